//! NICO output: joint limits that no command leaves, the mood-to-face
//! mapping, the configuration file's errors, and the JSON-lines sink.

use affcore::experiments::study::StudyResults;
use affcore::io::nico::{DEFAULT_LIMITS, parse_limits};
use affcore_components::nico::{
    Cue, Face, FacePreset, Gestures, JointLimits, NicoCommand, NicoConfig, commands_for,
    face_for_mood, face_image, line,
};
use proptest::prelude::*;

use crate::cli::{affcore, ok};
use crate::common::{data_path, read_json, temp_dir};

fn default_limits() -> JointLimits {
    parse_limits(DEFAULT_LIMITS, "built-in").expect("the built-in limits parse")
}

#[test]
fn the_built_in_limits_are_nicos_default_configuration() {
    let limits = default_limits();
    assert_eq!(limits.limit("head_y"), Some((-89.0, 79.0)));
    assert_eq!(limits.limit("head_z"), Some((-179.0, 180.0)));
    assert_eq!(limits.limit("l_wrist_x"), Some((-110.0, 50.0)));
    assert_eq!(limits.iter().count(), 20);
}

#[test]
fn a_bad_limits_file_names_the_file_the_field_and_the_value() {
    let cases = [
        ("[1, 2]", "not a motor configuration"),
        ("{\"controllers\": {}}", "field `motors` is missing"),
        (
            "{\"motors\": {\"head_y\": {\"angle_limit\": [10, -10]}, \"head_z\": {\"angle_limit\": [-1, 1]}}}",
            "field `motors.head_y.angle_limit` = [10, -10]",
        ),
        (
            "{\"motors\": {\"head_y\": {\"angle_limit\": \"wide\"}}}",
            "field `motors.head_y.angle_limit` = \"wide\"",
        ),
        (
            "{\"motors\": {\"head_z\": {\"angle_limit\": [-1, 1]}}}",
            "field `motors.head_y` is missing",
        ),
    ];
    for (text, expected) in cases {
        let err = format!("{:#}", parse_limits(text, "limits.json").expect_err(text));
        assert!(
            err.contains("limits.json") && err.contains(expected),
            "{text}: {err}"
        );
    }
}

#[test]
fn the_face_follows_the_documented_circumplex_table() {
    let cases = [
        ([0.05, 0.05], FacePreset::Neutral),
        ([f64::NAN, 0.5], FacePreset::Neutral),
        ([0.7, 0.2], FacePreset::Surprise),
        ([0.2, 0.6], FacePreset::Happiness),
        ([0.5, -0.5], FacePreset::Anger),
        ([0.1, -0.5], FacePreset::Disgust),
        ([-0.4, -0.3], FacePreset::Sadness),
    ];
    for (mood, preset) in cases {
        assert_eq!(face_for_mood(mood), preset, "{mood:?}");
    }
}

#[test]
fn faces_are_drawn_into_the_three_led_matrices() {
    for preset in FacePreset::ALL {
        let (w, h, pixels) = face_image(preset, 8);
        assert_eq!((w, h, pixels.len()), (128, 136, 128 * 136));
        let lit = pixels.iter().filter(|&&p| p == 255).count();
        if preset == FacePreset::Clear {
            assert_eq!(lit, 0);
        } else {
            assert!(lit > 0, "{preset:?}");
        }
    }
    let happy = face_image(FacePreset::Happiness, 1).2;
    let sad = face_image(FacePreset::Sadness, 1).2;
    assert_ne!(happy, sad);
}

#[test]
fn the_robot_says_its_offer_in_points_and_bonbons() {
    let text = line(Cue::Offer {
        participant: 35,
        robot: 65,
    });
    assert_eq!(
        text,
        "I offer you 35 points, that is 7 bonbons. Do you accept?"
    );
    assert!(line(Cue::AskReasons).contains("reasons"));
}

fn cue() -> impl Strategy<Value = Cue> {
    prop_oneof![
        Just(Cue::Greeting),
        (0u32..=100).prop_map(|p| Cue::Offer {
            participant: p,
            robot: 100 - p
        }),
        Just(Cue::AskReasons),
        (0u32..=100).prop_map(|p| Cue::Accepted {
            participant: p,
            robot: 100 - p
        }),
        Just(Cue::Aborted),
    ]
}

fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1.0f64..1.0,
        -1e9f64..1e9,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
    ]
}

/// Head limits from narrow to wide, including ones that exclude the
/// neutral pose.
fn limits() -> impl Strategy<Value = JointLimits> {
    (-90.0f64..60.0, 0.0f64..120.0, -180.0f64..0.0, 0.0f64..180.0).prop_map(
        |(y_lo, y_span, z_lo, z_span)| {
            JointLimits::new([
                ("head_y".to_owned(), y_lo, y_lo + y_span),
                ("head_z".to_owned(), z_lo, z_lo + z_span),
            ])
            .expect("valid limits")
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn no_command_ever_leaves_the_joint_limits(
        cue in cue(),
        arousal in any_value(),
        valence in any_value(),
        limits in limits(),
        mood_gestures in any::<bool>(),
        t in 0u64..1_000_000_000_000,
    ) {
        let config = NicoConfig {
            face: Face::Mood,
            gestures: if mood_gestures { Gestures::Mood } else { Gestures::Fixed },
            ..NicoConfig::default()
        };
        let commands = commands_for(cue, Some([arousal, valence]), &config, &limits, t)
            .expect("the head joints are configured");
        prop_assert!(commands.iter().any(|c| matches!(c.command, NicoCommand::Say(_))));
        for c in &commands {
            prop_assert!(c.t_ns >= t);
            if let NicoCommand::SetAngle(m) = &c.command {
                let (lo, hi) = limits.limit(&m.param1).expect("a configured joint");
                prop_assert!(m.param2.is_finite() && (lo..=hi).contains(&m.param2),
                    "{} = {} outside [{lo}, {hi}]", m.param1, m.param2);
                prop_assert!((0.0..=1.0).contains(&m.param3), "speed {}", m.param3);
            }
        }
        let preset = face_for_mood([arousal, valence]);
        prop_assert!(FacePreset::ALL.contains(&preset));
    }
}

#[test]
fn commands_stream_as_json_lines_on_standard_output() {
    let dir = temp_dir("nico-stdout");
    let text = std::fs::read_to_string(data_path("study-small.toml")).expect("reads");
    let text = text.replace(
        "sink = \"nico-commands.jsonl\"",
        "sink = \"-\"\nface = { mode = \"mood\" }\ngestures = \"mood\"",
    );
    std::fs::write(dir.join("s.toml"), text).expect("writes");
    let stdout = ok(&affcore(&["run", "s.toml", "--out", "out"], &dir));
    let limits = default_limits();
    let mut topics = std::collections::BTreeSet::new();
    let mut last_session_offer = None;
    for l in stdout.lines() {
        let v: serde_json::Value = serde_json::from_str(l).expect("every line is JSON");
        let topic = v["topic"].as_str().expect("topic");
        topics.insert(topic.to_owned());
        assert!(v["t_ns"].is_u64() && v["session"].is_string(), "{l}");
        match v["type"].as_str().expect("type") {
            "nicomsg/sff" => {
                let joint = v["msg"]["param1"].as_str().expect("joint");
                let angle = v["msg"]["param2"].as_f64().expect("angle");
                let (lo, hi) = limits.limit(joint).expect("configured");
                assert!((lo..=hi).contains(&angle), "{l}");
            }
            "nicomsg/SayText" => {
                let said = v["msg"]["text"].as_str().expect("text");
                if said.starts_with("I offer you") {
                    last_session_offer = Some(v["session"].clone());
                }
                assert_eq!(v["msg"]["language"], "en-GB");
            }
            "nicomsg/s" => {
                let preset = v["msg"]["param1"].as_str().expect("preset");
                assert!(FacePreset::ALL.iter().any(|p| p.name() == preset), "{l}");
            }
            other => panic!("type {other}"),
        }
    }
    assert_eq!(
        topics.into_iter().collect::<Vec<_>>(),
        [
            "/nico/faceExpression/sendFaceExpression",
            "/nico/motion/setAngle",
            "/nico/text_to_speech/say"
        ]
    );
    assert!(last_session_offer.is_some());
    let results: StudyResults = read_json(&dir.join("out/results.json"));
    assert_eq!(results.command_sink, Some(stdout.lines().count()));
}

#[test]
fn a_scenario_with_bad_nico_settings_is_refused() {
    let dir = temp_dir("nico-refused");
    let text = std::fs::read_to_string(data_path("study-small.toml")).expect("reads");
    let cases = [
        ("limits = \"missing.json\"", "field `nico.limits`"),
        ("speed = -1.0", "field `nico.speed` = -1"),
        ("face = { mode = \"sometimes\" }", "sometimes"),
    ];
    for (i, (line, expected)) in cases.iter().enumerate() {
        let bad = text.replace("[nico]\n", &format!("[nico]\n{line}\n"));
        let file = format!("n{i}.toml");
        std::fs::write(dir.join(&file), bad).expect("writes");
        let out = affcore(&["check", &file], &dir);
        assert!(!out.status.success(), "{line}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&file) && err.contains(expected),
            "{line}: {err}"
        );
    }
    std::fs::write(dir.join("bad-limits.json"), "{\"motors\": {}}").expect("writes");
    let bad = text.replace("[nico]\n", "[nico]\nlimits = \"bad-limits.json\"\n");
    std::fs::write(dir.join("l.toml"), bad).expect("writes");
    let err = String::from_utf8_lossy(&affcore(&["check", "l.toml"], &dir).stderr).into_owned();
    assert!(
        err.contains("bad-limits.json") && err.contains("field `motors.head_"),
        "{err}"
    );
}
