//! Recording a run to MCAP, the log format of Foxglove and ROS 2 bags.
//!
//! Every message is JSON (schema encoding `jsonschema`, message encoding
//! `json`); Foxglove's own types (`foxglove.Log`, `foxglove.RawImage`) by
//! their exact schema names. Log and publish times are the simulated clock
//! (500 ms a chunk), so the same scenario and seed give the same file. Topics
//! per session `<id>` (the session's name, e.g. `p03-baseline`):
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/session/<id>/perception` | `affcore.Perception` | chunk kind, the winners' arousal-valence and their mean |
//! | `/session/<id>/memory` | `affcore.Memory` | the affective memory's read-out and size |
//! | `/session/<id>/core` | `affcore.Core` | the condition, the cores' BMUs this chunk, the clock |
//! | `/session/<id>/mood` | `affcore.Mood` | the mood's read-out and size |
//! | `/session/<id>/offer` | `affcore.Offer` | round, shares, points |
//! | `/session/<id>/response` | `affcore.Response` | round, accepted |
//! | `/session/<id>/nico/motion/setAngle` | `nicomsg/sff` | joint, degrees, fraction of max speed |
//! | `/session/<id>/nico/faceExpression/sendFaceExpression` | `nicomsg/s` | preset |
//! | `/session/<id>/nico/text_to_speech/say` | `nicomsg/SayText` | text, language, pitch, speed |
//! | `/session/<id>/nico/face/image` | `foxglove.RawImage` | the LED matrices, mono8 |
//! | `/log` | `foxglove.Log` | the engine's log lines |
//!
//! Metadata records: `run` (seed, scenario, version, engine) and one
//! `session` record per session (its name and condition); the scenario file
//! is attached. Chunks are LZ4-compressed and closed and flushed after every
//! simulated chunk, so a run that is killed leaves a file readable up to its
//! last chunk; a run that fails with an error still finishes the file.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use affcore_components::Real;
use affcore_components::ecs::GwrNetwork;
use affcore_components::nico::{FacePreset, NicoCommand, face_image};
use affcore_components::perception::Chunk;
use affcore_components::session::{
    AffectiveMemory, Cores, Engaged, InteractionClock, MoodFusion, OfferMade, Perception,
    RobotMood, Session, SessionName,
};
use affcore_systems::nico::NicoEvent;
use anyhow::{Context, Result};
use bevy_ecs::prelude::{Entity, World};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// The `[recording]` section of a scenario: record the sessions of the
/// run's study to MCAP.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RecordingSpec {
    /// The file, relative to the study's output folder.
    #[serde(default = "default_file")]
    pub file: PathBuf,
    /// Whether each face command also records the LED face as an image.
    #[serde(default = "yes")]
    pub face_images: bool,
}

fn default_file() -> PathBuf {
    PathBuf::from("recording.mcap")
}
fn yes() -> bool {
    true
}

impl Default for RecordingSpec {
    fn default() -> Self {
        RecordingSpec {
            file: default_file(),
            face_images: true,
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

/// The JSON schemas of the channels, by schema name.
fn schema(name: &str) -> Value {
    let time = json!({"type": "object", "properties": {
        "sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}}});
    let av = json!({"type": ["array", "null"], "items": {"type": "number"}});
    let props = match name {
        "foxglove.Log" => json!({
            "timestamp": time, "level": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5]},
            "message": {"type": "string"}, "name": {"type": "string"},
            "file": {"type": "string"}, "line": {"type": "integer", "minimum": 0}}),
        "foxglove.RawImage" => json!({
            "timestamp": time, "frame_id": {"type": "string"},
            "width": {"type": "integer"}, "height": {"type": "integer"},
            "encoding": {"type": "string"}, "step": {"type": "integer"},
            "data": {"type": "string", "contentEncoding": "base64"}}),
        "affcore.Perception" => json!({
            "chunk": {"type": "string", "enum": ["feature", "missing", "ended"]},
            "arousal": {"type": ["number", "null"]}, "valence": {"type": ["number", "null"]},
            "winners": {"type": "array", "items": av}}),
        "affcore.Memory" | "affcore.Mood" => json!({
            "arousal": {"type": ["number", "null"]}, "valence": {"type": ["number", "null"]},
            "neurons": {"type": "integer"}}),
        "affcore.Core" => json!({
            "condition": {"type": "string"}, "clock": {"type": "integer"},
            "time_perception": {"type": "array", "items": av},
            "social_conditioning": {"type": "array", "items": av}}),
        "affcore.Offer" => json!({
            "round": {"type": "integer"}, "robot_share": {"type": "number"},
            "human_share": {"type": "number"}, "participant_points": {"type": "integer"}}),
        "affcore.Response" => json!({
            "round": {"type": "integer"}, "accepted": {"type": "boolean"},
            "human_share": {"type": "number"}}),
        "nicomsg/sff" => json!({
            "param1": {"type": "string"}, "param2": {"type": "number"},
            "param3": {"type": "number", "minimum": 0, "maximum": 1}}),
        "nicomsg/s" => json!({"param1": {"type": "string"}}),
        "nicomsg/SayText" => json!({
            "text": {"type": "string"}, "language": {"type": "string"},
            "pitch": {"type": "number"}, "speed": {"type": "number"},
            "blocking": {"type": "boolean"}}),
        _ => json!({}),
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

fn stamp(t_ns: u64) -> Value {
    json!({"sec": t_ns / 1_000_000_000, "nsec": t_ns % 1_000_000_000})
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

/// An open recording.
pub struct Recorder {
    writer: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, (u16, u32)>,
    offers: HashSet<(Entity, usize)>,
    answers: HashSet<(Entity, usize)>,
    messages: u64,
    face_images: bool,
}

const SCHEMAS: [&str; 11] = [
    "foxglove.Log",
    "foxglove.RawImage",
    "affcore.Perception",
    "affcore.Memory",
    "affcore.Mood",
    "affcore.Core",
    "affcore.Offer",
    "affcore.Response",
    "nicomsg/sff",
    "nicomsg/s",
    "nicomsg/SayText",
];

impl Recorder {
    /// Creates the file, writes the run's metadata and attaches the
    /// scenario.
    ///
    /// The recording is written to `PATH.partial` and renamed to `path` by
    /// [`Recorder::finish`], so an earlier recording at `path` stays whole
    /// until the new one is; an interrupted one opens after
    /// `affcore recover PATH.partial`.
    pub fn create(path: &Path, info: &RunInfo, face_images: bool) -> Result<Recorder> {
        crate::io::output::check_writable(path)?;
        if let Some(parent) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("{}: cannot create the folder", parent.display()))?;
        }
        let partial = partial_path(path);
        let file = File::create(&partial)
            .with_context(|| format!("{}: cannot create the recording", partial.display()))?;
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .profile("")
            .library(format!("affcore {}", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(1 << 20));
        let mut writer = options
            .create(BufWriter::new(file))
            .with_context(|| format!("{}: cannot start the recording", path.display()))?;
        let err = |e: mcap::McapError| anyhow::anyhow!("{}: {e}", path.display());
        let metadata = BTreeMap::from([
            ("seed".to_owned(), info.seed.to_string()),
            ("scenario".to_owned(), info.scenario.clone()),
            ("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned()),
            ("engine".to_owned(), "affcore".to_owned()),
            ("clock".to_owned(), "simulated, 500 ms per chunk".to_owned()),
        ]);
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "run".to_owned(),
                metadata,
            })
            .map_err(err)?;
        writer
            .attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: info.source.0.clone(),
                media_type: "application/toml".to_owned(),
                data: std::borrow::Cow::Borrowed(info.source.1.as_bytes()),
            })
            .map_err(err)?;
        let mut schemas = HashMap::new();
        for name in SCHEMAS {
            let data = serde_json::to_vec(&schema(name))?;
            let id = writer.add_schema(name, "jsonschema", &data).map_err(err)?;
            schemas.insert(name, id);
        }
        Ok(Recorder {
            writer,
            path: path.to_owned(),
            schemas,
            channels: HashMap::new(),
            offers: HashSet::new(),
            answers: HashSet::new(),
            messages: 0,
            face_images,
        })
    }

    fn err(&self, e: mcap::McapError) -> anyhow::Error {
        anyhow::anyhow!("{}: {e}", self.path.display())
    }

    /// Writes `value` on `topic` (schema `schema`) at `t_ns`.
    pub fn json(
        &mut self,
        topic: &str,
        schema: &'static str,
        t_ns: u64,
        value: &Value,
    ) -> Result<()> {
        let channel = match self.channels.get_mut(topic) {
            Some(c) => c,
            None => {
                let schema_id = self.schemas.get(schema).copied().unwrap_or(0);
                let id = self
                    .writer
                    .add_channel(schema_id, topic, "json", &BTreeMap::new())
                    .map_err(|e| anyhow::anyhow!("{}: {e}", self.path.display()))?;
                self.channels.entry(topic.to_owned()).or_insert((id, 0))
            }
        };
        let (id, sequence) = *channel;
        channel.1 += 1;
        let data = serde_json::to_vec(value)?;
        self.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: id,
                    sequence,
                    log_time: t_ns,
                    publish_time: t_ns,
                },
                &data,
            )
            .map_err(|e| anyhow::anyhow!("{}: {e}", self.path.display()))?;
        self.messages += 1;
        Ok(())
    }

    /// An engine log line on `/log` (level 2 = INFO, 3 = WARNING).
    pub fn log(&mut self, t_ns: u64, level: u8, message: &str) -> Result<()> {
        self.json(
            "/log",
            "foxglove.Log",
            t_ns,
            &json!({"timestamp": stamp(t_ns), "level": level, "message": message,
                    "name": "affcore", "file": "", "line": 0}),
        )
    }

    /// A `session` metadata record.
    pub fn session(&mut self, name: &str, fields: &[(&str, String)]) -> Result<()> {
        let mut metadata = BTreeMap::from([("session".to_owned(), name.to_owned())]);
        for (k, v) in fields {
            metadata.insert((*k).to_owned(), v.clone());
        }
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: "session".to_owned(),
                metadata,
            })
            .map_err(|e| self.err(e))
    }

    /// A NICO command of session `name` (and, for a face, its image).
    pub fn nico(&mut self, name: &str, event: &NicoEvent) -> Result<()> {
        let topic = format!(
            "/session/{name}/nico{}",
            event.command.topic().trim_start_matches("/nico")
        );
        let message = crate::io::nico::message_json(&event.command);
        self.json(&topic, event.command.ros_type(), event.t_ns, &message)?;
        if self.face_images
            && let NicoCommand::Face(face) = &event.command
            && let Some(preset) = FacePreset::ALL.iter().find(|p| p.name() == face.param1)
        {
            let (w, h, pixels) = face_image(*preset, 8);
            self.json(
                &format!("/session/{name}/nico/face/image"),
                "foxglove.RawImage",
                event.t_ns,
                &json!({"timestamp": stamp(event.t_ns), "frame_id": "nico_face",
                        "width": w, "height": h, "encoding": "mono8", "step": w,
                        "data": base64(&pixels)}),
            )?;
        }
        Ok(())
    }

    /// Records every named session that is live (its robot is in it) after
    /// a chunk at `t_ns`: perception, memory, cores and mood; and every
    /// offer made or answered since the last call.
    pub fn record_tick<F: Real>(&mut self, world: &mut World, t_ns: u64) -> Result<()> {
        self.record_sessions::<F>(world, t_ns)?;
        self.record_offers(world, t_ns)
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
            world
                .get::<GwrNetwork<F>>(network)
                .and_then(|n| n.network())
                .map_or(0, |n| n.len())
        };
        for (_, session, name, clock) in &live {
            let mut messages: Vec<(&'static str, &'static str, Value)> = Vec::new();
            if let Some(p) = world.get::<Perception<F>>(session.user) {
                let mean = p
                    .percept
                    .mean_affect()
                    .filter(|_| p.chunk == Chunk::Feature);
                messages.push((
                    "perception",
                    "affcore.Perception",
                    json!({"chunk": match p.chunk {
                            Chunk::Feature => "feature", Chunk::Missing => "missing",
                            Chunk::Ended => "ended" },
                           "arousal": mean.map(|m| m[0]), "valence": mean.map(|m| m[1]),
                           "winners": if p.chunk == Chunk::Feature { p.percept.affect.clone() } else { Vec::new() }}),
                ));
            }
            if let Some(m) = world.get::<AffectiveMemory>(session.user) {
                messages.push((
                    "memory",
                    "affcore.Memory",
                    json!({"arousal": m.affect.map(|a| a[0]), "valence": m.affect.map(|a| a[1]),
                           "neurons": neurons(world, m.network)}),
                ));
            }
            if let (Some(cores), Some(fusion)) = (
                world.get::<Cores<F>>(session.robot),
                world.get::<MoodFusion>(session.robot),
            ) {
                messages.push((
                    "core",
                    "affcore.Core",
                    json!({"condition": cores.condition.name(), "clock": clock,
                           "time_perception": fusion.inputs.time_perception,
                           "social_conditioning": fusion.inputs.social_conditioning}),
                ));
            }
            if let Some(m) = world.get::<RobotMood>(session.robot) {
                messages.push((
                    "mood",
                    "affcore.Mood",
                    json!({"arousal": m.affect.map(|a| a[0]), "valence": m.affect.map(|a| a[1]),
                           "neurons": neurons(world, m.network)}),
                ));
            }
            for (kind, schema, value) in messages {
                self.json(&format!("/session/{name}/{kind}"), schema, t_ns, &value)?;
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
            if self.offers.insert(key) {
                self.json(
                    &format!("/session/{name}/offer"),
                    "affcore.Offer",
                    t_ns,
                    &json!({"round": offer.round, "robot_share": offer.split.robot,
                            "human_share": offer.split.participant,
                            "participant_points": offer.split.participant_points()}),
                )?;
            }
            if let Some(accepted) = offer.accepted
                && self.answers.insert(key)
            {
                self.json(
                    &format!("/session/{name}/response"),
                    "affcore.Response",
                    t_ns,
                    &json!({"round": offer.round, "accepted": accepted,
                            "human_share": offer.split.participant}),
                )?;
                if accepted {
                    self.log(
                        t_ns,
                        2,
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
        self.writer.flush().map_err(|e| self.err(e))
    }

    /// Writes the summary, closes the file and renames it into place; the
    /// summary names it relative to `out_dir` when inside it, else as
    /// `shown` displays it.
    pub fn finish(
        mut self,
        out_dir: &Path,
        shown: impl Fn(&Path) -> PathBuf,
    ) -> Result<RecordingSummary> {
        self.writer.finish().map_err(|e| self.err(e))?;
        let partial = partial_path(&self.path);
        sync_finished(self.writer)
            .and_then(|()| std::fs::rename(&partial, &self.path))
            .with_context(|| format!("{}: cannot write", self.path.display()))?;
        let file = match self.path.strip_prefix(out_dir) {
            Ok(rel) => rel.display().to_string(),
            Err(_) => shown(&self.path).display().to_string(),
        };
        Ok(RecordingSummary {
            file,
            messages: self.messages,
            channels: self.channels.len(),
        })
    }
}
