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
use std::io::{BufWriter, Seek, Write};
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
    let file = std::fs::File::create(tmp).map_err(PathError::at(tmp, "cannot create"))?;
    let (sink, mut recovered) = copy_into(bytes, BufWriter::new(file), output)?;
    sink.into_inner()
        .map_err(|e| e.into_error())
        .and_then(|f| f.sync_all())
        .map_err(PathError::at(tmp, "cannot write"))?;
    recovered.file = output.to_owned();
    Ok(recovered)
}

/// Recovers the recording in `bytes` in memory: the complete recording
/// [`recover`] would write, and what it holds. Any bytes give a complete
/// recording or an error, never a panic (a fuzz target holds it to that).
pub fn recover_bytes(bytes: &[u8]) -> Result<(Vec<u8>, Recovered)> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(RecoverError::NotMcap {
            path: PathBuf::from("(bytes)"),
        });
    }
    let (sink, recovered) = copy_into(
        bytes,
        std::io::Cursor::new(Vec::new()),
        Path::new("(bytes)"),
    )?;
    Ok((sink.into_inner(), recovered))
}

/// Copies the records of `bytes`, up to the last whole chunk, into
/// `sink` as a complete recording; `output` names it in errors.
fn copy_into<W: Write + Seek>(bytes: &[u8], sink: W, output: &Path) -> Result<(W, Recovered)> {
    let err = |error: mcap::McapError| RecoverError::Mcap {
        path: output.to_owned(),
        error,
    };
    let reader = mcap::read::LinearReader::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .map_err(err)?;
    let mut copy = Copy {
        writer: None,
        sink: Some(sink),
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
    Ok((
        w.into_inner(),
        Recovered {
            file: output.to_owned(),
            messages: copy.messages,
            channels: copy.channels,
            complete,
            stopped,
        },
    ))
}

/// The recovered recording as it is written.
struct Copy<W: Write + Seek> {
    writer: Option<mcap::Writer<W>>,
    /// The output until the header opens the writer.
    sink: Option<W>,
    messages: u64,
    channels: u64,
}

impl<W: Write + Seek> Copy<W> {
    /// Copies one record (indexes and statistics are written anew).
    fn record(&mut self, record: Record<'_>) -> Result<(), mcap::McapError> {
        // The header comes first; it carries the profile and library.
        if let Record::Header(h) = &record {
            if let Some(f) = self.sink.take() {
                let w = mcap::WriteOptions::new()
                    .compression(Some(mcap::Compression::Lz4))
                    .profile(&h.profile)
                    .library(&h.library)
                    .chunk_size(Some(1 << 20))
                    .create(f)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn corpus(name: &str) -> Vec<u8> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fuzz/corpus/recover")
            .join(name);
        std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    /// The fuzz target's property on its seeds: a cut recording gives a
    /// complete one with what it held up to its last whole chunk, which the
    /// reader reads whole; what is not a recording is refused.
    #[test]
    fn recovering_in_memory_gives_a_recording_the_reader_reads_whole() {
        let whole = corpus("complete.mcap");
        let (bytes, all) = recover_bytes(&whole).expect("a complete recording");
        assert!(all.complete && all.stopped.is_none());
        let (cut_bytes, cut) = recover_bytes(&corpus("cut.mcap")).expect("a cut recording");
        assert!(!cut.complete && cut.stopped.is_some());
        assert!(
            0 < cut.messages && cut.messages < all.messages,
            "{cut:?} {all:?}"
        );
        for (bytes, recovered) in [(bytes, all), (cut_bytes, cut)] {
            let summary = mcap::Summary::read(&bytes)
                .expect("reads")
                .expect("a summary");
            let stats = summary.stats.expect("statistics");
            assert_eq!(stats.message_count, recovered.messages);
            let read = mcap::MessageStream::new(&bytes)
                .expect("opens")
                .map(|m| m.expect("a message"))
                .count();
            assert_eq!(read as u64, recovered.messages);
        }
        assert!(matches!(
            recover_bytes(b"not a recording"),
            Err(RecoverError::NotMcap { .. })
        ));
        // The magic alone: no header to recover from.
        assert!(recover_bytes(mcap::MAGIC).is_err());
    }
}
