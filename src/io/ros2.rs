//! The recording's messages as ROS 2 types: their definitions (the `.msg`
//! files under `ros/`), the `ros2msg` schema text of each, a JSON Schema
//! derived from the same definition, and CDR encoding.
//!
//! The engine's own messages are the package `ros/affcore_msgs` (a ROS 2
//! interface package that colcon builds); the others are the standard and
//! NICO types the recording uses, their field lines in `ros/interfaces/`:
//! `builtin_interfaces/Time`, `std_msgs/Header`, `sensor_msgs/JointState`,
//! Foxglove's `foxglove_msgs/Log`, `foxglove_msgs/RawImage` and
//! `foxglove_msgs/CompressedImage`. NICO's
//! commands are `affcore_msgs/SetAngle`, `FaceExpression` and
//! `SayTextRequest`: NICO's ROS 1 types (`nicomsg/sff`, `nicomsg/s`, the
//! service `nicomsg/SayText`) field for field, under names that ROS 2
//! allows (CamelCase; `sff` and `s` are not ROS 2 type names, and a
//! service request is not a message).
//!
//! A schema is written as ROS 2 bags write it: the type's definition, then
//! every type it uses (depth first, each once) after a line of 80 `=` and a
//! `MSG: pkg/Name` line. A message is CDR as ROS 2 sends it: the
//! encapsulation header `00 01 00 00` (plain CDR, little-endian), then the
//! fields in order, each aligned to its size from the end of the header,
//! strings with their length (terminator included) and a terminating NUL,
//! sequences with their length. [`decode`] reads a message back by its
//! definition alone, as the tools do; the tests hold every message the
//! recording writes to its definition with it.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// A message type's full name (`pkg/msg/Name`) and its definition.
#[derive(Clone, Copy, Debug)]
pub struct Definition {
    /// `pkg/msg/Name`.
    pub name: &'static str,
    /// The `.msg` text.
    pub text: &'static str,
}

macro_rules! definitions {
    ($($pkg:literal / $name:literal at $dir:literal),* $(,)?) => {
        /// Every message type the recording uses.
        pub const DEFINITIONS: &[Definition] = &[$(Definition {
            name: concat!($pkg, "/msg/", $name),
            text: include_str!(concat!("../../ros/", $dir, "/", $pkg, "/msg/", $name, ".msg")),
        }),*];
    };
}

definitions![
    "affcore_msgs" / "Affect" at ".",
    "affcore_msgs" / "Core" at ".",
    "affcore_msgs" / "CrowdProgress" at ".",
    "affcore_msgs" / "FaceExpression" at ".",
    "affcore_msgs" / "Memory" at ".",
    "affcore_msgs" / "Mood" at ".",
    "affcore_msgs" / "Offer" at ".",
    "affcore_msgs" / "Perception" at ".",
    "affcore_msgs" / "Response" at ".",
    "affcore_msgs" / "SayTextRequest" at ".",
    "affcore_msgs" / "Sensed" at ".",
    "affcore_msgs" / "SetAngle" at ".",
    "builtin_interfaces" / "Time" at "interfaces",
    "foxglove_msgs" / "CompressedImage" at "interfaces",
    "foxglove_msgs" / "Log" at "interfaces",
    "foxglove_msgs" / "RawImage" at "interfaces",
    "rcl_interfaces" / "Log" at "interfaces",
    "rosgraph_msgs" / "Clock" at "interfaces",
    "sensor_msgs" / "JointState" at "interfaces",
    "std_msgs" / "Header" at "interfaces",
];

/// The definition of `name` (`pkg/msg/Name` or `pkg/Name`).
pub fn definition(name: &str) -> Option<&'static Definition> {
    let full = full_name(name);
    DEFINITIONS.iter().find(|d| d.name == full)
}

/// `pkg/Name` as `pkg/msg/Name`; a full name as it is.
fn full_name(name: &str) -> String {
    match name.split('/').collect::<Vec<_>>()[..] {
        [pkg, ty] => format!("{pkg}/msg/{ty}"),
        _ => name.to_owned(),
    }
}

/// `pkg/msg/Name` as `pkg/Name`.
fn short_name(name: &str) -> String {
    match name.split('/').collect::<Vec<_>>()[..] {
        [pkg, _, ty] => format!("{pkg}/{ty}"),
        _ => name.to_owned(),
    }
}

/// A field's type: a primitive or a message, alone or a sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// The primitive (`float64`, `string`, ...) or the message's
    /// `pkg/msg/Name`.
    pub ty: String,
    /// Whether it is an unbounded sequence (`T[]`).
    pub sequence: bool,
    /// The field's name.
    pub name: String,
}

/// The primitive types of ROS 2 messages.
pub const PRIMITIVES: [&str; 14] = [
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string",
];

/// The fields of a definition, in order (comments and constants left
/// out); a type of the same package may be named without its package.
pub fn fields(definition: &Definition) -> Vec<Field> {
    let package = definition.name.split('/').next().unwrap_or_default();
    definition
        .text
        .lines()
        .map(|line| line.split('#').next().unwrap_or_default().trim())
        .filter(|line| !line.is_empty() && !line.contains('='))
        .filter_map(|line| {
            let mut words = line.split_whitespace();
            let (ty, name) = (words.next()?, words.next()?);
            let (ty, sequence) = match ty.strip_suffix("[]") {
                Some(t) => (t, true),
                None => (ty, false),
            };
            let ty = if PRIMITIVES.contains(&ty) {
                ty.to_owned()
            } else if ty.contains('/') {
                full_name(ty)
            } else {
                format!("{package}/msg/{ty}")
            };
            Some(Field {
                ty,
                sequence,
                name: name.to_owned(),
            })
        })
        .collect()
}

/// The message types `name` uses, depth first, each once (itself not
/// included).
fn dependencies(name: &str, out: &mut Vec<&'static Definition>) {
    let Some(def) = definition(name) else {
        return;
    };
    for field in fields(def) {
        if let Some(dep) = definition(&field.ty)
            && !out.iter().any(|d| d.name == dep.name)
            && dep.name != def.name
        {
            out.push(dep);
            dependencies(dep.name, out);
        }
    }
}

/// The `ros2msg` schema of `name`: its definition and those of the types
/// it uses. `None` for a type without a definition here.
pub fn ros2msg_schema(name: &str) -> Option<String> {
    let def = definition(name)?;
    let mut deps = Vec::new();
    dependencies(def.name, &mut deps);
    let mut text = def.text.trim_end().to_owned();
    for dep in deps {
        text.push('\n');
        text.push_str(&"=".repeat(80));
        text.push_str(&format!("\nMSG: {}\n", short_name(dep.name)));
        text.push_str(dep.text.trim_end());
    }
    text.push('\n');
    Some(text)
}

/// A JSON Schema for the JSON form of `name` (what `serde_json` writes
/// of the Rust types below): floats may be `null` (NaN), unsigned
/// integers are at least 0, sequences are arrays.
pub fn json_schema(name: &str) -> Option<Value> {
    fn schema_of(ty: &str) -> Value {
        match ty {
            "bool" => json!({"type": "boolean"}),
            "string" => json!({"type": "string"}),
            "float32" | "float64" => json!({"type": ["number", "null"]}),
            "byte" | "char" | "uint8" | "uint16" | "uint32" | "uint64" => {
                json!({"type": "integer", "minimum": 0})
            }
            t if PRIMITIVES.contains(&t) => json!({"type": "integer"}),
            t => object(t),
        }
    }
    fn object(name: &str) -> Value {
        let Some(def) = definition(name) else {
            return json!({"type": "object"});
        };
        let mut properties = serde_json::Map::new();
        let mut required = Vec::new();
        for f in fields(def) {
            let one = schema_of(&f.ty);
            let value = if f.sequence {
                json!({"type": "array", "items": one})
            } else {
                one
            };
            properties.insert(f.name.clone(), value);
            required.push(Value::String(f.name));
        }
        json!({"type": "object", "properties": properties, "required": required})
    }
    let def = definition(name)?;
    let mut schema = object(def.name);
    schema["title"] = Value::String(def.name.to_owned());
    Some(schema)
}

/// The CDR encapsulation header: plain CDR, little-endian.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `message` in CDR, as ROS 2 sends it.
pub fn cdr<T: Serialize>(message: &T) -> Result<Vec<u8>, cdr_encoding::Error> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(message)?;
    let mut out = Vec::with_capacity(CDR_LE.len() + body.len());
    out.extend_from_slice(&CDR_LE);
    out.extend_from_slice(&body);
    Ok(out)
}

/// What goes wrong reading a CDR message back.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DecodeError {
    /// The type has no definition here.
    #[error("no definition of `{0}`")]
    Unknown(String),
    /// The header is not plain little-endian CDR.
    #[error("encapsulation header {0:02x?} is not plain little-endian CDR")]
    Header(Vec<u8>),
    /// The message ends inside a field.
    #[error("the message ends inside field `{0}`")]
    Short(String),
    /// A string is not NUL-terminated UTF-8.
    #[error("field `{0}`: not a NUL-terminated UTF-8 string")]
    BadString(String),
    /// More bytes are left after the last field than padding to 4 explains.
    #[error("{0} bytes left after the last field")]
    Trailing(usize),
}

/// Reads a CDR message of type `name` by its definition alone, into the
/// JSON value `serde_json` writes of the same message (NaN as `null`).
pub fn decode(name: &str, bytes: &[u8]) -> Result<Value, DecodeError> {
    let def = definition(name).ok_or_else(|| DecodeError::Unknown(name.to_owned()))?;
    if bytes.len() < 4 || bytes[..4] != CDR_LE {
        return Err(DecodeError::Header(bytes[..bytes.len().min(4)].to_vec()));
    }
    let mut reader = Reader {
        body: &bytes[4..],
        at: 0,
    };
    let value = reader.message(def)?;
    // A sender may pad the message to a multiple of 4 bytes.
    let left = reader.body.len() - reader.at;
    if left > 3 {
        return Err(DecodeError::Trailing(left));
    }
    Ok(value)
}

struct Reader<'a> {
    body: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize, align: usize, field: &str) -> Result<&[u8], DecodeError> {
        self.at = self.at.div_ceil(align) * align;
        let bytes = self
            .body
            .get(self.at..self.at + n)
            .ok_or_else(|| DecodeError::Short(field.to_owned()))?;
        self.at += n;
        Ok(bytes)
    }

    fn u32(&mut self, field: &str) -> Result<u32, DecodeError> {
        let b = self.take(4, 4, field)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn primitive(&mut self, ty: &str, field: &str) -> Result<Value, DecodeError> {
        let size = match ty {
            "bool" | "byte" | "char" | "int8" | "uint8" => 1,
            "int16" | "uint16" => 2,
            "int32" | "uint32" | "float32" => 4,
            "string" => {
                let n = self.u32(field)? as usize;
                let b = self.take(n, 1, field)?;
                let text = b
                    .split_last()
                    .filter(|(nul, _)| **nul == 0)
                    .and_then(|(_, s)| std::str::from_utf8(s).ok())
                    .ok_or_else(|| DecodeError::BadString(field.to_owned()))?;
                return Ok(Value::String(text.to_owned()));
            }
            _ => 8,
        };
        let b = self.take(size, size, field)?;
        let mut raw = [0u8; 8];
        raw[..size].copy_from_slice(b);
        let word = u64::from_le_bytes(raw);
        Ok(match ty {
            "bool" => Value::Bool(word != 0),
            "float32" => json!(f32::from_bits(word as u32)),
            "float64" => json!(f64::from_bits(word)),
            "int8" => json!(word as u8 as i8),
            "int16" => json!(word as u16 as i16),
            "int32" => json!(word as u32 as i32),
            "int64" => json!(word as i64),
            _ => json!(word),
        })
    }

    fn one(&mut self, ty: &str, field: &str) -> Result<Value, DecodeError> {
        if PRIMITIVES.contains(&ty) {
            self.primitive(ty, field)
        } else {
            let def = definition(ty).ok_or_else(|| DecodeError::Unknown(ty.to_owned()))?;
            self.message(def)
        }
    }

    fn message(&mut self, def: &Definition) -> Result<Value, DecodeError> {
        let mut out = serde_json::Map::new();
        for f in fields(def) {
            let value = if f.sequence {
                let n = self.u32(&f.name)?;
                (0..n)
                    .map(|_| self.one(&f.ty, &f.name))
                    .collect::<Result<Vec<_>, _>>()
                    .map(Value::Array)?
            } else {
                self.one(&f.ty, &f.name)?
            };
            out.insert(f.name, value);
        }
        Ok(Value::Object(out))
    }
}

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Time {
    /// A time in nanoseconds (the simulated clock), its seconds saturating.
    pub fn from_ns(t_ns: u64) -> Time {
        Time {
            sec: i32::try_from(t_ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (t_ns % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When.
    pub stamp: Time,
    /// The frame.
    pub frame_id: String,
}

/// `sensor_msgs/JointState`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// When and in which frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions in radians.
    pub position: Vec<f64>,
    /// Velocities in radians a second.
    pub velocity: Vec<f64>,
    /// Efforts (none recorded).
    pub effort: Vec<f64>,
}

/// `foxglove_msgs/Log`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Log {
    /// When.
    pub timestamp: Time,
    /// 0..5: unknown, debug, info, warning, error, fatal.
    pub level: u8,
    /// The line.
    pub message: String,
    /// The process.
    pub name: String,
    /// Source file.
    pub file: String,
    /// Source line.
    pub line: u32,
}

/// `rcl_interfaces/Log`: a line on `/rosout`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RosLog {
    /// When.
    pub stamp: Time,
    /// 10 debug, 20 info, 30 warning, 40 error, 50 fatal.
    pub level: u8,
    /// The logger.
    pub name: String,
    /// The line.
    pub msg: String,
    /// Source file.
    pub file: String,
    /// Source function.
    pub function: String,
    /// Source line.
    pub line: u32,
}

/// `rosgraph_msgs/Clock`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The simulated time.
    pub clock: Time,
}

/// `foxglove_msgs/RawImage`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RawImage {
    /// When.
    pub timestamp: Time,
    /// The frame.
    pub frame_id: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixel encoding, e.g. `mono8`.
    pub encoding: String,
    /// Bytes a row.
    pub step: u32,
    /// The pixels.
    pub data: Vec<u8>,
}

/// `foxglove_msgs/CompressedImage`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// When.
    pub timestamp: Time,
    /// The frame.
    pub frame_id: String,
    /// The compressed image.
    pub data: Vec<u8>,
    /// Its format, e.g. `jpeg`.
    pub format: String,
}

/// `affcore_msgs/Affect`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Affect {
    /// Arousal (NaN for none).
    pub arousal: f64,
    /// Valence (NaN for none).
    pub valence: f64,
}

impl Affect {
    /// (arousal, valence), NaN for none.
    pub fn of(point: Option<[f64; 2]>) -> Affect {
        let [arousal, valence] = point.unwrap_or([f64::NAN; 2]);
        Affect { arousal, valence }
    }
}

/// `affcore_msgs/Perception`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Perception {
    /// When and whose.
    pub header: Header,
    /// 0 feature, 1 missing, 2 ended.
    pub chunk: u8,
    /// The winners' mean.
    pub mean: Affect,
    /// The winners, nearest first.
    pub winners: Vec<Affect>,
}

/// `affcore_msgs/Memory` and `affcore_msgs/Mood`: a network's read-out
/// and size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Readout {
    /// When and whose.
    pub header: Header,
    /// The read-out.
    pub affect: Affect,
    /// Neurons.
    pub neurons: u32,
}

/// `affcore_msgs/Core`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Core {
    /// When and whose.
    pub header: Header,
    /// The condition.
    pub condition: String,
    /// Chunks since the session began.
    pub clock: u32,
    /// The time-perception core's BMUs.
    pub time_perception: Vec<Affect>,
    /// The social-conditioning core's BMUs.
    pub social_conditioning: Vec<Affect>,
}

/// `affcore_msgs/Offer`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Offer {
    /// When and whose.
    pub header: Header,
    /// From 1.
    pub round: u32,
    /// The robot's share.
    pub robot_share: f64,
    /// The participant's share.
    pub human_share: f64,
    /// The participant's points.
    pub participant_points: u32,
}

/// `affcore_msgs/Response`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Response {
    /// When and whose.
    pub header: Header,
    /// From 1.
    pub round: u32,
    /// Accepted or not.
    pub accepted: bool,
    /// The participant's share answered.
    pub human_share: f64,
}

/// `affcore_msgs/Sensed`: what a live participant's camera and
/// microphone gave in one chunk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensed {
    /// When and whose.
    pub header: Header,
    /// The page's count, from 1.
    pub chunk: u64,
    /// Whether a face was found.
    pub face: bool,
    /// The detector's score.
    pub score: f32,
    /// x, y, width, height as fractions of the frame.
    pub bounds: Vec<f32>,
    /// The expression model's categories.
    pub categories: Vec<String>,
    /// Their probabilities.
    pub probabilities: Vec<f64>,
    /// Their arousal-valence.
    pub affect: Affect,
    /// Samples a second.
    pub sample_rate: u32,
    /// The samples' RMS.
    pub rms: f32,
    /// The samples.
    pub samples: Vec<i16>,
}

/// `affcore_msgs/CrowdProgress`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrowdProgress {
    /// When and whose.
    pub header: Header,
    /// The chunk, from 0.
    pub chunk: u32,
    /// Sessions.
    pub sessions: u32,
    /// Sessions over.
    pub done: u32,
    /// Accepted negotiations.
    pub accepted: u32,
    /// Sessions a fault stopped.
    pub faulted: u32,
}

/// A count as a `uint32` field, saturating.
pub fn count(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// The recording's ROS 2 types: definitions, schemas, names ROS 2
/// allows, CDR bytes, and reading a message back by its definition.
#[cfg(test)]
mod tests {
    use super::*;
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
        let h = Header {
            stamp: t,
            frame_id: "p00/nico".into(),
        };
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
            "rcl_interfaces/Log",
            RosLog {
                stamp: t,
                level: 20,
                name: "affcore".into(),
                msg: "hello".into(),
                file: String::new(),
                function: String::new(),
                line: 0,
            }
        );
        both!("rosgraph_msgs/Clock", Clock { clock: t });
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
                header: h.clone(),
                chunk: 0,
                mean: a,
                winners: vec![a, a],
            }
        );
        both!(
            "affcore_msgs/Mood",
            Readout {
                header: h.clone(),
                affect: none,
                neurons: 2,
            }
        );
        both!(
            "affcore_msgs/Memory",
            Readout {
                header: h.clone(),
                affect: a,
                neurons: 9,
            }
        );
        both!(
            "affcore_msgs/Core",
            Core {
                header: h.clone(),
                condition: "patient-excitatory".into(),
                clock: 3,
                time_perception: vec![a],
                social_conditioning: vec![],
            }
        );
        both!(
            "affcore_msgs/Offer",
            Offer {
                header: h.clone(),
                round: 1,
                robot_share: 0.7,
                human_share: 0.3,
                participant_points: 30,
            }
        );
        both!(
            "affcore_msgs/CrowdProgress",
            CrowdProgress {
                header: h.clone(),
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
                header: h.clone(),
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
}
