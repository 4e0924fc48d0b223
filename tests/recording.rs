//! MCAP recordings: read back with the `mcap` crate, every channel listed,
//! and a file cut short by a killed run still readable up to its last chunk.

use std::collections::{BTreeMap, BTreeSet};

use affcore::experiments::study::StudyResults;
use affcore::io::recording::{Recorder, RunInfo, base64};
use serde_json::json;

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

#[test]
fn a_study_recording_reads_back_with_every_channel() {
    let dir = temp_dir("recording");
    let scenario = data_path("study-small.toml");
    ok(&affcore(
        &[
            "run",
            scenario.to_str().expect("utf-8"),
            "--out",
            "out",
            "--record",
            "run.mcap",
        ],
        &dir,
    ));
    let bytes = std::fs::read(dir.join("run.mcap")).expect("the recording");
    let summary = mcap::read::Summary::read(&bytes)
        .expect("a summary")
        .expect("the file is finished");
    let schemas: BTreeSet<String> = summary.schemas.values().map(|s| s.name.clone()).collect();
    for name in [
        "foxglove.Log",
        "foxglove.RawImage",
        "affcore.Perception",
        "affcore.Mood",
        "nicomsg/sff",
        "nicomsg/SayText",
    ] {
        assert!(schemas.contains(name), "{name}: {schemas:?}");
    }
    assert!(summary.schemas.values().all(|s| s.encoding == "jsonschema"));
    let mut kinds: BTreeMap<String, usize> = BTreeMap::new();
    let mut last_mood = BTreeMap::new();
    let mut previous = 0;
    for message in mcap::MessageStream::new(&bytes).expect("a stream") {
        let message = message.expect("a message");
        assert_eq!(message.channel.message_encoding, "json");
        assert_eq!(message.publish_time, message.log_time);
        let body: serde_json::Value = serde_json::from_slice(&message.data).expect("JSON");
        let topic = &message.channel.topic;
        let kind = match topic.strip_prefix("/session/") {
            Some(rest) => rest.split_once('/').expect("a kind").1.to_owned(),
            None => topic.clone(),
        };
        if kind == "mood" {
            // Data messages are written in simulated-clock order.
            assert!(message.log_time >= previous);
            previous = message.log_time;
            let arousal = body["arousal"].as_f64().expect("a mood has its arousal");
            last_mood.insert(topic.clone(), arousal);
        }
        if kind == "nico/face/image" {
            assert_eq!(body["encoding"], "mono8");
        }
        *kinds.entry(kind).or_default() += 1;
    }
    for kind in [
        "perception",
        "memory",
        "core",
        "mood",
        "offer",
        "response",
        "nico/motion/setAngle",
        "nico/faceExpression/sendFaceExpression",
        "nico/text_to_speech/say",
        "nico/face/image",
        "/log",
    ] {
        assert!(kinds.get(kind).is_some_and(|&n| n > 0), "{kind}: {kinds:?}");
    }
    // 7 participants: an introduction and two negotiations each.
    assert_eq!(last_mood.len(), 21, "{last_mood:?}");
    assert_eq!(kinds["offer"], kinds["response"], "every offer is answered");
    let names: Vec<(String, BTreeMap<String, String>)> = summary
        .metadata_indexes
        .iter()
        .map(|i| {
            let m = mcap::read::metadata(&bytes, i).expect("metadata");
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
    assert!(run.contains_key("version"));
    let sessions = names.iter().filter(|(n, _)| n == "session").count();
    assert_eq!(sessions, 21);
    assert!(
        names
            .iter()
            .any(|(_, m)| m.get("condition").map(String::as_str) == Some("impatient-inhibitory"))
    );
    let attachment =
        mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).expect("the attachment");
    assert_eq!(attachment.name, "study-small.toml");
    assert!(
        std::str::from_utf8(&attachment.data)
            .expect("text")
            .contains("[study]")
    );
    let results: StudyResults = read_json(&dir.join("out/results.json"));
    let total: usize = kinds.values().sum();
    assert_eq!(results.recording.map(|r| r.messages), Some(total as u64));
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
    let mut recorder = Recorder::create(&path, &info, false).expect("created");
    for chunk in 0..5u64 {
        for k in 0..3 {
            recorder
                .json(
                    "/session/s/mood",
                    "affcore.Mood",
                    chunk * 500_000_000,
                    &json!({"arousal": k, "valence": 0.0, "neurons": chunk}),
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
        .json("/session/s/mood", "affcore.Mood", 9, &json!({"arousal": 9}))
        .expect("written");
    let summary = recorder.finish(&dir, |p| p.to_owned()).expect("finished");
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
