//! The affective pipeline: each network's role, the ECS sessions against the
//! World-free reference, and the mood-under-cores experiment.

use affcore::experiments::mood::{MoodExperimentSpec, Sampling, clip_source, run_sessions};
use affcore_components::affect::{AffectConfig, AffectPipeline, CoreClock};
use affcore_components::affective_core::{
    AffectiveCore, AffectiveCores, CoreCondition, Plasticity, SocialConditioning, TimePerception,
    time_query,
};
use affcore_components::clips::{ArousalBand, generate_clips};
use affcore_components::ecs::{GwrNetwork, Neurons};
use affcore_components::memory::memory_affect;
use affcore_components::mood::{MoodInput, MoodInputs, MoodOrder};
use affcore_components::perception::{FEATURE_DIM, SyntheticSource, mean_affect};
use affcore_components::session::{AffectiveMemory, Engaged, InteractionClock, RobotMood};
use affcore_gwr::PaperModel;

use crate::common::{init_pools, small_cores, small_perception};

fn spec(text: &str) -> MoodExperimentSpec {
    toml::from_str(text).expect("spec parses")
}

#[test]
fn recall_follows_a_sequence_without_learning() {
    let cores = small_cores();
    let mut net = cores.time[1].clone();
    let before = net.clone();
    let mut g = Vec::new();
    let mut last = Vec::new();
    for t in 0..30 {
        let x = time_query(0.08, t).map(|v| v as f32);
        let ranked = net.recall(&x, 2, &mut g).expect("recalls");
        assert_eq!(ranked.len(), 2);
        assert!(ranked[0].1 <= ranked[1].1, "nearest first");
        last = ranked;
    }
    assert_eq!(net.weights(), before.weights(), "recall does not learn");
    let b = last[0].0;
    let stride = net.rows() * net.dim();
    assert_eq!(
        net.previous_bmu(),
        &net.weights()[b as usize * stride..(b as usize + 1) * stride],
        "recall remembers the BMU as the next step's past"
    );
    assert_ne!(net.previous_bmu(), before.previous_bmu());
}

#[test]
fn rank_agrees_with_the_training_search() {
    let cores = small_cores();
    let net = cores.social[0].clone();
    let mut g = Vec::new();
    for q in [[0.7f32, 0.2], [-0.3, -0.8], [0.1, 0.9]] {
        let ranked = net.rank(&q, 2, &mut g).expect("ranks");
        let winners = net.find_winners(&g);
        assert_eq!((ranked[0].0, ranked[1].0), (winners.b, winners.s));
        assert!((ranked[0].1 - winners.d_b).abs() < 1e-6);
    }
}

fn respond(core: &mut AffectiveCore<f32>, query: [f64; 2], k: usize) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    core.respond(query, k, &mut out).expect("responds");
    assert_eq!(out.len(), k);
    out
}

#[test]
fn the_time_core_answers_with_the_stage_of_the_decay() {
    let cores = small_cores();
    let drift = |i: usize, tau: f64| -> f64 {
        let mut core = AffectiveCore::new(cores.time[i].clone(), Plasticity::Frozen);
        let answers: Vec<f64> = (0..40)
            .map(|t| mean_affect(&respond(&mut core, time_query(tau, t), 2)).expect("two")[1])
            .collect();
        answers[0] - answers[39]
    };
    let (patient, impatient) = (drift(0, 0.01), drift(1, 0.08));
    assert!(
        impatient > 0.1,
        "an impatient core's answer sinks within 20 s: {impatient}"
    );
    assert!(
        patient < impatient / 2.0,
        "a patient core's answer holds: {patient} against {impatient}"
    );
}

#[test]
fn social_conditioning_moves_arousal_and_keeps_valence() {
    let cores = small_cores();
    let mut excitatory = AffectiveCore::new(cores.social[0].clone(), Plasticity::Frozen);
    let mut inhibitory = AffectiveCore::new(cores.social[1].clone(), Plasticity::Frozen);
    for valence in [-0.6, 0.6] {
        let low = [-0.7, valence];
        let answer = mean_affect(&respond(&mut excitatory, low, 5)).expect("five");
        assert!(answer[0] > low[0] + 0.3, "excitatory amplifies: {answer:?}");
        assert_eq!(answer[1] > 0.0, valence > 0.0, "valence kept: {answer:?}");
        let high = [0.8, valence];
        let answer = mean_affect(&respond(&mut inhibitory, high, 5)).expect("five");
        assert!(
            answer[0] < high[0] - 0.3,
            "inhibitory diminishes: {answer:?}"
        );
        assert_eq!(answer[1] > 0.0, valence > 0.0, "valence kept: {answer:?}");
    }
    assert_eq!(
        excitatory.network().weights(),
        cores.social[0].weights(),
        "frozen"
    );
    let mut learning = AffectiveCore::new(cores.social[0].clone(), Plasticity::Learning);
    respond(&mut learning, [-0.7, 0.6], 5);
    assert_ne!(
        learning.network().weights(),
        cores.social[0].weights(),
        "learns"
    );
}

#[test]
fn mood_inputs_follow_the_order_and_skip_what_is_missing() {
    let inputs = MoodInputs {
        perception: vec![[1.0, 1.0], [2.0, 2.0]],
        memory: None,
        social_conditioning: vec![[3.0, 3.0]],
        time_perception: vec![[4.0, 4.0], [5.0, 5.0]],
    };
    let firsts = |order| -> Vec<f64> { inputs.ordered(order).map(|v| v[0]).collect() };
    assert_eq!(firsts(MoodOrder::PAPER), [1.0, 2.0, 3.0, 4.0, 5.0]);
    assert_eq!(
        firsts(MoodOrder::PAPER.reversed()),
        [4.0, 5.0, 3.0, 1.0, 2.0]
    );
    assert_eq!(inputs.len(), 5);
    assert_eq!(AffectConfig::default().order, MoodOrder::PAPER);
    assert!(MoodOrder::PAPER.is_permutation());
    let twice = MoodOrder([
        MoodInput::Memory,
        MoodInput::Memory,
        MoodInput::Perception,
        MoodInput::TimePerception,
    ]);
    assert!(!twice.is_permutation());
}

#[test]
fn the_memory_reads_out_through_the_readout_of_its_weights() {
    let (model, space) = small_perception();
    let mut pipe = AffectPipeline::new(
        model.clone(),
        AffectiveCores::none(),
        AffectConfig::default(),
    )
    .expect("pipeline");
    let clip = &generate_clips(1, ArousalBand::High, 12, 900, 4)[0];
    let mut source = SyntheticSource::new(space, clip.person, 5, 0.0);
    source.express(&clip.chunks);
    let mut last = None;
    while let Some(o) = pipe.chunk(&mut source).expect("chunk") {
        last = o.memory;
    }
    let memory = pipe.memory().expect("memory");
    assert_eq!(memory.dim(), FEATURE_DIM);
    assert_eq!(memory.contexts(), 10);
    let n = memory.len();
    let mut mean = vec![0.0f32; FEATURE_DIM];
    for i in 0..n as u32 {
        for (m, w) in mean.iter_mut().zip(memory.weight(i)) {
            *m += w / n as f32;
        }
    }
    let expected = model.readout.apply(&mean);
    let got = memory_affect(memory, &model.readout);
    assert_eq!(Some(got), last);
    assert!((got[0] - expected[0]).abs() < 1e-4 && (got[1] - expected[1]).abs() < 1e-4);
    // A high-arousal clip leaves a memory of high arousal.
    assert!(got[0] > 0.2, "{got:?}");
}

#[test]
fn a_missed_percept_still_moves_the_mood() {
    let (model, space) = small_perception();
    let cores = small_cores();
    let mut pipe = AffectPipeline::new(
        model,
        cores.cores(
            CoreCondition {
                time_perception: Some(TimePerception::Impatient),
                social_conditioning: Some(SocialConditioning::Excitatory),
            },
            Plasticity::Frozen,
        ),
        AffectConfig::default(),
    )
    .expect("pipeline");
    let clip = &generate_clips(1, ArousalBand::Any, 16, 900, 4)[0];
    let mut source = SyntheticSource::new(space, clip.person, 5, 1.0);
    source.express(&clip.chunks);
    let mut moods = Vec::new();
    while let Some(o) = pipe.chunk(&mut source).expect("chunk") {
        assert!(!o.perceived && o.memory.is_none());
        assert!(
            pipe.inputs().perception.is_empty() && pipe.inputs().social_conditioning.is_empty()
        );
        assert_eq!(pipe.inputs().time_perception.len(), 2);
        moods.push(o.mood.expect("the time core alone feeds the mood"));
    }
    assert_eq!(moods.len(), 16);
    assert!(
        moods[0][1] - moods[15][1] > 0.01,
        "the impatient clock runs: {moods:?}"
    );
}

#[test]
fn a_rejections_clock_holds_the_time_core_until_a_rejection() {
    let (model, space) = small_perception();
    let cores = small_cores();
    let impatient = CoreCondition {
        time_perception: Some(TimePerception::Impatient),
        social_conditioning: None,
    };
    let clip = &generate_clips(1, ArousalBand::Any, 12, 900, 4)[0];
    // The time core's answers per chunk, with a rejection after chunk 4.
    let answers = |clock| -> Vec<Vec<[f64; 2]>> {
        let config = AffectConfig {
            clock,
            ..AffectConfig::default()
        };
        let mut pipe = AffectPipeline::new(
            model.clone(),
            cores.cores(impatient, Plasticity::Frozen),
            config,
        )
        .expect("pipeline");
        let mut source = SyntheticSource::new(space.clone(), clip.person, 5, 0.0);
        source.express(&clip.chunks);
        let mut out = Vec::new();
        while pipe.chunk(&mut source).expect("chunk").is_some() {
            out.push(pipe.inputs().time_perception.clone());
            if out.len() == 4 {
                pipe.rejected();
            }
        }
        out
    };
    let by_rejections = answers(CoreClock::Rejections);
    assert_eq!(by_rejections.len(), 12);
    // t = 0 for the first four chunks, t = 1 after: two answers only.
    assert!(by_rejections[..4].iter().all(|a| *a == by_rejections[0]));
    assert!(by_rejections[4..].iter().all(|a| *a == by_rejections[4]));
    let by_chunks = answers(CoreClock::Chunks);
    assert_eq!(by_chunks[0], by_rejections[0], "both start at t = 0");
    // Counting chunks, the impatient core has sunk by chunk 12 (t = 11,
    // y = 0.41) below where one rejection leaves it (t = 1, y = 0.92).
    let arousal = |a: &[[f64; 2]]| a.iter().map(|v| v[0]).sum::<f64>() / a.len() as f64;
    assert!(
        arousal(&by_chunks[11]) < arousal(&by_rejections[11]) - 0.05,
        "{:?} vs {:?}",
        by_chunks[11],
        by_rejections[11]
    );
}

#[test]
fn the_order_of_the_mood_inputs_changes_the_mood() {
    let (model, space) = small_perception();
    let cores = small_cores();
    let condition = CoreCondition {
        time_perception: Some(TimePerception::Patient),
        social_conditioning: Some(SocialConditioning::Inhibitory),
    };
    let clips = generate_clips(6, ArousalBand::Any, 12, 900, 8);
    let final_moods = |order| -> Vec<[f64; 2]> {
        let config = AffectConfig {
            order,
            ..AffectConfig::default()
        };
        let mut pipe = AffectPipeline::new(
            model.clone(),
            cores.cores(condition, Plasticity::Frozen),
            config,
        )
        .expect("pipeline");
        clips
            .iter()
            .enumerate()
            .map(|(i, clip)| {
                pipe.meet().expect("meets");
                let mut source = SyntheticSource::new(space.clone(), clip.person, i as u64, 0.0);
                source.express(&clip.chunks);
                let mut last = None;
                while let Some(o) = pipe.chunk(&mut source).expect("chunk") {
                    last = o.mood;
                }
                last.expect("mood")
            })
            .collect()
    };
    let paper = final_moods(MoodOrder::PAPER);
    let reversed = final_moods(MoodOrder::PAPER.reversed());
    let gap: f64 = paper
        .iter()
        .zip(&reversed)
        .map(|(a, b)| (a[0] - b[0]).abs() + (a[1] - b[1]).abs())
        .sum::<f64>()
        / paper.len() as f64;
    assert!(gap > 0.005, "order matters: mean gap {gap}");
    assert_eq!(paper, final_moods(MoodOrder::PAPER), "deterministic");
}

fn small_spec() -> MoodExperimentSpec {
    spec("clips = 5\nchunks = 7\nmissing = 0.2\n")
}

#[test]
fn the_sessions_in_the_world_match_the_world_free_pipeline() {
    init_pools();
    let (_, space) = small_perception();
    let networks = small_cores();
    let seed = 31;
    for mood in ["continuous", "per-clip"] {
        let spec = spec(&format!(
            "clips = 5\nchunks = 7\nmissing = 0.2\nmood = \"{mood}\"\n"
        ));
        let run = run_sessions(&spec, &networks, &space, None, seed, |_, _| {}).expect("runs");
        assert_eq!(run.conditions, CoreCondition::paper_conditions());
        for (k, &condition) in run.conditions.iter().enumerate() {
            let mut pipe = AffectPipeline::with_params(
                networks.perception.clone(),
                networks.cores(condition, spec.cores),
                spec.affect(),
                spec.memory(),
                spec.mood(),
            )
            .expect("pipeline");
            let mut expected = Vec::new();
            for (c, clip) in run.clips.iter().enumerate() {
                if mood == "per-clip" {
                    pipe.forget_mood().expect("forgets");
                }
                pipe.meet().expect("meets");
                let mut source = clip_source(&space, clip, c, seed, spec.missing);
                let mut chunk = 0;
                while let Some(o) = pipe.chunk(&mut source).expect("chunk") {
                    if let Some(m) = o.mood {
                        expected.push((c, chunk, m));
                    }
                    chunk += 1;
                }
            }
            let got: Vec<_> = run
                .trajectory
                .iter()
                .filter(|s| s.condition == k)
                .map(|s| (s.clip, s.chunk, [s.arousal, s.valence]))
                .collect();
            assert_eq!(got, expected, "{mood}: condition {}", condition.name());
        }
        let every = run.samples(Sampling::EveryChunk);
        let ends = run.samples(Sampling::ClipEnd);
        assert_eq!(every.len(), run.trajectory.len());
        assert_eq!(ends.len(), 9 * 5, "one sample per condition and clip");
        assert!(ends.iter().all(|s| s.chunk == 6));
    }
}

/// FNV-1a over the bits of every mood sample.
fn hash_run(run: &affcore::experiments::mood::MoodRun) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for s in &run.trajectory {
        for v in [
            s.condition as u64,
            s.clip as u64,
            s.chunk as u64,
            s.arousal.to_bits(),
            s.valence.to_bits(),
        ] {
            for b in v.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

#[test]
fn the_experiment_is_deterministic_to_the_bit() {
    init_pools();
    let (_, space) = small_perception();
    let networks = small_cores();
    let spec = small_spec();
    let run = run_sessions(&spec, &networks, &space, None, 31, |_, _| {}).expect("runs");
    // A mood exists from the first chunk with two inputs on.
    assert!(run.trajectory.len() > 9 * 5 * 6 && run.trajectory.len() <= 9 * 5 * 7);
    let again = run_sessions(&spec, &networks, &space, None, 31, |_, _| {}).expect("runs");
    assert_eq!(hash_run(&run), hash_run(&again));
    assert_eq!(
        hash_run(&run),
        GOLDEN_MOOD_HASH,
        "the experiment's numbers changed: {}",
        hash_run(&run)
    );
}

/// The hash of the small experiment's moods; a change to any number in the
/// pipeline changes it.
const GOLDEN_MOOD_HASH: u64 = 14_792_803_256_201_998_185;

/// A user in `world` expressing one generated clip (16 chunks), with the
/// paper's affective memory.
fn clip_user(
    world: &mut bevy_ecs::world::World,
    space: &std::sync::Arc<affcore_components::perception::FeatureSpace>,
) -> bevy_ecs::entity::Entity {
    let clip = &generate_clips(1, ArousalBand::Any, 16, 900, 2)[0];
    let mut source = SyntheticSource::new(space.clone(), clip.person, 3, 0.0);
    source.express(&clip.chunks);
    affcore::engine::world::spawn_user::<f32>(
        world,
        Box::new(source),
        PaperModel::AffectiveMemory.params(),
    )
    .expect("user")
}

#[test]
fn a_memory_outlives_the_session_and_the_clock_restarts() {
    init_pools();
    let (model, space) = small_perception();
    let mut world = affcore::engine::world::session_world(model, 2);
    let user = clip_user(&mut world, &space);
    let memory = world.get::<AffectiveMemory>(user).expect("memory").network;
    let robot = affcore::engine::world::spawn_no_core_robot::<f32>(&mut world).expect("robot");
    let mut sizes = Vec::new();
    for round in 0..2 {
        let session = affcore::engine::world::start_session(&mut world, robot, user);
        for _ in 0..8 {
            affcore::engine::world::run_chunk(&mut world).expect("a chunk");
        }
        assert_eq!(
            world.get::<InteractionClock>(session),
            Some(&InteractionClock(8))
        );
        let memory_of_user = world.get::<AffectiveMemory>(user).expect("memory");
        assert_eq!(
            memory_of_user.network, memory,
            "round {round}: the same memory"
        );
        assert!(memory_of_user.affect.is_some());
        let net = world.get::<GwrNetwork<f32>>(memory).expect("network");
        let n = net.network().expect("seeded").len();
        let entities = world
            .get::<Neurons>(memory)
            .map_or(0, |e| e.entities().len());
        assert_eq!(entities, n, "every memory neuron is an entity");
        sizes.push(n);
        world.despawn(session);
        world.entity_mut(robot).insert(Engaged(None));
    }
    assert!(sizes[0] >= 2 && sizes[1] >= 2, "{sizes:?}");
    assert!(
        world
            .get::<RobotMood>(robot)
            .and_then(|m| m.affect)
            .is_some()
    );
}

#[test]
fn a_world_whose_perception_gwr_is_replaced_perceives_through_the_new_one() {
    use affcore_components::perception::{Percept, PerceptionModel};
    use affcore_components::session::{Perceiver, Perception};
    use std::sync::Arc;
    init_pools();
    let (first, space) = small_perception();
    // Another map of the same features (two epochs instead of three).
    let second = Arc::new(
        affcore::engine::training::synthetic_perception(&space, 8, 3000, 2).expect("trains"),
    );
    // Two chunks of the same user: through `models[0]`, then `models[1]`.
    let two_chunks = |models: [&Arc<PerceptionModel<f32>>; 2]| -> Percept<f32> {
        let mut world = affcore::engine::world::session_world(models[0].clone(), 2);
        let user = clip_user(&mut world, &space);
        affcore::engine::world::run_chunk(&mut world).expect("a chunk");
        world.insert_resource(Perceiver {
            model: models[1].clone(),
            winners: 2,
        });
        affcore::engine::world::run_chunk(&mut world).expect("a chunk");
        let perception = world.get::<Perception<f32>>(user).expect("perceived");
        perception.percept.clone()
    };
    let replaced = two_chunks([&first, &second]);
    assert_eq!(replaced.affect.len(), 2);
    assert_eq!(
        replaced,
        two_chunks([&second, &second]),
        "the new map's winners"
    );
    assert_ne!(
        replaced,
        two_chunks([&first, &first]),
        "the two maps tell this chunk apart"
    );
}

#[test]
fn bad_experiment_settings_are_refused_with_their_field() {
    for (text, field) in [
        ("clips = 0\n", "mood-experiment.clips"),
        ("missing = 1.5\n", "mood-experiment.missing"),
        (
            "order = [\"memory\", \"memory\", \"perception\", \"time-perception\"]\n",
            "mood-experiment.order",
        ),
        (
            "mood-params = { beta = 2.0 }\n",
            "mood-experiment.mood-params",
        ),
    ] {
        let err = format!("{:#}", spec(text).validate().expect_err(text));
        assert!(err.contains(field), "{text}: {err}");
    }
    let err =
        toml::from_str::<MoodExperimentSpec>("clips = 4\nclipz = 3\n").expect_err("unknown field");
    assert!(err.to_string().contains("clipz"), "{err}");
}

#[test]
fn the_experiment_must_name_networks_that_fit_their_role() {
    let decay = |name: &str| {
        format!(
            "[[network]]\nname = \"{name}\"\nbase = \"time-perception\"\n\
             data = {{ decay = {{ tau = 0.01, steps = 9 }} }}\n"
        )
    };
    let nets: String = ["p", "a", "b", "c", "d"].iter().map(|n| decay(n)).collect();
    let text = |robot: &str| format!("name = \"x\"\n{nets}[robot]\n{robot}[mood-experiment]\n");
    let refs = "patient = \"a\"\nimpatient = \"b\"\nexcitatory = \"c\"\ninhibitory = \"d\"\n";
    let plan = |t: String| {
        affcore::experiments::parse_scenario(
            &t,
            std::path::Path::new("s.toml"),
            std::path::Path::new("."),
        )
        .expect("parses")
        .plan(None)
        .map(|_| ())
    };
    let err = format!(
        "{:#}",
        plan(text(&format!("perception = \"nope\"\n{refs}"))).expect_err("unknown network")
    );
    assert!(
        err.contains("s.toml") && err.contains("robot.perception") && err.contains("nope"),
        "{err}"
    );
    let err = format!(
        "{:#}",
        plan(text(&format!("perception = \"p\"\n{refs}"))).expect_err("not on features")
    );
    assert!(
        err.contains("must be a network trained on `features`"),
        "{err}"
    );
    // An experiment that runs the robot needs the `[robot]` section, and a
    // scenario that names the networks in the experiment's section (as
    // earlier versions did) is told where they go, with the line.
    let no_robot = format!("name = \"x\"\n{nets}[mood-experiment]\nclips = 4\n");
    let err = format!("{:#}", plan(no_robot).expect_err("no robot"));
    assert!(
        err.contains("s.toml")
            && err.contains("section `mood-experiment` runs the robot")
            && err.contains("no `[robot]` section"),
        "{err}"
    );
    let parse = |t: &str| {
        affcore::experiments::parse_scenario(
            t,
            std::path::Path::new("s.toml"),
            std::path::Path::new("."),
        )
        .map(|_| ())
    };
    let old = format!("name = \"x\"\n{nets}[mood-experiment]\npatient = \"a\"\n");
    let err = format!("{:#}", parse(&old).expect_err("the fields moved"));
    assert!(
        err.contains("s.toml")
            && err.contains("unknown field `patient`")
            && err.contains("line 23")
            && err.contains("named once, in a `[robot]` section"),
        "{err}"
    );
    let typo = format!("name = \"x\"\n{nets}[mood-experiment]\nclipz = 4\n");
    let err = format!("{:#}", parse(&typo).expect_err("a typo"));
    assert!(err.contains("clipz") && !err.contains("`[robot]`"), "{err}");
}

/// The readout of four neurons at once is each neuron's own readout, bit
/// for bit, and the memory's mean adds them in neuron order: for memories
/// of 2 to 9 neurons (whole groups of four and the rest).
#[test]
fn the_memory_reads_four_neurons_at_once_as_one_at_a_time() {
    use affcore_components::perception::Readout;
    use affcore_gwr::{GwrParams, Network};
    let dim = FEATURE_DIM;
    let value = |i: usize, scale: f64| ((i * 7919) % 1013) as f64 / 1013.0 * scale - scale / 2.0;
    let readout = Readout {
        weights: (0..2 * dim).map(|i| value(i, 0.3)).collect(),
        bias: [0.125, -0.25],
    };
    for neurons in 2..=9 {
        let weights: Vec<f32> = (0..neurons * 11 * dim)
            .map(|i| value(i + neurons, 2.0) as f32)
            .collect();
        let memory = Network::from_parts(
            GwrParams {
                contexts: 10,
                ..GwrParams::reference()
            },
            dim,
            0,
            weights.clone(),
            vec![1.0; neurons],
            Vec::new(),
            &[(0, 1, 0)],
            weights[..11 * dim].to_vec(),
        )
        .expect("a valid memory");
        let rows: Vec<&[f32]> = (0..neurons as u32).map(|i| memory.weight(i)).collect();
        for four in rows.windows(4) {
            let at_once = readout.apply_each([four[0], four[1], four[2], four[3]]);
            for (got, row) in at_once.iter().zip(four) {
                let one = readout.apply(row);
                assert_eq!(
                    got.map(f64::to_bits),
                    one.map(f64::to_bits),
                    "{neurons} neurons"
                );
            }
        }
        let sum = rows.iter().fold([0.0, 0.0], |s, row| {
            let av = readout.apply(row);
            [s[0] + av[0], s[1] + av[1]]
        });
        let n = neurons as f64;
        let want = [sum[0] / n, sum[1] / n];
        let got = memory_affect(&memory, &readout);
        assert_eq!(
            got.map(f64::to_bits),
            want.map(f64::to_bits),
            "{neurons} neurons"
        );
    }
}

#[test]
fn a_sequence_clock_runs_the_time_cores_on_from_clip_to_clip() {
    init_pools();
    let (_, space) = small_perception();
    let networks = small_cores();
    let run = |clock: &str| {
        let spec = spec(&format!("clips = 4\nchunks = 6\nclock = \"{clock}\"\n"));
        run_sessions(&spec, &networks, &space, None, 31, |_, _| {}).expect("runs")
    };
    let (clip, sequence) = (run("clip"), run("sequence"));
    for (k, condition) in clip.conditions.iter().enumerate() {
        let moods = |r: &affcore::experiments::mood::MoodRun, first: bool| -> Vec<[f64; 2]> {
            r.trajectory
                .iter()
                .filter(|s| s.condition == k && (s.clip == 0) == first)
                .map(|s| [s.arousal, s.valence])
                .collect()
        };
        // The first clip starts both clocks at zero.
        assert_eq!(
            moods(&clip, true),
            moods(&sequence, true),
            "{}",
            condition.name()
        );
        let same = moods(&clip, false) == moods(&sequence, false);
        // Only a time-perception core reads the clock; the impatient one's
        // decay has gone far by the second clip (exp(-0.08 t), t >= 6).
        let name = condition.name();
        if !name.contains("patient") {
            assert!(same, "{name}: no time core, the same moods");
        } else if name.contains("impatient") {
            assert!(!same, "{name}: the clock runs on");
        }
    }
    let bad: Result<MoodExperimentSpec, _> = toml::from_str("clock = \"hours\"\n");
    assert!(bad.is_err_and(|e| e.to_string().contains("hours")));
}
