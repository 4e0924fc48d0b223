//! The user study with simulated participants: its figures, its files and
//! its determinism.

use affcore::experiments::study::{
    Estimate, StudyResults, chain_of, paper_implied_g_interactions, results_of,
};
use affcore::experiments::study::{
    Group, NegotiationRecord, ParticipantRecord, StudyCondition, StudyRun, StudySpec,
};
use affcore_components::negotiation::Outcome;
use affcore_components::respondents::{
    AcceptanceModel, Participant, PopulationShare, Style, draw_acceptance,
};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::cli::{affcore, run_on_one_and_two_threads, same_in_both};
use crate::common::{data_path, read_json, temp_dir};

#[test]
fn an_estimate_is_the_mean_and_its_standard_error() {
    let e = Estimate::of(&[1.0, 2.0, 3.0, 6.0]);
    assert_eq!(e.mean, Some(3.0));
    // Sample sd sqrt(14 / 3), over sqrt(4).
    assert!((e.se.expect("se") - (14.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
    assert_eq!(e.n, 4);
    let one = Estimate::of(&[5.0]);
    assert_eq!((one.mean, one.se), (Some(5.0), None));
    assert_eq!(Estimate::of(&[]).mean, None);
}

fn record(
    participant: usize,
    condition: StudyCondition,
    outcome: Outcome,
    offers: &[f64],
) -> NegotiationRecord {
    NegotiationRecord {
        participant,
        group: Group::PatientHighArousal,
        condition,
        order: 1,
        outcome,
        rejections: match outcome {
            Outcome::Accepted => offers.len() - 1,
            Outcome::Aborted => offers.len(),
        },
        offers: offers.to_vec(),
        moods: vec![None; offers.len()],
    }
}

fn spec() -> StudySpec {
    toml::from_str("").expect("a study section")
}

#[test]
fn the_papers_table_implies_smaller_effects_than_its_text() {
    // Interactions 8.71 +- 0.64 (28 accepted of 31), 9.35 +- 1.13 (14 of
    // 16), 8.33 +- 1.20 (12 of 15): standard deviations 3.39, 4.23, 4.16.
    let g = paper_implied_g_interactions();
    let expected = [0.17, -0.10, -0.24];
    for (g, e) in g.iter().zip(expected) {
        assert!((g - e).abs() < 0.01, "{g} against {e}");
    }
}

#[test]
fn the_chain_averages_mood_and_updates_per_negotiation() {
    use Outcome::Accepted;
    use StudyCondition::{Baseline, ImpatientLowArousal, PatientHighArousal};
    let with_moods = |participant, condition, offers: &[f64], moods: &[[f64; 2]]| {
        let mut r = record(participant, condition, Accepted, offers);
        r.moods = moods.iter().map(|m| Some(*m)).collect();
        r
    };
    let run = StudyRun {
        participants: Vec::new(),
        negotiations: vec![
            // The first offer's mood is not an update's: it is left out.
            with_moods(
                0,
                Baseline,
                &[10.0, 20.0, 40.0],
                &[[9.0, 9.0], [0.2, 0.1], [0.4, 0.3]],
            ),
            with_moods(1, Baseline, &[10.0, 16.0], &[[9.0, 9.0], [0.1, 0.0]]),
            with_moods(
                0,
                PatientHighArousal,
                &[0.0, 5.0],
                &[[9.0, 9.0], [0.5, 0.2]],
            ),
            with_moods(
                1,
                PatientHighArousal,
                &[0.0, 5.0, 10.0],
                &[[9.0, 9.0], [0.6, 0.3], [0.6, 0.1]],
            ),
            with_moods(2, ImpatientLowArousal, &[20.0], &[[9.0, 9.0]]),
        ],
        nico: Default::default(),
    };
    let chain = chain_of(&run);
    let close = |a: Option<f64>, b: f64| a.is_some_and(|a| (a - b).abs() < 1e-12);
    assert!(close(chain.mood_arousal.baseline.mean, (0.3 + 0.1) / 2.0));
    assert!(close(chain.mood_valence.baseline.mean, (0.2 + 0.0) / 2.0));
    assert!(close(chain.update.baseline.mean, (15.0 + 6.0) / 2.0));
    assert!(close(
        chain.mood_arousal.patient_high_arousal.mean,
        (0.5 + 0.6) / 2.0
    ));
    assert!(close(chain.update.patient_high_arousal.mean, 5.0));
    // A negotiation without updates has neither.
    assert_eq!(chain.update.impatient_low_arousal.n, 0);
    assert_eq!(chain.mood_arousal.impatient_low_arousal.n, 0);
    let g = chain.mood_arousal.hedges_g.baseline_vs_patient_high_arousal;
    let expected = affcore_components::stats::hedges_g(&[0.5, 0.6], &[0.3, 0.1]).expect("g");
    assert!(g.is_some_and(|g| (g - expected).abs() < 1e-12 && g > 0.0));
}

#[test]
fn the_tables_figures_follow_the_papers_definitions() {
    use Outcome::{Aborted, Accepted};
    use StudyCondition::{Baseline, ImpatientLowArousal, PatientHighArousal};
    let run = StudyRun {
        participants: (0..4)
            .map(|i| ParticipantRecord {
                participant: i,
                group: Group::PatientHighArousal,
                acceptance: "paper".into(),
                style: Some(Style::Fawning),
                expressiveness: Some(1.0),
                baseline_first: true,
                mood_after_introduction: None,
            })
            .collect(),
        negotiations: vec![
            record(0, Baseline, Accepted, &[10.0, 30.0, 45.0]),
            record(1, Baseline, Accepted, &[20.0, 40.0]),
            record(2, Baseline, Aborted, &[5.0; 20]),
            record(3, Baseline, Accepted, &[15.0, 55.0, 50.0, 48.0]),
            record(0, PatientHighArousal, Accepted, &[10.0, 20.0]),
            record(1, PatientHighArousal, Accepted, &[12.0]),
            record(2, ImpatientLowArousal, Aborted, &[60.0; 20]),
            record(3, ImpatientLowArousal, Aborted, &[52.0; 20]),
        ],
        nico: Default::default(),
    };
    let r = results_of(&spec(), &run);
    let b = &r.conditions.baseline;
    assert_eq!(b.negotiations, 4);
    // Rejections before acceptance, accepted negotiations only: 2, 1, 3.
    assert_eq!(b.interactions.mean, Some(2.0));
    assert_eq!(b.interactions.n, 3);
    assert_eq!(b.rejections_all.mean, Some((2.0 + 1.0 + 20.0 + 3.0) / 4.0));
    assert_eq!(b.first_offer.mean, Some(12.5));
    assert_eq!(b.accepted_offer.mean, Some((45.0 + 40.0 + 48.0) / 3.0));
    assert_eq!(b.final_offer_if_rejected.mean, Some(5.0));
    assert_eq!(
        b.final_offer_if_rejected.se, None,
        "one aborted negotiation"
    );
    // Only the fourth reached 50 points (and went back down).
    assert_eq!(b.offered_at_least_50, 0.25);
    assert_eq!(b.success_rate, 0.75);
    let p = &r.conditions.patient_high_arousal;
    assert_eq!((p.success_rate, p.offered_at_least_50), (1.0, 0.0));
    assert_eq!(p.final_offer_if_rejected.n, 0);
    let i = &r.conditions.impatient_low_arousal;
    assert_eq!((i.success_rate, i.interactions.n), (0.0, 0));
    assert_eq!(i.final_offer_if_rejected.mean, Some(56.0));
    // Hedges' g of interactions: baseline (2, 1, 3) against patient (1, 0).
    let g = r
        .hedges_g
        .interactions
        .baseline_vs_patient_high_arousal
        .expect("g");
    let expected = affcore_components::stats::hedges_g(&[1.0, 0.0], &[2.0, 1.0, 3.0]).expect("g");
    assert!((g - expected).abs() < 1e-12 && g < 0.0, "{g}");
    assert!(
        r.hedges_g
            .interactions
            .baseline_vs_impatient_low_arousal
            .is_none()
    );
    // `results.json` writes a missing mean or error as null, and reads
    // back as what was written.
    let json = serde_json::to_value(&r).expect("json");
    assert_eq!(
        json["conditions"]["baseline"]["final_offer_if_rejected"],
        serde_json::json!({"mean": 5.0, "se": null, "n": 1})
    );
    assert_eq!(
        json["conditions"]["impatient_low_arousal"]["accepted_offer"],
        serde_json::json!({"mean": null, "se": null, "n": 0})
    );
    let back: StudyResults = serde_json::from_value(json).expect("reads back");
    assert_eq!(back.conditions, r.conditions);
    assert_eq!(back.hedges_g, r.hedges_g);
}

#[test]
fn populations_draw_by_share_and_fehr_schmidt_resolves_per_person() {
    let population = [
        PopulationShare {
            share: 3.0,
            acceptance: AcceptanceModel::Paper,
        },
        PopulationShare {
            share: 1.0,
            acceptance: AcceptanceModel::FehrSchmidtPopulation,
        },
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let draws: Vec<AcceptanceModel> = (0..4000)
        .map(|_| draw_acceptance(&population, &mut rng))
        .collect();
    let paper = draws
        .iter()
        .filter(|m| **m == AcceptanceModel::Paper)
        .count();
    assert!(
        (2850..3150).contains(&paper),
        "{paper} of 4000, expected 3000"
    );
    let mut alphas = std::collections::BTreeMap::new();
    for seed in 0..2000 {
        let p = Participant::new(AcceptanceModel::FehrSchmidtPopulation, seed);
        let AcceptanceModel::InequityAversion { alpha } = p.model else {
            panic!("resolved to {:?}", p.model);
        };
        *alphas.entry((alpha * 10.0) as u32).or_insert(0usize) += 1;
    }
    assert_eq!(alphas.keys().copied().collect::<Vec<_>>(), [0, 5, 10, 40]);
    assert!((140..260).contains(&alphas[&40]), "{alphas:?}");
}

#[test]
fn the_introduction_is_pleasant_and_bounded() {
    let mut p = Participant::new(AcceptanceModel::Paper, 3);
    let intro = p.introduce(8);
    assert_eq!(intro.len(), 8);
    assert!(intro.iter().flatten().all(|v| (-1.0..=1.0).contains(v)));
    let valence: f64 = intro[3..].iter().map(|av| av[1]).sum::<f64>() / 5.0;
    assert!(valence > 0.05, "{valence}");
}

#[test]
fn a_study_without_a_policy_or_with_a_bad_population_is_refused() {
    let dir = temp_dir("study-refused");
    let text = std::fs::read_to_string(data_path("study-small.toml")).expect("reads");
    let no_pretrain = text.replace("[pretrain]", "[unused]");
    let cut = no_pretrain.find("[unused]").expect("section");
    let end = no_pretrain.find("[study]").expect("section");
    let no_policy = format!("{}{}", &no_pretrain[..cut], &no_pretrain[end..]);
    std::fs::write(dir.join("a.toml"), no_policy).expect("writes");
    let out = affcore(&["check", "a.toml"], &dir);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("a.toml") && err.contains("study.policy"),
        "{err}"
    );

    let missing = text.replace("folder = \".\"", "policy = \"nowhere.safetensors\"");
    std::fs::write(dir.join("b.toml"), missing).expect("writes");
    let err = String::from_utf8_lossy(&affcore(&["check", "b.toml"], &dir).stderr).into_owned();
    assert!(
        err.contains("field `study.policy` = \"nowhere.safetensors\": no such file"),
        "{err}"
    );
    // A file that is there but not a policy is opened and refused by check.
    std::fs::write(dir.join("nowhere.safetensors"), b"not a policy").expect("writes");
    let err = String::from_utf8_lossy(&affcore(&["check", "b.toml"], &dir).stderr).into_owned();
    assert!(
        err.contains("field `study.policy`") && err.contains("nowhere.safetensors"),
        "{err}"
    );

    let in_study = |line: &str| text.replace("[study]\n", &format!("[study]\n{line}\n"));
    let bad = in_study("population = [{ share = -1.0, acceptance = { model = \"paper\" } }]");
    std::fs::write(dir.join("c.toml"), bad).expect("writes");
    let err = String::from_utf8_lossy(&affcore(&["check", "c.toml"], &dir).stderr).into_owned();
    assert!(
        err.contains("field `study.population[0].share` = -1"),
        "{err}"
    );

    let typo = in_study(
        "population = [{ share = 1.0, acceptance = { model = \"logistic\", s50 = 0.2, kk = 3.0 } }]",
    );
    std::fs::write(dir.join("d.toml"), typo).expect("writes");
    let err = String::from_utf8_lossy(&affcore(&["check", "d.toml"], &dir).stderr).into_owned();
    assert!(err.contains("d.toml") && err.contains("kk"), "{err}");
}

#[test]
fn the_study_writes_its_table_and_figures_the_same_on_one_and_two_threads() {
    let dir = run_on_one_and_two_threads("study-small.toml", "cli-study");
    let out = dir.join("one");
    let results: StudyResults = read_json(&out.join("results.json"));
    assert_eq!(results.participants, 7);
    for (c, n) in [
        (StudyCondition::Baseline, 7),
        (StudyCondition::PatientHighArousal, 4),
        (StudyCondition::ImpatientLowArousal, 3),
    ] {
        let r = results.conditions.get(c);
        assert_eq!(r.negotiations, n, "{c:?}");
        for (share, v) in [
            ("offered_at_least_50", r.offered_at_least_50),
            ("success_rate", r.success_rate),
        ] {
            assert!((0.0..=1.0).contains(&v), "{c:?}.{share} = {v}");
        }
        let first = r.first_offer.mean.expect("first offer");
        assert!((0.0..=20.0).contains(&first), "{c:?}: {first}");
    }
    // Two more studies with new participants, each with the paper's
    // directions checked, tallied in the report.
    let reps = &results.replications;
    assert_eq!(reps.len(), 2);
    assert_ne!(reps[0].seed, reps[1].seed);
    assert_ne!(reps[0].conditions, results.conditions);
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(report.contains("| the paper's direction | this study | holds in |"));
    assert!(report.contains("imply +0.17, -0.10 and -0.24"), "{report}");
    let chain = results.chain.mood_arousal.baseline.mean;
    assert!(chain.is_some_and(|a| (-1.0..=1.0).contains(&a)));
    let negotiations = &results.negotiations;
    assert_eq!(negotiations.len(), 14);
    for pair in negotiations.chunks(2) {
        assert_eq!(pair[0].participant, pair[1].participant);
        assert_eq!((pair[0].order, pair[1].order), (1, 2));
        let baselines = pair
            .iter()
            .filter(|n| n.condition == StudyCondition::Baseline)
            .count();
        assert_eq!(baselines, 1, "one baseline negotiation each: {pair:?}");
    }
    for n in negotiations {
        let offers = n.offers.len();
        match n.outcome {
            Outcome::Accepted => assert_eq!(offers, n.rejections + 1, "{n:?}"),
            Outcome::Aborted => assert_eq!((offers, n.rejections), (20, 20), "{n:?}"),
        }
        assert_eq!(n.moods.len(), offers);
    }
    for png in [
        "offer_trajectories.png",
        "mood_over_rounds.png",
        "replications.png",
    ] {
        assert!(
            std::fs::read(out.join(png))
                .expect(png)
                .starts_with(b"\x89PNG"),
            "{png}"
        );
    }
    assert!(out.join("pretrain/policy.safetensors").is_file());
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(
        report.contains("## User study with simulated participants")
            && report.contains("| Interactions |")
            && report.contains("What the gaps come from"),
        "{report}"
    );
    same_in_both(
        &dir,
        &[
            "results.json",
            "negotiations.csv",
            "report.md",
            "summary.json",
        ],
    );
}

/// A policy whose action is NaN.
struct Broken;

/// A policy that always raises by half its range.
pub struct Steady;

impl affcore_systems::negotiation::NegotiationPolicy for Steady {
    fn act(&mut self, _state: [f32; 4]) -> f32 {
        0.5
    }
    fn max_step(&self) -> f64 {
        0.1
    }
}

impl affcore_systems::negotiation::NegotiationPolicy for Broken {
    fn act(&mut self, _state: [f32; 4]) -> f32 {
        f32::NAN
    }
    fn max_step(&self) -> f64 {
        0.1
    }
}

/// A World built as the study builds it: one participant (whose source is
/// `source`) negotiating with a No Core robot that plays `policy`, in a
/// session named `p00-baseline`.
fn study_world(
    source: Box<dyn affcore_components::perception::PerceptionSource>,
    policy: Box<dyn affcore_systems::negotiation::NegotiationPolicy>,
) -> (bevy_ecs::world::World, bevy_ecs::entity::Entity) {
    use affcore::engine::world::{session_world, spawn_participant, start_negotiation};
    use affcore_components::negotiation::{RewardConfig, Split};
    use affcore_components::session::{Respondent, SessionName};
    crate::common::init_pools();
    let (model, _) = crate::common::small_perception();
    let mut world = session_world(model, 2);
    world.insert_resource(affcore_systems::negotiation::Policy::new(
        policy,
        RewardConfig::default(),
    ));
    // Someone who never accepts, so the negotiation runs on.
    let user = spawn_participant::<f32>(
        &mut world,
        source,
        Respondent::Participant(Participant::new(
            AcceptanceModel::Logistic { s50: 2.0, k: 10.0 },
            3,
        )),
    )
    .expect("user");
    let robot = affcore::engine::world::spawn_no_core_robot::<f32>(&mut world).expect("robot");
    let session = start_negotiation(&mut world, robot, user, Split::offering(0.3), 2);
    world
        .entity_mut(session)
        .insert(SessionName("p00-baseline".to_owned()));
    (world, user)
}

fn calm_source() -> affcore_components::perception::SyntheticSource {
    let (_, space) = crate::common::small_perception();
    let mut source = affcore_components::perception::SyntheticSource::new(
        space,
        affcore::engine::persons::STUDY,
        3,
        0.0,
    );
    source.express(&[[0.1, 0.1]; 60]);
    source
}

#[test]
fn a_nan_in_a_study_session_stops_the_run_naming_session_network_and_chunk() {
    use affcore::engine::world::run_chunk;
    use affcore_components::ecs::SampleQueue;
    use affcore_components::session::AffectiveMemory;
    // A feature with a NaN, in the third chunk.
    let source = crate::crowd::BrokenSource {
        inner: calm_source(),
        chunk: 0,
        bad: 3,
    };
    let (mut world, _) = study_world(Box::new(source), Box::new(Steady));
    run_chunk(&mut world).expect("chunk 1");
    run_chunk(&mut world).expect("chunk 2");
    let e = format!("{:#}", run_chunk(&mut world).expect_err("chunk 3 stops"));
    assert!(
        e.starts_with("chunk 3, session p00-baseline, the perception of user"),
        "{e}"
    );
    assert!(e.contains("value 0 is NaN"), "{e}");
    // A NaN sample reaching the memory.
    let (mut world, user) = study_world(Box::new(calm_source()), Box::new(Steady));
    run_chunk(&mut world).expect("chunk 1");
    let memory = world.get::<AffectiveMemory>(user).expect("memory").network;
    world
        .get_mut::<SampleQueue<f32>>(memory)
        .expect("queue")
        .push(&[f32::NAN; 200]);
    let e = format!("{:#}", run_chunk(&mut world).expect_err("chunk 2 stops"));
    assert!(
        e.starts_with("chunk 2, session p00-baseline, the affective memory (network"),
        "{e}"
    );
    assert!(e.contains("sample 0 of the chunk was refused"), "{e}");
    // A policy whose action is NaN: the first update (after one rejection
    // and two chunks of watching) stops the run.
    let (mut world, _) = study_world(Box::new(calm_source()), Box::new(Broken));
    let mut stopped = None;
    for chunk in 1..=5 {
        if let Err(e) = run_chunk(&mut world) {
            stopped = Some((chunk, format!("{e:#}")));
            break;
        }
    }
    let (chunk, e) = stopped.expect("the policy stops the run");
    assert_eq!(chunk, 2, "{e}");
    assert!(
        e.contains("session p00-baseline, the negotiation: the policy's action is NaN"),
        "{e}"
    );
}

#[test]
fn a_world_without_the_session_schedule_is_an_error_not_a_panic() {
    let mut world = bevy_ecs::world::World::new();
    let e = format!(
        "{:#}",
        affcore::engine::world::run_chunk(&mut world).expect_err("no schedule")
    );
    assert!(e.contains("SessionSchedule"), "{e}");
    assert!(e.contains("session_world"), "{e}");
}

#[test]
fn each_personality_plays_its_own_pretrained_policy_in_the_study() {
    use affcore::experiments::study::{NegotiationRecord, StudyCondition};
    use affcore_components::negotiation::{PlainActor, Split, policy_state};
    let dir = crate::common::temp_dir("study-personal");
    let text = std::fs::read_to_string(crate::common::data_path("study-small.toml"))
        .expect("reads")
        .replace(
            "episodes = 150\n",
            "episodes = 60\nenv = { mood = \"robot\" }\n\
             personalities = [\"patient-excitatory\", \"impatient-inhibitory\"]\n",
        )
        .replace("replications = 2", "personal-policies = true");
    std::fs::write(dir.join("personal.toml"), &text).expect("writes");
    crate::cli::ok(&crate::cli::affcore(
        &["run", "personal.toml", "--out", "out"],
        &dir,
    ));
    let out = dir.join("out");
    let device = affcore::learning::ddpg::learning_device();
    let actor = |file: &str| -> PlainActor {
        affcore::learning::policy_file::load(&out.join("pretrain").join(file), &device)
            .expect("loads")
            .plain
    };
    let main = actor("policy.safetensors");
    let patient = actor("policy-patient-excitatory.safetensors");
    let impatient = actor("policy-impatient-inhibitory.safetensors");
    let results: serde_json::Value = crate::common::read_json(&out.join("results.json"));
    let negotiations: Vec<NegotiationRecord> =
        serde_json::from_value(results["negotiations"].clone()).expect("negotiations");
    // Every update is the one its robot's own policy makes in the state it
    // was chosen in (the mood then, the offer it replaced); somewhere the
    // main policy would have made another.
    let (mut updates, mut not_main) = (0, 0);
    for n in &negotiations {
        let plays = match n.condition {
            StudyCondition::Baseline => &main,
            StudyCondition::PatientHighArousal => &patient,
            StudyCondition::ImpatientLowArousal => &impatient,
        };
        for k in 1..n.offers.len() {
            let mood = n.moods[k].expect("a mood at each update");
            let before = Split::offering(n.offers[k - 1] / 100.0);
            let step = |a: &PlainActor| {
                let state = policy_state(mood, before);
                100.0
                    * Split::offering(before.participant + a.max_step * f64::from(a.act(state)))
                        .participant
            };
            assert!(
                (step(plays) - n.offers[k]).abs() < 1e-3,
                "{:?}, update {k}: {} against {}",
                n.condition,
                step(plays),
                n.offers[k]
            );
            updates += 1;
            if n.condition != StudyCondition::Baseline && (step(&main) - n.offers[k]).abs() > 1e-2 {
                not_main += 1;
            }
        }
    }
    assert!(
        updates > 10 && not_main > 0,
        "{updates} updates, {not_main}"
    );
}
