//! Crowds of concurrent sessions: the same results whatever the thread
//! count and however they are sharded, the plain actor that plays them,
//! and the errors of shards that do not belong together.

use affcore::experiments::crowd::{CrowdResults, Shard, ShardFile};
use affcore_components::negotiation::Outcome;
use affcore_components::negotiation::PlainActor;
use affcore_components::respondents::Style;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::cli::{affcore, ok, run_on_one_and_two_threads, same_in_both};
use crate::common::{data_path, read_json, temp_dir};

#[test]
fn a_crowd_is_the_same_on_one_and_two_threads() {
    let dir = run_on_one_and_two_threads("crowd-small.toml", "crowd-threads");
    same_in_both(&dir, &["results.json", "sessions.csv", "report.md"]);
    let results: CrowdResults = read_json(&dir.join("one/results.json"));
    assert_eq!(results.sessions, 60);
    let conditions = &results.conditions;
    let names: Vec<&str> = conditions.iter().map(|c| c.condition.as_str()).collect();
    assert_eq!(
        names,
        ["no-core", "patient-excitatory", "impatient-inhibitory"]
    );
    for c in conditions {
        assert_eq!(c.sessions, 20);
        assert!((0.0..=1.0).contains(&c.figures.success_rate));
    }
    let csv = std::fs::read_to_string(dir.join("one/sessions.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 61);
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.contains(",accepted,") || l.contains(",aborted,")),
        "every session ends"
    );
    assert!(results.offers >= 60);
    // The first link of the paper's chain: the personality moves the
    // robot's mood in its direction. The patient, excitatory robot ends
    // more aroused than the No Core robot, the impatient, inhibitory one
    // calmer, and the two personalities differ by a large effect (here
    // about g = -2.2; at least 1 is asked).
    let arousal = |i: usize| {
        let e = &conditions[i].mood_arousal;
        let n = e.n as f64;
        let (m, se) = (e.mean.expect("mean"), e.se.expect("se"));
        (m, se * n.sqrt(), n)
    };
    let (none, patient, impatient) = (arousal(0), arousal(1), arousal(2));
    assert!(patient.0 > none.0 && impatient.0 < none.0, "{conditions:?}");
    let pooled = (((patient.2 - 1.0) * patient.1.powi(2)
        + (impatient.2 - 1.0) * impatient.1.powi(2))
        / (patient.2 + impatient.2 - 2.0))
        .sqrt();
    let d = (impatient.0 - patient.0) / pooled;
    assert!(d <= -1.0, "arousal d {d}");
    // Every pair of conditions has its g.
    let pairs = &results.hedges_g;
    assert_eq!(pairs.len(), 3);
    assert_eq!(
        (pairs[2].a.as_str(), pairs[2].b.as_str()),
        ("patient-excitatory", "impatient-inhibitory")
    );
}

#[test]
fn shards_merge_into_the_results_of_one_run() {
    let dir = temp_dir("crowd-shards");
    let scenario = data_path("crowd-small.toml");
    let s = scenario.to_str().expect("utf-8");
    ok(&affcore(&["run", s, "--out", "whole"], &dir));
    for part in ["0/3", "1/3", "2/3"] {
        let out = format!("shard-{}", &part[..1]);
        ok(&affcore(&["run", s, "--shard", part, "--out", &out], &dir));
        assert!(dir.join(&out).join("crowd-shard.json").is_file());
        assert!(!dir.join(&out).join("results.json").exists());
    }
    let merged = ok(&affcore(
        &["merge", "--out", "merged", "shard-2", "shard-0", "shard-1"],
        &dir,
    ));
    assert!(
        merged.contains("merged 60 sessions from 3 shards"),
        "{merged}"
    );
    for f in ["results.json", "sessions.csv"] {
        let a = std::fs::read(dir.join("whole").join(f)).expect("reads");
        let b = std::fs::read(dir.join("merged").join(f)).expect("reads");
        assert!(a == b, "{f}: merged shards differ from one run");
    }
    // A missing shard, a shard given twice, a shard of another crowd.
    let err = |args: &[&str]| {
        let out = affcore(args, &dir);
        assert!(!out.status.success(), "{args:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = err(&["merge", "--out", "m1", "shard-0", "shard-1"]);
    assert!(e.contains("shard 2/3 is missing"), "{e}");
    let e = err(&["merge", "--out", "m2", "shard-0", "shard-1", "shard-1"]);
    assert!(e.contains("both are shard 1/3"), "{e}");
    ok(&affcore(
        &["run", s, "--shard", "1/3", "--seed", "8", "--out", "other"],
        &dir,
    ));
    let e = err(&["merge", "--out", "m3", "shard-0", "other", "shard-2"]);
    assert!(
        e.contains("not a shard of the same crowd") && e.contains("other"),
        "{e}"
    );
    // Shards whose records or scenario were changed: each change is named.
    let shard: ShardFile = read_json(&dir.join("shard-1/crowd-shard.json"));
    let accepted = shard
        .records
        .iter()
        .position(|r| r.outcome == Some(Outcome::Accepted) && r.rejections > 0)
        .expect("an accepted session with rejections");
    type Change = Box<dyn Fn(&mut ShardFile)>;
    let cases: Vec<(&str, Change, &str)> = vec![
        (
            "offer",
            Box::new(|f| f.records[0].offers[1] = 999.0),
            "field `offers[1]` = 999",
        ),
        (
            "outcome",
            Box::new(move |f| f.records[accepted].outcome = Some(Outcome::Aborted)),
            "field `outcome` = Some(Aborted)",
        ),
        (
            "answers",
            Box::new(move |f| {
                let offers = &mut f.records[accepted].offers;
                let last = offers.len() - 1;
                offers[last] = 0.0;
            }),
            "the participant's answers",
        ),
        (
            "condition",
            Box::new(|f| f.records[0].condition = "no-core".into()),
            "field `condition` = \"no-core\"",
        ),
        (
            "style",
            Box::new(|f| {
                f.records[0].style = match f.records[0].style {
                    Style::Fawning => Style::Commanding,
                    Style::Commanding => Style::Fawning,
                };
            }),
            "field `style`",
        ),
        (
            "first-offer",
            Box::new(|f| f.records[0].offers[0] = 50.0),
            "the robot's first offer is",
        ),
        (
            "records",
            Box::new(|f| {
                f.records.pop();
            }),
            "field `records`",
        ),
        (
            "index",
            Box::new(|f| f.records[0].index = 0),
            "field `records[0].index` = 0",
        ),
        (
            "network",
            Box::new(|f| {
                f.scenario_text = f.scenario_text.replacen("epochs = 10", "epochs = 11", 1)
            }),
            "the scenarios differ in `network`",
        ),
        (
            "policy",
            Box::new(|f| f.policy_digest = "0000000000000000".into()),
            "field `policy_digest`",
        ),
    ];
    for (name, change, says) in cases {
        let mut file = shard.clone();
        change(&mut file);
        let folder = dir.join(format!("tampered-{name}"));
        std::fs::create_dir_all(&folder).expect("folder");
        std::fs::write(
            folder.join("crowd-shard.json"),
            serde_json::to_vec(&file).expect("json"),
        )
        .expect("writes");
        let folder = folder.to_str().expect("utf-8").to_owned();
        let e = err(&["merge", "--out", "m5", "shard-0", &folder, "shard-2"]);
        assert!(e.contains(says) && e.contains("tampered"), "{name}: {e}");
    }
    // An output folder that is a shard's, or lies inside one, is refused
    // before anything is written: the merge would remove the shard's files.
    let before = std::fs::read(dir.join("shard-0/crowd-shard.json")).expect("reads");
    for out in ["shard-0", "shard-0/merged", "./shard-1/../shard-0"] {
        let e = err(&["merge", "--out", out, "shard-0", "shard-1", "shard-2"]);
        assert!(
            e.contains(&format!("--out {out}")) && e.contains("inside it"),
            "{out}: {e}"
        );
    }
    let e = err(&[
        "merge",
        "--out",
        "shard-2",
        "shard-0",
        "shard-1",
        "shard-2/crowd-shard.json",
    ]);
    assert!(e.contains("shard-2/crowd-shard.json"), "{e}");
    assert_eq!(
        std::fs::read(dir.join("shard-0/crowd-shard.json")).expect("still there"),
        before
    );
    assert!(!dir.join("shard-0/merged").exists());
    std::fs::write(dir.join("junk.json"), "{\"format\": 3}").expect("writes");
    let e = err(&["merge", "--out", "m4", "junk.json"]);
    assert!(
        e.contains("junk.json") && e.contains("not a crowd shard file"),
        "{e}"
    );
}

#[test]
fn shard_arguments_are_checked() {
    assert_eq!(Shard::parse("2/5"), Ok(Shard { part: 2, count: 5 }));
    for bad in ["5/5", "1", "a/2", "1/0"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
    let dir = temp_dir("crowd-shard-args");
    let study = data_path("study-small.toml");
    let out = affcore(
        &["run", study.to_str().expect("utf-8"), "--shard", "0/2"],
        &dir,
    );
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--shard") && e.contains("no `[crowd]`"), "{e}");
    // A negative part is the shard's own error, not an unknown argument.
    let out = affcore(
        &["run", study.to_str().expect("utf-8"), "--shard", "-1/4"],
        &dir,
    );
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("`-1` is not a shard number"), "{e}");
}

#[test]
fn the_plain_actor_acts_as_the_trained_network() {
    use affcore::learning::ddpg::{Ddpg, DdpgConfig};
    let dir = temp_dir("plain-actor");
    let device = affcore::learning::ddpg::learning_device();
    let ddpg = Ddpg::new(DdpgConfig {
        seed: 11,
        ..DdpgConfig::default()
    });
    let path = dir.join("p.safetensors");
    affcore::learning::policy_file::save(&ddpg.actor, 0.2, &path).expect("saves");
    let loaded = affcore::learning::policy_file::load(&path, &device).expect("loads");
    let plain: &PlainActor = &loaded.plain;
    assert_eq!(plain.max_step, 0.2);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..200 {
        let state = [
            (2.0 * affcore_components::perception::unit(&mut rng) - 1.0) as f32,
            (2.0 * affcore_components::perception::unit(&mut rng) - 1.0) as f32,
            affcore_components::perception::unit(&mut rng) as f32,
            affcore_components::perception::unit(&mut rng) as f32,
        ];
        let a = plain.act(state);
        let b = ddpg.act(state);
        assert!((a - b).abs() < 1e-5, "{state:?}: {a} against {b}");
    }
}

/// A fixed actor with weights drawn from `seed` (its actions are far from
/// zero, so offers move).
fn drawn_actor(seed: u64) -> PlainActor {
    use affcore_components::negotiation::ACTOR_HIDDEN;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw = |n: usize, scale: f64| -> Vec<f32> {
        (0..n)
            .map(|_| (scale * (2.0 * affcore_components::perception::unit(&mut rng) - 1.0)) as f32)
            .collect()
    };
    PlainActor::new(
        (draw(4 * ACTOR_HIDDEN, 1.0), draw(ACTOR_HIDDEN, 0.5)),
        (draw(ACTOR_HIDDEN, 0.4), vec![0.3]),
        0.1,
    )
    .expect("shapes")
}

fn small_crowd_spec(
    sessions: usize,
    introduction: usize,
) -> affcore::experiments::crowd::CrowdSpec {
    toml::from_str(&format!(
        "sessions = {sessions}\nintroduction = {introduction}\n\
         missing = 0.1\n"
    ))
    .expect("a crowd section")
}

/// One crowd session without a World: the World-free affect pipeline and
/// the negotiation's rules written out here (answer after the chunk's
/// affect; after a rejection the participant's reaction for `watch`
/// chunks, then the policy's update from the mood and the rejected offer).
fn oracle_session(
    spec: &affcore::experiments::crowd::CrowdSpec,
    networks: &affcore::experiments::mood::ExperimentNetworks<f32>,
    space: &std::sync::Arc<affcore_components::perception::FeatureSpace>,
    actor: &PlainActor,
    seed: u64,
    i: usize,
) -> affcore::experiments::crowd::CrowdRecord {
    use affcore_components::affect::{AffectConfig, AffectPipeline};
    use affcore_components::affective_core::Plasticity;
    use affcore_components::mood::mood_affect;
    use affcore_components::negotiation::{MAX_REJECTIONS, Outcome, Split, policy_state};
    let core = affcore::experiments::crowd::condition(&spec.conditions[i % spec.conditions.len()])
        .expect("a condition");
    let affcore::experiments::crowd::CrowdParticipant {
        mut participant,
        mut source,
        first: mut offer,
    } = affcore::experiments::crowd::draw_participant(spec, space, seed, i);
    let mut pipe = AffectPipeline::new(
        networks.perception.clone(),
        networks.cores(core, Plasticity::Frozen),
        AffectConfig {
            clock: spec.clock,
            ..AffectConfig::default()
        },
    )
    .expect("a pipeline");
    let mut chunks = 0;
    for _ in 0..spec.introduction {
        pipe.chunk(&mut source).expect("a chunk");
        chunks += 1;
    }
    pipe.restart_clock();
    let mut offers = vec![100.0 * offer.participant];
    let mut moods = Vec::new();
    let (mut rejections, mut outcome, mut watching) = (0, None, None::<usize>);
    let mut mood = None;
    for _ in 0..MAX_REJECTIONS * (spec.watch + 1) + 2 {
        pipe.chunk(&mut source).expect("a chunk");
        chunks += 1;
        mood = pipe.mood().map(mood_affect);
        if watching.is_none() {
            if participant.answer(offer.participant) {
                outcome = Some(Outcome::Accepted);
                break;
            }
            rejections += 1;
            pipe.rejected();
            if rejections >= MAX_REJECTIONS {
                outcome = Some(Outcome::Aborted);
                break;
            }
            source.express(&participant.react(offer.participant, spec.watch));
            watching = Some(spec.watch);
        }
        match watching {
            Some(left) if left > 1 => watching = Some(left - 1),
            Some(_) => {
                let state = policy_state(mood.unwrap_or([0.0, 0.0]), offer);
                moods.push(mood.unwrap_or([0.0, 0.0]));
                let action = actor.act(state).clamp(-1.0, 1.0);
                offer = Split::offering(offer.participant + actor.max_step * f64::from(action));
                offers.push(100.0 * offer.participant);
                watching = None;
            }
            None => {}
        }
    }
    affcore::experiments::crowd::CrowdRecord {
        index: i,
        condition: core.name(),
        acceptance: participant.model.name().to_owned(),
        style: participant.style,
        outcome,
        rejections,
        offers,
        moods,
        mood,
        chunks,
        fault: None,
    }
}

type Fixture = (
    affcore::experiments::mood::ExperimentNetworks<f32>,
    std::sync::Arc<affcore_components::perception::FeatureSpace>,
    PlainActor,
);

/// The small networks, feature space and drawn actor the crowd tests play.
fn crowd_fixture() -> Fixture {
    crate::common::init_pools();
    let networks = crate::common::small_cores();
    let (_, space) = crate::common::small_perception();
    (networks, space, drawn_actor(5))
}

/// The records of a whole crowd of `spec` played by `actor` with `seed`.
fn play(
    spec: &affcore::experiments::crowd::CrowdSpec,
    (networks, space): (
        &affcore::experiments::mood::ExperimentNetworks<f32>,
        &std::sync::Arc<affcore_components::perception::FeatureSpace>,
    ),
    actor: &PlainActor,
    seed: u64,
) -> Vec<affcore::experiments::crowd::CrowdRecord> {
    affcore::experiments::crowd::run_crowd(
        spec,
        networks,
        space,
        actor.clone().into(),
        seed,
        Shard::WHOLE,
        |_| {},
    )
    .expect("plays")
    .0
}

#[test]
fn a_crowd_session_is_the_world_free_pipeline_and_the_rules_of_the_game() {
    let (networks, space, actor) = crowd_fixture();
    for introduction in [0, 3] {
        let spec = small_crowd_spec(9, introduction);
        let mut ticks = Vec::new();
        let (records, timing) = affcore::experiments::crowd::run_crowd(
            &spec,
            &networks,
            &space,
            actor.clone().into(),
            17,
            Shard::WHOLE,
            |tick| ticks.push(*tick),
        )
        .expect("plays");
        assert_eq!(timing.sessions, 9);
        // The progress after every chunk: the chunks in order, the sessions
        // over never fewer, all of them over at the end.
        assert!(
            ticks
                .windows(2)
                .all(|w| w[1].chunk == w[0].chunk + 1 && w[1].done >= w[0].done)
        );
        let last = ticks.last().expect("a chunk");
        assert_eq!((last.sessions, last.done), (9, 9));
        let accepted = records
            .iter()
            .filter(|r| r.outcome == Some(Outcome::Accepted))
            .count();
        assert_eq!(last.accepted, accepted);
        let mut raised = false;
        for record in &records {
            let oracle = oracle_session(&spec, &networks, &space, &actor, 17, record.index);
            assert_eq!(record, &oracle, "session {}", record.index);
            raised |= record.offers.len() > 1;
        }
        assert!(raised, "some negotiation saw an update");
    }
}

/// A source that delivers good features and then, at chunk `bad`, one
/// whose first value is NaN.
pub(crate) struct BrokenSource {
    pub(crate) inner: affcore_components::perception::SyntheticSource,
    pub(crate) chunk: usize,
    pub(crate) bad: usize,
}

impl affcore_components::perception::PerceptionSource for BrokenSource {
    fn next_chunk(&mut self, out: &mut [f64]) -> affcore_components::perception::Chunk {
        let chunk = self.inner.next_chunk(out);
        self.chunk += 1;
        if self.chunk == self.bad {
            out[0] = f64::NAN;
            return affcore_components::perception::Chunk::Feature;
        }
        chunk
    }
    fn pending(&self) -> usize {
        self.inner.pending()
    }
    fn express(&mut self, trajectory: &[[f64; 2]]) -> bool {
        affcore_components::perception::PerceptionSource::express(&mut self.inner, trajectory)
    }
}

#[test]
fn a_fault_in_a_crowd_stops_it_or_skips_its_session() {
    use affcore::experiments::crowd::{FaultHandling, build_crowd, crowd_results, play_crowd};
    use affcore_components::perception::SyntheticSource;
    use affcore_components::session::Stimulus;
    crate::common::init_pools();
    let networks = crate::common::small_cores();
    let (_, space) = crate::common::small_perception();
    for handling in [FaultHandling::Stop, FaultHandling::Skip] {
        let mut spec = small_crowd_spec(6, 2);
        spec.faults = handling;
        let mut world = build_crowd(
            &spec,
            &networks,
            &space,
            &drawn_actor(5).into(),
            17,
            Shard::WHOLE,
        )
        .expect("builds");
        // Session 4's participant shows a broken feature in its second
        // chunk (of its introduction).
        let mut seats = world.query::<(
            bevy_ecs::prelude::Entity,
            &affcore::experiments::crowd::CrowdSeat,
        )>();
        let user = seats
            .iter(&world)
            .find(|(_, s)| s.index == 4)
            .map(|(e, _)| e)
            .expect("session 4");
        let mut inner = SyntheticSource::new(space.clone(), 77, 3, 0.0);
        inner.express(&[[0.2, 0.1]; 40]);
        world
            .entity_mut(user)
            .insert(Stimulus(Box::new(BrokenSource {
                inner,
                chunk: 0,
                bad: 2,
            })));
        let played = play_crowd::<f32>(&mut world, &spec, |_| {});
        match handling {
            FaultHandling::Stop => {
                let e = format!("{:#}", played.expect_err("stops"));
                assert!(e.contains("crowd session 4: chunk 2,"), "{e}");
                assert!(e.contains("perception of user"), "{e}");
                assert!(e.contains("not a finite number"), "{e}");
            }
            FaultHandling::Skip => {
                let (records, _) = played.expect("plays on");
                assert_eq!(records.len(), 6);
                for r in &records {
                    assert_eq!(r.fault.is_some(), r.index == 4, "session {}", r.index);
                    assert_eq!(r.outcome.is_some(), r.index != 4, "session {}", r.index);
                }
                let results = crowd_results(&spec, "t", 17, &records);
                assert_eq!(results.skipped.len(), 1);
                assert_eq!(results.skipped[0].index, 4);
                assert_eq!(results.sessions, 5);
                let report = affcore::experiments::crowd::report_section(&results);
                assert!(report.contains("1 sessions were skipped"), "{report}");
            }
        }
    }
}

#[test]
fn a_paired_crowd_seats_each_participant_with_every_robot() {
    let (networks, space, actor) = crowd_fixture();
    let mut spec = small_crowd_spec(12, 2);
    spec.paired = true;
    spec.conditions = ["no-core", "no-core", "patient-excitatory"]
        .map(str::to_owned)
        .to_vec();
    let records = play(&spec, (&networks, &space), &actor, 17);
    for p in 0..4 {
        let [a, b, c] = [&records[3 * p], &records[3 * p + 1], &records[3 * p + 2]];
        // The same person meeting the same robot twice: the same session.
        let twin = affcore::experiments::crowd::CrowdRecord {
            index: a.index,
            ..b.clone()
        };
        assert_eq!(a, &twin, "participant {p}");
        // Meeting another robot: the same person and first offer.
        assert_eq!((&a.acceptance, a.style), (&c.acceptance, c.style));
        assert_eq!(a.offers[0], c.offers[0], "participant {p}'s first offer");
    }
    // Unpaired, the sessions are different people.
    spec.paired = false;
    let unpaired = play(&spec, (&networks, &space), &actor, 17);
    assert!(unpaired.chunks(3).any(|s| s[0].offers[0] != s[1].offers[0]));
    // The paired effects are the participants' own differences.
    spec.paired = true;
    let effects = affcore::experiments::crowd::paired_effects(&spec, &records);
    assert_eq!(effects.len(), 1);
    let e = &effects[0];
    assert_eq!(
        (e.a.as_str(), e.b.as_str(), e.participants),
        ("no-core", "patient-excitatory", 4)
    );
    let rounds = e.rounds_to_acceptance.expect("four pairs");
    let by_hand: f64 = (0..4)
        .map(|p| records[3 * p + 2].rejections as f64 - records[3 * p + 1].rejections as f64)
        .sum::<f64>()
        / 4.0;
    assert!(
        (rounds.mean - by_hand).abs() < 1e-12,
        "{rounds:?} against {by_hand}"
    );
    assert!(rounds.low <= rounds.mean && rounds.mean <= rounds.high);
    // A paired crowd needs whole participants.
    spec.sessions = 13;
    let err = spec.validate().expect_err("13 sessions, 3 conditions");
    assert!(
        err.to_string().contains("crowd.sessions") && err.to_string().contains("13"),
        "{err}"
    );
}

/// An actor whose update is tanh(`beta` arousal + 0.1) times its range: it
/// reads the mood's arousal alone, by a slope the test knows.
fn arousal_reader(beta: f32) -> PlainActor {
    use affcore_components::negotiation::ACTOR_HIDDEN;
    let mut hidden = vec![0.0; 4 * ACTOR_HIDDEN];
    hidden[0] = beta;
    let mut bias = vec![0.0; ACTOR_HIDDEN];
    bias[0] = 2.0;
    let mut out = vec![0.0; ACTOR_HIDDEN];
    out[0] = 1.0;
    PlainActor::new((hidden, bias), (out, vec![-1.9]), 0.1).expect("shapes")
}

#[test]
fn the_chain_recovers_an_effect_the_policy_is_known_to_have() {
    let (networks, space, _) = crowd_fixture();
    let mut spec = small_crowd_spec(60, 2);
    spec.paired = true;
    spec.conditions = ["patient-excitatory", "impatient-inhibitory"]
        .map(str::to_owned)
        .to_vec();
    let chain = |actor: PlainActor| {
        let records = play(&spec, (&networks, &space), &actor, 23);
        let links =
            affcore::experiments::crowd::chain_links(&spec, &records, &actor.clone().into());
        assert_eq!(links.len(), 1);
        links[0].clone()
    };
    // A policy blind to the mood: the robots' moods differ, their offers do
    // not, and the chain says so exactly.
    let blind = chain(arousal_reader(0.0));
    let arousal = blind.mood_arousal.expect("moods");
    assert!(
        arousal.excludes_zero(),
        "the cores move the mood: {arousal:?}"
    );
    for d in [blind.predicted, blind.counterfactual, blind.observed] {
        let d = d.expect("pairs");
        assert_eq!((d.mean, d.low, d.high), (0.0, 0.0, 0.0), "{blind:?}");
    }
    assert_eq!(blind.slopes_a.arousal, 0.0);
    // A policy that reads arousal by a known slope: the measured slope is
    // it, and the predicted difference (slope times mood difference) is the
    // replayed one, to the curvature of tanh.
    let reader = chain(arousal_reader(0.5));
    let slope = 100.0 * 0.1 * 0.5 * (1.0 - 0.1f64.tanh().powi(2));
    assert!(
        (reader.slopes_a.arousal - slope).abs() < 0.1 * slope,
        "{} against {slope}",
        reader.slopes_a.arousal
    );
    let (predicted, replayed) = (
        reader.predicted.expect("pairs"),
        reader.counterfactual.expect("pairs"),
    );
    assert!(replayed.excludes_zero(), "{replayed:?}");
    assert!(
        (predicted.mean - replayed.mean).abs() < 0.1 * replayed.mean.abs(),
        "{predicted:?} against {replayed:?}"
    );
    assert_eq!(
        replayed.mean.signum(),
        reader.mood_arousal.expect("moods").mean.signum()
    );
}

/// A policy that adds `points` to the participant's share at every update,
/// whatever its state.
fn constant_raise(points: f64) -> PlainActor {
    use affcore_components::negotiation::ACTOR_HIDDEN;
    let zeros = |n: usize| vec![0.0; n];
    let b = (points / 10.0).atanh() as f32;
    PlainActor::new(
        (zeros(4 * ACTOR_HIDDEN), zeros(ACTOR_HIDDEN)),
        (zeros(ACTOR_HIDDEN), vec![b]),
        0.1,
    )
    .expect("shapes")
}

#[test]
fn each_personality_plays_its_own_policy_and_the_chain_names_the_difference() {
    use affcore::experiments::crowd::{CrowdPolicies, condition, run_crowd};
    let (networks, space, _) = crowd_fixture();
    let mut spec = small_crowd_spec(30, 2);
    spec.paired = true;
    spec.missing = 0.0;
    spec.conditions = ["no-core", "patient-excitatory", "impatient-inhibitory"]
        .map(str::to_owned)
        .to_vec();
    let policies = CrowdPolicies {
        shared: constant_raise(1.0),
        personal: vec![
            (
                condition("patient-excitatory").expect("a condition"),
                constant_raise(2.0),
            ),
            (
                condition("impatient-inhibitory").expect("a condition"),
                constant_raise(3.0),
            ),
        ],
    };
    let (records, _) = run_crowd(
        &spec,
        &networks,
        &space,
        policies.clone(),
        31,
        Shard::WHOLE,
        |_| {},
    )
    .expect("plays");
    // Each robot raises by its own policy's step: No Core by the main
    // policy's.
    let mut updated = 0;
    for r in &records {
        let step = match r.condition.as_str() {
            "no-core" => 1.0,
            "patient-excitatory" => 2.0,
            _ => 3.0,
        };
        for w in r.offers.windows(2) {
            assert!((w[1] - w[0] - step).abs() < 1e-3, "{r:?}");
            updated += 1;
        }
    }
    assert!(updated > 30, "updates were made: {updated}");
    // The chain names what the second robot's policy does differently on
    // the first's states: 1 point between the personalities, and nothing
    // of it comes from the mood (the policies ignore it).
    let links = affcore::experiments::crowd::chain_links(&spec, &records, &policies);
    let link = links
        .iter()
        .find(|l| l.a == "patient-excitatory" && l.b == "impatient-inhibitory")
        .expect("the personalities' link");
    for d in [link.policy, link.predicted, link.counterfactual] {
        let d = d.expect("pairs");
        assert!((d.mean - 1.0).abs() < 1e-4, "{link:?}");
    }
    // One policy for all: no policy difference to name.
    let shared: CrowdPolicies = constant_raise(1.0).into();
    let links = affcore::experiments::crowd::chain_links(&spec, &records, &shared);
    assert!(links.iter().all(|l| l.policy.is_none()), "{links:?}");
}

#[test]
fn personal_policies_come_from_pretraining_with_the_cores_end_to_end() {
    let dir = temp_dir("crowd-personal");
    let text = std::fs::read_to_string(data_path("crowd-small.toml")).expect("reads");
    let text = text
        .replace(
            "sessions = 0\n",
            "sessions = 0\nepisodes = 60\npersonalities = [\"impatient-inhibitory\"]\n\
             env = { mood = \"robot\" }\nreplications = 1\n",
        )
        .replace("episodes = 150\n", "")
        .replace(
            "[crowd]\nsessions = 60\n",
            "[crowd]\nsessions = 40\npaired = true\npersonal-policies = true\n\
             conditions = [\"no-core\", \"impatient-inhibitory\"]\n",
        );
    std::fs::write(dir.join("personal.toml"), &text).expect("writes");
    ok(&affcore(&["run", "personal.toml", "--out", "out"], &dir));
    let out = dir.join("out");
    let pretrained: affcore::experiments::pretrain::PretrainResults =
        read_json(&out.join("pretrain/results.json"));
    assert_eq!(pretrained.personalities.len(), 1);
    let own = &pretrained.personalities[0];
    assert_eq!(own.condition, "impatient-inhibitory");
    assert_eq!(own.file, "policy-impatient-inhibitory.safetensors");
    assert!(own.updates > 0);
    // Pre-trained again on the replication's seed, as the main policy is,
    // and the two set against each other by seed in the report.
    assert_eq!(own.replications.len(), 1);
    assert_eq!(own.replications[0].seed, pretrained.replications[1].seed);
    let device = affcore::learning::ddpg::learning_device();
    let main =
        affcore::learning::policy_file::load(&out.join("pretrain/policy.safetensors"), &device)
            .expect("loads")
            .plain;
    let personal =
        affcore::learning::policy_file::load(&out.join("pretrain").join(&own.file), &device)
            .expect("loads")
            .plain;
    assert_ne!(main, personal, "the cores change what is learned");
    let results: CrowdResults = read_json(&out.join("results.json"));
    let link = &results.chain[0];
    assert_eq!(
        (link.a.as_str(), link.b.as_str()),
        ("no-core", "impatient-inhibitory")
    );
    assert!(link.policy.is_some(), "{link:?}");
    let report = std::fs::read_to_string(out.join("report.md")).expect("report");
    assert!(report.contains("One policy per personality"), "{report}");
    assert!(
        report.contains("| impatient-inhibitory minus no-core |"),
        "{report}"
    );
    // Without the personality's policy the check says which field asks for
    // it.
    std::fs::write(
        dir.join("missing.toml"),
        text.replace("personalities = [\"impatient-inhibitory\"]\n", ""),
    )
    .expect("writes");
    let refused = affcore(&["check", "missing.toml"], &dir);
    assert!(!refused.status.success());
    let e = String::from_utf8_lossy(&refused.stderr);
    assert!(
        e.contains("crowd.personal-policies") && e.contains("pretrain.personalities"),
        "{e}"
    );
}

/// SIGTERM stops a crowd after its chunk: the exit code is 143, the
/// finished sessions are kept in the crowd's `crowd-progress.json`, a
/// `--resume` of another run's progress is refused naming the field, and
/// `--resume` of its own ends with the files of an uninterrupted run and
/// removes the progress.
#[test]
fn a_crowd_stopped_by_sigterm_resumes_to_the_results_of_an_uninterrupted_run() {
    use std::io::BufRead as _;
    let dir = temp_dir("crowd-sigterm");
    let text = std::fs::read_to_string(data_path("crowd-small.toml")).expect("scenario");
    assert!(text.contains("sessions = 60\n"));
    let scenario = dir.join("crowd-long.toml");
    std::fs::write(
        &scenario,
        text.replace("sessions = 60\n", "sessions = 3000\n"),
    )
    .expect("writes");
    let s = scenario.to_str().expect("utf-8");
    ok(&affcore(&["run", s, "--out", "whole"], &dir));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_affcore"))
        .args(["run", s, "--out", "stopped"])
        .env("AFFCORE_PROGRESS_SECONDS", "0")
        .current_dir(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starts");
    // Stopped once a progress line shows finished sessions.
    let mut said = String::new();
    let mut lines = std::io::BufReader::new(child.stderr.take().expect("stderr")).lines();
    for line in lines.by_ref() {
        let line = line.expect("a line");
        said.push_str(&line);
        said.push('\n');
        let done = sessions_done(&line).unwrap_or(0);
        if done > 0 {
            crate::common::terminate(&child);
            break;
        }
    }
    for line in lines {
        said.push_str(&line.expect("a line"));
        said.push('\n');
    }
    let status = child.wait().expect("ends");
    assert_eq!(status.code(), Some(143), "{said}");
    let progress = dir.join("stopped/crowd-progress.json");
    assert!(
        said.contains("stopped by SIGTERM at a chunk boundary")
            && said.contains("kept in stopped/crowd-progress.json")
            && said.contains("--resume"),
        "{said}"
    );
    let kept: ShardFile = read_json(&progress);
    assert_eq!(kept.format, affcore::experiments::crowd::PROGRESS_FORMAT);
    assert!(!kept.records.is_empty() && kept.records.len() < 3000);
    assert!(!dir.join("stopped/results.json").exists());
    // Another run's progress (another seed) is refused, naming the field.
    let original = std::fs::read(&progress).expect("reads");
    let mut other: serde_json::Value = serde_json::from_slice(&original).expect("json");
    other["seed"] = serde_json::json!(8);
    std::fs::write(&progress, serde_json::to_vec(&other).expect("json")).expect("writes");
    let refused = affcore(&["run", s, "--out", "stopped", "--resume"], &dir);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(65), "{err}");
    assert!(
        err.contains("crowd-progress.json") && err.contains("field `seed` = \"8\""),
        "{err}"
    );
    std::fs::write(&progress, &original).expect("writes");
    let resumed = affcore(&["run", s, "--out", "stopped", "--resume"], &dir);
    let err = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "{err}");
    assert!(
        err.contains(&format!(
            "{} sessions finished before the run was stopped",
            kept.records.len()
        )),
        "{err}"
    );
    assert!(
        !progress.exists(),
        "the progress outlived the finished crowd"
    );
    for file in ["results.json", "sessions.csv", "report.md", "summary.json"] {
        let a = std::fs::read(dir.join("whole").join(file)).expect("reads");
        let b = std::fs::read(dir.join("stopped").join(file)).expect("reads");
        assert!(a == b, "{file} differs from the uninterrupted run's");
    }
}

/// The sessions done in a progress line: `progress: 1200/3000 sessions at
/// 4 s, ...` gives 1200.
fn sessions_done(line: &str) -> Option<usize> {
    let (count, rest) = line.strip_prefix("progress: ")?.split_once(' ')?;
    let (done, _) = count.split_once('/')?;
    if rest.starts_with("sessions") {
        done.parse().ok()
    } else {
        None
    }
}
