//! One 500 ms chunk of one user through the whole affective pipeline:
//! perception (render a 200-d feature, the Perception-GWR's two winners),
//! the affective memory (a 200-d Gamma-GWR, K = 10, learning both
//! winners), the affective cores (an impatient time-perception core and an
//! inhibitory social-conditioning core answering their queries) and the
//! mood (a Gamma-GWR, K = 10, learning the ten inputs in 10 passes). Run
//! with `cargo bench --bench affect`.
//!
//! - `affect_chunk`: the World-free pipeline.
//! - `affect_chunk_ecs`: the same chunk as one run of the session schedule
//!   on a World with one user, one robot and their session; the difference
//!   is the ECS bookkeeping of a chunk (queues, neuron entities, faults).
//! - `stimulus_chunk`: the simulated participant's part of it alone, its
//!   200-d feature rendered (the feature space's mixing, 200 `tanh` and 200
//!   normal draws): what every session-chunk of a simulated crowd costs
//!   before the robot perceives anything.
//!
//! Each measured chunk starts from the same state: a user and robot 32
//! chunks into their interaction.

use std::sync::Arc;

use affcore::experiments::mood::ExperimentNetworks;
use affcore_components::affect::{AffectConfig, AffectPipeline};
use affcore_components::affective_core::{
    CoreCondition, Plasticity, SocialConditioning, TimePerception,
};
use affcore_components::clips::{ArousalBand, generate_clips};
use affcore_components::perception::{FeatureSpace, SyntheticSource};
use affcore_gwr::PaperModel;
use bevy_ecs::world::World;
use divan::Bencher;

#[path = "common/mod.rs"]
mod common;

fn main() {
    affcore::engine::threads::init_threads(Some(1));
    divan::main();
}

const WARM_CHUNKS: usize = 32;

struct Fixture {
    networks: ExperimentNetworks<f32>,
    space: Arc<FeatureSpace>,
    condition: CoreCondition,
}

fn fixture() -> &'static Fixture {
    static FIXTURE: std::sync::OnceLock<Fixture> = std::sync::OnceLock::new();
    FIXTURE.get_or_init(|| {
        let (networks, space) = common::trained_networks();
        Fixture {
            networks,
            space,
            condition: CoreCondition {
                time_perception: Some(TimePerception::Impatient),
                social_conditioning: Some(SocialConditioning::Inhibitory),
            },
        }
    })
}

fn source(f: &Fixture) -> SyntheticSource {
    let clip = &generate_clips(1, ArousalBand::Any, 2 * WARM_CHUNKS, 900, 4)[0];
    let mut source = SyntheticSource::new(f.space.clone(), clip.person, 5, 0.0);
    source.express(&clip.chunks);
    source
}

#[divan::bench]
fn affect_chunk(bencher: Bencher) {
    let f = fixture();
    let mut pipe = AffectPipeline::new(
        f.networks.perception.clone(),
        f.networks.cores(f.condition, Plasticity::Frozen),
        AffectConfig::default(),
    )
    .expect("pipeline");
    let mut src = source(f);
    for _ in 0..WARM_CHUNKS {
        pipe.chunk(&mut src).expect("chunk");
    }
    bencher
        .with_inputs(|| (pipe.clone(), src.clone()))
        .bench_local_values(|(mut pipe, mut src)| pipe.chunk(&mut src).expect("chunk"));
}

fn warm_world(f: &Fixture) -> World {
    use affcore::engine::world::{
        run_chunk, session_world, spawn_robot, spawn_user, start_session,
    };
    let mut world = session_world(f.networks.perception.clone(), 2);
    let user = spawn_user::<f32>(
        &mut world,
        Box::new(source(f)),
        PaperModel::AffectiveMemory.params(),
    )
    .expect("user");
    let robot = spawn_robot::<f32>(
        &mut world,
        f.condition,
        f.networks.cores(f.condition, Plasticity::Frozen),
        AffectConfig::default(),
        PaperModel::Mood.params(),
    )
    .expect("robot");
    start_session(&mut world, robot, user);
    for _ in 0..WARM_CHUNKS {
        run_chunk(&mut world).expect("a chunk");
    }
    world
}

#[divan::bench(sample_count = 100, sample_size = 1)]
fn affect_chunk_ecs(bencher: Bencher) {
    let f = fixture();
    bencher
        .with_inputs(|| warm_world(f))
        .bench_local_refs(|world| affcore::engine::world::run_chunk(world).expect("a chunk"));
}

#[divan::bench]
fn stimulus_chunk(bencher: Bencher) {
    use affcore_components::perception::{FEATURE_DIM, PerceptionSource};
    let f = fixture();
    let mut feature = vec![0.0; FEATURE_DIM];
    bencher
        .with_inputs(|| source(f))
        .bench_local_refs(|src| src.next_chunk(&mut feature));
}
