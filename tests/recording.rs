//! MCAP recordings: read back with the `mcap` crate and every message
//! decoded by its schema alone (ROS 2 CDR and JSON alike), every channel
//! listed, joint states within NICO's limits, and a file cut short by a
//! killed run still readable up to its last chunk.

use std::collections::BTreeMap;
use std::path::Path;

use affcore::experiments::study::StudyResults;
use affcore::io::nico::NicoSpec;
use affcore::io::recording::{Recorder, RecordingSpec, RunInfo, base64};
use affcore::io::ros2;
use serde_json::Value;

use crate::cli::{affcore, ok};
use crate::common::{data_path, read_json, temp_dir};

#[test]
fn base64_matches_the_rfc_examples() {
    for (plain, coded) in [
        ("", ""),
        ("f", "Zg=="),
        ("fo", "Zm8="),
        ("foo", "Zm9v"),
        ("foob", "Zm9vYg=="),
        ("fooba", "Zm9vYmE="),
        ("foobar", "Zm9vYmFy"),
    ] {
        assert_eq!(base64(plain.as_bytes()), coded);
    }
}

/// One message of a recording, decoded.
struct Read {
    topic: String,
    schema: String,
    log_time: u64,
    body: Value,
}

/// Records the small study in `encoding` and reads every message back by
/// its schema alone: CDR by the definition the schema carries, JSON as
/// JSON.
fn record_small_study(dir: &Path, encoding: &str) -> (Vec<Read>, mcap::read::Summary, Vec<u8>) {
    let scenario = data_path("study-small.toml");
    ok(&affcore(
        &[
            "run",
            scenario.to_str().expect("utf-8"),
            "--out",
            "out",
            "--record",
            "run.mcap",
            "--record-encoding",
            encoding,
        ],
        dir,
    ));
    let bytes = std::fs::read(dir.join("run.mcap")).expect("the recording");
    let summary = mcap::read::Summary::read(&bytes)
        .expect("a summary")
        .expect("the file is finished");
    let mut read = Vec::new();
    for message in mcap::MessageStream::new(&bytes).expect("a stream") {
        let message = message.expect("a message");
        assert_eq!(message.publish_time, message.log_time);
        let schema = message.channel.schema.as_ref().expect("a schema");
        let body = match encoding {
            "ros2" => {
                assert_eq!(message.channel.message_encoding, "cdr");
                assert_eq!(schema.encoding, "ros2msg");
                let text = std::str::from_utf8(&schema.data).expect("text");
                assert_eq!(Some(text), ros2::ros2msg_schema(&schema.name).as_deref());
                ros2::decode(&schema.name, &message.data)
                    .unwrap_or_else(|e| panic!("{}: {e}", message.channel.topic))
            }
            _ => {
                assert_eq!(message.channel.message_encoding, "json");
                assert_eq!(schema.encoding, "jsonschema");
                serde_json::from_slice(&message.data).expect("JSON")
            }
        };
        read.push(Read {
            topic: message.channel.topic.clone(),
            schema: schema.name.clone(),
            log_time: message.log_time,
            body,
        });
    }
    (read, summary, bytes)
}

/// The small study's ROS 2 recording, made once for the tests that read
/// it: its folder, its messages and its bytes.
fn ros2_study() -> &'static (std::path::PathBuf, Vec<Read>, Vec<u8>) {
    static STUDY: std::sync::OnceLock<(std::path::PathBuf, Vec<Read>, Vec<u8>)> =
        std::sync::OnceLock::new();
    STUDY.get_or_init(|| {
        let dir = temp_dir("recording");
        let (messages, _, bytes) = record_small_study(&dir, "ros2");
        (dir, messages, bytes)
    })
}

/// A topic's kind: what follows `/session/<id>/`, or the topic.
pub fn kind(topic: &str) -> String {
    match topic.strip_prefix("/session/") {
        Some(rest) => rest.split_once('/').expect("a kind").1.to_owned(),
        None => topic.to_owned(),
    }
}

/// Whether `name` is a fully qualified ROS 2 topic name, by rcl's rules
/// (`rcl_validate_topic_name` and `rmw_validate_full_topic_name`): `/`
/// then tokens of letters, digits and `_` separated by single `/`, no token
/// empty or starting with a digit, no `__`, no `/` at the end.
fn ros2_topic_name(name: &str) -> Result<(), String> {
    let Some(rest) = name.strip_prefix('/') else {
        return Err("does not start with `/`".into());
    };
    if name.contains("__") {
        return Err("holds repeated underscores".into());
    }
    for token in rest.split('/') {
        if token.is_empty() {
            return Err("holds an empty token (`//` or a `/` at the end)".into());
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(format!("token `{token}` starts with a digit"));
        }
        if let Some(c) = token
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
        {
            return Err(format!("token `{token}` holds `{c}`"));
        }
    }
    Ok(())
}

/// Whether `name` is a ROS 2 message type, `package/msg/Type` (a package
/// of lowercase letters, digits and `_`, a type in upper camel case).
fn ros2_type_name(name: &str) -> bool {
    let parts: Vec<&str> = name.split('/').collect();
    let [package, "msg", ty] = parts[..] else {
        return false;
    };
    package.starts_with(|c: char| c.is_ascii_lowercase())
        && package
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !package.contains("__")
        && ty.starts_with(|c: char| c.is_ascii_uppercase())
        && ty.chars().all(|c| c.is_ascii_alphanumeric())
}

#[test]
fn ros2_names_are_checked_by_rcls_rules() {
    for good in [
        "/log",
        "/session/p00_baseline/nico/motion/setAngle",
        "/a1/b_c",
    ] {
        assert_eq!(ros2_topic_name(good), Ok(()), "{good}");
    }
    for bad in [
        "/session/p00-baseline/mood",
        "/session/00p/mood",
        "/session//mood",
        "/session/mood/",
        "/a__b",
        "session/mood",
    ] {
        assert!(ros2_topic_name(bad).is_err(), "{bad}");
    }
    assert!(ros2_type_name("sensor_msgs/msg/JointState"));
    assert!(!ros2_type_name("foxglove.Log") && !ros2_type_name("nicomsg/sff"));
    for (id, token) in [
        ("p00-baseline", "p00_baseline"),
        ("p06-introduction", "p06_introduction"),
        ("P-7F3A--x", "P_7F3A_x"),
        ("12-a", "s12_a"),
        ("--", "s"),
    ] {
        assert_eq!(affcore::io::recording::topic_token(id), token);
        assert_eq!(ros2_topic_name(&format!("/session/{token}/mood")), Ok(()));
    }
}

#[test]
fn a_study_recording_reads_back_with_every_channel_in_both_encodings() {
    let (dir, messages, bytes) = ros2_study();
    let summary = mcap::read::Summary::read(bytes)
        .expect("a summary")
        .expect("the file is finished");
    assert_eq!(
        summary.stats.as_ref().map(|s| s.message_count),
        Some(messages.len() as u64)
    );
    let mut kinds: BTreeMap<String, usize> = BTreeMap::new();
    let mut last_mood = BTreeMap::new();
    let mut previous = 0;
    let mut types = BTreeMap::new();
    for m in messages {
        let kind = kind(&m.topic);
        types.insert(kind.clone(), m.schema.clone());
        if kind == "mood" {
            // Data messages are written in simulated-clock order.
            assert!(m.log_time >= previous);
            previous = m.log_time;
            let arousal = m.body["affect"]["arousal"]
                .as_f64()
                .expect("a mood has its arousal");
            last_mood.insert(m.topic.clone(), arousal);
        }
        if kind == "nico/face/image" {
            assert_eq!(m.body["encoding"], "mono8");
            let data = m.body["data"].as_array().expect("bytes");
            assert_eq!(
                m.body["step"].as_u64().map(|s| s as usize * 136),
                Some(data.len())
            );
        }
        *kinds.entry(kind).or_default() += 1;
    }
    // Every topic a ROS 2 name and every type a ROS 2 type (the JSON
    // recording's topics are these, checked below): `ros2 bag play` and
    // `ros2 topic echo` refuse anything else, which the pure-Python
    // readers do not check.
    for m in messages {
        if let Err(why) = ros2_topic_name(&m.topic) {
            panic!("topic {:?}: {why}", m.topic);
        }
        assert!(ros2_type_name(&m.schema), "type {:?}", m.schema);
    }
    let want = [
        ("perception", "affcore_msgs/msg/Perception"),
        ("memory", "affcore_msgs/msg/Memory"),
        ("core", "affcore_msgs/msg/Core"),
        ("mood", "affcore_msgs/msg/Mood"),
        ("offer", "affcore_msgs/msg/Offer"),
        ("response", "affcore_msgs/msg/Response"),
        ("nico/motion/setAngle", "affcore_msgs/msg/SetAngle"),
        (
            "nico/faceExpression/sendFaceExpression",
            "affcore_msgs/msg/FaceExpression",
        ),
        ("nico/text_to_speech/say", "affcore_msgs/msg/SayTextRequest"),
        ("nico/face/image", "foxglove_msgs/msg/RawImage"),
        ("joint_states", "sensor_msgs/msg/JointState"),
        ("/rosout", "rcl_interfaces/msg/Log"),
        ("/clock", "rosgraph_msgs/msg/Clock"),
    ];
    assert_eq!(
        types,
        want.iter()
            .map(|(k, t)| (k.to_string(), t.to_string()))
            .collect()
    );
    // 7 participants: an introduction and two negotiations each.
    assert_eq!(last_mood.len(), 21, "{last_mood:?}");
    assert_eq!(kinds["offer"], kinds["response"], "every offer is answered");
    // The header record (after the magic): opcode, length, the profile.
    assert_eq!(bytes[8], 0x01, "a header record");
    let n = u32::from_le_bytes(bytes[17..21].try_into().expect("4 bytes")) as usize;
    assert_eq!(&bytes[21..21 + n], b"ros2", "the ros2 profile");
    let names: Vec<(String, BTreeMap<String, String>)> = summary
        .metadata_indexes
        .iter()
        .map(|i| {
            let m = mcap::read::metadata(bytes, i).expect("metadata");
            (m.name, m.metadata)
        })
        .collect();
    let run = &names
        .iter()
        .find(|(n, _)| n == "run")
        .expect("run metadata")
        .1;
    assert_eq!(run["seed"], "7");
    assert_eq!(run["scenario"], "study-small");
    assert_eq!(run["encoding"], "ros2");
    assert_eq!(run["epoch"], "2020-01-01T00:00:00Z");
    assert!(run.contains_key("version"));
    let sessions = names.iter().filter(|(n, _)| n == "session").count();
    assert_eq!(sessions, 21);
    // Each session's record names the id and the token its topics use.
    for (_, m) in names.iter().filter(|(n, _)| n == "session") {
        let token = affcore::io::recording::topic_token(&m["session"]);
        assert_eq!(m["topic_name"], token);
        assert!(kinds.contains_key("mood"));
    }
    assert!(
        names
            .iter()
            .any(|(_, m)| m.get("condition").map(String::as_str) == Some("impatient-inhibitory"))
    );
    let attachment =
        mcap::read::attachment(bytes, &summary.attachment_indexes[0]).expect("the attachment");
    assert_eq!(attachment.name, "study-small.toml");
    assert!(
        std::str::from_utf8(&attachment.data)
            .expect("text")
            .contains("[study]")
    );
    let results: StudyResults = read_json(&dir.join("out/results.json"));
    let total: usize = kinds.values().sum();
    assert_eq!(results.recording.map(|r| r.messages), Some(total as u64));

    check_layout(messages);

    // The JSON recording carries the same messages at the same times; only
    // the log (Foxglove's `/log` for ROS 2's `/rosout`) and Foxglove's image
    // types have their JSON shapes.
    let json_dir = temp_dir("recording-json");
    let (json_messages, json_summary, _) = record_small_study(&json_dir, "json");
    assert_eq!(json_messages.len(), messages.len());
    for (r, j) in messages.iter().zip(&json_messages) {
        let topic = if r.topic == "/rosout" {
            "/log"
        } else {
            &r.topic
        };
        assert_eq!((topic, r.log_time), (j.topic.as_str(), j.log_time));
        match j.schema.as_str() {
            "foxglove.Log" => {
                assert_eq!(r.body["msg"], j.body["message"]);
                // builtin_interfaces/Time's `nanosec` is Foxglove's `nsec`.
                assert_eq!(r.body["stamp"]["sec"], j.body["timestamp"]["sec"]);
                assert_eq!(r.body["stamp"]["nanosec"], j.body["timestamp"]["nsec"]);
                assert_eq!(
                    (r.body["level"].as_u64(), j.body["level"].as_u64()),
                    (Some(20), Some(2))
                );
            }
            "foxglove.RawImage" => {
                let pixels: Vec<u8> = r.body["data"]
                    .as_array()
                    .expect("bytes")
                    .iter()
                    .map(|b| b.as_u64().expect("a byte") as u8)
                    .collect();
                assert_eq!(j.body["data"], base64(&pixels));
            }
            other => {
                assert_eq!(other, r.schema);
                assert_eq!(r.body, j.body, "{} at {}", r.topic, r.log_time);
            }
        }
    }
    for schema in json_summary.schemas.values() {
        let text: Value = serde_json::from_slice(&schema.data).expect("a JSON Schema");
        assert_eq!(text["type"], "object", "{}", schema.name);
    }
}

/// A stamp's nanoseconds since the Unix epoch.
fn stamp_ns(stamp: &Value) -> u64 {
    let sec = stamp["sec"].as_u64().expect("seconds");
    let nanosec = stamp["nanosec"].as_u64().expect("nanoseconds");
    sec * 1_000_000_000 + nanosec
}

#[test]
fn stamped_messages_carry_headers_from_the_epoch_and_rosbag2s_qos() {
    let (_, messages, bytes) = ros2_study();
    // 2020-01-01T00:00:00Z, the default epoch.
    let epoch = 1_577_836_800u64 * 1_000_000_000;
    let mut clocks = Vec::new();
    for m in messages {
        assert!(m.log_time >= epoch, "{} at {}", m.topic, m.log_time);
        let kind = kind(&m.topic);
        let stamp = if let Some(header) = m.body.get("header") {
            let frame = header["frame_id"].as_str().expect("a frame id");
            let token = m.topic.split('/').nth(2).expect("a session's topic");
            let whose = match kind.as_str() {
                "perception" | "memory" | "response" => "participant",
                "core" | "mood" | "offer" | "joint_states" => "nico",
                other => panic!("{other} has a header"),
            };
            assert_eq!(frame, format!("{token}/{whose}"), "{}", m.topic);
            header["stamp"].clone()
        } else {
            match m.schema.as_str() {
                "rcl_interfaces/msg/Log" => m.body["stamp"].clone(),
                "rosgraph_msgs/msg/Clock" => {
                    clocks.push(stamp_ns(&m.body["clock"]));
                    m.body["clock"].clone()
                }
                "foxglove_msgs/msg/RawImage" => {
                    let token = m.topic.split('/').nth(2).expect("a session's topic");
                    assert_eq!(m.body["frame_id"], format!("{token}/nico_face"));
                    m.body["timestamp"].clone()
                }
                // NICO's commands are its own message types, without a stamp.
                _ => {
                    assert!(kind.starts_with("nico/"), "{} has no stamp", m.topic);
                    continue;
                }
            }
        };
        assert_eq!(stamp_ns(&stamp), m.log_time, "{}", m.topic);
    }
    // `/clock` ticks at the end of every chunk, 500 ms of simulated time,
    // the first 500 ms after the epoch.
    assert!(clocks.len() > 10, "{} clock messages", clocks.len());
    assert_eq!(clocks[0], epoch + 500_000_000);
    assert!(clocks.windows(2).all(|w| w[1] - w[0] == 500_000_000));
    // Every channel offers a QoS profile as rosbag2 writes it.
    let summary = mcap::read::Summary::read(bytes)
        .expect("a summary")
        .expect("finished");
    for channel in summary.channels.values() {
        let qos = &channel.metadata["offered_qos_profiles"];
        let depth = match channel.topic.as_str() {
            "/rosout" => "depth: 1000",
            "/clock" => "depth: 1",
            _ => "depth: 10",
        };
        assert!(
            qos.starts_with("- history: 1\n"),
            "{}: {qos}",
            channel.topic
        );
        assert!(
            qos.lines().any(|l| l.trim() == depth),
            "{}: {qos}",
            channel.topic
        );
    }
}

/// Every topic and field the Foxglove layout in `assets/` shows is in the
/// recording of the small study: the topic recorded, the field path (with
/// its indexes) present in its first message.
fn check_layout(messages: &[Read]) {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/foxglove/session-layout.json"),
    )
    .expect("the layout");
    let layout: Value = serde_json::from_str(&text).expect("JSON");
    let mut shown = Vec::new();
    fn walk(v: &Value, key: &str, out: &mut Vec<String>) {
        match v {
            Value::Object(m) => m.iter().for_each(|(k, v)| walk(v, k, out)),
            Value::Array(a) => a.iter().for_each(|v| walk(v, key, out)),
            Value::String(s)
                if ["value", "imageTopic", "topicPath", "topicToRender"].contains(&key) =>
            {
                out.push(s.clone())
            }
            _ => {}
        }
    }
    walk(&layout["configById"], "", &mut shown);
    assert!(shown.len() >= 10, "{shown:?}");
    // Every panel the tree names is configured, and every configured one
    // is in the tree.
    let mut panels = Vec::new();
    fn leaves(v: &Value, out: &mut Vec<String>) {
        match v {
            Value::String(s) => out.push(s.clone()),
            Value::Object(m) => ["first", "second"].iter().for_each(|k| leaves(&m[*k], out)),
            _ => panic!("a layout node: {v}"),
        }
    }
    leaves(&layout["layout"], &mut panels);
    let mut configured: Vec<String> = layout["configById"]
        .as_object()
        .expect("panels")
        .keys()
        .cloned()
        .collect();
    panels.sort();
    configured.sort();
    assert_eq!(panels, configured);
    for path in shown {
        let (topic, fields) = match path.split_once('.') {
            Some((t, f)) => (t, f),
            None => (path.as_str(), ""),
        };
        let first = messages
            .iter()
            .find(|m| m.topic == topic)
            .unwrap_or_else(|| panic!("{path}: topic `{topic}` is not recorded"));
        let mut at = &first.body;
        for part in fields.split('.').filter(|p| !p.is_empty()) {
            let (name, index) = match part.split_once('[') {
                Some((n, i)) => (n, i.trim_end_matches(']').parse::<usize>().ok()),
                None => (part, None),
            };
            let missing = || panic!("{path}: no `{part}` in {}", first.body);
            at = at.get(name).unwrap_or_else(missing);
            if let Some(i) = index {
                at = at.get(i).unwrap_or_else(missing);
            }
        }
    }
}

#[test]
fn joint_states_follow_every_motion_command_within_the_limits() {
    let (_, messages, _) = ros2_study();
    let limits: Value = serde_json::from_str(affcore::io::nico::DEFAULT_LIMITS).expect("JSON");
    let limit = |joint: &str| -> (f64, f64) {
        let l = &limits["motors"][joint]["angle_limit"];
        (
            l[0].as_f64().expect("lower").to_radians(),
            l[1].as_f64().expect("upper").to_radians(),
        )
    };
    let mut last_target: BTreeMap<(String, String), f64> = BTreeMap::new();
    let mut last_state: BTreeMap<String, Value> = BTreeMap::new();
    let mut states = 0;
    for m in messages {
        let session = m.topic.split('/').nth(2).unwrap_or_default().to_owned();
        match kind(&m.topic).as_str() {
            "nico/motion/setAngle" => {
                let joint = m.body["param1"].as_str().expect("a joint").to_owned();
                let angle = m.body["param2"].as_f64().expect("degrees");
                last_target.insert((session, joint), angle.to_radians());
            }
            "joint_states" => {
                states += 1;
                let names = m.body["name"].as_array().expect("names");
                let positions = m.body["position"].as_array().expect("positions");
                assert_eq!(names.len(), positions.len());
                assert_eq!(
                    m.body["velocity"].as_array().map(Vec::len),
                    Some(names.len())
                );
                for (name, p) in names.iter().zip(positions) {
                    let (lo, hi) = limit(name.as_str().expect("a name"));
                    let p = p.as_f64().expect("radians");
                    assert!(lo <= p && p <= hi, "{}: {name} at {p} rad", m.topic);
                }
                let stamp = &m.body["header"]["stamp"];
                let ns = stamp["sec"].as_u64().expect("sec") * 1_000_000_000
                    + stamp["nanosec"].as_u64().expect("nanosec");
                assert_eq!(ns, m.log_time, "the stamp is the log time");
                last_state.insert(session, m.body.clone());
            }
            _ => {}
        }
    }
    assert!(states > 0);
    // Every session's joints come to rest on their last commanded angles.
    for ((session, joint), target) in &last_target {
        let state = &last_state[session];
        let names = state["name"].as_array().expect("names");
        let i = names.iter().position(|n| n == joint).expect("the joint");
        let at = state["position"][i].as_f64().expect("radians");
        assert!(
            (at - target).abs() < 1e-12,
            "{session}: {joint} at {at}, not {target}"
        );
        assert_eq!(state["velocity"][i].as_f64(), Some(0.0));
    }
}

#[test]
fn a_killed_run_leaves_a_file_readable_up_to_its_last_chunk() {
    let dir = temp_dir("recording-cut");
    let path = dir.join("cut.mcap");
    let info = RunInfo {
        seed: 1,
        scenario: "cut".to_owned(),
        source: ("cut.toml".to_owned(), "name = \"cut\"\n".to_owned()),
    };
    let spec = RecordingSpec {
        face_images: false,
        ..RecordingSpec::default()
    };
    let limits = NicoSpec::default()
        .load_limits(&dir)
        .expect("the built-in limits");
    let mut recorder = Recorder::new(Some(&path), None, &info, &spec, limits).expect("created");
    let mood = |k: u64| ros2::Readout {
        header: ros2::Header::default(),
        affect: ros2::Affect::of(Some([k as f64, 0.0])),
        neurons: 2,
    };
    for chunk in 0..5u64 {
        for k in 0..3 {
            recorder
                .write(
                    "/session/s/mood",
                    "affcore_msgs/msg/Mood",
                    chunk * 500_000_000,
                    &mood(k),
                )
                .expect("written");
        }
        recorder.end_chunk().expect("flushed");
    }
    // What a killed process leaves: everything flushed so far, no summary,
    // in the partial file beside the recording's place.
    let partial = affcore::io::recording::partial_path(&path);
    assert!(!path.exists());
    let flushed = std::fs::read(&partial).expect("reads");
    recorder
        .write("/session/s/mood", "affcore_msgs/msg/Mood", 9, &mood(9))
        .expect("written");
    let summary = recorder
        .finish(&dir, |p| p.to_owned())
        .expect("finished")
        .expect("a file");
    assert_eq!(summary.file, "cut.mcap");
    assert!(path.exists() && !partial.exists());
    let cut = dir.join("cut-copy.mcap");
    std::fs::write(&cut, &flushed).expect("writes");
    let bytes = std::fs::read(&cut).expect("reads");
    assert!(
        mcap::read::Summary::read(&bytes).is_err()
            || mcap::read::Summary::read(&bytes).ok().flatten().is_none()
    );
    let mut read = 0;
    for message in
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .expect("a stream")
    {
        match message {
            Ok(m) => {
                assert_eq!(m.channel.topic, "/session/s/mood");
                read += 1;
            }
            Err(_) => break,
        }
    }
    assert_eq!(read, 15, "every flushed chunk reads back");
    // Recovered, the cut copy is a complete recording of those 15.
    let recovered = dir.join("recovered.mcap");
    let r = affcore::io::recover::recover(&cut, &recovered, false).expect("recovers");
    assert_eq!((r.messages, r.complete), (15, false));
    let bytes = std::fs::read(&recovered).expect("reads");
    let summary = mcap::read::Summary::read(&bytes)
        .expect("a summary")
        .expect("present");
    assert_eq!(summary.stats.expect("statistics").message_count, 15);
    assert_eq!(
        mcap::MessageStream::new(&bytes).expect("a stream").count(),
        15
    );
    // The finished file has all 16.
    let whole = std::fs::read(&path).expect("reads");
    assert_eq!(
        mcap::MessageStream::new(&whole)
            .expect("a stream")
            .filter(Result::is_ok)
            .count(),
        16
    );
}

#[test]
fn a_recording_reads_back_message_for_message_with_its_metadata() {
    use affcore::io::readback::{ReadError, read};
    let (dir, messages, bytes) = ros2_study();
    let path = dir.join("run.mcap");
    let back = read(&path, None).expect("reads back");
    assert_eq!(back.messages.len(), messages.len());
    for (b, m) in back.messages.iter().zip(messages) {
        assert_eq!(
            (&b.topic, &b.schema, b.log_time, &b.body),
            (&m.topic, &m.schema, m.log_time, &m.body)
        );
    }
    assert_eq!(back.metadata["run"].len(), 1);
    assert_eq!(back.metadata["run"][0]["epoch"], "2020-01-01T00:00:00Z");
    assert_eq!(
        back.metadata["session"].len(),
        21,
        "7 participants x 3 sessions"
    );
    // Only the topics asked for.
    let wanted = ["/session/p00_baseline/mood".to_owned(), "/clock".to_owned()];
    let some = read(&path, Some(&wanted)).expect("reads back");
    assert!(some.messages.iter().all(|m| wanted.contains(&m.topic)));
    let mood = messages.iter().filter(|m| m.topic == wanted[0]).count();
    assert!(mood > 0 && some.messages.len() > mood);
    // A file cut off is not a finished recording: the error names the file
    // and the way to recover it.
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("writes");
    let error = read(&cut, None).expect_err("cut off");
    assert!(matches!(error, ReadError::NotFinished { .. }), "{error}");
    let text = error.to_string();
    assert!(
        text.contains("cut.mcap") && text.contains("affcore recover"),
        "{text}"
    );
    let missing = read(&dir.join("nothing.mcap"), None).expect_err("missing");
    assert!(
        matches!(missing, ReadError::Io { .. }) && missing.to_string().contains("nothing.mcap")
    );
}

#[test]
fn a_json_recording_reads_back_as_json() {
    let dir = temp_dir("readback-json");
    let (messages, _, _) = record_small_study(&dir, "json");
    let back = affcore::io::readback::read(&dir.join("run.mcap"), None).expect("reads back");
    assert_eq!(back.messages.len(), messages.len());
    assert!(
        back.messages
            .iter()
            .zip(&messages)
            .all(|(b, m)| b.body == m.body)
    );
    assert!(back.messages.iter().any(|m| m.schema == "foxglove.Log"));
}
