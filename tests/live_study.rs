//! The live study: the engine's protocol with one participant after
//! another (chunks ticked by hand), and the server with a participant
//! played over HTTP on the real clock, with the requests a careless or
//! hostile page makes.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::time::Duration;

use affcore::experiments::study::live::engine::{
    Action, Command, Control, Devices, Engine, Refusal, Setup, Shared,
};
use affcore::experiments::study::live::http::Server;
use affcore::experiments::study::live::perception::PageChunk;
use affcore::experiments::study::live::questionnaires::ITEMS;
use affcore::experiments::study::live::records::{DataFolder, Status};
use affcore::experiments::study::{StudyIo, StudySpec};
use affcore_components::negotiation::RewardConfig;
use serde_json::Value;

/// An engine on `networks` whose robots raise every offer by 5 points
/// (`Steady`), with no recording.
fn setup<'a>(
    spec: &'a StudySpec,
    networks: &'a affcore::experiments::mood::ExperimentNetworks<f32>,
    seed: u64,
    data: DataFolder,
    shared: Shared,
) -> Setup<'a> {
    let policy = affcore_systems::negotiation::Policy::new(
        Box::new(crate::study::Steady),
        RewardConfig::default(),
    );
    Setup {
        spec,
        networks,
        policy,
        seed,
        data,
        shared,
        recording: None,
        live: None,
        perceiver: affcore::experiments::study::live::perception::Perceiver::Expressions,
    }
}

fn io() -> StudyIo {
    let nico = affcore::io::nico::NicoSpec::default();
    StudyIo {
        nico: nico.config(),
        limits: nico
            .load_limits(Path::new("."))
            .expect("the built-in limits"),
        sink: None,
        recorder: None,
    }
}

fn spec(text: &str) -> StudySpec {
    toml::from_str(text).expect("a study section")
}

/// Consent to the study without the camera and the microphone.
const NO_CONSENT: Action = Action::Consent {
    recording: false,
    devices: None,
};

fn ratings(value: i64) -> BTreeMap<String, i64> {
    ITEMS.iter().map(|i| (i.key.to_owned(), value)).collect()
}

/// Sends `command` (made with its reply channel) and returns the reply.
fn ask(
    engine: &mut Engine<'_, '_>,
    make: impl FnOnce(affcore::experiments::study::live::engine::Reply<()>) -> Command,
) -> Result<(), Refusal> {
    let (tx, mut rx) = tokio::sync::oneshot::channel();
    engine.handle(make(tx)).expect("no fault");
    rx.try_recv().expect("answered at once")
}

fn act(engine: &mut Engine<'_, '_>, page: &str, action: Action) -> Result<(), Refusal> {
    ask(engine, |reply| Command::Act {
        page: page.to_owned(),
        action,
        reply,
    })
}

/// A chunk from `page` with a face whose expression is `happy` (the rest
/// neutral), a 64 x 64 grey crop and 50 ms of silence.
fn sense(engine: &mut Engine<'_, '_>, page: &str, n: u64, happy: f64) -> Result<(), Refusal> {
    sense_with(engine, page, n, happy, 0)
}

/// The same with 500 ms of a square wave of `amplitude` at 16 kHz.
fn sense_with(
    engine: &mut Engine<'_, '_>,
    page: &str,
    n: u64,
    happy: f64,
    amplitude: i16,
) -> Result<(), Refusal> {
    use base64::Engine as _;
    use image::ImageEncoder as _;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&[100u8; 64 * 64], 64, 64, image::ExtendedColorType::L8)
        .expect("a PNG");
    let samples = if amplitude == 0 { 800 } else { 8000 };
    let audio: Vec<u8> = (0..samples)
        .flat_map(|i| (if i % 20 < 10 { amplitude } else { -amplitude }).to_le_bytes())
        .collect();
    let chunk: PageChunk = serde_json::from_value(serde_json::json!({
        "page": page,
        "chunk": n,
        "face": {
            "score": 0.9,
            "box": [0.3, 0.2, 0.3, 0.4],
            "expressions": {"neutral": 1.0 - happy, "happy": happy, "sad": 0.0, "angry": 0.0,
                            "fearful": 0.0, "disgusted": 0.0, "surprised": 0.0},
            "crop": base64::engine::general_purpose::STANDARD.encode(png),
        },
        "audio": {"rate": 16000, "samples": base64::engine::general_purpose::STANDARD.encode(audio)},
    }))
    .expect("a page's chunk");
    send_chunk(engine, chunk)
}

fn send_chunk(engine: &mut Engine<'_, '_>, chunk: PageChunk) -> Result<(), Refusal> {
    ask(engine, |reply| Command::Sense {
        chunk: Box::new(chunk),
        reply,
    })
}

fn events(shared: &Shared) -> Vec<Value> {
    shared.board.lock().expect("board").events.clone()
}

fn last_of(shared: &Shared, kind: &str) -> Option<Value> {
    events(shared).into_iter().rev().find(|e| e["type"] == kind)
}

fn stage(shared: &Shared) -> String {
    last_of(shared, "stage").map_or_else(String::new, |e| {
        e["stage"].as_str().unwrap_or("").to_owned()
    })
}

/// Ticks until the stage is `want` (at most `most` chunks).
fn tick_until(engine: &mut Engine<'_, '_>, shared: &Shared, want: &str, most: usize) {
    for _ in 0..most {
        if stage(shared) == want {
            return;
        }
        engine.tick().expect("a chunk");
    }
    assert_eq!(stage(shared), want, "after {most} chunks");
}

/// Plays negotiation `number` of the page: rejects `rejections` offers,
/// then accepts one.
fn negotiate(engine: &mut Engine<'_, '_>, shared: &Shared, page: &str, rejections: usize) {
    for r in 0..=rejections {
        let round = last_of(shared, "offer").expect("an offer")["round"]
            .as_u64()
            .expect("round") as usize;
        assert_eq!(round, r + 1);
        let accept = r == rejections;
        act(engine, page, Action::Answer { round, accept }).expect("answered");
        // The same offer twice is refused.
        let again = act(engine, page, Action::Answer { round, accept });
        assert_eq!(again.map_err(|e| e.status), Err(409));
        for _ in 0..10 {
            engine.tick().expect("a chunk");
            let next = last_of(shared, "offer").and_then(|e| e["round"].as_u64());
            if accept || next == Some(round as u64 + 1) {
                break;
            }
        }
    }
    tick_until(engine, shared, "questionnaire", 3);
}

#[test]
fn the_engine_plays_the_papers_protocol_and_keeps_every_step() {
    crate::common::init_pools();
    let networks = crate::common::small_cores();
    let spec =
        spec("introduction = 2\nwatch = 1\npatient-high-arousal = 1\nimpatient-low-arousal = 1");
    let dir = crate::common::temp_dir("live-engine");
    let data = DataFolder::open(&dir, "live-test").expect("data folder");
    let shared = Shared::new();
    let mut io = io();
    let mut engine = Engine::new(setup(&spec, &networks, 5, data, shared.clone()), &mut io);
    let join = |engine: &mut Engine<'_, '_>, page: &str| {
        ask(engine, |reply| Command::Join {
            page: page.to_owned(),
            reply,
        })
    };
    // Nothing to answer before anyone joins; one participant at a time.
    assert_eq!(
        act(&mut engine, "a", Action::Ready).map_err(|e| e.status),
        Err(409)
    );
    join(&mut engine, "a").expect("the first page joins");
    assert_eq!(join(&mut engine, "b").map_err(|e| e.status), Err(409));
    assert_eq!(stage(&shared), "consent");
    // Out of turn: refused, naming the stage.
    let early = act(
        &mut engine,
        "a",
        Action::Answer {
            round: 1,
            accept: true,
        },
    )
    .expect_err("early");
    assert!(early.error.contains("consent"), "{early:?}");
    assert_eq!(
        act(&mut engine, "b", Action::Ready).map_err(|e| e.status),
        Err(409)
    );
    act(&mut engine, "a", NO_CONSENT).expect("consent");
    assert_eq!(stage(&shared), "rules");
    assert_eq!(
        last_of(&shared, "stage").expect("rules")["perceiving"],
        false
    );
    // Without consent the camera's chunks are refused, and nothing of
    // them is kept.
    assert_eq!(
        sense(&mut engine, "a", 1, 1.0).map_err(|e| e.status),
        Err(409)
    );
    // NICO greets (the rules) and shows its face.
    assert!(
        last_of(&shared, "say")
            .is_some_and(|s| s["text"].as_str().is_some_and(|t| t.contains("100 points")))
    );
    assert!(last_of(&shared, "face").is_some());
    assert!(!engine.ticking(), "no clock before the introduction");
    act(&mut engine, "a", Action::Ready).expect("ready");
    assert!(engine.ticking());
    // The page goes away: the clock waits for it.
    engine
        .handle(Command::Left { page: "a".into() })
        .expect("left");
    assert!(!engine.ticking());
    engine
        .handle(Command::Back { page: "a".into() })
        .expect("back");
    assert!(engine.ticking());
    tick_until(&mut engine, &shared, "negotiation", 3);
    let first = last_of(&shared, "offer").expect("the first offer");
    assert_eq!(first["round"], 1);
    let points = first["participant"].as_f64().expect("points");
    assert!(
        (0.0..=20.0).contains(&points),
        "a first offer of at most 20 points: {first}"
    );
    assert_eq!(
        first["participant"]
            .as_f64()
            .map(|p| p + first["robot"].as_f64().unwrap_or(0.0)),
        Some(100.0)
    );
    negotiate(&mut engine, &shared, "a", 2);
    // A questionnaire with an item off the scale is refused; the session goes on.
    let mut bad = ratings(3);
    bad.insert("asch.honest".into(), 9);
    let refused = act(
        &mut engine,
        "a",
        Action::Questionnaire {
            order: 1,
            ratings: bad,
        },
    )
    .expect_err("off the scale");
    assert_eq!(refused.status, 400);
    assert!(refused.error.contains("asch.honest"), "{refused:?}");
    act(
        &mut engine,
        "a",
        Action::Questionnaire {
            order: 1,
            ratings: ratings(4),
        },
    )
    .expect("the first questionnaire");
    assert_eq!(stage(&shared), "negotiation");
    negotiate(&mut engine, &shared, "a", 0);
    act(
        &mut engine,
        "a",
        Action::Questionnaire {
            order: 2,
            ratings: ratings(2),
        },
    )
    .expect("the second");
    assert_eq!(stage(&shared), "debriefing");
    let debrief = last_of(&shared, "stage").expect("debriefing");
    let id = debrief["id"].as_str().expect("a pseudonym").to_owned();
    assert!(id.starts_with("P-") && id.len() == 8, "{id}");
    act(&mut engine, "a", Action::Finish).expect("finish");
    assert_eq!(stage(&shared), "done");

    // Everything was written as it went.
    let folder = DataFolder::open(&dir, "live-test").expect("reopen");
    let p = &folder.records.participants[0];
    assert_eq!((p.id.as_str(), p.status), (id.as_str(), Status::Complete));
    assert_eq!(p.negotiations.len(), 2);
    assert_eq!(p.negotiations[0].rejections, 2);
    assert_eq!(p.negotiations[0].offers.len(), 3);
    // Steady raises by 5 points an update.
    let steps: Vec<f64> = p.negotiations[0]
        .offers
        .windows(2)
        .map(|w| w[1] - w[0])
        .collect();
    assert!(steps.iter().all(|s| (s - 5.0).abs() < 1e-6), "{steps:?}");
    assert_eq!(p.questionnaires.len(), 2);
    assert_eq!(p.questionnaires[0].condition, p.negotiations[0].condition);
    let csv = std::fs::read_to_string(dir.join("negotiations.csv")).expect("negotiations.csv");
    assert_eq!(csv.lines().count(), 3, "{csv}");
    let q = std::fs::read_to_string(dir.join("questionnaires.csv")).expect("questionnaires.csv");
    assert_eq!(q.lines().count(), 1 + 2 * ITEMS.len());
    let report = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(
        report.contains("Table V") && report.contains("## Questionnaires"),
        "{report}"
    );
    let results: Value = crate::common::read_json(&dir.join("results.json"));
    assert_eq!(results["participants"], 1);

    // The second participant joins the other group; the experimenter
    // aborts them mid-negotiation, then ends the study.
    join(&mut engine, "b").expect("the next page joins");
    act(
        &mut engine,
        "b",
        Action::Consent {
            recording: true,
            devices: Some(Devices {
                camera: true,
                microphone: true,
                error: None,
            }),
        },
    )
    .expect("consent");
    assert_eq!(
        last_of(&shared, "stage").expect("rules")["perceiving"],
        true
    );
    // Not with the robot yet: refused.
    assert_eq!(
        sense(&mut engine, "b", 1, 1.0).map_err(|e| e.status),
        Err(409)
    );
    act(&mut engine, "b", Action::Ready).expect("ready");
    // A happy face, then a malformed chunk (refused, counted, the session
    // goes on), then a chunk with no face: the first chunk is perceived,
    // the second is missing.
    sense(&mut engine, "b", 1, 1.0).expect("a face");
    engine.tick().expect("a chunk");
    let bad: PageChunk = serde_json::from_value(serde_json::json!({
        "page": "b", "chunk": 2,
        "face": {"score": 2.0, "box": [0.1, 0.1, 0.5, 0.5], "expressions": {}, "crop": ""}
    }))
    .expect("parses");
    let refused = send_chunk(&mut engine, bad).expect_err("malformed");
    assert_eq!(refused.status, 400);
    assert!(refused.error.contains("face.score"), "{refused:?}");
    let faceless: PageChunk =
        serde_json::from_value(serde_json::json!({"page": "b", "chunk": 3})).expect("parses");
    send_chunk(&mut engine, faceless).expect("no face");
    tick_until(&mut engine, &shared, "negotiation", 3);
    // The camera is unplugged: the robot stops perceiving, the page is told.
    act(
        &mut engine,
        "b",
        Action::Devices(Devices {
            camera: false,
            microphone: true,
            error: Some("video ended (unplugged or stopped)".into()),
        }),
    )
    .expect("devices");
    assert_eq!(
        last_of(&shared, "devices").expect("devices")["perceiving"],
        false
    );
    assert_eq!(
        sense(&mut engine, "b", 4, 1.0).map_err(|e| e.status),
        Err(409)
    );
    ask(&mut engine, |reply| Command::Control {
        control: Control::Pause,
        reply,
    })
    .expect("pause");
    assert!(!engine.ticking());
    assert_eq!(join(&mut engine, "c").map_err(|e| e.status), Err(409));
    ask(&mut engine, |reply| Command::Control {
        control: Control::Abort,
        reply,
    })
    .expect("abort");
    assert_eq!(stage(&shared), "interrupted");
    // Paused: nobody new joins.
    assert_eq!(join(&mut engine, "c").map_err(|e| e.status), Err(503));
    ask(&mut engine, |reply| Command::Control {
        control: Control::End,
        reply,
    })
    .expect("end");
    assert!(engine.ended());
    drop(engine);
    let folder = DataFolder::open(&dir, "live-test").expect("reopen");
    let b = &folder.records.participants[1];
    assert_ne!(
        b.group, folder.records.participants[0].group,
        "balanced groups"
    );
    assert_eq!(b.status, Status::Interrupted);
    assert!(b.consent_recording);
    let seen = &b.perception;
    assert_eq!(
        (seen.chunks, seen.faces, seen.perceived, seen.refused),
        (2, 1, 1, 1),
        "{seen:?}"
    );
    assert!(!seen.camera && seen.microphone);
    assert_eq!(
        seen.device_error.as_deref(),
        Some("video ended (unplugged or stopped)")
    );
    // The negotiation cut short is kept as it stood.
    assert_eq!(b.negotiations.len(), 1);
    // Withdrawal removes the first participant everywhere.
    let gone = affcore::experiments::study::live::withdraw(&dir, &id).expect("withdraw");
    assert_eq!(gone.id, id);
    for f in ["participants.json", "questionnaires.csv"] {
        let text = std::fs::read_to_string(dir.join(f)).expect("read");
        assert!(!text.contains(&id), "{f} still names {id}");
    }
    let csv = std::fs::read_to_string(dir.join("negotiations.csv")).expect("negotiations.csv");
    assert_eq!(csv.lines().count(), 2, "{csv}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A pipe whose reader has gone.
struct GoneBridge;

impl Write for GoneBridge {
    fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
        Err(std::io::ErrorKind::BrokenPipe.into())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Err(std::io::ErrorKind::BrokenPipe.into())
    }
}

#[test]
fn a_live_study_outlives_its_robots_bridge() {
    crate::common::init_pools();
    let networks = crate::common::small_cores();
    let spec = spec("introduction = 2\nwatch = 1");
    let dir = crate::common::temp_dir("live-bridge");
    let shared = Shared::new();
    let mut io = io();
    io.sink = Some(affcore::io::nico::CommandSink::to_writer(
        Box::new(GoneBridge),
        "the bridge's pipe",
    ));
    let data = DataFolder::open(&dir, "live-test").expect("data folder");
    let mut engine = Engine::new(setup(&spec, &networks, 5, data, shared.clone()), &mut io);
    ask(&mut engine, |reply| Command::Join {
        page: "a".into(),
        reply,
    })
    .expect("joins");
    // NICO's greeting finds the bridge gone: the study goes on, the page
    // is the robot, and the experimenter sees why.
    act(&mut engine, "a", NO_CONSENT).expect("consent");
    assert!(last_of(&shared, "say").is_some(), "the page still speaks");
    act(&mut engine, "a", Action::Ready).expect("ready");
    tick_until(&mut engine, &shared, "negotiation", 4);
    let view = shared.board.lock().expect("board").view.clone();
    assert_eq!(view["robot"]["sink"], false);
    let lost = view["robot"]["sink_lost"].as_str().unwrap_or_default();
    assert!(lost.contains("the bridge's pipe"), "{view}");
    assert!(engine.nico_counts().speech > 0);
    drop(engine);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recorded_chunks_export_as_an_mccnn_training_folder() {
    use affcore::io::recording::{Encoding, RecordingSpec, RunInfo};
    crate::common::init_pools();
    let networks = crate::common::small_cores();
    let spec = spec("introduction = 6\nwatch = 1");
    for encoding in [Encoding::Ros2, Encoding::Json] {
        let dir = crate::common::temp_dir("live-export");
        let shared = Shared::new();
        let mut io = io();
        let mut s = setup(
            &spec,
            &networks,
            5,
            DataFolder::open(&dir, "live-test").expect("data folder"),
            shared.clone(),
        );
        s.recording = Some(affcore::experiments::study::live::engine::RecordingSetup {
            spec: RecordingSpec {
                encoding,
                ..RecordingSpec::default()
            },
            info: RunInfo {
                seed: 5,
                scenario: "live-test".into(),
                source: ("live-test.toml".into(), String::new()),
            },
            file: true,
        });
        let mut engine = Engine::new(s, &mut io);
        ask(&mut engine, |reply| Command::Join {
            page: "a".into(),
            reply,
        })
        .expect("joins");
        let devices = Devices {
            camera: true,
            microphone: true,
            error: None,
        };
        act(
            &mut engine,
            "a",
            Action::Consent {
                recording: true,
                devices: Some(devices),
            },
        )
        .expect("consent");
        act(&mut engine, "a", Action::Ready).expect("ready");
        // A happy face speaking, a neutral face silent, a neutral face
        // speaking, no face.
        sense_with(&mut engine, "a", 1, 1.0, 8000).expect("chunk 1");
        engine.tick().expect("a chunk");
        sense_with(&mut engine, "a", 2, 0.0, 0).expect("chunk 2");
        engine.tick().expect("a chunk");
        sense_with(&mut engine, "a", 3, 0.0, 8000).expect("chunk 3");
        engine.tick().expect("a chunk");
        let faceless: PageChunk =
            serde_json::from_value(serde_json::json!({"page": "a", "chunk": 4})).expect("parses");
        send_chunk(&mut engine, faceless).expect("chunk 4");
        ask(&mut engine, |reply| Command::Control {
            control: Control::End,
            reply,
        })
        .expect("end");
        drop(engine);
        let out = dir.join("export");
        let e = affcore::experiments::study::live::export::export(&dir, &out).expect("exports");
        assert_eq!((e.clips, e.participants, e.left_out), (2, 1, 2), "{e:?}");
        let labels = std::fs::read_to_string(&e.labels).expect("labels.csv");
        let rows: Vec<&str> = labels.lines().collect();
        assert_eq!(rows.len(), 3, "{labels}");
        // The happy face at Russell and Mehrabian's happy, the neutral one
        // at the origin.
        assert!(
            rows[1].ends_with("-c0001/frames") && rows[1].contains(",0.510000,0.810000,"),
            "{labels}"
        );
        assert!(
            rows[2].contains("-c0003,") && rows[2].contains(",0.000000,0.000000,"),
            "{labels}"
        );
        // `affcore mccnn train` reads it: every clip one chunk with a face
        // and a voice, the crop's grey as the face.
        let data = affcore::learning::mccnn::data::Dataset::load(&out).expect("a data set");
        assert_eq!(data.clips.len(), 2);
        assert_eq!(data.chunks.len(), 2);
        for c in &data.chunks {
            let face = c.face.as_ref().expect("a face");
            assert!(face.iter().all(|&v| (v - 100.0 / 255.0).abs() < 1e-6));
            assert!(c.audio.is_some());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// One HTTP/1.1 request; the status and the body.
fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &str,
) -> (u16, String) {
    let mut stream = TcpStream::connect(addr).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .expect("timeout");
    let mut text = format!("{method} {path} HTTP/1.1\r\nConnection: close\r\n");
    if !headers
        .iter()
        .any(|(k, _)| k.eq_ignore_ascii_case("content-length"))
    {
        text.push_str(&format!("Content-Length: {}\r\n", body.len()));
    }
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
        text.push_str(&format!("Host: {addr}\r\n"));
    }
    if !body.is_empty() {
        text.push_str("Content-Type: application/json\r\n");
    }
    for (k, v) in headers {
        text.push_str(&format!("{k}: {v}\r\n"));
    }
    text.push_str("\r\n");
    stream.write_all(text.as_bytes()).expect("send");
    let _ = stream.write_all(body.as_bytes());
    let mut reply = Vec::new();
    let _ = stream.read_to_end(&mut reply);
    let reply = String::from_utf8_lossy(&reply).into_owned();
    let status = reply
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let body = reply
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_owned();
    (status, body)
}

/// Ends the study on the server at `addr` when dropped.
struct EndOnDrop {
    addr: SocketAddr,
    key: String,
}

impl Drop for EndOnDrop {
    fn drop(&mut self) {
        // Best effort, never a panic: the server may be gone already.
        let body = r#"{"action":"end"}"#;
        if let Ok(mut stream) = TcpStream::connect(self.addr) {
            let _ = write!(
                stream,
                "POST /api/control?token={} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n\
                 Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
                self.key,
                self.addr,
                body.len()
            );
            let _ = stream.read_to_end(&mut Vec::new());
        }
    }
}

/// Reads a page's event stream until an event satisfies `done`.
fn read_events(addr: SocketAddr, page: &str, mut done: impl FnMut(&Value) -> bool) -> Vec<Value> {
    let mut stream = TcpStream::connect(addr).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(30)))
        .expect("timeout");
    write!(
        stream,
        "GET /api/events?page={page} HTTP/1.1\r\nHost: {addr}\r\nAccept: text/event-stream\r\n\r\n"
    )
    .expect("send");
    let mut seen = Vec::new();
    // Keep-alives come every 15 s, so a read never times out: the stream
    // is given a minute for the event, then the test fails saying what came.
    let started = std::time::Instant::now();
    for line in BufReader::new(stream).lines() {
        let line = line.expect("an event line");
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no such event in a minute; seen {seen:?}"
        );
        if let Some(data) = line
            .strip_prefix("data: ")
            .or_else(|| line.strip_prefix("data:"))
        {
            let event: Value = serde_json::from_str(data).expect("JSON");
            let stop = done(&event);
            seen.push(event);
            if stop {
                break;
            }
        }
    }
    seen
}

#[test]
fn the_server_plays_a_participant_on_the_clock_and_refuses_what_a_page_must_not_do() {
    crate::common::init_pools();
    let networks = crate::common::small_cores();
    let spec = spec("introduction = 2\nwatch = 1");
    let dir = crate::common::temp_dir("live-server");
    let data = DataFolder::open(&dir, "live-http").expect("data folder");
    let shared = Shared::new();
    let (commands, inbox) = std::sync::mpsc::channel();
    let addr: SocketAddr = "127.0.0.1:0".parse().expect("addr");
    let server = Server::start(addr, None, commands, shared.clone()).expect("listens");
    let key = server.access().key.clone();
    let addr = server.addr();
    let client = std::thread::spawn(move || {
        // Whatever happens here, the study ends (an assertion that fails
        // would otherwise leave the engine serving for ever).
        let _end = EndOnDrop {
            addr,
            key: key.clone(),
        };
        let post = |path: &str, body: &str| request(addr, "POST", path, &[], body);
        let (status, page) = request(addr, "GET", "/", &[], "");
        assert_eq!(status, 200);
        assert!(page.contains("participant.js"));
        let (status, png) = request(addr, "GET", "/assets/face-happiness.png", &[], "");
        assert_eq!(status, 200, "{png}");
        // Another site's page, a rebound host name, no key, a huge body,
        // broken JSON: refused, nothing changes.
        let (status, _) = request(
            addr,
            "POST",
            "/api/join",
            &[("Origin", "http://evil.example")],
            r#"{"page":"p1"}"#,
        );
        assert_eq!(status, 403);
        let (status, _) = request(addr, "GET", "/", &[("Host", "evil.example")], "");
        assert_eq!(status, 421);
        let (status, _) = request(addr, "GET", "/experimenter", &[], "");
        assert_eq!(status, 401);
        // A body one byte over the cap (so the server reads all of it, and
        // no reset of unread data races its answer).
        let over = format!(
            r#"{{"page":"{}"}}"#,
            "x".repeat(affcore::experiments::study::live::http::BODY_LIMIT + 1 - 11)
        );
        assert_eq!(
            over.len(),
            affcore::experiments::study::live::http::BODY_LIMIT + 1
        );
        let (status, _) = post("/api/join", &over);
        assert_eq!(status, 413);
        let (status, _) = post("/api/join", "{not json");
        assert!((400..500).contains(&status), "{status}");
        let (status, _) = post("/api/join", r#"{"page":"../etc"}"#);
        assert_eq!(status, 400);
        // A participant.
        assert_eq!(post("/api/join", r#"{"page":"p1"}"#).0, 200);
        assert_eq!(post("/api/join", r#"{"page":"p2"}"#).0, 409);
        let (status, body) = post("/api/act", r#"{"page":"p1","action":{"type":"dance"}}"#);
        assert_eq!(status, 400, "{body}");
        let act = |action: &str| post("/api/act", &format!(r#"{{"page":"p1","action":{action}}}"#));
        assert_eq!(act(r#"{"type":"consent","recording":false}"#).0, 200);
        assert_eq!(act(r#"{"type":"ready"}"#).0, 200);
        // The camera's chunks have a larger cap of their own (a chunk over
        // the other requests' cap is read; one over its own is not), and
        // without consent nothing of them is taken.
        let sense_over = |cap: usize| {
            let body = format!(
                r#"{{"page":"p1","chunk":1,"face":null,"audio":{{"rate":48000,"samples":"{}"}}}}"#,
                "A".repeat(cap + 1 - 71)
            );
            assert_eq!(body.len(), cap + 1);
            post("/api/sense", &body).0
        };
        assert_eq!(
            sense_over(affcore::experiments::study::live::http::SENSE_LIMIT),
            413
        );
        assert_eq!(
            sense_over(affcore::experiments::study::live::http::BODY_LIMIT),
            409
        );
        let (status, body) = post("/api/sense", r#"{"page":"p1","chunk":1,"video":"..."}"#);
        assert!(
            (400..500).contains(&status) && body.contains("video"),
            "{status} {body}"
        );
        for number in 1..=2 {
            let mut within = false;
            let seen = read_events(addr, "p1", |e| {
                if e["type"] == "stage" {
                    within = e["stage"] == "negotiation" && e["number"] == number;
                }
                within && e["type"] == "offer"
            });
            let offer = seen.last().expect("an offer");
            let round = offer["round"].as_u64().expect("round");
            let answer = format!(r#"{{"type":"answer","round":{round},"accept":true}}"#);
            assert_eq!(act(&answer).0, 200);
            read_events(addr, "p1", |e| {
                e["type"] == "stage" && e["stage"] == "questionnaire" && e["number"] == number
            });
            let sheet: BTreeMap<String, i64> =
                ITEMS.iter().map(|i| (i.key.to_owned(), 3)).collect();
            let body =
                serde_json::json!({"type": "questionnaire", "order": number, "ratings": sheet});
            assert_eq!(act(&body.to_string()).0, 200);
        }
        assert_eq!(act(r#"{"type":"finish"}"#).0, 200);
        let (status, view) = request(addr, "GET", &format!("/api/view?token={key}"), &[], "");
        assert_eq!(status, 200);
        let view: Value = serde_json::from_str(&view).expect("the view");
        assert_eq!(view["participants"][0]["status"], "complete");
        let (status, _) = request(
            addr,
            "POST",
            &format!("/api/control?token={key}"),
            &[],
            r#"{"action":"end"}"#,
        );
        assert_eq!(status, 200);
    });
    let mut io = io();
    let mut engine = Engine::new(setup(&spec, &networks, 9, data, shared), &mut io);
    engine.serve(&inbox).expect("the study runs");
    drop(engine);
    server.stop();
    client.join().expect("the participant's requests");
    let folder = DataFolder::open(&dir, "live-http").expect("reopen");
    assert_eq!(folder.records.participants.len(), 1);
    assert_eq!(folder.records.participants[0].questionnaires.len(), 2);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The command line: a scenario without a study, a bad address and an
/// unknown pseudonym are refused with what is wrong, before anything runs.
#[test]
fn the_server_caps_its_connections_and_closes_the_slow_and_the_idle() {
    use affcore::experiments::study::live::http::{HEADER_SECONDS, MAX_CONNECTIONS};
    let (commands, _inbox) = std::sync::mpsc::channel();
    let addr: SocketAddr = "127.0.0.1:0".parse().expect("addr");
    let server = Server::start(addr, None, commands, Shared::new()).expect("listens");
    let addr = server.addr();
    assert_eq!(request(addr, "GET", "/", &[], "").0, 200);
    // As many connections as it serves, held open: half send nothing,
    // half the start of a request's headers and no more.
    let started = std::time::Instant::now();
    let held: Vec<TcpStream> = (0..MAX_CONNECTIONS)
        .map(|i| {
            let mut stream = TcpStream::connect(addr).expect("connects");
            if i % 2 == 1 {
                write!(stream, "GET / HTTP/1.1\r\nHost: {addr}\r\n").expect("sends");
            }
            stream
        })
        .collect();
    // One more is answered 503 at once, not left waiting.
    let (status, body) = request(addr, "GET", "/", &[], "");
    assert_eq!(status, 503, "{body}");
    assert!(
        started.elapsed() < Duration::from_secs(HEADER_SECONDS),
        "the refusal came after the held connections could have been closed"
    );
    // Each held connection is closed once its headers are overdue.
    for mut stream in held {
        stream
            .set_read_timeout(Some(Duration::from_secs(HEADER_SECONDS + 30)))
            .expect("timeout");
        let mut rest = Vec::new();
        match stream.read_to_end(&mut rest) {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => {}
            Err(e) => panic!("a held connection was not closed: {e}"),
        }
    }
    let waited = started.elapsed();
    assert!(
        waited >= Duration::from_secs(HEADER_SECONDS - 1),
        "held connections closed after {waited:?}, before their {HEADER_SECONDS} s"
    );
    // And it serves again.
    assert_eq!(request(addr, "GET", "/", &[], "").0, 200);
    server.stop();
}

#[test]
fn study_commands_refuse_what_they_cannot_serve() {
    let dir = crate::common::temp_dir("live-cli");
    let pretrain = crate::common::data_path("pretrain-small.toml");
    let pretrain = pretrain.to_str().expect("utf-8");
    let refused = |args: &[&str]| {
        let out = crate::cli::affcore(args, &dir);
        assert!(
            matches!(out.status.code(), Some(65 | 74)),
            "{args:?}: {:?}",
            out.status
        );
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = refused(&["study", "serve", pretrain, "--addr", "127.0.0.1:0"]);
    assert!(e.contains("the scenario has no `[study]` to serve"), "{e}");
    let e = refused(&["study", "serve", pretrain, "--addr", "nowhere:port"]);
    assert!(e.contains("--addr nowhere:port"), "{e}");
    let e = refused(&["study", "withdraw", "P-NOBODY", "--data", "missing"]);
    assert!(e.contains("participants.json"), "{e}");
    // Perceiving with the MCCNN needs a scenario with one.
    let live = std::fs::read_to_string(crate::common::data_path("live-study-small.toml"))
        .expect("the scenario");
    let mccnn = dir.join("mccnn.toml");
    std::fs::write(
        &mccnn,
        live.replace("[study]\n", "[study]\nlive-perception = \"mccnn\"\n"),
    )
    .expect("write");
    let e = refused(&["check", mccnn.to_str().expect("utf-8")]);
    assert!(
        e.contains("field `study.live-perception` = \"mccnn\"") && e.contains("[media]"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
