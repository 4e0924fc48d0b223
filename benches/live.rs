//! The live study's engine (run with `cargo bench --bench live`):
//!
//! - `chunk`: one 500 ms chunk of a participant's negotiation, as the
//!   server runs it every 500 ms while the participant is with the robot:
//!   the affect chunk (perception, memory, cores, mood), the negotiation,
//!   NICO's commands, the page's events and the experimenter's view. What
//!   it costs is what the clock does not have to spare for the next chunk.
//! - `sensed_chunk`: the same chunk for a participant whose camera and
//!   microphone the robot perceives: the page's chunk as the engine takes
//!   it (a face with its expressions and 64 x 64 PNG crop, 500 ms of audio
//!   at 48 kHz: checked, placed on the circumplex and in the feature space)
//!   and then the chunk that perceives it, up to the mood's update. This is
//!   the engine's part of the time from the end of a 500 ms chunk to its
//!   mood update (the page's face detection and the request's hop are the
//!   browser's and the network's).
//! - `sensed_chunk_mccnn`: the same with `live-perception = "mccnn"`: the
//!   MCCNN (the paper's architecture, weights untrained: its cost is its
//!   size's) on the crop and the audio's log-Mel spectrogram instead of the
//!   expressions' nearest prototype.

use affcore::experiments::study::StudyIo;
use affcore::experiments::study::live::engine::{Action, Command, Devices, Engine, Setup, Shared};
use affcore::experiments::study::live::perception::{MccnnPerceiver, PageChunk, Perceiver};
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

/// What an engine runs on.
struct Fixture {
    spec: affcore::experiments::study::StudySpec,
    networks: affcore::experiments::mood::ExperimentNetworks<f32>,
    io: StudyIo,
    dir: tempfile::TempDir,
}

fn fixture() -> Fixture {
    affcore::engine::threads::init_threads(Some(1));
    let space = std::sync::Arc::new(affcore_components::perception::FeatureSpace::new(11));
    let perception = affcore::engine::training::synthetic_perception(&space, 8, 3000, 3)
        .expect("a Perception-GWR");
    let networks =
        affcore::experiments::mood::ExperimentNetworks::with_cores_on_truth(perception.into())
            .expect("cores");
    let nico = affcore::io::nico::NicoSpec::default();
    Fixture {
        spec: toml::from_str("introduction = 2").expect("a study section"),
        networks,
        io: StudyIo {
            nico: nico.config(),
            limits: nico.load_limits(std::path::Path::new(".")).expect("limits"),
            sink: None,
            recorder: None,
        },
        dir: tempfile::tempdir().expect("a folder"),
    }
}

/// An engine whose participant is in the first negotiation, its offer
/// unanswered (every chunk runs the whole session), perceived through the
/// camera if `camera`.
fn engine(
    f: &mut Fixture,
    camera: bool,
    perceiver: affcore::experiments::study::live::perception::Perceiver,
) -> Engine<'_, '_> {
    let setup = Setup {
        spec: &f.spec,
        networks: &f.networks,
        policy: affcore_systems::negotiation::Policy::new(
            Box::new(Steady),
            RewardConfig::default(),
        ),
        seed: 3,
        data: DataFolder::open(f.dir.path(), "bench").expect("data folder"),
        shared: Shared::new(),
        recording: None,
        live: None,
        perceiver,
    };
    let mut engine = Engine::new(setup, &mut f.io);
    send(&mut engine, "page", None);
    let devices = camera.then_some(Devices {
        camera: true,
        microphone: true,
        error: None,
    });
    send(
        &mut engine,
        "page",
        Some(Action::Consent {
            recording: camera,
            devices,
        }),
    );
    send(&mut engine, "page", Some(Action::Ready));
    for _ in 0..4 {
        engine.tick().expect("a chunk");
    }
    engine
}

#[divan::bench(sample_count = 30, sample_size = 10)]
fn chunk(bencher: Bencher) {
    let mut f = fixture();
    let mut engine = engine(&mut f, false, Perceiver::Expressions);
    bencher.bench_local(|| engine.tick().expect("a chunk"));
}

/// A page's chunk: a mostly happy face, 500 ms of a 220 Hz tone at 48 kHz.
fn page_chunk() -> PageChunk {
    use base64::Engine as _;
    use image::ImageEncoder as _;
    let b64 = |bytes: &[u8]| base64::engine::general_purpose::STANDARD.encode(bytes);
    let face: Vec<u8> = (0..64 * 64).map(|i| (i % 251) as u8).collect();
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&face, 64, 64, image::ExtendedColorType::L8)
        .expect("a PNG");
    let audio: Vec<u8> = (0..24_000)
        .flat_map(|i| {
            {
                let t = f64::from(i) / 48_000.0;
                ((t * 220.0 * std::f64::consts::TAU).sin() * 8000.0) as i16
            }
            .to_le_bytes()
        })
        .collect();
    serde_json::from_value(serde_json::json!({
        "page": "page",
        "chunk": 1,
        "face": {
            "score": 0.93,
            "box": [0.3, 0.2, 0.3, 0.4],
            "expressions": {"neutral": 0.2, "happy": 0.7, "sad": 0.02, "angry": 0.02,
                            "fearful": 0.02, "disgusted": 0.02, "surprised": 0.02},
            "crop": b64(&png),
        },
        "audio": {"rate": 48000, "samples": b64(&audio)},
    }))
    .expect("a page's chunk")
}

#[divan::bench(sample_count = 30, sample_size = 10)]
fn sensed_chunk(bencher: Bencher) {
    sensed(bencher, Perceiver::Expressions);
}

#[divan::bench(sample_count = 30, sample_size = 10)]
fn sensed_chunk_mccnn(bencher: Bencher) {
    use affcore::learning::mccnn::network::Architecture;
    let model = affcore::learning::mccnn::train::untrained(Architecture::default(), 1);
    sensed(
        bencher,
        Perceiver::Mccnn(Box::new(MccnnPerceiver::new(model))),
    );
}

fn sensed(bencher: Bencher, perceiver: Perceiver) {
    let mut f = fixture();
    let mut engine = engine(&mut f, true, perceiver);
    let chunk = page_chunk();
    bencher.bench_local(|| {
        let (tx, mut rx) = tokio::sync::oneshot::channel();
        engine
            .handle(Command::Sense {
                chunk: Box::new(chunk.clone()),
                reply: tx,
            })
            .expect("no fault");
        rx.try_recv().expect("answered").expect("taken");
        engine.tick().expect("a chunk");
    });
}
