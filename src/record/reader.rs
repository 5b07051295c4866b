//! Reading a recording back: as a stream of messages in file order, the
//! run metadata, and what a damaged file still holds.
//!
//! The file is read front to back with the mcap crate's sans-I/O linear
//! reader, so no summary is needed. Chunks are decompressed and their CRC
//! checked before any of their records is used (`prevalidate_chunk_crcs`):
//! a file whose writer was killed ends in a chunk with placeholder lengths
//! (`u64::MAX`), and everything before it, i.e. every complete chunk, is
//! recovered, with a warning in [`Recording::damage`]. A file that does not
//! start with the MCAP magic is refused, and so is a directory.
//!
//! # A stream, in bounded memory
//!
//! [`RecordingStream`] hands out the messages of the topics a command asks
//! for ([`Keep`]) one at a time; everything else is only counted. What it
//! holds at any time is the channels, schemas and metadata records read so
//! far, per-channel counts, and the one chunk being read (at most
//! [`MAX_RECORD_BYTES`]). Messages on channels the command does not need,
//! and messages whose channel was never declared (the MCAP specification
//! puts a channel before its messages; such a message cannot be decoded),
//! are never kept: they are counted in [`Recording::counts`] and
//! [`Recording::undeclared_messages`]. `info`, `plot` and `replay` consume
//! states this way, in file (= log-time) order, so a day-long recording
//! is read in the memory of one chunk plus what the command itself keeps.
//! [`Recording`] (every kept message in memory) is built on the stream,
//! for small files and tests.
//!
//! # Decompressed bytes per file
//!
//! Streaming bounds memory, not work: zstd turns a few kilobytes of zeros
//! into gigabytes (a 90 KB file expanded to 1.6 GB). Chunks are therefore
//! decompressed by a zstd decoder that counts what it writes and stops when
//! the file's total would exceed [`decompressed_bytes_allowed`] of the
//! bytes read so far, `MAX_EXPANSION_RATIO` times the file bytes plus
//! `DECOMPRESSED_BYTES_SLACK`. The file is then refused with
//! [`ReadError::DecompressionBomb`], which names the file, how far
//! decompression had got and what is allowed. Uncompressed records cost
//! no more than their file bytes and are not counted.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use mcap::records::Record;
use mcap::sans_io::decompressor::{DecompressResult, Decompressor};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::wire::{self, RosMessage, WireError};

use super::{run_keys, RUN_METADATA};

/// Largest record or chunk accepted, compressed or decompressed \[bytes\]:
/// the most memory the reader itself holds at once. boomsim closes a chunk
/// once it passes 1 MiB, so a chunk is at most 1 MiB plus one message; the
/// largest message is the `/boom/shape` path of a step, about 80 MB at the
/// configuration's limit of 10^6 elements (its `BoomState` is 48 MB).
/// 256 MiB leaves three times that; only damage comes near it. A larger
/// record ends the read as damage (everything before it is kept).
pub const MAX_RECORD_BYTES: usize = 256 << 20;

/// The largest ratio of decompressed bytes to file bytes a recording may
/// have (see [`decompressed_bytes_allowed`]). Measured on boomsim's zstd
/// chunks of the default 1 MiB: 2.6 to 3.7 for deploying runs (the
/// fixtures in `tests/data/`), 7.7 for a boom held still for 20 s, and for
/// the most repetitive recording there can be, identical states that
/// differ only in step and stamp (`tests/streaming_memory.rs`), 22 at 8
/// elements, 90 at 100, 24 at 1000 and 6.6 at 4000 (a chunk holds fewer
/// messages to match against as they grow). Larger chunks (`--chunk-size`)
/// give such states more to match: 143 and 280 at 100 and 1000 elements in
/// 16 MiB chunks, 738 at 1000 elements in 256 MiB chunks. 2000 leaves 22
/// times the largest at the default chunk size and 2.7 times that extreme;
/// a compression bomb (runs of zeros) reaches 10^4, and zstd's own limit
/// is about 3 10^4.
pub const MAX_EXPANSION_RATIO: u64 = 2000;

/// Decompressed bytes a file may have beyond `MAX_EXPANSION_RATIO` times
/// its size \[bytes\], so that a small file is not judged by its first
/// chunk's ratio alone: 64 MiB (a quarter of [`MAX_RECORD_BYTES`]).
pub const DECOMPRESSED_BYTES_SLACK: u64 = 64 << 20;

/// Decompressed bytes allowed once `file_bytes` bytes of a file have been
/// read: `MAX_EXPANSION_RATIO * file_bytes + DECOMPRESSED_BYTES_SLACK`.
/// Reading stops with [`ReadError::DecompressionBomb`] beyond it, so the
/// work of reading a file is bounded by its size.
pub fn decompressed_bytes_allowed(file_bytes: u64) -> u64 {
    MAX_EXPANSION_RATIO
        .saturating_mul(file_bytes)
        .saturating_add(DECOMPRESSED_BYTES_SLACK)
}

/// A recording that cannot be read (or lacks what was asked for).
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot open `{}`: {source}", path.display())]
    Open {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("`{}` is a directory, not a recording: give the path of an MCAP file in it (e.g. `{}/NAME.mcap`)", path.display(), path.display())]
    IsDirectory { path: PathBuf },
    #[error("`{}` is not an MCAP file: {reason} (expected a recording written by `boomsim simulate --out FILE.mcap` or rosbag2's MCAP storage)", path.display())]
    NotMcap { path: PathBuf, reason: String },
    #[error(
        "`{}`: its compressed chunks expand to more than {allowed} bytes after {file_bytes} bytes \
         of the file ({decompressed} bytes decompressed so far); at most MAX_EXPANSION_RATIO = \
         {MAX_EXPANSION_RATIO} times the file bytes plus DECOMPRESSED_BYTES_SLACK = \
         {DECOMPRESSED_BYTES_SLACK} bytes are decompressed (boomsim's recordings expand 3 to \
         90 times in chunks of the default size, 740 at most in 256 MiB chunks): the file is damaged or built to exhaust the reader",
        path.display()
    )]
    DecompressionBomb {
        path: PathBuf,
        file_bytes: u64,
        decompressed: u64,
        allowed: u64,
    },
    #[error("`{}` has no topic `{topic}` ({expected}); topics present: {present}", path.display())]
    MissingTopic {
        path: PathBuf,
        topic: String,
        expected: String,
        present: String,
    },
    #[error("`{}` has no message on topic `{topic}` ({expected})", path.display())]
    NoMessages {
        path: PathBuf,
        topic: String,
        expected: String,
    },
    #[error("`{}`, topic `{topic}` carries {found}, expected {expected}", path.display())]
    WrongType {
        path: PathBuf,
        topic: String,
        found: String,
        expected: String,
    },
    #[error("`{}`, topic `{topic}`: the file's `{type_name}` has another field layout than this build's ({difference}); it was recorded with another version of the message: read it with the boomsim that wrote it, or record it again", path.display())]
    Layout {
        path: PathBuf,
        topic: String,
        type_name: String,
        difference: String,
    },
    #[error("`{}`, topic `{topic}`, message {index}: {source}", path.display())]
    Decode {
        path: PathBuf,
        topic: String,
        index: usize,
        source: WireError,
    },
    #[error("`{}` has no `{RUN_METADATA}` metadata record with key `{key}` (was it written by boomsim?)", path.display())]
    MissingMetadata { path: PathBuf, key: &'static str },
}

/// One channel of the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
    /// `pkg/msg/Type`, empty when the channel has no schema.
    pub schema_name: String,
    pub schema_encoding: String,
    /// The schema text; only for the channels whose messages are kept
    /// (empty for the others, so that many channels of one large schema
    /// do not copy it many times).
    pub schema_data: Vec<u8>,
}

/// A message as stored: undecoded bytes (encapsulation header + CDR).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoredMessage {
    pub channel_id: u16,
    pub sequence: u32,
    /// \[ns\]
    pub log_time: u64,
    /// \[ns\]
    pub publish_time: u64,
    pub data: Vec<u8>,
}

/// Message count and log-time span of one topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicStats {
    pub topic: String,
    pub type_name: String,
    pub count: u64,
    /// \[ns\]
    pub first_log_time: Option<u64>,
    /// \[ns\]
    pub last_log_time: Option<u64>,
}

/// Message count and log-time span \[ns\] of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ChannelCount {
    pub count: u64,
    pub first_log_time: u64,
    pub last_log_time: u64,
}

/// Which messages a read keeps (or a stream hands out).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep<'a> {
    All,
    /// Only messages on these topics (all are still counted).
    Topics(&'a [&'a str]),
}

/// Everything read from a recording.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub path: PathBuf,
    /// Header profile (`ros2` for rosbag2-form files).
    pub profile: String,
    pub library: String,
    pub channels: BTreeMap<u16, ChannelInfo>,
    /// In file order; only those of the kept topics (see
    /// [`Recording::open_topics`]); always empty in a
    /// [`RecordingStream`]'s [`RecordingStream::recording`].
    pub messages: Vec<StoredMessage>,
    /// Count and log-time span of every channel's messages, kept or not,
    /// declared or not.
    pub counts: BTreeMap<u16, ChannelCount>,
    /// Messages whose channel id no channel record declared before them:
    /// counted, never kept.
    pub undeclared_messages: u64,
    /// Metadata records by name, in file order.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Why the file ended early, if it did: everything before the damage
    /// (all complete chunks) is in `messages`.
    pub damage: Option<String>,
}

/// What the counting zstd decoder and the read loop share: the bytes
/// decompressed so far in this file and how many are allowed now.
#[derive(Debug)]
struct DecompressionBudget {
    decompressed: AtomicU64,
    allowed: AtomicU64,
    exceeded: AtomicBool,
}

/// The `zstd` chunk decoder of a read: zstd's streaming decoder that stops
/// (with an error the read loop turns into [`ReadError::DecompressionBomb`])
/// before the file's decompressed total passes its budget. It never writes
/// more than one byte past the budget.
struct BudgetedZstd {
    stream: Option<zstd::zstd_safe::DStream<'static>>,
    next_read: usize,
    budget: Arc<DecompressionBudget>,
}

fn zstd_error(code: zstd::zstd_safe::ErrorCode) -> mcap::McapError {
    mcap::McapError::DecompressionError(zstd::zstd_safe::get_error_name(code).to_string())
}

impl Decompressor for BudgetedZstd {
    fn next_read_size(&self) -> usize {
        self.next_read
    }

    fn decompress(&mut self, src: &[u8], dst: &mut [u8]) -> mcap::McapResult<DecompressResult> {
        let done = self.budget.decompressed.load(Ordering::Relaxed);
        let allowed = self.budget.allowed.load(Ordering::Relaxed);
        // One byte more than the budget shows that it is exceeded.
        let room = allowed.saturating_sub(done).saturating_add(1);
        let dst_len = dst.len().min(usize::try_from(room).unwrap_or(usize::MAX));
        if self.stream.is_none() {
            let mut stream = zstd::zstd_safe::DStream::create();
            stream.init().map_err(zstd_error)?;
            self.stream = Some(stream);
        }
        let stream = self.stream.as_mut().expect("created above");
        let mut input = zstd::zstd_safe::InBuffer::around(src);
        let mut output = zstd::zstd_safe::OutBuffer::around(&mut dst[..dst_len]);
        self.next_read = stream
            .decompress_stream(&mut output, &mut input)
            .map_err(zstd_error)?;
        let wrote = output.pos();
        let total = done + wrote as u64;
        self.budget.decompressed.store(total, Ordering::Relaxed);
        if total > allowed {
            self.budget.exceeded.store(true, Ordering::Relaxed);
            return Err(mcap::McapError::DecompressionError(
                "the file's decompressed bytes exceed their budget".to_string(),
            ));
        }
        Ok(DecompressResult {
            consumed: input.pos,
            wrote,
        })
    }

    fn reset(&mut self) -> mcap::McapResult<()> {
        self.next_read = 0;
        if let Some(stream) = self.stream.as_mut() {
            stream
                .reset(zstd::zstd_safe::ResetDirective::SessionOnly)
                .map_err(zstd_error)?;
        }
        Ok(())
    }

    fn name(&self) -> &'static str {
        "zstd"
    }
}

/// The record of `opcode`, parsed, if a linear read uses it (`None`:
/// skipped); the failure's text if it cannot be parsed. Only the records
/// used here are parsed: mcap 0.26's parse_record panics on an attachment
/// shorter than its header (found by fuzz/replay_reader), and indexes and
/// attachments carry nothing a linear read needs.
fn parse_used_record(opcode: u8, data: &[u8]) -> Result<Option<Record<'_>>, String> {
    use mcap::records::op;
    if !matches!(
        opcode,
        op::HEADER | op::FOOTER | op::SCHEMA | op::CHANNEL | op::MESSAGE | op::METADATA
    ) {
        return Ok(None);
    }
    mcap::parse_record(opcode, data)
        .map(Some)
        .map_err(|e| format!("bad record (opcode 0x{opcode:02x}): {e}"))
}

/// Declares channel `c` (the first declaration of an id counts), with its
/// schema, kept if `keep` (`None`: every topic) names its topic; the
/// schema's text is held only for a kept channel.
fn add_channel(
    rec: &mut Recording,
    kept: &mut BTreeMap<u16, bool>,
    schemas: &BTreeMap<u16, (String, String, Vec<u8>)>,
    keep: Option<&[String]>,
    c: mcap::records::Channel,
) {
    if rec.channels.contains_key(&c.id) {
        return;
    }
    let keep = keep.is_none_or(|t| t.contains(&c.topic));
    kept.insert(c.id, keep);
    let (schema_name, schema_encoding, schema_data) = match schemas.get(&c.schema_id) {
        Some((name, encoding, data)) => (
            name.clone(),
            encoding.clone(),
            if keep { data.clone() } else { Vec::new() },
        ),
        None => Default::default(),
    };
    rec.channels.insert(
        c.id,
        ChannelInfo {
            id: c.id,
            topic: c.topic,
            message_encoding: c.message_encoding,
            metadata: c.metadata,
            schema_name,
            schema_encoding,
            schema_data,
        },
    );
}

/// Counts a message on its channel (count, first and last log time) and
/// hands it out if its channel is kept; a message on an undeclared channel
/// is counted as such.
fn count_message(
    rec: &mut Recording,
    kept: &BTreeMap<u16, bool>,
    header: &mcap::records::MessageHeader,
    data: std::borrow::Cow<'_, [u8]>,
) -> Option<StoredMessage> {
    let t = header.log_time;
    let c = rec.counts.entry(header.channel_id).or_insert(ChannelCount {
        count: 0,
        first_log_time: t,
        last_log_time: t,
    });
    c.count += 1;
    c.first_log_time = c.first_log_time.min(t);
    c.last_log_time = c.last_log_time.max(t);
    match kept.get(&header.channel_id) {
        Some(true) => Some(StoredMessage {
            channel_id: header.channel_id,
            sequence: header.sequence,
            log_time: header.log_time,
            publish_time: header.publish_time,
            data: data.into_owned(),
        }),
        Some(false) => None,
        None => {
            rec.undeclared_messages += 1;
            None
        }
    }
}

/// A recording read front to back, one message of the kept topics at a
/// time (see the module docs); the channels, metadata and counts read so
/// far are in [`RecordingStream::recording`].
pub struct RecordingStream<R: Read> {
    source: R,
    reader: LinearReader,
    budget: Arc<DecompressionBudget>,
    rec: Recording,
    /// `None`: every topic.
    keep: Option<Vec<String>>,
    /// Channel id -> whether its messages are handed out.
    kept: BTreeMap<u16, bool>,
    schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
    bytes_read: u64,
    message_count: u64,
    saw_magic: bool,
    saw_footer: bool,
    failure: Option<String>,
    ended: bool,
}

impl RecordingStream<std::io::BufReader<File>> {
    /// Opens `path` for a stream of the messages `keep` asks for.
    pub fn open(path: &Path, keep: Keep<'_>) -> Result<Self, ReadError> {
        // A directory opens (and then fails to read) on Linux.
        if std::fs::metadata(path).is_ok_and(|m| m.is_dir()) {
            return Err(ReadError::IsDirectory {
                path: path.to_path_buf(),
            });
        }
        let file = File::open(path).map_err(|source| ReadError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(RecordingStream::new(
            std::io::BufReader::new(file),
            path,
            keep,
        ))
    }
}

impl<R: Read> RecordingStream<R> {
    /// A stream of the messages `keep` asks for, read from `source`;
    /// `path` names it in errors.
    pub fn new(source: R, path: &Path, keep: Keep<'_>) -> Self {
        let budget = Arc::new(DecompressionBudget {
            decompressed: AtomicU64::new(0),
            allowed: AtomicU64::new(decompressed_bytes_allowed(0)),
            exceeded: AtomicBool::new(false),
        });
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(MAX_RECORD_BYTES),
        );
        reader
            .add_decompressor(BudgetedZstd {
                stream: None,
                next_read: 0,
                budget: budget.clone(),
            })
            .expect("the name `zstd` is not empty");
        RecordingStream {
            source,
            reader,
            budget,
            rec: Recording {
                path: path.to_path_buf(),
                ..Default::default()
            },
            keep: match keep {
                Keep::All => None,
                Keep::Topics(t) => Some(t.iter().map(|s| s.to_string()).collect()),
            },
            kept: BTreeMap::new(),
            schemas: BTreeMap::new(),
            bytes_read: 0,
            message_count: 0,
            saw_magic: false,
            saw_footer: false,
            failure: None,
            ended: false,
        }
    }

    /// What has been read so far: header, channels, metadata, counts (no
    /// messages).
    pub fn recording(&self) -> &Recording {
        &self.rec
    }

    /// The next message of a kept topic, in file order; `None` at the end
    /// of the file or at damage (then [`Recording::damage`] says what).
    pub fn next_message(&mut self) -> Result<Option<StoredMessage>, ReadError> {
        if self.ended {
            return Ok(None);
        }
        match self.advance() {
            Ok(Some(m)) => Ok(Some(m)),
            Ok(None) => {
                self.ended = true;
                self.conclude().map(|()| None)
            }
            Err(e) => {
                self.ended = true;
                Err(e)
            }
        }
    }

    /// Reads the rest of the file (handing nothing out) and returns what
    /// was read, without messages.
    pub fn finish(mut self) -> Result<Recording, ReadError> {
        while self.next_message()?.is_some() {}
        Ok(self.rec)
    }

    /// Reads records until a kept message; `None` at the end.
    fn advance(&mut self) -> Result<Option<StoredMessage>, ReadError> {
        while let Some(event) = self.reader.next_event() {
            let event = match event {
                Ok(e) => e,
                Err(e) => return self.reader_failed(e).map(|()| None),
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    if !self.fill(need) {
                        return Ok(None);
                    }
                }
                LinearReadEvent::Record { opcode, data } => {
                    self.saw_magic = true;
                    let record = match parse_used_record(opcode, data) {
                        Ok(Some(r)) => r,
                        Ok(None) => continue,
                        Err(why) => {
                            self.failure = Some(why);
                            return Ok(None);
                        }
                    };
                    let rec = &mut self.rec;
                    match record {
                        Record::Header(h) => {
                            rec.profile = h.profile;
                            rec.library = h.library;
                        }
                        Record::Schema { header, data } => {
                            self.schemas.insert(
                                header.id,
                                (header.name, header.encoding, data.into_owned()),
                            );
                        }
                        Record::Channel(c) => {
                            add_channel(rec, &mut self.kept, &self.schemas, self.keep.as_deref(), c)
                        }
                        Record::Message { header, data } => {
                            self.message_count += 1;
                            if let Some(m) = count_message(rec, &self.kept, &header, data) {
                                return Ok(Some(m));
                            }
                        }
                        Record::Metadata(m) => rec.metadata.push((m.name, m.metadata)),
                        Record::Footer(_) => self.saw_footer = true,
                        _ => {}
                    }
                }
            }
        }
        Ok(None)
    }

    /// The reader refused the file: a decompression bomb is an error; any
    /// other failure ends the read there, as damage.
    fn reader_failed(&mut self, e: mcap::McapError) -> Result<(), ReadError> {
        if self.budget.exceeded.load(Ordering::Relaxed) {
            return Err(ReadError::DecompressionBomb {
                path: self.rec.path.clone(),
                file_bytes: self.bytes_read,
                decompressed: self.budget.decompressed.load(Ordering::Relaxed),
                allowed: self.budget.allowed.load(Ordering::Relaxed),
            });
        }
        self.failure = Some(match e {
            mcap::McapError::ChunkTooLarge(n) => {
                format!("a chunk of {n} bytes, more than MAX_RECORD_BYTES = {MAX_RECORD_BYTES}")
            }
            mcap::McapError::RecordTooLarge { opcode, len } => format!(
                "a record (opcode 0x{opcode:02x}) of {len} bytes, more than \
                 MAX_RECORD_BYTES = {MAX_RECORD_BYTES}"
            ),
            e => e.to_string(),
        });
        Ok(())
    }

    /// Reads up to `need` bytes (at most 1 MiB) from the source into the
    /// reader and raises the decompression allowance with them; `false`
    /// after a read error (recorded as the failure).
    fn fill(&mut self, need: usize) -> bool {
        let buf = self.reader.insert(need.min(1 << 20));
        match self.source.read(buf) {
            Ok(n) => {
                self.bytes_read += n as u64;
                self.reader.notify_read(n);
                self.budget.allowed.store(
                    decompressed_bytes_allowed(self.bytes_read),
                    Ordering::Relaxed,
                );
                true
            }
            Err(e) => {
                self.reader.notify_read(0);
                self.failure = Some(format!("read error: {e}"));
                false
            }
        }
    }

    /// At the end: a file with no MCAP record is refused; an early end is
    /// recorded as damage.
    fn conclude(&mut self) -> Result<(), ReadError> {
        let (failure, n) = (&self.failure, self.bytes_read);
        if !self.saw_magic {
            let reason = match (failure, n) {
                (None, 0) => "the file is empty".to_string(),
                (Some(f), 0) => format!("nothing could be read ({f})"),
                (Some(f), n) if n < 8 => format!("only {n} bytes ({f})"),
                (Some(f), _) => format!("it does not start with the MCAP magic bytes ({f})"),
                (None, n) => format!("{n} bytes and no MCAP record"),
            };
            return Err(ReadError::NotMcap {
                path: self.rec.path.clone(),
                reason,
            });
        }
        let count = self.message_count;
        if let Some(f) = failure {
            self.rec.damage = Some(format!(
                "the file is truncated or damaged after {count} messages ({f}); \
                 only the complete chunks before that point were read (was the recorder killed?)"
            ));
        } else if !self.saw_footer {
            self.rec.damage = Some(format!(
                "the file ends without a footer after {count} messages; \
                 it is truncated (was the recorder killed?) but all its records were read"
            ));
        }
        Ok(())
    }
}

/// The messages of one topic of a [`RecordingStream`], decoded as `T`
/// with their log time \[ns\], in file order. The topic's channel is checked
/// to carry `T` (type name, encoding, field layout) when its first message
/// arrives; at the end, a topic that never appeared is
/// [`ReadError::MissingTopic`] (and, with [`TopicStream::nonempty`], one
/// without messages [`ReadError::NoMessages`]).
pub struct TopicStream<T: RosMessage, R: Read> {
    stream: RecordingStream<R>,
    topic: String,
    channel: Option<u16>,
    index: usize,
    require_messages: bool,
    done: bool,
    _type: std::marker::PhantomData<fn() -> T>,
}

impl<T: RosMessage> TopicStream<T, std::io::BufReader<File>> {
    /// The messages of `topic` in `path`.
    pub fn open(path: &Path, topic: &str) -> Result<Self, ReadError> {
        Ok(TopicStream::new(
            RecordingStream::open(path, Keep::Topics(&[topic]))?,
            topic,
        ))
    }
}

impl<T: RosMessage, R: Read> TopicStream<T, R> {
    /// The messages of `topic` out of `stream` (which must keep `topic`;
    /// messages of other kept topics are skipped).
    pub fn new(stream: RecordingStream<R>, topic: &str) -> Self {
        TopicStream {
            stream,
            topic: topic.to_string(),
            channel: None,
            index: 0,
            require_messages: false,
            done: false,
            _type: std::marker::PhantomData,
        }
    }

    /// At least one message is required: an empty topic ends the stream
    /// with [`ReadError::NoMessages`].
    pub fn nonempty(mut self) -> Self {
        self.require_messages = true;
        self
    }

    /// What has been read so far (see [`RecordingStream::recording`]).
    pub fn recording(&self) -> &Recording {
        self.stream.recording()
    }

    /// Messages handed out so far.
    pub fn count(&self) -> usize {
        self.index
    }

    /// Reads the rest of the file and returns what was read.
    pub fn finish(self) -> Result<Recording, ReadError> {
        self.stream.finish()
    }

    fn next_decoded(&mut self) -> Result<Option<(u64, T)>, ReadError> {
        while let Some(m) = self.stream.next_message()? {
            let id = match self.channel {
                Some(id) => id,
                None => match self.stream.recording().channel(&self.topic) {
                    Some(ch) if ch.id == m.channel_id => {
                        self.stream.recording().typed_channel::<T>(&self.topic)?;
                        self.channel = Some(ch.id);
                        ch.id
                    }
                    _ => continue,
                },
            };
            if m.channel_id != id {
                continue;
            }
            let index = self.index;
            self.index += 1;
            return wire::decode::<T>(&m.data)
                .map(|msg| Some((m.log_time, msg)))
                .map_err(|source| ReadError::Decode {
                    path: self.stream.recording().path.clone(),
                    topic: self.topic.clone(),
                    index,
                    source,
                });
        }
        // The end: a topic that is not there at all, or has no message.
        let rec = self.stream.recording();
        if self.channel.is_none() {
            rec.typed_channel::<T>(&self.topic)?;
            if self.require_messages {
                return Err(ReadError::NoMessages {
                    path: rec.path.clone(),
                    topic: self.topic.clone(),
                    expected: T::type_name(),
                });
            }
        }
        Ok(None)
    }
}

impl<T: RosMessage, R: Read> Iterator for TopicStream<T, R> {
    type Item = Result<(u64, T), ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let item = self.next_decoded().transpose();
        if !matches!(item, Some(Ok(_))) {
            self.done = true;
        }
        item
    }
}

impl Recording {
    /// Reads `path` whole.
    pub fn open(path: &Path) -> Result<Recording, ReadError> {
        Recording::open_topics_inner(path, Keep::All)
    }

    /// Reads `path`, keeping only the messages of `topics` in memory (the
    /// others are counted).
    pub fn open_topics(path: &Path, topics: &[&str]) -> Result<Recording, ReadError> {
        Recording::open_topics_inner(path, Keep::Topics(topics))
    }

    fn open_topics_inner(path: &Path, keep: Keep<'_>) -> Result<Recording, ReadError> {
        Recording::collect(RecordingStream::open(path, keep)?)
    }

    /// Reads a recording from `source`, keeping all messages; `path` names
    /// it in errors.
    pub fn read_from(source: impl Read, path: &Path) -> Result<Recording, ReadError> {
        Recording::read_with(source, path, Keep::All)
    }

    /// Reads a recording from `source`, keeping the messages `keep` asks for.
    pub fn read_with(
        source: impl Read,
        path: &Path,
        keep: Keep<'_>,
    ) -> Result<Recording, ReadError> {
        Recording::collect(RecordingStream::new(source, path, keep))
    }

    fn collect<R: Read>(mut stream: RecordingStream<R>) -> Result<Recording, ReadError> {
        let mut messages = Vec::new();
        while let Some(m) = stream.next_message()? {
            messages.push(m);
        }
        let mut rec = stream.finish()?;
        rec.messages = messages;
        Ok(rec)
    }

    /// The channel carrying `topic`, if any.
    pub fn channel(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels.values().find(|c| c.topic == topic)
    }

    /// Topic names, in channel id order.
    pub fn topic_names(&self) -> Vec<&str> {
        self.channels.values().map(|c| c.topic.as_str()).collect()
    }

    /// Per-topic counts and time spans, in channel id order.
    pub fn topic_stats(&self) -> Vec<TopicStats> {
        self.channels
            .values()
            .map(|c| {
                let n = self.counts.get(&c.id);
                TopicStats {
                    topic: c.topic.clone(),
                    type_name: c.schema_name.clone(),
                    count: n.map_or(0, |n| n.count),
                    first_log_time: n.map(|n| n.first_log_time),
                    last_log_time: n.map(|n| n.last_log_time),
                }
            })
            .collect()
    }

    /// Number of messages in the file (kept or not).
    pub fn message_count(&self) -> u64 {
        self.counts.values().map(|c| c.count).sum()
    }

    /// Log-time span of all messages \[ns\].
    pub fn time_span(&self) -> Option<(u64, u64)> {
        let first = self.counts.values().map(|c| c.first_log_time).min()?;
        let last = self.counts.values().map(|c| c.last_log_time).max()?;
        Some((first, last))
    }

    /// The channel of `topic`, checked to carry `T` in CDR.
    pub fn typed_channel<T: RosMessage>(&self, topic: &str) -> Result<&ChannelInfo, ReadError> {
        let expected = T::type_name();
        let ch = self.channel(topic).ok_or_else(|| ReadError::MissingTopic {
            path: self.path.clone(),
            topic: topic.to_string(),
            expected: expected.clone(),
            present: {
                let names = self.topic_names();
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            },
        })?;
        if ch.schema_name != expected || ch.message_encoding != "cdr" {
            return Err(ReadError::WrongType {
                path: self.path.clone(),
                topic: topic.to_string(),
                found: format!(
                    "`{}` in `{}`",
                    if ch.schema_name.is_empty() {
                        "(no schema)"
                    } else {
                        &ch.schema_name
                    },
                    ch.message_encoding
                ),
                expected: format!("`{expected}` in `cdr`"),
            });
        }
        if let Some(difference) = layout_difference(&expected, &ch.schema_data) {
            return Err(ReadError::Layout {
                path: self.path.clone(),
                topic: topic.to_string(),
                type_name: expected,
                difference,
            });
        }
        Ok(ch)
    }

    /// Decodes every message on `topic` as `T`, with its log time \[ns\], in
    /// file order.
    pub fn decode<T: RosMessage>(&self, topic: &str) -> Result<Vec<(u64, T)>, ReadError> {
        let id = self.typed_channel::<T>(topic)?.id;
        self.messages
            .iter()
            .filter(|m| m.channel_id == id)
            .enumerate()
            .map(|(index, m)| {
                wire::decode::<T>(&m.data)
                    .map(|msg| (m.log_time, msg))
                    .map_err(|source| ReadError::Decode {
                        path: self.path.clone(),
                        topic: topic.to_string(),
                        index,
                        source,
                    })
            })
            .collect()
    }

    /// Decodes `m`, the message number `index` (from 0) on `topic`, as `T`
    /// (the channel checked with [`Recording::typed_channel`] before).
    pub fn decode_message<T: RosMessage>(
        &self,
        topic: &str,
        index: usize,
        m: &StoredMessage,
    ) -> Result<T, ReadError> {
        wire::decode::<T>(&m.data).map_err(|source| ReadError::Decode {
            path: self.path.clone(),
            topic: topic.to_string(),
            index,
            source,
        })
    }

    /// A value of the run metadata record.
    pub fn run_value(&self, key: &'static str) -> Result<&str, ReadError> {
        self.metadata
            .iter()
            .filter(|(name, _)| name == RUN_METADATA)
            .find_map(|(_, m)| m.get(key))
            .map(String::as_str)
            .ok_or_else(|| ReadError::MissingMetadata {
                path: self.path.clone(),
                key,
            })
    }

    /// The effective TOML configuration the run was made with.
    pub fn config_toml(&self) -> Result<&str, ReadError> {
        self.run_value(run_keys::CONFIG_TOML)
    }
}

/// How the field list of the root type in a stored `ros2msg` schema
/// differs from the embedded definition of `type_name`, if it does. CDR
/// carries no field names, so a message of another layout would decode to
/// wrong values or fail midway; this names the fields instead. A schema
/// that is empty, or that the `.msg` parser cannot read, is not judged
/// (decoding decides); comments, constants and defaults do not count.
pub fn layout_difference(type_name: &str, schema_data: &[u8]) -> Option<String> {
    use wire::schema::{self, FieldDef};
    let ours = schema::interface(type_name)?;
    let text = std::str::from_utf8(schema_data).ok()?;
    // The root definition ends at the first delimiter line.
    let root = text
        .split('\n')
        .take_while(|l| l.trim_end() != schema::DELIMITER)
        .collect::<Vec<_>>()
        .join("\n");
    if root.trim().is_empty() {
        return None;
    }
    let fields = |text: &str| -> Option<Vec<FieldDef>> {
        let all = schema::parse_fields(ours.package, type_name, text).ok()?;
        Some(all.into_iter().filter(|f| !f.is_constant).collect())
    };
    let (theirs, ours) = (fields(&root)?, fields(ours.text)?);
    if theirs == ours {
        return None;
    }
    // An older layout, the first fields of ours, that the decoder reads.
    if ours.starts_with(&theirs) && schema::older_layouts(type_name).contains(&theirs.len()) {
        return None;
    }
    let names = |v: &[FieldDef]| v.iter().map(|f| f.name.clone()).collect::<Vec<_>>();
    let (theirs_n, ours_n) = (names(&theirs), names(&ours));
    let missing: Vec<&str> = ours_n
        .iter()
        .filter(|n| !theirs_n.contains(n))
        .map(String::as_str)
        .collect();
    let extra: Vec<&str> = theirs_n
        .iter()
        .filter(|n| !ours_n.contains(n))
        .map(String::as_str)
        .collect();
    let mut parts = Vec::new();
    if !missing.is_empty() {
        parts.push(format!("not in the file: {}", missing.join(", ")));
    }
    if !extra.is_empty() {
        parts.push(format!("only in the file: {}", extra.join(", ")));
    }
    if parts.is_empty() {
        parts.push("the same field names in another order or of other types".to_string());
    }
    Some(parts.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::schema::ros2msg_schema;

    const STATE: &str = "boomsim_msgs/msg/BoomState";

    #[test]
    fn a_schema_of_this_build_has_no_layout_difference() {
        for i in crate::wire::schema::INTERFACES {
            let name = format!("{}/msg/{}", i.package, i.name);
            let text = ros2msg_schema(&name).unwrap();
            assert_eq!(layout_difference(&name, text.as_bytes()), None, "{name}");
        }
        // rosbag2's text of the same type, other comments and a default.
        let foreign =
            "# This was originally provided as an example message.\nfloat64 data 0.0 # [m/s]\n";
        assert_eq!(
            layout_difference("std_msgs/msg/Float64", foreign.as_bytes()),
            None
        );
        assert_eq!(layout_difference(STATE, b""), None);
    }

    /// A BoomState recorded before the energy balance and the guide
    /// reaction were added is refused naming what it lacks.
    #[test]
    fn an_older_boom_state_layout_names_the_missing_fields() {
        let ours = ros2msg_schema(STATE).unwrap();
        let old: String = ours
            .lines()
            .filter(|l| {
                !(l.starts_with("float64 ")
                    && (l.contains("energy_change")
                        || l.contains("_work")
                        || l.contains("dissipated")
                        || l.contains("energy_residual")
                        || (l.contains("reaction_")
                            && !l.contains("lateral")
                            && !l.contains("torsional"))))
            })
            .map(|l| format!("{l}\n"))
            .collect();
        let d = layout_difference(STATE, old.as_bytes()).expect("a difference");
        assert!(
            d.starts_with("not in the file: energy_change, gravity_work,")
                && d.ends_with("reaction_moment")
                && !d.contains("only in the file"),
            "{d}"
        );
        // Same names, another order.
        let swapped = ours.replacen(
            "float64 kinetic_energy\nfloat64 strain_energy",
            "float64 strain_energy\nfloat64 kinetic_energy",
            1,
        );
        assert_ne!(swapped, ours);
        let d = layout_difference(STATE, swapped.as_bytes()).expect("a difference");
        assert!(d.contains("another order"), "{d}");
    }
}
