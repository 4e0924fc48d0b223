//! Recording a run to MCAP, the log format of Foxglove and ROS 2 bags.
//!
//! Two encodings ([`Encoding`]): **ROS 2** (the default; MCAP profile
//! `ros2`, schemas `ros2msg`, messages CDR, as `ros2 bag record` writes
//! them; the types in [`crate::io::ros2`]), which rosbag tools replay and
//! viewers decode into typed messages; or **JSON** (schemas `jsonschema`
//! derived from the same definitions, messages `json`, Foxglove's JSON
//! types `foxglove.Log`, `foxglove.RawImage` and `foxglove.CompressedImage`
//! by their exact names).
//! Log and publish times are the recording's [`Epoch`] (by default
//! 2020-01-01T00:00:00Z) plus the simulated clock (500 ms a chunk), so the
//! same scenario and seed give the same file; every engine message starts
//! with a `std_msgs/Header` whose stamp is that time and whose `frame_id`
//! names who it is about (`<token>/participant` for what was perceived of
//! and answered by the participant, `<token>/nico` for the robot's core,
//! mood, offers and joints, `<token>/nico_face` for its face). Topics per
//! session, under its [`topic_token`] `<token>` (`p03-baseline` records as
//! `p03_baseline`):
//!
//! | topic | type | content |
//! |---|---|---|
//! | `/session/<token>/perception` | `affcore_msgs/msg/Perception` | chunk kind, the winners' arousal-valence and their mean |
//! | `/session/<token>/memory` | `affcore_msgs/msg/Memory` | the affective memory's read-out and size |
//! | `/session/<token>/core` | `affcore_msgs/msg/Core` | the condition, the cores' BMUs this chunk, the clock |
//! | `/session/<token>/mood` | `affcore_msgs/msg/Mood` | the mood's read-out and size |
//! | `/session/<token>/offer` | `affcore_msgs/msg/Offer` | round, shares, points |
//! | `/session/<token>/response` | `affcore_msgs/msg/Response` | round, accepted |
//! | `/session/<token>/nico/motion/setAngle` | `affcore_msgs/msg/SetAngle` (`nicomsg/sff`) | joint, degrees, fraction of max speed |
//! | `/session/<token>/nico/faceExpression/sendFaceExpression` | `affcore_msgs/msg/FaceExpression` (`nicomsg/s`) | preset |
//! | `/session/<token>/nico/text_to_speech/say` | `affcore_msgs/msg/SayTextRequest` (`nicomsg/SayText`'s request) | text, language, pitch, speed |
//! | `/session/<token>/joint_states` | `sensor_msgs/msg/JointState` | every joint's position (rad) and velocity (rad/s), 10 Hz while moving |
//! | `/session/<token>/nico/face/image` | `foxglove_msgs/msg/RawImage` (JSON: `foxglove.RawImage`) | the LED matrices, mono8 |
//! | `/participant/camera` | `foxglove_msgs/msg/CompressedImage` (JSON: `foxglove.CompressedImage`) | a live participant's camera frame at the chunk's end, JPEG |
//! | `/participant/sensed` | `affcore_msgs/msg/Sensed` | a live participant's chunk: the face's score, box, expression probabilities and their arousal-valence; the audio's rate, RMS and samples |
//! | `/participant/face/image` | `foxglove_msgs/msg/RawImage` (JSON: `foxglove.RawImage`) | a live participant's face, 64 x 64 mono8 |
//! | `/rosout` | `rcl_interfaces/msg/Log` (JSON: `/log`, `foxglove.Log`) | the engine's log lines |
//! | `/clock` | `rosgraph_msgs/msg/Clock` | the simulated clock, every chunk (for `ros2 bag play --clock`) |
//!
//! In ROS 2's encoding every channel carries rosbag2's
//! `offered_qos_profiles` metadata ([`offered_qos`]).
//!
//! Metadata records: `run` (seed, scenario, version, engine, encoding,
//! epoch) and
//! one `session` record per session (its name and condition); the scenario
//! file is attached. Chunks are LZ4-compressed and closed and flushed after
//! every simulated chunk, so a run that is killed leaves a file readable up
//! to its last chunk; a run that fails with an error still finishes the
//! file.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use affcore_components::ecs::GwrNetwork;
use affcore_components::joints::JointTrack;
use affcore_components::nico::{FacePreset, JointLimits, NicoCommand, face_image};
use affcore_components::perception::Chunk;
use affcore_components::session::{
    AffectiveMemory, Cores, Engaged, InteractionClock, MoodFusion, OfferMade, Perception,
    RobotMood, Session, SessionName,
};
use affcore_gwr::Real;
use affcore_systems::nico::NicoEvent;
use bevy_ecs::prelude::{Entity, World};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::error::{BoxError, PathError};
use crate::io::live::Live;
use crate::io::output::OutputError;
use crate::io::ros2;

/// How a recording encodes its messages.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Encoding {
    /// ROS 2: profile `ros2`, `ros2msg` schemas, CDR messages.
    #[default]
    Ros2,
    /// JSON: `jsonschema` schemas, JSON messages.
    Json,
}

impl Encoding {
    /// The name in scenarios and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Ros2 => "ros2",
            Encoding::Json => "json",
        }
    }

    /// The MCAP message encoding.
    pub fn message_encoding(self) -> &'static str {
        match self {
            Encoding::Ros2 => "cdr",
            Encoding::Json => "json",
        }
    }

    /// The schema of type `name`: its encoding and text (`ros2msg` or
    /// `jsonschema`).
    pub(crate) fn schema(self, name: &str) -> Result<(&'static str, Vec<u8>)> {
        Ok(match self {
            Encoding::Ros2 => (
                "ros2msg",
                ros2::ros2msg_schema(name)
                    .ok_or_else(|| RecordingError::Schema {
                        name: name.to_owned(),
                        ros2: true,
                    })?
                    .into_bytes(),
            ),
            Encoding::Json => {
                let schema = match name {
                    "foxglove.Log" | "foxglove.RawImage" | "foxglove.CompressedImage" => {
                        foxglove_json_schema(name)
                    }
                    _ => ros2::json_schema(name).ok_or_else(|| RecordingError::Schema {
                        name: name.to_owned(),
                        ros2: false,
                    })?,
                };
                let text = serde_json::to_vec(&schema).map_err(|e| RecordingError::Encode {
                    shown: "schema".to_owned(),
                    topic: name.to_owned(),
                    source: e.into(),
                })?;
                ("jsonschema", text)
            }
        })
    }

    /// `message` in this encoding.
    pub(crate) fn encode<M: Serialize>(self, message: &M) -> Result<Vec<u8>, BoxError> {
        Ok(match self {
            Encoding::Ros2 => ros2::cdr(message)?,
            Encoding::Json => serde_json::to_vec(message)?,
        })
    }
}

/// Why a recording cannot be written. Each message names the file (or the
/// live view) and, where one is at fault, the topic or the session.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordingError {
    /// The file or its folder cannot be created, written or moved into
    /// place.
    #[error(transparent)]
    Io(#[from] PathError),
    /// The file is where an output cannot go.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The MCAP writer failed.
    #[error("{shown}: {error}")]
    Mcap {
        /// The file.
        shown: String,
        /// The writer's error.
        error: mcap::McapError,
    },
    /// A message cannot be encoded in the recording's encoding.
    #[error("{shown}: {topic}")]
    Encode {
        /// The file or the live view.
        shown: String,
        /// The message's topic.
        topic: String,
        /// The encoder's error.
        #[source]
        source: BoxError,
    },
    /// A message type the encoding has no schema for.
    #[error("no {}definition of `{name}`", if *ros2 { "ROS 2 " } else { "" })]
    Schema {
        /// The type.
        name: String,
        /// Whether the encoding is ROS 2's.
        ros2: bool,
    },
    /// A motion command that NICO's joints refuse.
    #[error("{shown}: session {session}")]
    Joints {
        /// The file or the live view.
        shown: String,
        /// The session.
        session: String,
        /// NICO's refusal.
        #[source]
        source: affcore_components::nico::NicoError,
    },
    /// The live view cannot take the message.
    #[error(transparent)]
    Live(BoxError),
}

type Result<T, E = RecordingError> = std::result::Result<T, E>;

/// The `[recording]` section of a scenario: record the sessions of the
/// run's study to MCAP.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct RecordingSpec {
    /// The file, relative to the study's output folder.
    pub file: PathBuf,
    /// Whether each face command also records the LED face as an image.
    pub face_images: bool,
    /// `ros2` (the default) or `json`.
    pub encoding: Encoding,
    /// When the simulated clock's 0 is: a TOML offset date-time or an RFC
    /// 3339 string (`2020-01-01T00:00:00Z`, the default for a scenario's
    /// study; a live study's default is the moment its server starts).
    pub epoch: Option<Epoch>,
}

/// The wall-clock time of a recording's simulated 0, in nanoseconds since
/// 1970-01-01T00:00:00Z (UTC). Every stamp, log time and publish time is
/// the epoch plus the simulated clock.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Epoch {
    unix_ns: u64,
}

impl Epoch {
    /// The epoch of a scenario's recording unless it names one:
    /// 2020-01-01T00:00:00Z.
    pub const DEFAULT: Epoch = Epoch {
        unix_ns: 1_577_836_800 * 1_000_000_000,
    };

    /// The latest epoch: stamps are `builtin_interfaces/Time`, whose
    /// seconds are an `int32`, so an epoch leaves a year of simulated time
    /// before 2038-01-19.
    const LATEST_S: u64 = i32::MAX as u64 - 366 * 86_400;

    /// Now, from the wall clock (a live study's default).
    pub fn now() -> Epoch {
        let since = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Epoch {
            unix_ns: u64::try_from(since.as_nanos())
                .unwrap_or(u64::MAX)
                .min(Epoch::LATEST_S * 1_000_000_000),
        }
    }

    /// Nanoseconds since the Unix epoch.
    pub fn unix_ns(self) -> u64 {
        self.unix_ns
    }

    /// The epoch of a TOML offset date-time (a date, a time and an offset
    /// from UTC), from 1970 to a year before 2038-01-19.
    pub fn from_datetime(at: &toml::value::Datetime) -> Result<Epoch, String> {
        use toml::value::Offset;
        let (Some(date), Some(time), Some(offset)) = (at.date, at.time, at.offset) else {
            return Err(format!(
                "`{at}` is not an offset date-time: give a date, a time and an offset from UTC, e.g. 2020-01-01T00:00:00Z"
            ));
        };
        let offset_s = match offset {
            Offset::Z => 0,
            Offset::Custom { minutes } => i64::from(minutes) * 60,
        };
        let days = days_from_civil(
            i64::from(date.year),
            i64::from(date.month),
            i64::from(date.day),
        );
        let seconds = days * 86_400
            + i64::from(time.hour) * 3_600
            + i64::from(time.minute) * 60
            + i64::from(time.second.unwrap_or(0))
            - offset_s;
        match u64::try_from(seconds) {
            Ok(s) if s <= Epoch::LATEST_S => Ok(Epoch {
                unix_ns: s * 1_000_000_000 + u64::from(time.nanosecond.unwrap_or(0)),
            }),
            _ => Err(format!(
                "`{at}` is out of range: stamps are ROS 2 times (int32 seconds), so the epoch must lie from 1970-01-01T00:00:00Z to a year before 2038-01-19"
            )),
        }
    }
}

impl std::fmt::Display for Epoch {
    /// RFC 3339 in UTC, e.g. `2020-01-01T00:00:00Z` (with the nanoseconds
    /// where there are any).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self.unix_ns / 1_000_000_000;
        let ns = self.unix_ns % 1_000_000_000;
        let (year, month, day) = civil_from_days((s / 86_400) as i64);
        let t = s % 86_400;
        write!(
            f,
            "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}",
            t / 3_600,
            t / 60 % 60,
            t % 60
        )?;
        if ns > 0 {
            write!(f, ".{ns:09}")?;
        }
        f.write_str("Z")
    }
}

impl<'de> Deserialize<'de> for Epoch {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Epoch, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Given {
            Datetime(toml::value::Datetime),
            Text(String),
        }
        let at = match Given::deserialize(deserializer)? {
            Given::Datetime(at) => at,
            Given::Text(text) => text.parse().map_err(|e| {
                serde::de::Error::custom(format!(
                    "`{text}` is not an RFC 3339 date-time ({e}), e.g. 2020-01-01T00:00:00Z"
                ))
            })?,
        };
        Epoch::from_datetime(&at).map_err(serde::de::Error::custom)
    }
}

/// Days from 1970-01-01 to a date of the proleptic Gregorian calendar
/// (Howard Hinnant's `days_from_civil`).
fn days_from_civil(year: i64, month: i64, day: i64) -> i64 {
    let year = if month <= 2 { year - 1 } else { year };
    let era = year.div_euclid(400);
    let year_of_era = year - era * 400;
    let day_of_year = (153 * (month + if month > 2 { -3 } else { 9 }) + 2) / 5 + day - 1;
    let day_of_era = year_of_era * 365 + year_of_era / 4 - year_of_era / 100 + day_of_year;
    era * 146_097 + day_of_era - 719_468
}

/// The date of a count of days from 1970-01-01 (`civil_from_days`).
fn civil_from_days(days: i64) -> (i64, i64, i64) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let day_of_era = z - era * 146_097;
    let year_of_era =
        (day_of_era - day_of_era / 1_460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let mp = (5 * day_of_year + 2) / 153;
    let day = day_of_year - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    (year_of_era + era * 400 + i64::from(month <= 2), month, day)
}

impl Default for RecordingSpec {
    /// Every field a scenario leaves out: `recording.mcap` in ROS 2's
    /// encoding, with the LED face's images.
    fn default() -> Self {
        RecordingSpec {
            file: PathBuf::from("recording.mcap"),
            face_images: true,
            encoding: Encoding::default(),
            epoch: None,
        }
    }
}

/// What a run says about itself in the recording.
#[derive(Clone, Debug)]
pub struct RunInfo {
    /// The run's seed.
    pub seed: u64,
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file's name and text (attached).
    pub source: (String, String),
}

/// Foxglove's JSON schemas of its log and image types (the JSON encoding
/// names them as Foxglove recognises them).
fn foxglove_json_schema(name: &str) -> Value {
    let time = json!({"type": "object", "properties": {
        "sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}}});
    let props = match name {
        "foxglove.Log" => json!({
            "timestamp": time, "level": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5]},
            "message": {"type": "string"}, "name": {"type": "string"},
            "file": {"type": "string"}, "line": {"type": "integer", "minimum": 0}}),
        "foxglove.CompressedImage" => json!({
            "timestamp": time, "frame_id": {"type": "string"},
            "data": {"type": "string", "contentEncoding": "base64"},
            "format": {"type": "string"}}),
        _ => json!({
            "timestamp": time, "frame_id": {"type": "string"},
            "width": {"type": "integer"}, "height": {"type": "integer"},
            "encoding": {"type": "string"}, "step": {"type": "integer"},
            "data": {"type": "string", "contentEncoding": "base64"}}),
    };
    json!({"title": name, "type": "object", "properties": props})
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for group in bytes.chunks(3) {
        let b = [
            group[0],
            group.get(1).copied().unwrap_or(0),
            group.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (i, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if i <= group.len() {
                out.push(char::from(ALPHABET[((n >> shift) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A message of one of Foxglove's types.
enum Foxglove {
    Log(ros2::Log),
    Image(ros2::RawImage),
    Compressed(ros2::CompressedImage),
}

impl Foxglove {
    /// Foxglove's JSON name and form: times as `{sec, nsec}`, bytes as
    /// base64.
    fn json(&self) -> (&'static str, Value) {
        let stamp = |t: &ros2::Time| json!({"sec": t.sec, "nsec": t.nanosec});
        match self {
            Foxglove::Log(m) => (
                "foxglove.Log",
                json!({"timestamp": stamp(&m.timestamp), "level": m.level,
                       "message": m.message, "name": m.name, "file": m.file, "line": m.line}),
            ),
            Foxglove::Image(m) => (
                "foxglove.RawImage",
                json!({"timestamp": stamp(&m.timestamp), "frame_id": m.frame_id,
                       "width": m.width, "height": m.height, "encoding": m.encoding,
                       "step": m.step, "data": base64(&m.data)}),
            ),
            Foxglove::Compressed(m) => (
                "foxglove.CompressedImage",
                json!({"timestamp": stamp(&m.timestamp), "frame_id": m.frame_id,
                       "data": base64(&m.data), "format": m.format}),
            ),
        }
    }
}

/// The ROS 2 type a NICO command is recorded as: NICO's ROS 1 type field
/// for field (for the speech service, its request as a message).
pub fn recorded_type(command: &NicoCommand) -> &'static str {
    match command {
        NicoCommand::SetAngle(_) => "affcore_msgs/msg/SetAngle",
        NicoCommand::Face(_) => "affcore_msgs/msg/FaceExpression",
        NicoCommand::Say(_) => "affcore_msgs/msg/SayTextRequest",
    }
}

/// What a finished recording holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RecordingSummary {
    /// The file, relative to the run's output folder when inside it.
    pub file: String,
    /// Messages written.
    pub messages: u64,
    /// Channels (topics) written.
    pub channels: usize,
    /// The encoding (`ros2` or `json`).
    #[serde(default)]
    pub encoding: Encoding,
}

/// Flushes a finished MCAP writer's file and syncs it to disk.
pub fn sync_finished(writer: mcap::Writer<BufWriter<File>>) -> std::io::Result<()> {
    writer
        .into_inner()
        .into_inner()
        .map_err(|e| e.into_error())
        .and_then(|f| f.sync_all())
}

/// Where a recording meant for `path` is written until it is complete.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_owned();
    name.push(".partial");
    path.with_file_name(name)
}

/// A log line's severity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogLevel {
    /// What was expected.
    Info,
    /// What may be wrong.
    Warning,
}

impl LogLevel {
    /// `rcl_interfaces/msg/Log`'s level (`INFO` 20, `WARN` 30).
    fn ros(self) -> u8 {
        match self {
            LogLevel::Info => 20,
            LogLevel::Warning => 30,
        }
    }

    /// `foxglove.Log`'s level (`INFO` 2, `WARNING` 3).
    fn foxglove(self) -> u8 {
        match self {
            LogLevel::Info => 2,
            LogLevel::Warning => 3,
        }
    }
}

/// The QoS profile a channel's publisher offers, as rosbag2 writes it in
/// the channel's `offered_qos_profiles` (a YAML list with one profile;
/// policies as rmw's numbers, which every rosbag2 since Humble reads in a
/// bag without rosbag2's own metadata): reliable and volatile, keep last
/// 10, durations unspecified (0, rmw's default); `/rosout` as rcl
/// publishes it (reliable, transient local, keep last 1000, a lifespan of
/// 10 s), `/clock` as rclcpp's `ClockQoS` (best effort, keep last 1).
pub fn offered_qos(topic: &str) -> String {
    // history 1 keep last; reliability 1 reliable, 2 best effort;
    // durability 1 transient local, 2 volatile; liveliness 1 automatic.
    let (depth, reliability, durability, lifespan_s) = match topic {
        "/rosout" => (1000, 1, 1, 10),
        "/clock" => (1, 2, 2, 0),
        _ => (10, 1, 2, 0),
    };
    format!(
        "- history: 1\n  depth: {depth}\n  reliability: {reliability}\n  durability: {durability}\n  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: {lifespan_s}\n    nsec: 0\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false"
    )
}

/// An open recording: an MCAP file, a live view, or both.
pub struct Recorder {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: Option<PathBuf>,
    live: Option<Arc<Live>>,
    encoding: Encoding,
    /// Each schema's encoding and text, made on first use.
    schema_texts: HashMap<&'static str, (&'static str, Vec<u8>)>,
    /// The file's schema ids.
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, (u16, u32)>,
    offers: HashSet<(Entity, usize)>,
    answers: HashSet<(Entity, usize)>,
    /// Each session's joints, by session name.
    joints: BTreeMap<String, JointTrack>,
    limits: Arc<JointLimits>,
    messages: u64,
    face_images: bool,
    /// The simulated clock's 0, in nanoseconds since the Unix epoch.
    epoch_ns: u64,
}

impl Recorder {
    /// A recording to `path` (if any) and the `live` view (if any), in
    /// `spec`'s encoding; `limits` names the joints of the joint states.
    pub fn new(
        path: Option<&Path>,
        live: Option<Arc<Live>>,
        info: &RunInfo,
        spec: &RecordingSpec,
        limits: Arc<JointLimits>,
    ) -> Result<Recorder> {
        let writer = match path {
            Some(path) => Some(Recorder::create_file(path, info, spec)?),
            None => None,
        };
        if let Some(live) = &live {
            live.begin();
        }
        Ok(Recorder {
            writer,
            path: path.map(Path::to_owned),
            live,
            encoding: spec.encoding,
            schema_texts: HashMap::new(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            offers: HashSet::new(),
            answers: HashSet::new(),
            joints: BTreeMap::new(),
            limits,
            messages: 0,
            face_images: spec.face_images,
            epoch_ns: spec.epoch.unwrap_or(Epoch::DEFAULT).unix_ns(),
        })
    }

    /// Creates the file, writes the run's metadata and attaches the
    /// scenario.
    ///
    /// The recording is written to `PATH.partial` and renamed to `path` by
    /// [`Recorder::finish`], so an earlier recording at `path` stays whole
    /// until the new one is; an interrupted one opens after
    /// `affcore recover PATH.partial`.
    fn create_file(
        path: &Path,
        info: &RunInfo,
        spec: &RecordingSpec,
    ) -> Result<mcap::Writer<BufWriter<File>>> {
        crate::io::output::check_writable(path)?;
        if let Some(parent) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .map_err(PathError::at(parent, "cannot create the folder"))?;
        }
        let partial = partial_path(path);
        // A `.partial` left by an earlier run (or planted: a symbolic link
        // is removed, never written through) makes way; the new one is
        // created with O_EXCL, so nothing put there in between is written.
        if std::fs::symlink_metadata(&partial)
            .is_ok_and(|m| m.file_type().is_file() || m.file_type().is_symlink())
        {
            std::fs::remove_file(&partial).map_err(PathError::at(
                &partial,
                "cannot replace the earlier partial recording",
            ))?;
        }
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&partial)
            .map_err(PathError::at(&partial, "cannot create the recording"))?;
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .profile(match spec.encoding {
                Encoding::Ros2 => "ros2",
                Encoding::Json => "",
            })
            .library(format!("affcore {}", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(1 << 20));
        let err = |error: mcap::McapError| RecordingError::Mcap {
            shown: path.display().to_string(),
            error,
        };
        let mut writer = options.create(BufWriter::new(file)).map_err(err)?;
        let epoch = spec.epoch.unwrap_or(Epoch::DEFAULT);
        let metadata = BTreeMap::from([
            ("seed".to_owned(), info.seed.to_string()),
            ("scenario".to_owned(), info.scenario.clone()),
            ("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned()),
            ("engine".to_owned(), "affcore".to_owned()),
            (
                "clock".to_owned(),
                "simulated, 500 ms per chunk, from the epoch".to_owned(),
            ),
            ("epoch".to_owned(), epoch.to_string()),
            ("encoding".to_owned(), spec.encoding.name().to_owned()),
        ]);
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "run".to_owned(),
                metadata,
            })
            .map_err(err)?;
        writer
            .attach(&mcap::Attachment {
                log_time: epoch.unix_ns(),
                create_time: epoch.unix_ns(),
                name: info.source.0.clone(),
                media_type: "application/toml".to_owned(),
                data: std::borrow::Cow::Borrowed(info.source.1.as_bytes()),
            })
            .map_err(err)?;
        Ok(writer)
    }

    /// What errors name: the file, or the live view.
    fn shown(&self) -> String {
        self.path
            .as_ref()
            .map_or_else(|| "live view".to_owned(), |p| p.display().to_string())
    }

    /// The wall-clock time of simulated time `t_ns`: the epoch plus it.
    fn at(&self, t_ns: u64) -> u64 {
        self.epoch_ns.saturating_add(t_ns)
    }

    /// The stamp of simulated time `t_ns`.
    fn stamp(&self, t_ns: u64) -> ros2::Time {
        ros2::Time::from_ns(self.at(t_ns))
    }

    /// The header of a message of simulated time `t_ns` in `frame_id`.
    fn header(&self, t_ns: u64, frame_id: String) -> ros2::Header {
        ros2::Header {
            stamp: self.stamp(t_ns),
            frame_id,
        }
    }

    /// The encoding and text of schema `name`, made on first use.
    fn schema_text(&mut self, name: &'static str) -> Result<&(&'static str, Vec<u8>)> {
        if self.schema_texts.contains_key(name) {
            return Ok(&self.schema_texts[name]);
        }
        let text = self.encoding.schema(name)?;
        Ok(self.schema_texts.entry(name).or_insert(text))
    }

    /// The file's id of schema `name`, written on first use.
    fn schema_id(&mut self, name: &'static str) -> Result<u16> {
        if let Some(&id) = self.schemas.get(name) {
            return Ok(id);
        }
        let (encoding, data) = self.schema_text(name)?.clone();
        let Some(writer) = self.writer.as_mut() else {
            return Ok(0);
        };
        let id =
            writer
                .add_schema(name, encoding, &data)
                .map_err(|error| RecordingError::Mcap {
                    shown: self.shown(),
                    error,
                })?;
        self.schemas.insert(name, id);
        Ok(id)
    }

    /// Writes an encoded message on `topic` (type `schema`) at `t_ns` to
    /// the file and the live view.
    fn write_bytes(
        &mut self,
        topic: &str,
        schema: &'static str,
        t_ns: u64,
        data: &[u8],
    ) -> Result<()> {
        let at = self.at(t_ns);
        if self.live.is_some() {
            // The schema goes with a topic's first message only.
            let new = (!self.channels.contains_key(topic))
                .then(|| self.schema_text(schema).cloned())
                .transpose()?;
            let message_encoding = self.encoding.message_encoding();
            if let Some(live) = &self.live {
                let schema = new.as_ref().map(|(e, text)| (schema, *e, text.as_slice()));
                live.publish(topic, schema, message_encoding, at, data)
                    .map_err(|e| RecordingError::Live(e.into()))?;
            }
        }
        let (id, sequence) = match self.channels.get_mut(topic) {
            Some(c) => {
                c.1 += 1;
                (c.0, c.1 - 1)
            }
            None => {
                let schema_id = self.schema_id(schema)?;
                let encoding = self.encoding.message_encoding();
                let metadata = match self.encoding {
                    Encoding::Ros2 => {
                        BTreeMap::from([("offered_qos_profiles".to_owned(), offered_qos(topic))])
                    }
                    Encoding::Json => BTreeMap::new(),
                };
                let id = match self.writer.as_mut() {
                    Some(w) => w
                        .add_channel(schema_id, topic, encoding, &metadata)
                        .map_err(|error| RecordingError::Mcap {
                            shown: self.shown(),
                            error,
                        })?,
                    None => 0,
                };
                self.channels.insert(topic.to_owned(), (id, 1));
                (id, 0)
            }
        };
        if let Some(writer) = self.writer.as_mut() {
            writer
                .write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: id,
                        sequence,
                        log_time: at,
                        publish_time: at,
                    },
                    data,
                )
                .map_err(|error| RecordingError::Mcap {
                    shown: self.shown(),
                    error,
                })?;
        }
        self.messages += 1;
        Ok(())
    }

    /// Writes `message` (of ROS 2 type `ty`) on `topic` at `t_ns`, in the
    /// recording's encoding.
    pub fn write<M: Serialize>(
        &mut self,
        topic: &str,
        ty: &'static str,
        t_ns: u64,
        message: &M,
    ) -> Result<()> {
        let data = self
            .encoding
            .encode(message)
            .map_err(|source| RecordingError::Encode {
                shown: self.shown(),
                topic: topic.to_owned(),
                source,
            })?;
        self.write_bytes(topic, ty, t_ns, &data)
    }

    /// An engine log line: on `/rosout` as `rcl_interfaces/msg/Log` in
    /// ROS 2's encoding, on `/log` as `foxglove.Log` in JSON.
    pub(crate) fn log(&mut self, t_ns: u64, level: LogLevel, message: &str) -> Result<()> {
        match self.encoding {
            Encoding::Ros2 => {
                let log = ros2::RosLog {
                    stamp: self.stamp(t_ns),
                    level: level.ros(),
                    name: "affcore".to_owned(),
                    msg: message.to_owned(),
                    file: String::new(),
                    function: String::new(),
                    line: 0,
                };
                self.write("/rosout", "rcl_interfaces/msg/Log", t_ns, &log)
            }
            Encoding::Json => {
                let log = ros2::Log {
                    timestamp: self.stamp(t_ns),
                    level: level.foxglove(),
                    message: message.to_owned(),
                    name: "affcore".to_owned(),
                    file: String::new(),
                    line: 0,
                };
                self.write_foxglove("/log", t_ns, Foxglove::Log(log))
            }
        }
    }

    /// The simulated clock on `/clock` (`rosgraph_msgs/msg/Clock`), so
    /// that nodes with `use_sim_time` follow a played recording.
    fn clock(&mut self, t_ns: u64) -> Result<()> {
        let clock = ros2::Clock {
            clock: self.stamp(t_ns),
        };
        self.write("/clock", "rosgraph_msgs/msg/Clock", t_ns, &clock)
    }

    /// Writes one of Foxglove's types: as its ROS 2 message, or in JSON in
    /// the shape and under the name Foxglove gives it.
    fn write_foxglove(&mut self, topic: &str, t_ns: u64, message: Foxglove) -> Result<()> {
        match self.encoding {
            Encoding::Ros2 => match &message {
                Foxglove::Log(m) => self.write(topic, "foxglove_msgs/msg/Log", t_ns, m),
                Foxglove::Image(m) => self.write(topic, "foxglove_msgs/msg/RawImage", t_ns, m),
                Foxglove::Compressed(m) => {
                    self.write(topic, "foxglove_msgs/msg/CompressedImage", t_ns, m)
                }
            },
            Encoding::Json => {
                let (ty, json) = message.json();
                self.write(topic, ty, t_ns, &json)
            }
        }
    }

    /// A `session` metadata record: the session's id, the name its topics
    /// go under ([`topic_token`]) and `fields`.
    pub(crate) fn session(&mut self, name: &str, fields: &[(&str, String)]) -> Result<()> {
        let mut metadata = BTreeMap::from([
            ("session".to_owned(), name.to_owned()),
            ("topic_name".to_owned(), topic_token(name)),
        ]);
        for (k, v) in fields {
            metadata.insert((*k).to_owned(), v.clone());
        }
        match self.writer.as_mut() {
            Some(w) => w
                .write_metadata(&mcap::records::Metadata {
                    name: "session".to_owned(),
                    metadata,
                })
                .map_err(|error| RecordingError::Mcap {
                    shown: self.shown(),
                    error,
                }),
            None => Ok(()),
        }
    }

    /// A NICO command of session `name` (for a face, also its image; for
    /// a motion, the joints' track).
    pub(crate) fn nico(&mut self, name: &str, event: &NicoEvent) -> Result<()> {
        let token = topic_token(name);
        let topic = format!(
            "/session/{token}/nico{}",
            event.command.topic().trim_start_matches("/nico")
        );
        let ty = recorded_type(&event.command);
        match &event.command {
            NicoCommand::SetAngle(m) => {
                self.write(&topic, ty, event.t_ns, m)?;
                let limits = &self.limits;
                self.joints
                    .entry(name.to_owned())
                    .or_insert_with(|| JointTrack::new(limits))
                    .command(event.t_ns, m)
                    .map_err(|source| RecordingError::Joints {
                        shown: self.shown(),
                        session: name.to_owned(),
                        source,
                    })?;
            }
            NicoCommand::Face(m) => self.write(&topic, ty, event.t_ns, m)?,
            NicoCommand::Say(m) => self.write(&topic, ty, event.t_ns, m)?,
        }
        if self.face_images
            && let NicoCommand::Face(face) = &event.command
            && let Some(preset) = FacePreset::ALL.iter().find(|p| p.name() == face.param1)
        {
            let (w, h, pixels) = face_image(*preset, 8);
            let image = ros2::RawImage {
                timestamp: self.stamp(event.t_ns),
                frame_id: format!("{token}/nico_face"),
                width: ros2::count(w),
                height: ros2::count(h),
                encoding: "mono8".to_owned(),
                step: ros2::count(w),
                data: pixels,
            };
            let topic = format!("/session/{token}/nico/face/image");
            self.write_foxglove(&topic, event.t_ns, Foxglove::Image(image))?;
        }
        Ok(())
    }

    /// What a live participant's camera and microphone gave in a chunk, at
    /// `t_ns`: the camera's frame (a JPEG, if the page sent one) on
    /// `/participant/camera`, the chunk on `/participant/sensed`, and the
    /// face's grey crop (`side` x `side`, if one was found) on
    /// `/participant/face/image`; the chunk's header is the recorder's.
    pub fn sensed(
        &mut self,
        t_ns: u64,
        mut sensed: ros2::Sensed,
        frame: Option<&[u8]>,
        crop: Option<(usize, &[u8])>,
    ) -> Result<()> {
        if let Some(jpeg) = frame {
            let image = ros2::CompressedImage {
                timestamp: self.stamp(t_ns),
                frame_id: "participant_camera".to_owned(),
                data: jpeg.to_vec(),
                format: "jpeg".to_owned(),
            };
            self.write_foxglove("/participant/camera", t_ns, Foxglove::Compressed(image))?;
        }
        sensed.header = self.header(t_ns, "participant".to_owned());
        self.write(
            "/participant/sensed",
            "affcore_msgs/msg/Sensed",
            t_ns,
            &sensed,
        )?;
        if let Some((side, pixels)) = crop {
            let image = ros2::RawImage {
                timestamp: self.stamp(t_ns),
                frame_id: "participant_face".to_owned(),
                width: ros2::count(side),
                height: ros2::count(side),
                encoding: "mono8".to_owned(),
                step: ros2::count(side),
                data: pixels.to_vec(),
            };
            self.write_foxglove("/participant/face/image", t_ns, Foxglove::Image(image))?;
        }
        Ok(())
    }

    /// Records every named session that is live (its robot is in it) after
    /// a chunk at `t_ns`: perception, memory, cores and mood; every offer
    /// made or answered since the last call; and the joint states up to
    /// `t_ns`.
    pub(crate) fn record_tick<F: Real>(&mut self, world: &mut World, t_ns: u64) -> Result<()> {
        self.clock(t_ns)?;
        self.record_sessions::<F>(world, t_ns)?;
        self.record_offers(world, t_ns)?;
        self.record_joints(Some(t_ns))?;
        let at = self.at(t_ns);
        if let Some(live) = &self.live {
            live.tick(at);
        }
        Ok(())
    }

    /// Each session's joint states up to `until` (all of them for `None`).
    fn record_joints(&mut self, until: Option<u64>) -> Result<()> {
        let epoch_ns = self.epoch_ns;
        let mut states = Vec::new();
        for (name, track) in &mut self.joints {
            let samples = match until {
                Some(t) => track.advance(t),
                None => track.finish(),
            };
            let token = topic_token(name);
            for s in samples {
                states.push((
                    format!("/session/{token}/joint_states"),
                    ros2::JointState {
                        header: ros2::Header {
                            stamp: ros2::Time::from_ns(epoch_ns.saturating_add(s.t_ns)),
                            frame_id: format!("{token}/nico"),
                        },
                        name: track.names().to_vec(),
                        position: s.position,
                        velocity: s.velocity,
                        effort: Vec::new(),
                    },
                    s.t_ns,
                ));
            }
        }
        for (topic, state, t) in states {
            self.write(&topic, "sensor_msgs/msg/JointState", t, &state)?;
        }
        Ok(())
    }

    /// Perception, memory, cores and mood of every live named session.
    fn record_sessions<F: Real>(&mut self, world: &mut World, t_ns: u64) -> Result<()> {
        let mut sessions = world.query::<(Entity, &Session, &SessionName, &InteractionClock)>();
        let live: Vec<(Entity, Session, String, usize)> = sessions
            .iter(world)
            .filter(|(e, s, _, _)| {
                world
                    .get::<Engaged>(s.robot)
                    .is_some_and(|g| g.0 == Some(*e))
            })
            .map(|(e, s, n, c)| (e, *s, n.0.clone(), c.0))
            .collect();
        let neurons = |world: &World, network: Entity| {
            ros2::count(
                world
                    .get::<GwrNetwork<F>>(network)
                    .and_then(|n| n.network())
                    .map_or(0, |n| n.len()),
            )
        };
        let affects = |points: &[[f64; 2]]| -> Vec<ros2::Affect> {
            points.iter().map(|&p| ros2::Affect::of(Some(p))).collect()
        };
        for (_, session, name, clock) in &live {
            let token = topic_token(name);
            let participant = self.header(t_ns, format!("{token}/participant"));
            let nico = self.header(t_ns, format!("{token}/nico"));
            if let Some(p) = world.get::<Perception<F>>(session.user) {
                let feature = p.chunk == Chunk::Feature;
                let message = ros2::Perception {
                    header: participant.clone(),
                    chunk: match p.chunk {
                        Chunk::Feature => 0,
                        Chunk::Missing => 1,
                        Chunk::Ended => 2,
                    },
                    mean: ros2::Affect::of(p.percept.mean_affect().filter(|_| feature)),
                    winners: if feature {
                        affects(&p.percept.affect)
                    } else {
                        Vec::new()
                    },
                };
                let topic = format!("/session/{token}/perception");
                self.write(&topic, "affcore_msgs/msg/Perception", t_ns, &message)?;
            }
            if let Some(m) = world.get::<AffectiveMemory>(session.user) {
                let message = ros2::Readout {
                    header: participant.clone(),
                    affect: ros2::Affect::of(m.affect),
                    neurons: neurons(world, m.network),
                };
                let topic = format!("/session/{token}/memory");
                self.write(&topic, "affcore_msgs/msg/Memory", t_ns, &message)?;
            }
            if let (Some(cores), Some(fusion)) = (
                world.get::<Cores<F>>(session.robot),
                world.get::<MoodFusion>(session.robot),
            ) {
                let message = ros2::Core {
                    header: nico.clone(),
                    condition: cores.condition.name().to_owned(),
                    clock: ros2::count(*clock),
                    time_perception: affects(&fusion.inputs.time_perception),
                    social_conditioning: affects(&fusion.inputs.social_conditioning),
                };
                let topic = format!("/session/{token}/core");
                self.write(&topic, "affcore_msgs/msg/Core", t_ns, &message)?;
            }
            if let Some(m) = world.get::<RobotMood>(session.robot) {
                let message = ros2::Readout {
                    header: nico.clone(),
                    affect: ros2::Affect::of(m.affect),
                    neurons: neurons(world, m.network),
                };
                let topic = format!("/session/{token}/mood");
                self.write(&topic, "affcore_msgs/msg/Mood", t_ns, &message)?;
            }
        }
        Ok(())
    }

    /// Every offer made or answered since the last call (and a log line for
    /// each accepted one).
    fn record_offers(&mut self, world: &mut World, t_ns: u64) -> Result<()> {
        let names: HashMap<Entity, String> = world
            .query::<(Entity, &SessionName)>()
            .iter(world)
            .map(|(e, n)| (e, n.0.clone()))
            .collect();
        let mut offers = world.query::<&OfferMade>();
        let made: Vec<OfferMade> = offers.iter(world).copied().collect();
        for offer in made {
            let Some(name) = names.get(&offer.session) else {
                continue;
            };
            let key = (offer.session, offer.round);
            let round = ros2::count(offer.round);
            let token = topic_token(name);
            if self.offers.insert(key) {
                self.write(
                    &format!("/session/{token}/offer"),
                    "affcore_msgs/msg/Offer",
                    t_ns,
                    &ros2::Offer {
                        header: self.header(t_ns, format!("{token}/nico")),
                        round,
                        robot_share: offer.split.robot,
                        human_share: offer.split.participant,
                        participant_points: offer.split.participant_points(),
                    },
                )?;
            }
            if let Some(accepted) = offer.accepted
                && self.answers.insert(key)
            {
                self.write(
                    &format!("/session/{token}/response"),
                    "affcore_msgs/msg/Response",
                    t_ns,
                    &ros2::Response {
                        header: self.header(t_ns, format!("{token}/participant")),
                        round,
                        accepted,
                        human_share: offer.split.participant,
                    },
                )?;
                if accepted {
                    self.log(
                        t_ns,
                        LogLevel::Info,
                        &format!(
                            "{name}: offer {} accepted ({} points for the participant)",
                            offer.round,
                            offer.split.participant_points()
                        ),
                    )?;
                }
            }
        }
        Ok(())
    }

    /// Closes the current chunk and flushes it to the file.
    pub fn end_chunk(&mut self) -> Result<()> {
        match self.writer.as_mut() {
            Some(w) => w.flush().map_err(|error| RecordingError::Mcap {
                shown: self.shown(),
                error,
            }),
            None => Ok(()),
        }
    }

    /// Writes the joints' remaining motion and finishes the file: writes its summary, closes it and renames it
    /// into place. What the file holds (none without a file) names it
    /// relative to `out_dir` when inside it, else as `shown` displays it.
    pub fn finish(
        mut self,
        out_dir: &Path,
        shown: impl Fn(&Path) -> PathBuf,
    ) -> Result<Option<RecordingSummary>> {
        let written = self.record_joints(None);
        let (Some(mut writer), Some(path)) = (self.writer.take(), self.path.take()) else {
            return written.map(|()| None);
        };
        writer.finish().map_err(|error| RecordingError::Mcap {
            shown: path.display().to_string(),
            error,
        })?;
        let partial = partial_path(&path);
        sync_finished(writer)
            .and_then(|()| std::fs::rename(&partial, &path))
            .map_err(PathError::at(&path, "cannot write"))?;
        written?;
        let file = match path.strip_prefix(out_dir) {
            Ok(rel) => rel.display().to_string(),
            Err(_) => shown(&path).display().to_string(),
        };
        Ok(Some(RecordingSummary {
            file,
            messages: self.messages,
            channels: self.channels.len(),
            encoding: self.encoding,
        }))
    }
}

/// The name a session's topics go under: its id as one token of a ROS 2
/// name (rcl's rules: letters, digits and `_`, not starting with a digit,
/// no `__`), so that `ros2 bag play` and `ros2 topic echo` take them.
/// Every other character becomes `_` (`p00-baseline` records under
/// `/session/p00_baseline/`), repeated and outer underscores are dropped,
/// and an id that would start with a digit (or be empty) gets an `s` in
/// front. The `session` metadata record keeps the id and this name.
pub fn topic_token(session: &str) -> String {
    let mut token = String::with_capacity(session.len() + 1);
    for c in session.chars() {
        let c = if c.is_ascii_alphanumeric() { c } else { '_' };
        if !(c == '_' && (token.is_empty() || token.ends_with('_'))) {
            token.push(c);
        }
    }
    while token.ends_with('_') {
        token.pop();
    }
    if token.is_empty() || token.starts_with(|c: char| c.is_ascii_digit()) {
        token.insert(0, 's');
    }
    token
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    struct Section {
        epoch: Epoch,
    }

    fn epoch(toml_text: &str) -> Result<Epoch, String> {
        toml::from_str::<Section>(toml_text)
            .map(|s| s.epoch)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn an_epoch_is_read_from_a_toml_date_time_or_an_rfc_3339_string() {
        let default = epoch("epoch = 2020-01-01T00:00:00Z").expect("an epoch");
        assert_eq!(default, Epoch::DEFAULT);
        assert_eq!(
            epoch(r#"epoch = "2020-01-01T00:00:00Z""#).expect("an epoch"),
            default
        );
        // An offset east of UTC is earlier in UTC.
        let east = epoch("epoch = 2020-01-01T02:00:00+02:00").expect("an epoch");
        assert_eq!(east, default);
        let leap = epoch("epoch = 2024-02-29T12:34:56.000000789Z").expect("an epoch");
        assert_eq!(leap.unix_ns(), 1_709_210_096 * 1_000_000_000 + 789);
        assert_eq!(
            epoch("epoch = 1970-01-01T00:00:00Z")
                .expect("an epoch")
                .unix_ns(),
            0
        );
    }

    #[test]
    fn an_epoch_writes_as_rfc_3339_in_utc_and_reads_back() {
        for text in [
            "2020-01-01T00:00:00Z",
            "2024-02-29T23:59:59.000000001Z",
            "1999-12-31T12:00:00.5Z",
            "2036-06-30T00:00:00Z",
        ] {
            let at = epoch(&format!("epoch = {text}")).expect("an epoch");
            let written = at.to_string();
            assert_eq!(
                epoch(&format!("epoch = {written:?}")).expect("an epoch"),
                at,
                "{text}"
            );
        }
        assert_eq!(Epoch::DEFAULT.to_string(), "2020-01-01T00:00:00Z");
        let half = epoch("epoch = 1999-12-31T12:00:00.5Z").expect("an epoch");
        assert_eq!(half.to_string(), "1999-12-31T12:00:00.500000000Z");
        let east = epoch("epoch = 2020-06-01T00:30:00+05:30").expect("an epoch");
        assert_eq!(east.to_string(), "2020-05-31T19:00:00Z");
    }

    #[test]
    fn epochs_ros_time_cannot_stamp_are_refused_naming_the_value() {
        let before = epoch("epoch = 1969-12-31T23:59:59Z").expect_err("refused");
        assert!(
            before.contains("1969-12-31T23:59:59Z") && before.contains("out of range"),
            "{before}"
        );
        let after = epoch("epoch = 2037-06-01T00:00:00Z").expect_err("refused");
        assert!(
            after.contains("2037-06-01T00:00:00Z") && after.contains("2038-01-19"),
            "{after}"
        );
        // The latest epoch leaves a year of simulated time.
        assert!(epoch("epoch = 2037-01-18T00:00:00Z").is_ok());
        let local = epoch("epoch = 2020-01-01T00:00:00").expect_err("refused");
        assert!(
            local.contains("2020-01-01T00:00:00") && local.contains("offset"),
            "{local}"
        );
        let date = epoch("epoch = 2020-01-01").expect_err("refused");
        assert!(date.contains("not an offset date-time"), "{date}");
        let text = epoch(r#"epoch = "next tuesday""#).expect_err("refused");
        assert!(
            text.contains("next tuesday") && text.contains("RFC 3339"),
            "{text}"
        );
    }

    #[test]
    fn the_epoch_of_now_is_after_the_default_and_stampable() {
        let now = Epoch::now();
        assert!(now.unix_ns() > Epoch::DEFAULT.unix_ns());
        assert!(now.unix_ns() <= Epoch::LATEST_S * 1_000_000_000);
    }

    #[test]
    fn qos_profiles_are_rosbag2s_yaml_with_rcls_profiles_for_rosout_and_clock() {
        let data = offered_qos("/session/p00_baseline/mood");
        assert!(
            data.starts_with("- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n"),
            "{data}"
        );
        let rosout = offered_qos("/rosout");
        assert!(
            rosout.contains("depth: 1000") && rosout.contains("durability: 1"),
            "{rosout}"
        );
        assert!(rosout.contains("lifespan:\n    sec: 10\n"), "{rosout}");
        let clock = offered_qos("/clock");
        assert!(
            clock.contains("depth: 1\n") && clock.contains("reliability: 2"),
            "{clock}"
        );
        for profile in [data, rosout, clock] {
            assert_eq!(profile.lines().filter(|l| l.starts_with("- ")).count(), 1);
            assert!(profile.ends_with("avoid_ros_namespace_conventions: false"));
        }
    }

    #[test]
    fn session_ids_become_one_rcl_token() {
        for (id, token) in [
            ("p00-baseline", "p00_baseline"),
            ("p03_patient", "p03_patient"),
            ("--a--b--", "a_b"),
            ("7up", "s7up"),
            ("", "s"),
            ("émile", "mile"),
        ] {
            assert_eq!(topic_token(id), token, "{id}");
        }
    }
}
