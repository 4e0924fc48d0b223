//! NICO output around the system: the `[nico]` scenario section, the joint
//! limits file, and the JSON-lines command sink that a bridge to the robot
//! reads.
//!
//! The limits file has the shape of the NICO software's motor
//! configuration (`nico_humanoid_upper.json`): `motors.<joint>.angle_limit`
//! = [lower, upper] in degrees; other fields are ignored, so the robot's own
//! file can be named instead of the copy in `config/`.
//!
//! The sink writes one JSON object per command and line:
//! `{"t_ns": 4500000000, "session": "p03-baseline", "topic":
//! "/nico/text_to_speech/say", "type": "nicomsg/SayText", "msg": {...}}`,
//! `msg` holding exactly the fields of the ROS message or service request.

use crate::error::{SettingError, refuse};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use affcore_components::nico::{Face, Gestures, JointLimits, NicoCommand, NicoConfig, NicoError};
use affcore_systems::nico::NicoEvent;
use serde::{Deserialize, Serialize};

/// The built-in joint limits (`config/nico-joint-limits.json`).
pub const DEFAULT_LIMITS: &str = include_str!("../../config/nico-joint-limits.json");

/// The `[nico]` section of a scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct NicoSpec {
    /// The joint limits file, relative to the scenario (default: the
    /// built-in copy of NICO's default configuration).
    pub limits: Option<PathBuf>,
    /// Where commands go besides the recording: a file (relative to the
    /// output folder) or `-` for standard output; none by default.
    pub sink: Option<String>,
    /// The face: `{ mode = "fixed", preset = "happiness" }` (the paper: the
    /// same in every condition) or `{ mode = "mood" }`.
    pub face: Face,
    /// Head gestures: `fixed` or `mood`.
    pub gestures: Gestures,
    /// Speech language.
    pub language: String,
    /// Speech pitch shift in octaves.
    pub pitch: f64,
    /// Speech speed factor.
    pub speed: f64,
}

impl Default for NicoSpec {
    fn default() -> Self {
        let c = NicoConfig::default();
        NicoSpec {
            limits: None,
            sink: None,
            face: c.face,
            gestures: c.gestures,
            language: c.language,
            pitch: c.pitch,
            speed: c.speed,
        }
    }
}

impl NicoSpec {
    /// The output system's settings.
    pub fn config(&self) -> NicoConfig {
        NicoConfig {
            face: self.face,
            gestures: self.gestures,
            language: self.language.clone(),
            pitch: self.pitch,
            speed: self.speed,
        }
    }

    /// Checks the numbers; errors name the field and the value.
    pub fn validate(&self) -> Result<(), SettingError> {
        if !(self.pitch.is_finite() && (-2.0..=2.0).contains(&self.pitch)) {
            refuse!(
                "nico.pitch",
                "field `nico.pitch` = {}: must lie in [-2, 2] octaves",
                self.pitch
            );
        }
        if !(self.speed.is_finite() && self.speed > 0.0 && self.speed <= 4.0) {
            refuse!(
                "nico.speed",
                "field `nico.speed` = {}: must lie in (0, 4]",
                self.speed
            );
        }
        if self.language.trim().is_empty() {
            refuse!("nico.language", "field `nico.language` is empty");
        }
        Ok(())
    }

    /// Loads the joint limits (`dir`: the scenario's folder).
    pub fn load_limits(&self, dir: &Path) -> Result<Arc<JointLimits>> {
        Ok(Arc::new(match &self.limits {
            Some(file) => {
                let path = dir.join(file);
                let text = crate::resources::read_whole_string(&path).map_err(|source| {
                    NicoFileError::Io {
                        shown: path.display().to_string(),
                        what: "cannot read the joint limits",
                        source,
                    }
                })?;
                parse_limits(&text, &path.display().to_string())?
            }
            None => parse_limits(DEFAULT_LIMITS, "<built-in nico-joint-limits.json>")?,
        }))
    }
}

/// Why NICO's joint limits or its command sink were refused. Each message
/// names the file, and for a limit the field and the value.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NicoFileError {
    /// The file cannot be read, created or written.
    #[error("{shown}: {what}")]
    Io {
        /// The file (or `standard output`).
        shown: String,
        /// What could not be done.
        what: &'static str,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The limits file is not JSON of a motor configuration's shape.
    #[error("{shown}: not a motor configuration")]
    Format {
        /// The file.
        shown: String,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A field of the limits is missing or out of range.
    #[error("{shown}: {message}")]
    Invalid {
        /// The file.
        shown: String,
        /// The field (`motors.head_z.angle_limit`).
        field: String,
        /// What is wrong, with the value.
        message: String,
    },
}

fn invalid(source: &str, field: String, message: String) -> NicoFileError {
    NicoFileError::Invalid {
        shown: source.to_owned(),
        field,
        message,
    }
}

type Result<T, E = NicoFileError> = std::result::Result<T, E>;

#[derive(Deserialize)]
struct MotorConfig {
    motors: Option<BTreeMap<String, serde_json::Value>>,
}

/// Parses a limits file; errors name `source`, the field and the value.
pub fn parse_limits(text: &str, source: &str) -> Result<JointLimits> {
    let config: MotorConfig = serde_json::from_str(text).map_err(|e| NicoFileError::Format {
        shown: source.to_owned(),
        source: e,
    })?;
    let Some(motors) = config.motors else {
        return Err(invalid(
            source,
            "motors".to_owned(),
            "field `motors` is missing".to_owned(),
        ));
    };
    let mut limits = Vec::with_capacity(motors.len());
    for (joint, motor) in &motors {
        let limit = &motor["angle_limit"];
        let pair = limit
            .as_array()
            .filter(|a| a.len() == 2)
            .and_then(|a| Some((a[0].as_f64()?, a[1].as_f64()?)));
        let Some((lo, hi)) = pair else {
            return Err(invalid(
                source,
                format!("motors.{joint}.angle_limit"),
                format!(
                    "field `motors.{joint}.angle_limit` = {limit}: must be [lower, upper] in \
                     degrees"
                ),
            ));
        };
        limits.push((joint.clone(), lo, hi));
    }
    JointLimits::new(limits).map_err(|e| match e {
        NicoError::BadLimit { joint, lo, hi } => invalid(
            source,
            format!("motors.{joint}.angle_limit"),
            format!(
                "field `motors.{joint}.angle_limit` = [{lo}, {hi}]: must be a finite interval, \
                 lower first"
            ),
        ),
        NicoError::MissingJoint(joint) => invalid(
            source,
            format!("motors.{joint}"),
            format!("field `motors.{joint}` is missing: the output system moves it"),
        ),
        other => invalid(source, "motors".to_owned(), other.to_string()),
    })
}

/// The ROS message of a command, as JSON.
pub fn message_json(command: &NicoCommand) -> serde_json::Value {
    let value = match command {
        NicoCommand::SetAngle(m) => serde_json::to_value(m),
        NicoCommand::Face(m) => serde_json::to_value(m),
        NicoCommand::Say(m) => serde_json::to_value(m),
    };
    value.unwrap_or(serde_json::Value::Null)
}

#[derive(Serialize)]
struct SinkLine<'a> {
    t_ns: u64,
    session: &'a str,
    topic: &'static str,
    #[serde(rename = "type")]
    ros_type: &'static str,
    msg: serde_json::Value,
}

/// The JSON-lines command sink.
pub struct CommandSink {
    out: Box<dyn Write + Send>,
    name: String,
    lines: usize,
}

impl CommandSink {
    /// `-` is standard output; anything else a file in `out_dir`.
    pub(crate) fn open(target: &str, out_dir: &Path) -> Result<CommandSink> {
        CommandSink::open_with(target, out_dir, false)
    }

    /// The same, a file appended to (a live study's, which goes on over
    /// several runs of the server).
    pub(crate) fn open_appending(target: &str, out_dir: &Path) -> Result<CommandSink> {
        CommandSink::open_with(target, out_dir, true)
    }

    fn open_with(target: &str, out_dir: &Path, append: bool) -> Result<CommandSink> {
        if target == "-" {
            return Ok(CommandSink {
                out: Box::new(std::io::stdout()),
                name: "standard output".to_owned(),
                lines: 0,
            });
        }
        let path = out_dir.join(target);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|source| NicoFileError::Io {
                shown: parent.display().to_string(),
                what: "cannot create the folder",
                source,
            })?;
        }
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .append(append)
            .truncate(!append)
            .open(&path);
        let file = file.map_err(|source| NicoFileError::Io {
            shown: path.display().to_string(),
            what: "cannot create the command sink",
            source,
        })?;
        Ok(CommandSink {
            out: Box::new(std::io::BufWriter::new(file)),
            name: path.display().to_string(),
            lines: 0,
        })
    }

    /// A sink writing to `out`, named `name` in its errors (a pipe, a
    /// socket; the tests' failing writers).
    pub fn to_writer(out: Box<dyn Write + Send>, name: &str) -> CommandSink {
        CommandSink {
            out,
            name: name.to_owned(),
            lines: 0,
        }
    }

    /// Writes one command of session `session`.
    pub fn write(&mut self, session: &str, event: &NicoEvent) -> Result<()> {
        let line = SinkLine {
            t_ns: event.t_ns,
            session,
            topic: event.command.topic(),
            ros_type: event.command.ros_type(),
            msg: message_json(&event.command),
        };
        serde_json::to_writer(&mut self.out, &line)
            .map_err(std::io::Error::from)
            .and_then(|()| self.out.write_all(b"\n"))
            .map_err(|source| NicoFileError::Io {
                shown: self.name.clone(),
                what: "cannot write",
                source,
            })?;
        self.lines += 1;
        Ok(())
    }

    /// Flushes what was written (after every chunk, so a bridge sees the
    /// commands as they are made).
    pub(crate) fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(|source| NicoFileError::Io {
            shown: self.name.clone(),
            what: "cannot write",
            source,
        })
    }

    /// Lines written.
    pub fn lines(&self) -> usize {
        self.lines
    }
}
