//! The Ultimatum Game, the offline environment, the DDPG policy and its
//! file.

use affcore::experiments::pretrain::{
    PretrainSpec, Pretrained, assess, compare, evaluate, pretrain, sensitivity,
};
use affcore::learning::ddpg::learning_device;
use affcore::learning::ddpg::{Ddpg, DdpgConfig, OutputInit};
use affcore::learning::policy_file;
use affcore_components::negotiation::{
    DecayTarget, MAX_REJECTIONS, OfferRule, Outcome, PretrainEnvConfig, PretrainEpisode,
    RewardConfig, Split, cosine_distance, fixed_increment_action, paper_acceptance, random_starts,
    respondent_affect,
};

use crate::common::temp_dir;

#[test]
fn the_acceptance_model_is_the_papers() {
    for (h, p) in [
        (1.0, 1.0),
        (0.7, 1.0),
        (0.69, 0.69),
        (0.5, 0.5),
        (0.49, 0.1),
        (0.4, 0.1),
        (0.39, 0.0),
        (0.0, 0.0),
    ] {
        assert_eq!(paper_acceptance(h), p, "share {h}");
    }
    let s = Split::offering(0.42);
    assert!((s.robot + s.participant - 1.0).abs() < 1e-12);
    assert_eq!(s.participant_points(), 40);
    assert_eq!(Split::offering(0.43).participant_points(), 45);
    assert_eq!(Split::offering(1.7).participant, 1.0);
}

#[test]
fn first_offers_are_drawn_as_their_reading_says() {
    use affcore_components::negotiation::FirstOffer;
    use rand_chacha::ChaCha8Rng;
    use rand_chacha::rand_core::SeedableRng;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut counts = [0usize; 4];
    let (mut uniform, n) = (0.0, 8000);
    for _ in 0..n {
        let points = FirstOffer::Bonbons.draw(&mut rng).participant_points();
        assert!([5, 10, 15, 20].contains(&points), "{points}");
        counts[(points / 5 - 1) as usize] += 1;
        let u = FirstOffer::Uniform.draw(&mut rng).participant;
        assert!((0.0..=0.2).contains(&u));
        uniform += u;
    }
    for c in counts {
        assert!((c as f64 / n as f64 - 0.25).abs() < 0.02, "{counts:?}");
    }
    assert!((100.0 * uniform / n as f64 - 10.0).abs() < 0.3);
    // The same stream gives the same rank of offer under both readings.
    let draw = |r: FirstOffer| r.draw(&mut ChaCha8Rng::seed_from_u64(9)).participant;
    let (u, b) = (draw(FirstOffer::Uniform), draw(FirstOffer::Bonbons));
    assert_eq!((u / 0.05).floor() + 1.0, (b / 0.05).round(), "{u} and {b}");
    // An episode's first offer follows the environment's reading.
    let env = PretrainEnvConfig {
        first_offer: FirstOffer::Bonbons,
        ..PretrainEnvConfig::default()
    };
    for seed in 0..20 {
        let e = PretrainEpisode::new(env, [0.2, 0.1], seed);
        let p = e.offer.participant * 100.0;
        assert!(
            (p / 5.0 - (p / 5.0).round()).abs() < 1e-9 && p >= 5.0,
            "{p}"
        );
    }
}

#[test]
fn a_negotiation_starts_low_and_is_aborted_after_twenty_rejections() {
    let env = PretrainEnvConfig::default();
    let rewards = RewardConfig::default();
    for seed in 0..50 {
        let mut e = PretrainEpisode::new(env, [0.2, 0.1], seed);
        assert!(e.offer.participant <= 0.2, "first offer {:?}", e.offer);
        // A robot that only ever lowers its offer is never accepted.
        let mut last = None;
        while e.outcome.is_none() {
            last = Some(e.step(-1.0, &rewards));
        }
        assert_eq!(e.outcome, Some(Outcome::Aborted));
        assert_eq!(e.rejections, MAX_REJECTIONS);
        assert_eq!(e.rounds, MAX_REJECTIONS);
        assert_eq!(e.robot_payoff(), 0.0);
        let last = last.expect("stepped");
        assert!(last.done && last.reward <= -0.99, "{last:?}");
    }
}

#[test]
fn rewards_follow_the_paper() {
    let r = RewardConfig::default();
    let (a, b, c) = (
        Split::offering(0.2),
        Split::offering(0.3),
        Split::offering(0.6),
    );
    assert!(
        (r.offer_reward(a, b) - 0.1 * r.offer).abs() < 1e-12,
        "a raise of 10 points while keeping more than half"
    );
    assert_eq!(r.offer_reward(b, a), 0.0, "a cut");
    assert!(
        (r.offer_reward(b, c) - 0.2 * r.offer).abs() < 1e-12,
        "only the part below half counts"
    );
    assert_eq!(
        r.offer_reward(c, Split::offering(0.7)),
        0.0,
        "the robot keeps less than half"
    );
    let per_raise = RewardConfig {
        offer_rule: OfferRule::PerRaise,
        ..r
    };
    assert_eq!(per_raise.offer_reward(a, b), per_raise.offer);
    assert_eq!(per_raise.offer_reward(b, c), 0.0);
    assert!(r.mood_reward([0.2, -0.5], [0.1, 0.4]) > 0.0, "valence up");
    assert!(r.mood_reward([0.1, 0.4], [0.2, -0.5]) < 0.0, "valence down");
    assert_eq!(cosine_distance([1.0, 0.0], [2.0, 0.0]), 0.0);
    assert!((cosine_distance([1.0, 0.0], [0.0, 1.0]) - 1.0).abs() < 1e-12);
    // A fairer offer leaves the respondent in a better mood.
    let env = PretrainEnvConfig::default();
    let mut fair = PretrainEpisode::new(env, [0.0, 0.0], 3);
    let mut unfair = PretrainEpisode::new(env, [0.0, 0.0], 3);
    if fair.outcome.is_none() {
        fair.step(1.0, &r);
        unfair.step(-1.0, &r);
        if fair.outcome.is_none() && unfair.outcome.is_none() {
            assert!(fair.mood[1] > unfair.mood[1]);
        }
    }
}

fn small_spec(episodes: usize) -> PretrainSpec {
    toml::from_str(&format!(
        "perception = \"p\"\nepisodes = {episodes}\nevaluation = 300\n"
    ))
    .expect("spec")
}

#[test]
fn the_offer_reward_per_point_pays_the_same_however_many_raises() {
    // From 10 to 50 points in 2, 8 or 40 raises: the per-point rule pays
    // offer x 0.4 each time; the per-raise rule pays for every raise, so a
    // policy that creeps up in small steps earns more.
    for rule in [OfferRule::PerPoint, OfferRule::PerRaise] {
        let r = RewardConfig {
            offer_rule: rule,
            ..RewardConfig::default()
        };
        let total = |raises: usize| -> f64 {
            (0..raises)
                .map(|i| {
                    let at = |k: usize| Split::offering(0.1 + 0.4 * k as f64 / raises as f64);
                    r.offer_reward(at(i), at(i + 1))
                })
                .sum()
        };
        let sums = [total(2), total(8), total(40)];
        match rule {
            OfferRule::PerPoint => {
                for s in sums {
                    assert!((s - 0.4 * r.offer).abs() < 1e-9, "{sums:?}");
                }
            }
            // The last raise reaches half: the robot no longer keeps more.
            OfferRule::PerRaise => assert_eq!(sums, [1.0, 7.0, 39.0].map(|n| n * r.offer)),
        }
    }
}

#[test]
fn the_start_state_decays_towards_its_target() {
    let start = [0.6, 0.7];
    let even = Split::offering(0.5);
    for target in [DecayTarget::Unfair, DecayTarget::Neutral] {
        let env = PretrainEnvConfig {
            decay_towards: target,
            ..PretrainEnvConfig::default()
        };
        let goal = match target {
            DecayTarget::Unfair => env.unfair,
            DecayTarget::Neutral => [0.0, 0.0],
        };
        let distance = |k: usize| {
            let a = respondent_affect(&env, start, k, even);
            ((a[0] - goal[0]).powi(2) + (a[1] - goal[1]).powi(2)).sqrt()
        };
        // s_k - u = (s_0 - u) exp(-decay k) for an even split (no shift).
        for k in [1, 5, 19] {
            let expected = distance(0) * (-env.decay * k as f64).exp();
            assert!((distance(k) - expected).abs() < 1e-12, "{target:?} {k}");
        }
    }
}

#[test]
fn an_untrained_actor_barely_moves_the_offer_with_lillicraps_initialisation() {
    let states: Vec<[f32; 4]> = random_starts(200, 4)
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let h = (i % 10) as f32 / 10.0;
            [m[0] as f32, m[1] as f32, 1.0 - h, h]
        })
        .collect();
    let largest = |init: OutputInit| {
        let ddpg = Ddpg::new(DdpgConfig {
            init,
            seed: 3,
            ..DdpgConfig::default()
        });
        states
            .iter()
            .map(|s| ddpg.act(*s).abs())
            .fold(0.0f32, f32::max)
    };
    assert!(largest(OutputInit::Lillicrap) < 0.05);
    assert!(largest(OutputInit::FanIn) > 0.1);
}

#[test]
fn the_plain_actor_is_the_trained_actor_without_its_graph() {
    let spec = small_spec(60);
    let starts = random_starts(50, 2);
    let trained = pretrain(&spec, &starts, 4, |_| {}).expect("trains");
    let plain = trained.ddpg.actor.plain(spec.env.max_step);
    assert_eq!(plain.max_step, spec.env.max_step);
    for (i, m) in starts.iter().enumerate() {
        let h = (i % 10) as f32 / 10.0;
        let s = [m[0] as f32, m[1] as f32, 1.0 - h, h];
        assert!((plain.act(s) - trained.ddpg.act(s)).abs() < 1e-5, "{s:?}");
    }
}

#[test]
fn a_pretraining_section_with_a_bad_reward_or_too_many_replications_is_refused() {
    let mut spec = small_spec(10);
    spec.rewards.mood = f64::NAN;
    let err = spec.validate().expect_err("NaN mood reward").to_string();
    assert!(
        err.contains("pretrain.rewards.mood") && err.contains("NaN"),
        "{err}"
    );
    let mut spec = small_spec(10);
    spec.replications = 1001;
    let err = spec.validate().expect_err("too many").to_string();
    assert!(
        err.contains("pretrain.replications") && err.contains("1001"),
        "{err}"
    );
    spec.replications = 9;
    assert!(spec.validate().is_ok());
}

#[test]
fn a_pretraining_episode_can_be_answered_by_a_simulated_participant() {
    use affcore_components::respondents::AcceptanceModel;
    // A hold-out who wants half: rejects every offer below 50 points and
    // accepts the first at or above it, where the paper's rule would accept
    // an even split half of the time; its reactions are the participant's,
    // not the decayed start state.
    let env = PretrainEnvConfig {
        respondent: Some(AcceptanceModel::HoldOut {
            target: 0.5,
            greed: 0.0,
        }),
        ..PretrainEnvConfig::default()
    };
    let rewards = RewardConfig::default();
    for seed in 0..20 {
        let mut episode = PretrainEpisode::new(env, [0.9, 0.9], seed);
        assert_eq!(
            episode.outcome, None,
            "the first offer is at most 20 points"
        );
        let mut moods = Vec::new();
        while episode.outcome.is_none() {
            let t = episode.step(0.5, &rewards);
            moods.push([t.next[0], t.next[1]]);
        }
        assert_eq!(episode.outcome, Some(Outcome::Accepted));
        assert!(episode.offer.participant >= 0.5 && episode.offer.participant < 0.6);
        // The mood after each rejection is the participant's reaction to
        // it, which no pleasant start survives: valence below the start's.
        assert!(
            moods[..moods.len() - 1].iter().all(|m| m[1] < 0.9),
            "{moods:?}"
        );
    }
    // A respondent's parameters are checked, naming the field.
    let mut spec = small_spec(10);
    spec.env.respondent = Some(AcceptanceModel::AffectCoupled {
        mas: 0.15,
        spread: 0.2,
        k: 20.0,
        anger: 2.0,
    });
    let err = spec.validate().expect_err("anger 2").to_string();
    assert!(
        err.contains("pretrain.env.respondent") && err.contains("anger"),
        "{err}"
    );
}

#[test]
fn sensitivity_recovers_the_slopes_of_a_linear_policy() {
    let states = [[0.1f32, -0.2, 0.7, 0.3], [-0.4, 0.3, 0.55, 0.45]];
    let policy = |s: [f32; 4]| 0.1 * s[0] - 0.2 * s[1] + 0.3 * s[3];
    let v = sensitivity(&states, 0.05, policy);
    // Points: 100 x max step x the coefficient.
    assert!((v.arousal - 0.5).abs() < 1e-3, "{v:?}");
    assert!((v.valence + 1.0).abs() < 1e-3, "{v:?}");
    assert!((v.offer - 1.5).abs() < 1e-3, "{v:?}");
    assert_eq!(v.states, 2);
}

/// Pre-trains `spec` on 500 random start states (seed 1) with seed 9.
fn pretrained(spec: &PretrainSpec) -> (Vec<[f64; 2]>, Pretrained) {
    let starts = random_starts(500, 1);
    let trained = pretrain(spec, &starts, 9, |_| {}).expect("trains");
    (starts, trained)
}

#[test]
fn pretraining_learns_the_papers_curve_with_steps_of_a_bonbon() {
    // The paper: negotiations per episode fall to about 10 as the policy
    // learns, with final offers of 40-60 %.
    let mut spec = small_spec(1500);
    spec.env.max_step = 0.05;
    let (starts, trained) = pretrained(&spec);
    let r = assess(&spec, &starts, 9, &trained);
    let (first, last) = (r.rounds_first, r.rounds_last);
    assert!(first > last + 2.0, "rounds {first} -> {last}");
    assert!(r.final_.mean_rounds <= 11.0, "{:?}", r.final_);
    assert!((0.4..=0.6).contains(&r.final_.mean_offer), "{:?}", r.final_);
}

#[test]
fn with_cheap_waiting_the_policy_reads_displeasure_as_time_to_give() {
    // With gamma 0.99 the policy raises its offer in small steps and learns
    // from the pre-training decay (towards aroused displeasure with every
    // rejection) that a displeased respondent means a long negotiation:
    // the lower the valence, the larger its raise (the paper's direction).
    let mut spec = small_spec(3000);
    spec.ddpg.gamma = 0.99;
    let (starts, trained) = pretrained(&spec);
    let v = assess(&spec, &starts, 9, &trained).sensitivity;
    // At least 3 points more per unit of valence lost (here about 6.4;
    // about 0 with the default discount), in steps of a few points.
    assert!(v.valence < -3.0, "{v:?}");
    assert!(v.mean_update < 5.0, "{v:?}");
}

#[test]
fn the_trained_policy_beats_the_fixed_increment_baseline() {
    // With room for an interior optimum (up to 20 points an update, the
    // default) DDPG learns more than a fixed raise; with a bonbon's worth
    // it learns to raise by the whole bonbon, which is the baseline.
    let spec = small_spec(3000);
    assert_eq!(spec.env.max_step, 0.2);
    let (starts, trained) = pretrained(&spec);
    let c = compare(&spec, &starts, 9, &trained.ddpg);
    assert!(
        c.policy.mean_payoff > c.baseline.mean_payoff,
        "trained {:?} against baseline {:?}",
        c.policy,
        c.baseline
    );
    // The baseline really is the fixed increment.
    let step = fixed_increment_action(spec.baseline_step, &spec.env);
    let again = evaluate(&spec, &starts, 9, spec.evaluation, |_| step);
    assert_eq!(again, c.baseline);
}

#[test]
fn pretraining_is_deterministic_and_the_policy_file_round_trips() {
    let spec = small_spec(120);
    let starts = random_starts(50, 2);
    let a = pretrain(&spec, &starts, 4, |_| {}).expect("trains");
    let b = pretrain(&spec, &starts, 4, |_| {}).expect("trains");
    assert_eq!(a.curve, b.curve);
    let probes = [[0.1f32, -0.3, 0.8, 0.2], [-0.6, 0.5, 0.55, 0.45]];
    for p in probes {
        assert_eq!(a.ddpg.act(p).to_bits(), b.ddpg.act(p).to_bits());
    }
    assert!(a.ddpg.updates > 0);
    let dir = temp_dir("policy");
    let path = dir.join("policy.safetensors");
    policy_file::save(&a.ddpg.actor, spec.env.max_step, &path).expect("saves");
    let device = learning_device();
    let loaded = policy_file::load(&path, &device).expect("loads");
    assert_eq!(loaded.max_step, spec.env.max_step);
    for p in probes {
        let x = affcore::learning::ddpg::act(&loaded.actor, p, &device);
        assert_eq!(x.to_bits(), a.ddpg.act(p).to_bits());
    }
    // Broken files are clear errors naming the file and what is wrong.
    let bytes = std::fs::read(&path).expect("reads");
    let broken = |data: &[u8]| -> String {
        match policy_file::parse(data, "p.safetensors", &device) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("accepted a broken file"),
        }
    };
    let err = broken(&bytes[..bytes.len() / 2]);
    assert!(err.contains("p.safetensors"), "{err}");
    let err = broken(b"not a policy");
    assert!(
        err.contains("p.safetensors") && err.contains("safetensors"),
        "{err}"
    );
    // Same-length edits of the header keep the file well-formed.
    let edit = |from: &[u8], to: &[u8]| -> Vec<u8> {
        let mut out = bytes.clone();
        let at = out
            .windows(from.len())
            .position(|w| w == from)
            .expect("the header holds it");
        out[at..at + from.len()].copy_from_slice(to);
        out
    };
    let err = broken(&edit(b"affcore-policy", b"affcore-xolicy"));
    assert!(
        err.contains("field `affcore-policy`") && err.contains("missing"),
        "{err}"
    );
    let err = broken(&edit(b"actor.hidden.bias", b"actor.hidden.bixs"));
    assert!(
        err.contains("field `actor.hidden.bias`") && err.contains("missing"),
        "{err}"
    );
    // A step beyond the 100 points (a share above 1) is refused.
    // (The header's metadata is a JSON string inside JSON: quotes escaped.)
    let key = "max_step\\\":";
    let step = format!("{key}{}", spec.env.max_step);
    let huge = format!("{key}{}", "9".repeat(step.len() - key.len()));
    let err = broken(&edit(step.as_bytes(), huge.as_bytes()));
    assert!(err.contains("max_step") && err.contains("(0, 1]"), "{err}");
    // A tensor the actor does not have: the file of another network.
    let with_extra = crate::common::with_extra_tensor(&bytes, "critic.hidden.weight");
    let err = broken(&with_extra);
    assert!(
        err.contains("field `critic.hidden.weight`")
            && err.contains("a tensor the actor does not have"),
        "{err}"
    );
    let missing = policy_file::load(&dir.join("none.safetensors"), &device);
    assert!(missing.is_err_and(|e| e.to_string().contains("none.safetensors")));
}

type Shared<T> = std::sync::Arc<std::sync::Mutex<Vec<T>>>;

/// A fixed policy that records the states it acts on and what it is taught.
struct Fixed {
    action: f32,
    acted: Shared<[f32; 4]>,
    taught: Shared<affcore_components::negotiation::Transition>,
}

impl affcore_systems::negotiation::NegotiationPolicy for Fixed {
    fn act(&mut self, state: [f32; 4]) -> f32 {
        self.acted.lock().expect("lock").push(state);
        self.action
    }
    fn max_step(&self) -> f64 {
        0.1
    }
    fn learn(&mut self, t: affcore_components::negotiation::Transition) {
        self.taught.lock().expect("lock").push(t);
    }
}

type Played = (
    affcore::engine::sessions::SessionFigures,
    Vec<affcore_components::negotiation::Transition>,
    Vec<[f32; 4]>,
);

fn play(action: f32, n: usize) -> Played {
    play_with(action, n, None)
}

fn play_with(
    action: f32,
    n: usize,
    participants: Option<affcore_components::respondents::AcceptanceModel>,
) -> Played {
    use affcore::engine::sessions::{SessionSettings, run_negotiations};
    let (model, space) = crate::common::small_perception();
    let taught = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let acted = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let policy = Fixed {
        action,
        acted: acted.clone(),
        taught: taught.clone(),
    };
    let figures = run_negotiations(
        &model,
        &space,
        Box::new(policy),
        SessionSettings {
            rewards: RewardConfig::default(),
            reaction: PretrainEnvConfig::default(),
            watch: 2,
            participants,
        },
        &random_starts(n, 3),
        8,
    )
    .expect("sessions run");
    let taught = taught.lock().expect("lock").clone();
    let acted = acted.lock().expect("lock").clone();
    (figures, taught, acted)
}

#[test]
fn sessions_in_the_world_follow_the_rules_with_a_mock_policy() {
    crate::common::init_pools();
    // A robot that only lowers its offer: every session is aborted after
    // 20 rejections, 20 offer entities each, nobody gets anything.
    let (never, taught, _) = play(-1.0, 4);
    assert_eq!(never.acceptance_rate, 0.0);
    assert_eq!(never.mean_payoff, 0.0);
    assert_eq!(never.mean_rounds, 20.0);
    assert_eq!(never.offers, 4 * 20);
    // Each update is taught once its answer is known; the last one ends the
    // negotiation with the abort penalty.
    assert_eq!(taught.len(), 4 * 19);
    assert_eq!(taught.iter().filter(|t| t.done).count(), 4);
    assert!(taught.iter().filter(|t| t.done).all(|t| t.reward <= -0.99));
    // The mood follows each participant's reaction while the robot watches.
    assert!(taught.iter().any(|t| t.next[0] != 0.0 || t.next[1] != 0.0));
    // A robot that raises by 10 points a round reaches 70 % within 8 offers,
    // which is always accepted.
    let (generous, ..) = play(1.0, 4);
    assert_eq!(generous.acceptance_rate, 1.0);
    assert!(generous.mean_rounds <= 8.0, "{generous:?}");
    assert!(generous.mean_offer <= 0.9 && generous.mean_offer >= 0.4);
    // Simulated participants answer through their own models: a hold-out
    // who wants 95 % accepts once ten-point raises reach it, never a cut.
    let holdout = affcore_components::respondents::AcceptanceModel::HoldOut {
        target: 0.95,
        greed: 0.0,
    };
    let (held, ..) = play_with(1.0, 3, Some(holdout));
    assert_eq!(held.acceptance_rate, 1.0);
    assert!(held.mean_offer >= 0.95, "{held:?}");
    let (stingy, ..) = play_with(-1.0, 3, Some(holdout));
    assert_eq!(stingy.acceptance_rate, 0.0);
}

#[test]
fn a_transition_ends_at_the_state_the_policy_acts_on_next() {
    crate::common::init_pools();
    // One session at a time, so acts and lessons alternate: update k is
    // taught before update k + 1 is chosen, and its next state is the state
    // that choice is made in, with the mood the participant's reaction to
    // the rejected offer left (the mood reward reads the same two moods).
    for action in [-1.0, 0.3] {
        let (_, taught, acted) = play(action, 1);
        assert_eq!(taught.len(), acted.len(), "every update is taught once");
        let last = taught.len() - 1;
        for (k, t) in taught.iter().enumerate() {
            assert_eq!(t.state, acted[k], "update {k}'s state");
            assert_eq!(t.done, k == last, "only the last update ends it");
            if k == last {
                continue;
            }
            assert_eq!(
                t.next,
                acted[k + 1],
                "update {k} ends where {} begins",
                k + 1
            );
            let moods = |s: [f32; 4]| [f64::from(s[0]), f64::from(s[1])];
            let split = |s: [f32; 4]| affcore_components::negotiation::Split {
                robot: f64::from(s[2]),
                participant: f64::from(s[3]),
            };
            let reward = affcore_components::negotiation::session_reward(
                &RewardConfig::default(),
                split(t.state),
                split(t.next),
                moods(t.state),
                moods(t.next),
                None,
            );
            assert!(
                (f64::from(t.reward) - reward).abs() < 1e-6,
                "update {k}'s reward"
            );
        }
    }
}

#[test]
fn a_learning_policy_keeps_learning_in_sessions() {
    use affcore::engine::sessions::{LoadedPolicy, SessionSettings, run_negotiations};
    crate::common::init_pools();
    let spec = small_spec(60);
    let starts = random_starts(20, 5);
    let trained = pretrain(&spec, &starts, 6, |_| {}).expect("trains");
    let before = trained.ddpg.updates;
    let probe = [0.0f32, 0.0, 0.9, 0.1];
    let acted = trained.ddpg.act(probe);
    let (model, space) = crate::common::small_perception();
    let settings = SessionSettings {
        rewards: spec.rewards,
        reaction: spec.env,
        watch: 2,
        participants: None,
    };
    let figures = run_negotiations(
        &model,
        &space,
        Box::new(LoadedPolicy::learning(trained.ddpg, spec.env.max_step)),
        settings,
        &starts[..6],
        2,
    )
    .expect("sessions run");
    assert_eq!(figures.sessions, 6);
    assert!(figures.offers >= 6);
    assert!(
        figures.policy_updates > before,
        "it learned from the sessions: {} -> {}",
        before,
        figures.policy_updates
    );
    // A frozen copy of the same actor plays the same sessions the same way.
    let again = pretrain(&spec, &starts, 6, |_| {}).expect("trains");
    assert_eq!(again.ddpg.updates, before);
    assert_eq!(again.ddpg.act(probe).to_bits(), acted.to_bits());
    let frozen = run_negotiations(
        &model,
        &space,
        Box::new(LoadedPolicy::frozen(
            again.ddpg.actor.clone(),
            spec.env.max_step,
        )),
        settings,
        &starts[..6],
        2,
    )
    .expect("sessions run");
    let replay = run_negotiations(
        &model,
        &space,
        Box::new(LoadedPolicy::frozen(again.ddpg.actor, spec.env.max_step)),
        settings,
        &starts[..6],
        2,
    )
    .expect("sessions run");
    assert_eq!(frozen, replay, "frozen sessions are deterministic");
    assert_eq!(frozen.policy_updates, 0);
}

#[test]
fn the_robots_own_mood_follows_the_respondent_compressed() {
    use affcore::experiments::pretrain::RobotMoodMaker;
    use affcore_components::negotiation::{EpisodeMoodMaker, EpisodeMoodSource};
    let (model, space) = crate::common::small_perception();
    let env = PretrainEnvConfig {
        mood: EpisodeMoodSource::Robot,
        ..PretrainEnvConfig::default()
    };
    let maker = RobotMoodMaker {
        model,
        space,
        watch: 3,
        personality: None,
    };
    let rewards = RewardConfig::default();
    // A robot that never raises: twenty rejections, the respondent's
    // affect decaying towards a wronged respondent's (0.5, -0.8).
    let play = |seed: u64| -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let mut robot = PretrainEpisode::watched(env, [0.0, 0.6], seed, maker.make(seed));
        let mut respondent = PretrainEpisode::new(env, [0.0, 0.6], seed);
        let (mut a, mut b) = (vec![robot.mood], vec![respondent.mood]);
        while robot.outcome.is_none() {
            robot.step(-1.0, &rewards);
            respondent.step(-1.0, &rewards);
            a.push(robot.mood);
            b.push(respondent.mood);
        }
        (a, b)
    };
    let (robot, respondent) = play(5);
    assert_eq!(robot.len(), respondent.len());
    // The same negotiation, another mood: the respondent's ends near
    // (0.5, -0.8); the robot's mean over its mood neurons follows it from
    // the pleased start, more slowly.
    let (r_end, p_end) = (robot[robot.len() - 1], respondent[respondent.len() - 1]);
    assert!(p_end[1] < -0.7, "{p_end:?}");
    assert!(robot[0][1] > 0.2, "starts pleased: {:?}", robot[0]);
    assert!(
        r_end[1] < robot[0][1] - 0.3,
        "falls: {:?} -> {r_end:?}",
        robot[0]
    );
    assert!(r_end[1] > p_end[1], "compressed: {r_end:?} vs {p_end:?}");
    assert_eq!(play(5).0, robot, "deterministic");
    assert_ne!(play(6).0, robot, "another respondent");
    // Pre-training refuses the robot's mood without its pipeline.
    let mut spec = small_spec(10);
    spec.env.mood = EpisodeMoodSource::Robot;
    let err = pretrain(&spec, &random_starts(5, 1), 1, |_| {})
        .err()
        .expect("refused")
        .to_string();
    assert!(err.contains("pretrain.env.mood"), "{err}");
}

#[test]
fn non_finite_or_out_of_range_settings_are_refused_with_their_field() {
    for (extra, field) in [
        ("rewards = { mood = nan }", "pretrain.rewards.mood"),
        ("rewards = { accepted = inf }", "pretrain.rewards.accepted"),
        ("ddpg = { actor-lr = nan }", "pretrain.ddpg.actor-lr"),
        ("ddpg = { critic-lr = -1.0 }", "pretrain.ddpg.critic-lr"),
        ("ddpg = { noise-start = inf }", "pretrain.ddpg.noise-start"),
        ("env = { decay = nan }", "pretrain.env.decay"),
        ("env = { fairness = -0.5 }", "pretrain.env.fairness"),
        ("env = { unfair = [0.5, -2.0] }", "pretrain.env.unfair[1]"),
        ("env = { max-step = 5.0 }", "pretrain.env.max-step"),
    ] {
        let spec: PretrainSpec =
            toml::from_str(&format!("perception = \"p\"\n{extra}\n")).expect("parses");
        let err = spec.validate().expect_err("refused").to_string();
        assert!(err.contains(&format!("field `{field}`")), "{extra}: {err}");
    }
}

#[test]
fn on_the_robots_own_mood_a_patient_discount_raises_more_the_less_pleased() {
    use affcore::experiments::pretrain::RobotMoodMaker;
    use affcore_components::negotiation::EpisodeMoodSource;
    // Pre-trained on the moods the robot's pipeline makes (as in sessions)
    // with Lillicrap et al.'s discount: the less pleased its mood, the more
    // it raises (the paper's direction), and its negotiations shorten as it
    // learns. (In sessions it then adds about 14 points an update, where
    // the same discount on the respondent's affect adds about 0:
    // docs/personality-chain.md.)
    let (model, space) = crate::common::small_perception();
    let mut spec = small_spec(3000);
    spec.ddpg.gamma = 0.99;
    spec.env.mood = EpisodeMoodSource::Robot;
    spec.robot_mood = Some(std::sync::Arc::new(RobotMoodMaker {
        model,
        space,
        watch: 3,
        personality: None,
    }));
    let (starts, trained) = pretrained(&spec);
    let a = assess(&spec, &starts, 9, &trained);
    let v = a.sensitivity;
    // At least a point more per unit of valence lost (here about 3.3).
    assert!(v.valence < -1.0, "{v:?}");
    assert!(a.rounds_last < a.rounds_first, "{a:?}");
}

#[test]
fn a_personality_in_pretraining_gives_its_robot_its_own_mood() {
    use affcore::experiments::crowd::condition;
    use affcore::experiments::pretrain::{Personality, RobotMoodMaker};
    use affcore_components::affective_core::Plasticity;
    use affcore_components::negotiation::{EpisodeMoodMaker, EpisodeMoodSource};
    let (model, space) = crate::common::small_perception();
    let networks = crate::common::small_cores();
    let env = PretrainEnvConfig {
        mood: EpisodeMoodSource::Robot,
        ..PretrainEnvConfig::default()
    };
    let maker = |name: Option<&str>| RobotMoodMaker {
        model: model.clone(),
        space: space.clone(),
        watch: 3,
        personality: name.map(|n| {
            let condition = condition(n).expect("a condition");
            Personality {
                condition,
                cores: networks.cores(condition, Plasticity::Frozen),
            }
        }),
    };
    let rewards = RewardConfig::default();
    // The same respondent, rejecting twenty offers that never rise.
    let moods = |maker: &RobotMoodMaker<f32>| -> Vec<[f64; 2]> {
        let mut episode = PretrainEpisode::watched(env, [0.0, 0.6], 5, maker.make(5));
        let mut moods = vec![episode.mood];
        while episode.outcome.is_none() {
            episode.step(-1.0, &rewards);
            moods.push(episode.mood);
        }
        moods
    };
    let (none, patient, impatient) = (
        moods(&maker(None)),
        moods(&maker(Some("patient-excitatory"))),
        moods(&maker(Some("impatient-inhibitory"))),
    );
    assert_eq!(none.len(), impatient.len(), "the same negotiation");
    assert_ne!(none, impatient);
    assert_ne!(patient, impatient);
    // Each episode's robot starts from fresh cores: the same moods again.
    assert_eq!(moods(&maker(Some("impatient-inhibitory"))), impatient);
    // The excitatory robot is the more aroused of the two over the episode.
    let mean_arousal = |m: &[[f64; 2]]| m.iter().map(|x| x[0]).sum::<f64>() / m.len() as f64;
    assert!(
        mean_arousal(&patient) > mean_arousal(&impatient),
        "{patient:?} against {impatient:?}"
    );
}

#[test]
fn personalities_are_refused_without_the_robots_mood_or_with_a_bad_name() {
    for (extra, said) in [
        (
            "personalities = [\"impatient\"]",
            "field `pretrain.personalities` = [\"impatient\"]: a personality acts through",
        ),
        (
            "personalities = [\"no-core\"]\nenv = { mood = \"robot\" }",
            "field `pretrain.personalities[0]` = \"no-core\": the main policy is the No Core",
        ),
        (
            "personalities = [\"patient\", \"stubborn\"]\nenv = { mood = \"robot\" }",
            "field `pretrain.personalities[1]` = \"stubborn\": not a core condition",
        ),
        (
            "personalities = [\"patient\", \"patient\"]\nenv = { mood = \"robot\" }",
            "field `pretrain.personalities[1]` = \"patient\": listed twice",
        ),
    ] {
        let spec: PretrainSpec =
            toml::from_str(&format!("perception = \"p\"\n{extra}\n")).expect("parses");
        let err = spec.validate().expect_err("refused").to_string();
        assert!(err.contains(said), "{extra}: {err}");
    }
    let spec: PretrainSpec = toml::from_str(
        "perception = \"p\"\npersonalities = [\"patient\"]\nenv = { mood = \"robot\" }\n",
    )
    .expect("parses");
    spec.validate()
        .expect("a personality with the robot's mood");
}

#[test]
fn a_personal_policy_lives_beside_the_main_one() {
    use affcore::experiments::pretrain::personal_policy_file;
    use std::path::Path;
    assert_eq!(
        personal_policy_file(Path::new("runs/pretrain/policy.safetensors"), "patient"),
        Path::new("runs/pretrain/policy-patient.safetensors")
    );
    assert_eq!(
        personal_policy_file(Path::new("saved/mine.safetensors"), "impatient-inhibitory"),
        Path::new("saved/mine-impatient-inhibitory.safetensors")
    );
}
