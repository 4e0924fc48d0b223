//! Reading a recording back: every message of a finished recording (either
//! encoding, [`crate::io::recording`]) decoded into JSON values, with the
//! file's metadata records. Python's `affcore.read_recording` builds its
//! DataFrames from this.
//!
//! A ROS 2 message is decoded by the engine's own definition of its type
//! ([`ros2::decode`]), after the recording's schema is checked to be that
//! definition, so that a recording written by another version of the
//! engine is refused rather than misread.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::io::ros2;

/// One message, decoded.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Message {
    /// Its channel's topic.
    pub topic: String,
    /// Its schema's name (`affcore_msgs/msg/Mood`, `foxglove.Log`, ...).
    pub schema: String,
    /// Nanoseconds since 1970 (the recording's epoch plus the simulated
    /// clock).
    pub log_time: u64,
    /// The message as JSON (as the JSON encoding writes it).
    pub body: Value,
}

/// A recording's messages (in log-time order, as the file holds them) and
/// its metadata records (`run`, one `session` per session), by name.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Messages {
    /// The messages of the topics asked for.
    pub messages: Vec<Message>,
    /// Every metadata record's map, by the record's name, in file order.
    pub metadata: BTreeMap<String, Vec<BTreeMap<String, String>>>,
}

/// Why a recording could not be read back.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadError {
    /// The file could not be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// Not a finished MCAP file.
    #[error(
        "{}: not a finished MCAP recording ({what}); `affcore recover` rebuilds one that was cut off",
        path.display()
    )]
    NotFinished {
        /// The file.
        path: PathBuf,
        /// What the reader found.
        what: String,
    },
    /// A message that does not decode as its channel says.
    #[error("{}: message {index} on {topic} ({schema}): {what}", path.display())]
    Message {
        /// The file.
        path: PathBuf,
        /// Its place among the file's messages (from 0).
        index: usize,
        /// Its topic.
        topic: String,
        /// Its schema's name.
        schema: String,
        /// What is wrong.
        what: String,
    },
}

/// Reads every message of the recording at `path` whose topic is in
/// `topics` (every topic for `None`), decoded, and its metadata.
pub fn read(path: &Path, topics: Option<&[String]>) -> Result<Messages, ReadError> {
    let bytes = crate::resources::read_whole(path).map_err(|error| ReadError::Io {
        path: path.to_owned(),
        error,
    })?;
    let not_finished = |what: String| ReadError::NotFinished {
        path: path.to_owned(),
        what,
    };
    let summary = mcap::read::Summary::read(&bytes)
        .map_err(|e| not_finished(e.to_string()))?
        .ok_or_else(|| not_finished("it has no summary".to_owned()))?;
    let mut metadata: BTreeMap<String, Vec<BTreeMap<String, String>>> = BTreeMap::new();
    for index in &summary.metadata_indexes {
        let record =
            mcap::read::metadata(&bytes, index).map_err(|e| not_finished(e.to_string()))?;
        metadata
            .entry(record.name)
            .or_default()
            .push(record.metadata);
    }
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| not_finished(e.to_string()))?;
    let mut messages = Vec::new();
    // Each schema is checked against the engine's definition once.
    let mut checked: HashMap<u16, bool> = HashMap::new();
    for (index, message) in stream.enumerate() {
        let message = message.map_err(|e| not_finished(e.to_string()))?;
        let topic = &message.channel.topic;
        if topics.is_some_and(|wanted| !wanted.iter().any(|t| t == topic)) {
            continue;
        }
        let schema = message.channel.schema.as_ref();
        let name = schema.map_or_else(String::new, |s| s.name.clone());
        let bad = |what: String| ReadError::Message {
            path: path.to_owned(),
            index,
            topic: topic.clone(),
            schema: name.clone(),
            what,
        };
        let body = match (message.channel.message_encoding.as_str(), schema) {
            ("cdr", Some(schema)) if schema.encoding == "ros2msg" => {
                let ours = *checked.entry(schema.id).or_insert_with(|| {
                    ros2::ros2msg_schema(&schema.name)
                        .as_deref()
                        .map(str::as_bytes)
                        == Some(&schema.data[..])
                });
                if !ours {
                    return Err(bad(
                        "its schema is not this engine's definition of the type (a recording of another version?)"
                            .to_owned(),
                    ));
                }
                ros2::decode(&schema.name, &message.data).map_err(|e| bad(e.to_string()))?
            }
            ("json", _) => {
                serde_json::from_slice(&message.data).map_err(|e| bad(format!("not JSON: {e}")))?
            }
            (encoding, _) => {
                return Err(bad(format!(
                    "message encoding {encoding:?} with schema encoding {:?}, which affcore does not write",
                    schema.map_or("", |s| s.encoding.as_str())
                )));
            }
        };
        messages.push(Message {
            topic: topic.clone(),
            schema: name,
            log_time: message.log_time,
            body,
        });
    }
    Ok(Messages { messages, metadata })
}
