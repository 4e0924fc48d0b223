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

use crate::io::output::{OutputError, check_writable, temp_beside};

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
    /// A recording read whole is damaged.
    #[error("{}: {what}", path.display())]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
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
    let tmp = temp_beside(output).map_err(PathError::at(output, "cannot create beside"))?;
    // Dropped on an error: the temporary file goes with it.
    match copy_records(&bytes, &tmp, output) {
        Ok(recovered) => {
            tmp.persist(output)
                .map_err(|e| e.error)
                .map_err(PathError::at(output, "cannot write"))?;
            Ok(recovered)
        }
        Err(e) => Err(RecoverError::Unrecoverable {
            path: input.to_owned(),
            source: Box::new(e),
        }),
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

fn copy_records(bytes: &[u8], tmp: &tempfile::NamedTempFile, output: &Path) -> Result<Recovered> {
    let file = tmp
        .as_file()
        .try_clone()
        .map_err(PathError::at(tmp.path(), "cannot write"))?;
    let (sink, mut recovered) = copy_into(bytes, BufWriter::new(file), output)?;
    sink.into_inner()
        .map_err(|e| e.into_error())
        .and_then(|f| f.sync_all())
        .map_err(PathError::at(tmp.path(), "cannot write"))?;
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
    let (sound, damage) = sound_prefix(bytes, mcap::MAGIC.len());
    let reader = mcap::read::LinearReader::new_with_options(
        &bytes[..sound],
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .map_err(err)?;
    let mut copy = Copy {
        writer: None,
        sink: Some(sink),
        messages: 0,
        channels: std::collections::BTreeSet::new(),
    };
    let (mut complete, mut stopped) = (false, None);
    for record in opened_records(reader) {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                stopped = Some(e);
                break;
            }
        };
        if copy.writer.is_none() && !matches!(record, Record::Header(_)) {
            return Err(RecoverError::NoHeader(
                "the first record is not the MCAP header",
            ));
        }
        match record {
            // The data section ended: the file was complete.
            Record::DataEnd(_) | Record::Footer(_) => {
                complete = true;
                break;
            }
            other => copy.record(other).map_err(err)?,
        }
    }
    if !complete && stopped.is_none() {
        stopped = damage;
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
            channels: copy.channels.len() as u64,
            complete,
            stopped,
        },
    ))
}

/// One message of a recording, with its channel's topic and encoding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordedMessage {
    /// The channel's topic.
    pub topic: String,
    /// The channel's message encoding (`cdr`, `json`).
    pub encoding: String,
    /// Its log time.
    pub log_time: u64,
    /// The message.
    pub data: Vec<u8>,
}

/// Every message of a whole MCAP recording, in file order, read as
/// recovery reads (each chunk checked whole, record lengths bounded by
/// their data), so a damaged file is an error, never a runaway
/// allocation; `shown` names the file in it.
pub fn read_messages(bytes: &[u8], shown: &Path) -> Result<Vec<RecordedMessage>> {
    let err = |what: String| RecoverError::Damaged {
        path: shown.to_owned(),
        what,
    };
    let (sound, damage) = sound_prefix(bytes, mcap::MAGIC.len());
    if let Some(damage) = damage {
        return Err(err(damage));
    }
    let reader = mcap::read::LinearReader::new(&bytes[..sound]).map_err(|e| err(e.to_string()))?;
    let mut channels = std::collections::HashMap::new();
    let mut out = Vec::new();
    for record in opened_records(reader) {
        match record.map_err(err)? {
            Record::Channel(c) => {
                channels.insert(c.id, (c.topic.clone(), c.message_encoding.clone()));
            }
            Record::Message { header, data } => {
                let (topic, encoding) =
                    channels.get(&header.channel_id).cloned().ok_or_else(|| {
                        err(format!(
                            "a message on unknown channel {}",
                            header.channel_id
                        ))
                    })?;
                out.push(RecordedMessage {
                    topic,
                    encoding,
                    log_time: header.log_time,
                    data: data.into_owned(),
                });
            }
            _ => {}
        }
    }
    Ok(out)
}

/// A recording's records in file order, each chunk opened in its place
/// (whole or not at all: every record in it read and its CRC checked,
/// [`chunk_records`], before any is given); a reader's error or a damaged
/// chunk is the last item, as text.
fn opened_records<'a>(
    reader: mcap::read::LinearReader<'a>,
) -> impl Iterator<Item = std::result::Result<Record<'a>, String>> {
    reader.flat_map(|record| -> Vec<std::result::Result<Record<'a>, String>> {
        match record {
            Err(e) => vec![Err(e.to_string())],
            Ok(Record::Chunk { header, data }) => match chunk_records(&header, &data) {
                Ok(records) => records.into_iter().map(Ok).collect(),
                Err(damage) => vec![Err(format!("a damaged chunk: {damage}"))],
            },
            Ok(other) => vec![Ok(other)],
        }
    })
}

/// The most an LZ4 block expands: 255 bytes from one (its format's bound),
/// with a little room for the frame.
const LZ4_MOST_RATIO: u64 = 255;

/// Whether a chunk's claimed uncompressed size can come from `compressed`
/// bytes of its compression, and fits in the memory the process has.
fn chunk_size_holds(
    header: &mcap::records::ChunkHeader,
    compressed: usize,
) -> std::result::Result<(), String> {
    let compressed = compressed as u64;
    let claimed = header.uncompressed_size;
    let most = match header.compression.as_str() {
        "" => compressed,
        _ => compressed.saturating_mul(LZ4_MOST_RATIO).saturating_add(64),
    };
    if claimed > most {
        return Err(format!(
            "its header claims {claimed} bytes uncompressed from {compressed} ({:?})",
            header.compression
        ));
    }
    if let Some(available) = crate::resources::available_memory()
        && claimed > available / 2
    {
        return Err(format!(
            "its header claims {} uncompressed, more than the memory the process has",
            crate::resources::bytes_text(u128::from(claimed))
        ));
    }
    Ok(())
}

/// The records of a chunk, all or none: its data decompressed to exactly
/// the size its header claims (a claim its data cannot hold, or past the
/// memory the process has, is refused before anything is allocated), its
/// CRC checked, its records read with lengths bounded by the data. (mcap's
/// own chunk reader reserves whatever length a damaged record inside a
/// chunk claims: 16 GiB, found by the fuzzer.)
fn chunk_records(
    header: &mcap::records::ChunkHeader,
    data: &[u8],
) -> std::result::Result<Vec<Record<'static>>, String> {
    use std::io::Read as _;
    chunk_size_holds(header, data.len())?;
    let size = usize::try_from(header.uncompressed_size).map_err(|e| e.to_string())?;
    let raw: std::borrow::Cow<'_, [u8]> = match header.compression.as_str() {
        "" => data.into(),
        "lz4" => {
            let mut out = Vec::with_capacity(size);
            lz4::Decoder::new(data)
                .and_then(|d| d.take(size as u64 + 1).read_to_end(&mut out))
                .map_err(|e| format!("its LZ4 data does not decode: {e}"))?;
            out.into()
        }
        other => {
            return Err(format!(
                "its compression {other:?} is not one this build reads"
            ));
        }
    };
    if raw.len() != size {
        return Err(format!(
            "its data holds {} bytes, its header says {size}",
            raw.len()
        ));
    }
    if header.uncompressed_crc != 0 && crc32fast::hash(&raw) != header.uncompressed_crc {
        return Err("its CRC does not match its data".to_owned());
    }
    if let (_, Some(damage)) = sound_prefix(&raw, 0) {
        return Err(damage);
    }
    mcap::read::LinearReader::sans_magic(&raw)
        .map(|r| r.map(Record::into_owned))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())
}

/// How far the records of `bytes` from `start` can be handed to mcap's
/// parser: the end of the last record before one whose fields claim more
/// bytes than the record holds, with what that record claims. (mcap's
/// parser reserves a string's or an array's claimed length before it
/// reads: 4 GiB for one damaged metadata record, found by the fuzzer
/// under AddressSanitizer.) A record cut off by the end of the data is
/// left to the parser, which reports it.
fn sound_prefix(bytes: &[u8], start: usize) -> (usize, Option<String>) {
    let mut at = start;
    while let Some(head) = bytes.get(at..at + 9) {
        let opcode = head[0];
        let mut len = [0u8; 8];
        len.copy_from_slice(&head[1..]);
        let len = u64::from_le_bytes(len);
        let Some(body) = usize::try_from(len)
            .ok()
            .and_then(|len| bytes.get(at + 9..(at + 9).checked_add(len)?))
        else {
            break;
        };
        if fields_hold(opcode, body).is_none() {
            return (
                at,
                Some(format!(
                    "the record at byte {at} (opcode {opcode:#04x}) has a field longer than \
                     the record"
                )),
            );
        }
        at += 9 + body.len();
    }
    (bytes.len(), None)
}

/// Whether every length-prefixed field of a record of `opcode` (MCAP's
/// record layouts) fits in its `body`; `None` where one does not.
fn fields_hold(opcode: u8, body: &[u8]) -> Option<()> {
    let mut f = Fields { bytes: body };
    match opcode {
        // Header: profile, library.
        0x01 => f.string().and_then(|()| f.string()),
        // Schema: id, name, encoding, data.
        0x03 => f
            .skip(2)
            .and_then(|()| f.string())
            .and_then(|()| f.string())
            .and_then(|()| f.string()),
        // Channel: id, schema id, topic, message encoding, metadata.
        0x04 => f
            .skip(4)
            .and_then(|()| f.string())
            .and_then(|()| f.string())
            .and_then(|()| f.string_map()),
        // Chunk: times, size, CRC, compression, records.
        0x06 => f
            .skip(28)
            .and_then(|()| f.string())
            .and_then(|()| f.bytes64()),
        // Message index: channel id, entries.
        0x07 => f.skip(2).and_then(|()| f.string()),
        // Chunk index: times, offset, length, index offsets, index length,
        // compression, sizes.
        0x08 => f
            .skip(32)
            .and_then(|()| f.string())
            .and_then(|()| f.skip(8))
            .and_then(|()| f.string()),
        // Attachment: times, name, media type, data.
        0x09 => f
            .skip(16)
            .and_then(|()| f.string())
            .and_then(|()| f.string())
            .and_then(|()| f.bytes64()),
        // Attachment index: offsets, times, size, name, media type.
        0x0A => f
            .skip(40)
            .and_then(|()| f.string())
            .and_then(|()| f.string()),
        // Statistics: counts, times, channel message counts.
        0x0B => f.skip(42).and_then(|()| f.string()),
        // Metadata: name, map.
        0x0C => f.string().and_then(|()| f.string_map()),
        // Metadata index: offset, length, name.
        0x0D => f.skip(16).and_then(|()| f.string()),
        _ => Some(()),
    }
}

/// A record's body read field by field, each length checked against what
/// is left.
struct Fields<'a> {
    bytes: &'a [u8],
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let (taken, rest) = self.bytes.split_at_checked(n)?;
        self.bytes = rest;
        Some(taken)
    }

    fn skip(&mut self, n: usize) -> Option<()> {
        self.take(n).map(|_| ())
    }

    fn len32(&mut self) -> Option<usize> {
        let b = self.take(4)?;
        usize::try_from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])).ok()
    }

    /// A string or a byte array with a 4-byte length.
    fn string(&mut self) -> Option<()> {
        let n = self.len32()?;
        self.skip(n)
    }

    /// A byte array with an 8-byte length.
    fn bytes64(&mut self) -> Option<()> {
        let b = self.take(8)?;
        let mut len = [0u8; 8];
        len.copy_from_slice(b);
        let n = usize::try_from(u64::from_le_bytes(len)).ok()?;
        self.skip(n)
    }

    /// A map of strings to strings: its byte length, then its entries,
    /// each string within the map.
    fn string_map(&mut self) -> Option<()> {
        let n = self.len32()?;
        let mut map = Fields {
            bytes: self.take(n)?,
        };
        while !map.bytes.is_empty() {
            map.string()?;
            map.string()?;
        }
        Some(())
    }
}

/// The recovered recording as it is written.
struct Copy<W: Write + Seek> {
    writer: Option<mcap::Writer<W>>,
    /// The output until the header opens the writer.
    sink: Option<W>,
    messages: u64,
    /// The channels copied (a recording may repeat a channel's record, in
    /// every chunk that uses it: found by the fuzzer, which counted 46
    /// channels where the recovered file has 25).
    channels: std::collections::BTreeSet<u16>,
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
                self.channels.insert(c.id);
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
            let mut read = 0;
            for message in mcap::MessageStream::new(&bytes).expect("opens") {
                message.expect("a message");
                read += 1;
            }
            assert_eq!(read as u64, recovered.messages);
        }
        assert!(matches!(
            recover_bytes(b"not a recording"),
            Err(RecoverError::NotMcap { .. })
        ));
        // The magic alone: no header to recover from.
        assert!(recover_bytes(mcap::MAGIC).is_err());
    }

    /// Found by the fuzzer: a damaged chunk made recovery allocate 16 GiB
    /// (mcap's chunk reader reserves whatever a damaged record inside it
    /// claims) and abort. The chunk is decoded to the size its header
    /// claims and checked, and recovery stops there, at once.
    #[test]
    fn a_damaged_chunk_is_where_recovery_stops_without_allocating_its_claims() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/fuzz/recording-chunk-claims-16-gib.mcap");
        let bytes = std::fs::read(&path).expect("the fuzzer's input");
        let (out, recovered) = recover_bytes(&bytes).expect("what came before it");
        let stopped = recovered.stopped.as_deref().unwrap_or_default();
        assert!(stopped.starts_with("a damaged chunk: "), "{recovered:?}");
        assert_eq!(recovered.messages, 0, "the first chunk is the damaged one");
        assert!(mcap::Summary::read(&out).expect("reads").is_some());
    }

    /// Found by the fuzzer under AddressSanitizer: a metadata record whose
    /// map holds a string claiming 4 GiB, which mcap's parser reserved
    /// before reading (an abort under a memory limit). The record is found
    /// damaged before it is parsed: recovery stops there with what came
    /// before, and reading the recording whole is an error naming it.
    #[test]
    fn a_record_whose_fields_claim_more_than_it_holds_is_not_parsed() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/fuzz/recording-metadata-claims-4-gib.mcap");
        let bytes = std::fs::read(&path).expect("the fuzzer's input");
        let (at, damage) = sound_prefix(&bytes, mcap::MAGIC.len());
        let damage = damage.expect("found damaged");
        assert!(
            damage.contains(&format!("the record at byte {at} (opcode 0x0c)"))
                && damage.contains("a field longer than the record"),
            "{damage}"
        );
        let (out, recovered) = recover_bytes(&bytes).expect("what came before it");
        assert_eq!(recovered.stopped.as_deref(), Some(damage.as_str()));
        assert!(mcap::Summary::read(&out).expect("reads").is_some());
        let e = read_messages(&bytes, &path)
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("recording-metadata-claims-4-gib.mcap") && e.contains("opcode 0x0c"),
            "{e}"
        );
        // Every record of a sound recording holds.
        let (whole, _) = recover_bytes(&bytes[..at]).expect("recovers");
        assert_eq!(sound_prefix(&whole, mcap::MAGIC.len()), (whole.len(), None));
        // A string's length past the record, in each kind of field.
        let mut fields = Fields {
            bytes: &[9, 0, 0, 0, b'a'],
        };
        assert!(fields.string().is_none());
        assert!(fields_hold(0x01, &[1, 0, 0, 0, b'a', 0, 0, 0, 0]).is_some());
        assert!(fields_hold(0x01, &[1, 0, 0, 0, b'a', 5, 0, 0, 0]).is_none());
        assert!(
            fields_hold(
                0x0C,
                &[0, 0, 0, 0, 8, 0, 0, 0, 255, 255, 255, 255, 0, 0, 0, 0]
            )
            .is_none()
        );
    }

    /// Found by the fuzzer: a recording that repeats channel records
    /// (as chunks may) was reported with every repeat counted as a channel.
    #[test]
    fn repeated_channel_records_count_once() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/fuzz/recording-repeated-channel-records.mcap");
        let bytes = std::fs::read(&path).expect("the fuzzer's input");
        let (out, recovered) = recover_bytes(&bytes).expect("recovers");
        let summary = mcap::Summary::read(&out)
            .expect("reads")
            .expect("a summary");
        let stats = summary.stats.expect("statistics");
        assert_eq!(u64::from(stats.channel_count), recovered.channels);
        assert_eq!(stats.message_count, recovered.messages);
    }

    #[test]
    fn a_chunk_header_claiming_more_than_its_data_can_hold_is_refused_unread() {
        let header = |compression: &str, uncompressed_size| mcap::records::ChunkHeader {
            message_start_time: 0,
            message_end_time: 0,
            uncompressed_size,
            uncompressed_crc: 0,
            compression: compression.to_owned(),
            compressed_size: 100,
        };
        assert!(chunk_size_holds(&header("lz4", 1000), 100).is_ok());
        let e = chunk_size_holds(&header("lz4", 1 << 34), 100).expect_err("16 GiB from 100 B");
        assert!(
            e.contains("claims 17179869184 bytes uncompressed from 100"),
            "{e}"
        );
        // Uncompressed: exactly its data.
        assert!(chunk_size_holds(&header("", 100), 100).is_ok());
        assert!(chunk_size_holds(&header("", 101), 100).is_err());
        // What the header claims is what its data must decode to.
        let e = chunk_records(&header("", 100), &[0u8; 99]).expect_err("short");
        assert!(e.contains("refused") || e.contains("claims"), "{e}");
        let e = chunk_records(&header("zstd", 10), &[0u8; 10]).expect_err("zstd");
        assert!(e.contains("\"zstd\" is not one this build reads"), "{e}");
    }
}
