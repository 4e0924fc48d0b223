//! Recovering an interrupted MCAP recording.
//!
//! A recording is written chunk by chunk (LZ4, about 1 MiB each, flushed at
//! the end of every simulated chunk of a session); its summary (indexes and
//! statistics) and footer come only when the run finishes. A run killed
//! before that leaves a file that ends inside a chunk and has no footer: the
//! official readers' default mode looks for the footer and finds none.
//! [`recover`] reads such a file from the start, keeps every record up to
//! the last complete chunk whose CRC checks (the header, metadata,
//! attachments, schemas, channels and the messages of those chunks), and
//! writes them as a complete recording with its summary, which every reader
//! opens.

use crate::error::PathError;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::Record;
use serde::Serialize;

use crate::io::output::{OutputError, check_writable, fresh_beside};

/// Why a recording cannot be recovered. Each message names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecoverError {
    /// A file cannot be read, created or written.
    #[error(transparent)]
    Io(#[from] PathError),
    /// The input does not start as an MCAP file does.
    #[error(
        "{}: not an MCAP recording (it does not start with the MCAP magic bytes)",
        path.display()
    )]
    NotMcap {
        /// The input.
        path: PathBuf,
    },
    /// The output is the input.
    #[error("{}: the recovered copy must go to another file than the input", path.display())]
    SameFile {
        /// The output.
        path: PathBuf,
    },
    /// The output exists and replacing it was not asked for.
    #[error("{}: exists; choose another output or pass --force to replace it", path.display())]
    Exists {
        /// The output.
        path: PathBuf,
    },
    /// The output is where a file cannot go.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The records read cannot make a recording.
    #[error("{}: cannot recover", path.display())]
    Unrecoverable {
        /// The input.
        path: PathBuf,
        /// Why.
        #[source]
        source: Box<RecoverError>,
    },
    /// The file has no MCAP header record, or another record comes first.
    #[error("{0}")]
    NoHeader(&'static str),
    /// The MCAP writer failed.
    #[error("{}: {error}", path.display())]
    Mcap {
        /// The output.
        path: PathBuf,
        /// The writer's error.
        error: mcap::McapError,
    },
}

type Result<T, E = RecoverError> = std::result::Result<T, E>;

/// What [`recover`] kept.
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct Recovered {
    /// The recovered file.
    pub file: PathBuf,
    /// Messages kept.
    pub messages: u64,
    /// Channels kept.
    pub channels: u64,
    /// Whether the input was already complete (it ended with its footer).
    pub complete: bool,
    /// Where reading stopped, when the input was cut off or damaged.
    pub stopped: Option<String>,
}

/// The default name of the recovered copy of `input`: without its
/// `.partial` suffix, or `NAME.recovered.mcap`.
pub fn default_output(input: &Path) -> PathBuf {
    let name = input.file_name().unwrap_or_default().to_string_lossy();
    match name.strip_suffix(".partial") {
        Some(stem) if !stem.is_empty() => input.with_file_name(stem),
        _ => {
            let stem = name.strip_suffix(".mcap").unwrap_or(&name);
            input.with_file_name(format!("{stem}.recovered.mcap"))
        }
    }
}

/// Reads the recording `input` (complete, cut off or damaged at the end)
/// and writes what it holds up to its last complete chunk to `output` as a
/// complete recording. `output` must not exist unless `replace`.
pub fn recover(input: &Path, output: &Path, replace: bool) -> Result<Recovered> {
    let bytes = crate::resources::read_whole(input).map_err(PathError::at(input, "cannot read"))?;
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(RecoverError::NotMcap {
            path: input.to_owned(),
        });
    }
    if same_file(input, output) {
        return Err(RecoverError::SameFile {
            path: output.to_owned(),
        });
    }
    if output.exists() && !replace {
        return Err(RecoverError::Exists {
            path: output.to_owned(),
        });
    }
    check_writable(output)?;
    let tmp = fresh_beside(output);
    let result = copy_records(&bytes, &tmp, output);
    match result {
        Ok(recovered) => {
            std::fs::rename(&tmp, output).map_err(PathError::at(output, "cannot write"))?;
            Ok(recovered)
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(RecoverError::Unrecoverable {
                path: input.to_owned(),
                source: Box::new(e),
            })
        }
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

fn copy_records(bytes: &[u8], tmp: &Path, output: &Path) -> Result<Recovered> {
    let err = |error: mcap::McapError| RecoverError::Mcap {
        path: output.to_owned(),
        error,
    };
    let file = std::fs::File::create(tmp).map_err(PathError::at(tmp, "cannot create"))?;
    let reader = mcap::read::LinearReader::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .map_err(err)?;
    let mut copy = Copy {
        writer: None,
        file: Some(file),
        messages: 0,
        channels: 0,
    };
    let (mut complete, mut stopped) = (false, None);
    for record in reader {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                stopped = Some(e.to_string());
                break;
            }
        };
        if copy.writer.is_none() && !matches!(record, Record::Header(_)) {
            return Err(RecoverError::NoHeader(
                "the first record is not the MCAP header",
            ));
        }
        match record {
            // A chunk counts only whole: every record in it read and its
            // CRC checked before any is copied.
            Record::Chunk { header, data } => {
                let inner: Result<Vec<Record<'_>>, _> =
                    match mcap::read::ChunkReader::new(header, &data) {
                        Ok(r) => r.map(|r| r.map(Record::into_owned)).collect(),
                        Err(e) => Err(e),
                    };
                match inner {
                    Ok(records) => {
                        for r in records {
                            copy.record(r).map_err(err)?;
                        }
                    }
                    Err(e) => {
                        stopped = Some(format!("a damaged chunk: {e}"));
                        break;
                    }
                }
            }
            // The data section ended: the file was complete.
            Record::DataEnd(_) | Record::Footer(_) => {
                complete = true;
                break;
            }
            other => copy.record(other).map_err(err)?,
        }
    }
    let Some(mut w) = copy.writer else {
        return Err(RecoverError::NoHeader(
            "no MCAP header record: nothing to recover",
        ));
    };
    w.finish().map_err(err)?;
    crate::io::recording::sync_finished(w).map_err(PathError::at(tmp, "cannot write"))?;
    Ok(Recovered {
        file: output.to_owned(),
        messages: copy.messages,
        channels: copy.channels,
        complete,
        stopped,
    })
}

/// The recovered recording as it is written.
struct Copy {
    writer: Option<mcap::Writer<BufWriter<std::fs::File>>>,
    /// The output file until the header opens the writer.
    file: Option<std::fs::File>,
    messages: u64,
    channels: u64,
}

impl Copy {
    /// Copies one record (indexes and statistics are written anew).
    fn record(&mut self, record: Record<'_>) -> Result<(), mcap::McapError> {
        // The header comes first; it carries the profile and library.
        if let Record::Header(h) = &record {
            if let Some(f) = self.file.take() {
                let w = mcap::WriteOptions::new()
                    .compression(Some(mcap::Compression::Lz4))
                    .profile(&h.profile)
                    .library(&h.library)
                    .chunk_size(Some(1 << 20))
                    .create(BufWriter::new(f))?;
                self.writer = Some(w);
            }
            return Ok(());
        }
        let Some(w) = self.writer.as_mut() else {
            // Not reached: the caller copies nothing before the header.
            return Ok(());
        };
        match record {
            Record::Schema { header, data } => {
                w.add_schema_with_id(header.id, &header.name, &header.encoding, &data)?;
            }
            Record::Channel(c) => {
                w.add_channel_with_id(
                    c.id,
                    c.schema_id,
                    &c.topic,
                    &c.message_encoding,
                    &c.metadata,
                )?;
                self.channels += 1;
            }
            Record::Message { header, data } => {
                w.write_to_known_channel(&header, &data)?;
                self.messages += 1;
            }
            Record::Metadata(m) => w.write_metadata(&m)?,
            Record::Attachment { header, data, .. } => w.attach(&mcap::Attachment {
                log_time: header.log_time,
                create_time: header.create_time,
                name: header.name,
                media_type: header.media_type,
                data,
            })?,
            _ => {}
        }
        Ok(())
    }
}
