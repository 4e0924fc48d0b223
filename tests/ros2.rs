//! The recording's ROS 2 types: definitions, schemas, names ROS 2
//! allows, CDR bytes, and reading a message back by its definition.

use affcore::io::ros2::*;
use serde_json::{Value, json};

#[test]
fn every_definition_names_types_that_are_defined() {
    for def in DEFINITIONS {
        for f in fields(def) {
            assert!(
                PRIMITIVES.contains(&f.ty.as_str()) || definition(&f.ty).is_some(),
                "{}: field {} of type {}",
                def.name,
                f.name,
                f.ty
            );
        }
    }
}

#[test]
fn every_type_and_field_name_is_one_ros_2_allows() {
    // rosidl: packages and fields lower snake case, types CamelCase.
    let snake = |s: &str| {
        s.starts_with(|c: char| c.is_ascii_lowercase())
            && s.chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
    };
    for def in DEFINITIONS {
        let parts: Vec<&str> = def.name.split('/').collect();
        assert_eq!(parts.len(), 3, "{}", def.name);
        assert!(snake(parts[0]) && parts[1] == "msg", "{}", def.name);
        assert!(
            parts[2].starts_with(|c: char| c.is_ascii_uppercase())
                && parts[2].chars().all(|c| c.is_ascii_alphanumeric()),
            "{}",
            def.name
        );
        for f in fields(def) {
            assert!(snake(&f.name), "{}: {}", def.name, f.name);
        }
    }
}

#[test]
fn a_schema_carries_its_dependencies_once_in_depth_first_order() {
    let text = ros2msg_schema("sensor_msgs/msg/JointState").expect("defined");
    let names: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("MSG: "))
        .collect();
    assert_eq!(names, ["std_msgs/Header", "builtin_interfaces/Time"]);
    assert!(text.starts_with("std_msgs/Header header\n"));
    let core = ros2msg_schema("affcore_msgs/Core").expect("defined");
    assert_eq!(core.matches("MSG: affcore_msgs/Affect").count(), 1);
    assert_eq!(ros2msg_schema("affcore_msgs/msg/Nothing"), None);
}

#[test]
fn cdr_bytes_follow_the_alignment_rules() {
    // A string (4-byte length, text, NUL), then a float64 aligned to 8
    // from the end of the header, then another.
    let sff = affcore_components::nico::SetAngle {
        param1: "head_y".to_owned(),
        param2: 1.5,
        param3: 0.05,
    };
    let bytes = cdr(&sff).expect("encodes");
    let mut want = CDR_LE.to_vec();
    want.extend_from_slice(&7u32.to_le_bytes());
    want.extend_from_slice(b"head_y\0");
    want.extend_from_slice(&[0; 5]);
    want.extend_from_slice(&1.5f64.to_le_bytes());
    want.extend_from_slice(&0.05f64.to_le_bytes());
    assert_eq!(bytes, want);
    assert_eq!(
        decode("affcore_msgs/SetAngle", &bytes),
        Ok(json!({"param1": "head_y", "param2": 1.5, "param3": 0.05}))
    );
}

#[test]
fn every_message_type_decodes_by_its_definition_to_what_it_encoded() {
    let t = Time::from_ns(4_500_000_000);
    let a = Affect::of(Some([0.25, -0.5]));
    let none = Affect::of(None);
    let check = |name: &str, bytes: Vec<u8>, json: Value| {
        assert_eq!(decode(name, &bytes).as_ref(), Ok(&json), "{name}");
        let schema = json_schema(name).expect("a schema");
        let props = schema["properties"].as_object().expect("properties");
        let keys: Vec<&String> = json.as_object().expect("an object").keys().collect();
        assert_eq!(props.keys().collect::<Vec<_>>(), keys, "{name}");
    };
    macro_rules! both {
        ($name:literal, $m:expr) => {{
            let m = $m;
            check(
                $name,
                cdr(&m).expect("encodes"),
                serde_json::to_value(&m).expect("json"),
            )
        }};
    }
    both!("builtin_interfaces/Time", t);
    both!(
        "sensor_msgs/JointState",
        JointState {
            header: Header {
                stamp: t,
                frame_id: String::new(),
            },
            name: vec!["head_y".into(), "head_z".into()],
            position: vec![0.1, -0.2],
            velocity: vec![0.0, 1.0],
            effort: Vec::new(),
        }
    );
    both!(
        "foxglove_msgs/Log",
        Log {
            timestamp: t,
            level: 2,
            message: "hello".into(),
            name: "affcore".into(),
            file: String::new(),
            line: 0,
        }
    );
    both!(
        "foxglove_msgs/RawImage",
        RawImage {
            timestamp: t,
            frame_id: "nico_face".into(),
            width: 3,
            height: 1,
            encoding: "mono8".into(),
            step: 3,
            data: vec![0, 255, 7],
        }
    );
    both!(
        "affcore_msgs/Perception",
        Perception {
            chunk: 0,
            mean: a,
            winners: vec![a, a],
        }
    );
    both!(
        "affcore_msgs/Mood",
        Readout {
            affect: none,
            neurons: 2,
        }
    );
    both!(
        "affcore_msgs/Memory",
        Readout {
            affect: a,
            neurons: 9,
        }
    );
    both!(
        "affcore_msgs/Core",
        Core {
            condition: "patient-excitatory".into(),
            clock: 3,
            time_perception: vec![a],
            social_conditioning: vec![],
        }
    );
    both!(
        "affcore_msgs/Offer",
        Offer {
            round: 1,
            robot_share: 0.7,
            human_share: 0.3,
            participant_points: 30,
        }
    );
    both!(
        "affcore_msgs/CrowdProgress",
        CrowdProgress {
            chunk: 12,
            sessions: 10_000,
            done: 9_000,
            accepted: 6_000,
            faulted: 1,
        }
    );
    both!(
        "affcore_msgs/Response",
        Response {
            round: 1,
            accepted: true,
            human_share: 0.3,
        }
    );
    both!(
        "affcore_msgs/SayTextRequest",
        affcore_components::nico::SayText {
            text: "I offer you 30 points.".into(),
            language: "en-GB".into(),
            pitch: 0.0,
            speed: 1.0,
            blocking: false,
        }
    );
    both!(
        "affcore_msgs/FaceExpression",
        affcore_components::nico::FaceExpression {
            param1: "happiness".into(),
        }
    );
}

#[test]
fn bad_messages_are_refused_with_what_is_wrong() {
    let bytes = cdr(&Time::from_ns(1)).expect("encodes");
    assert_eq!(
        decode("affcore_msgs/SetAngle", &bytes[..6]),
        Err(DecodeError::Short("param1".into()))
    );
    assert!(matches!(
        decode("builtin_interfaces/Time", &[1, 0, 0, 0, 0, 0, 0, 0]),
        Err(DecodeError::Header(_))
    ));
    assert!(matches!(
        decode("affcore_msgs/Nothing", &bytes),
        Err(DecodeError::Unknown(_))
    ));
    let mut long = bytes.clone();
    long.extend_from_slice(&[0; 8]);
    assert_eq!(
        decode("builtin_interfaces/Time", &long),
        Err(DecodeError::Trailing(8))
    );
}
