//! The live study's engine (run with `cargo bench --bench live`):
//!
//! - `chunk`: one 500 ms chunk of a participant's negotiation, as the
//!   server runs it every 500 ms while the participant is with the robot:
//!   the affect chunk (perception, memory, cores, mood), the negotiation,
//!   NICO's commands, the page's events and the experimenter's view. What
//!   it costs is what the clock does not have to spare for the next chunk.

use affcore::experiments::study::StudyIo;
use affcore::experiments::study::live::engine::{Action, Command, Engine, Setup, Shared};
use affcore::experiments::study::live::records::DataFolder;
use affcore_components::negotiation::RewardConfig;
use divan::Bencher;

fn main() {
    divan::main();
}

/// A policy that always raises by half its range.
struct Steady;

impl affcore_systems::negotiation::NegotiationPolicy for Steady {
    fn act(&mut self, _state: [f32; 4]) -> f32 {
        0.5
    }
    fn max_step(&self) -> f64 {
        0.1
    }
}

fn send(engine: &mut Engine<'_, '_>, page: &str, action: Option<Action>) {
    let (tx, mut rx) = tokio::sync::oneshot::channel();
    let command = match action {
        None => Command::Join {
            page: page.to_owned(),
            reply: tx,
        },
        Some(action) => Command::Act {
            page: page.to_owned(),
            action,
            reply: tx,
        },
    };
    engine.handle(command).expect("no fault");
    rx.try_recv().expect("answered").expect("carried out");
}

#[divan::bench(sample_count = 30, sample_size = 10)]
fn chunk(bencher: Bencher) {
    affcore::engine::threads::init_threads(Some(1));
    let space = std::sync::Arc::new(affcore_components::perception::FeatureSpace::new(11));
    let perception = affcore::engine::training::synthetic_perception(&space, 8, 3000, 3)
        .expect("a Perception-GWR");
    let networks =
        affcore::experiments::mood::ExperimentNetworks::with_cores_on_truth(perception.into())
            .expect("cores");
    let spec = toml::from_str("introduction = 2").expect("a study section");
    let dir = tempfile::tempdir().expect("a folder");
    let nico = affcore::io::nico::NicoSpec::default();
    let mut io = StudyIo {
        nico: nico.config(),
        limits: nico.load_limits(std::path::Path::new(".")).expect("limits"),
        sink: None,
        recorder: None,
    };
    let setup = Setup {
        spec: &spec,
        networks: &networks,
        policy: affcore_systems::negotiation::Policy::new(
            Box::new(Steady),
            RewardConfig::default(),
        ),
        seed: 3,
        data: DataFolder::open(dir.path(), "bench").expect("data folder"),
        shared: Shared::new(),
        recording: None,
        live: None,
    };
    let mut engine = Engine::new(setup, &mut io);
    send(&mut engine, "page", None);
    send(
        &mut engine,
        "page",
        Some(Action::Consent { recording: false }),
    );
    send(&mut engine, "page", Some(Action::Ready));
    // Through the introduction into the first negotiation, whose offer the
    // participant leaves unanswered: every chunk runs the whole session.
    for _ in 0..4 {
        engine.tick().expect("a chunk");
    }
    bencher.bench_local(|| engine.tick().expect("a chunk"));
}
