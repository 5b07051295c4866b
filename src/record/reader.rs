//! Reading a recording back: every message, the run metadata, and what a
//! damaged file still holds.
//!
//! The file is read front to back with the mcap crate's sans-I/O linear
//! reader, so no summary is needed. Chunks are decompressed and their CRC
//! checked before any of their records is used (`prevalidate_chunk_crcs`):
//! a file whose writer was killed ends in a chunk with placeholder lengths
//! (`u64::MAX`), and everything before it, i.e. every complete chunk, is
//! recovered, with a warning in [`Recording::damage`]. A file that does not
//! start with the MCAP magic is refused.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::wire::{self, RosMessage, WireError};

use super::{run_keys, RUN_METADATA};

/// Largest record or chunk accepted [bytes]; recordings use 1 MiB chunks,
/// so only damage comes near it.
const RECORD_LENGTH_LIMIT: usize = 1 << 30;

/// A recording that cannot be read (or lacks what was asked for).
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot open `{}`: {source}", path.display())]
    Open {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("`{}` is not an MCAP file: {reason} (expected a recording written by `boomsim simulate --out FILE.mcap` or rosbag2's MCAP storage)", path.display())]
    NotMcap { path: PathBuf, reason: String },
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
    pub schema_data: Vec<u8>,
}

/// A message as stored: undecoded bytes (encapsulation header + CDR).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoredMessage {
    pub channel_id: u16,
    pub sequence: u32,
    /// [ns]
    pub log_time: u64,
    /// [ns]
    pub publish_time: u64,
    pub data: Vec<u8>,
}

/// Message count and log-time span of one topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicStats {
    pub topic: String,
    pub type_name: String,
    pub count: u64,
    /// [ns]
    pub first_log_time: Option<u64>,
    /// [ns]
    pub last_log_time: Option<u64>,
}

/// Message count and log-time span [ns] of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ChannelCount {
    pub count: u64,
    pub first_log_time: u64,
    pub last_log_time: u64,
}

/// Which messages [`Recording::read_with`] keeps.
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
    /// [`Recording::open_topics`]).
    pub messages: Vec<StoredMessage>,
    /// Count and log-time span of every channel's messages, kept or not.
    pub counts: BTreeMap<u16, ChannelCount>,
    /// Metadata records by name, in file order.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Why the file ended early, if it did: everything before the damage
    /// (all complete chunks) is in `messages`.
    pub damage: Option<String>,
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
        let file = File::open(path).map_err(|source| ReadError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        Recording::read_with(std::io::BufReader::new(file), path, keep)
    }

    /// Reads a recording from `source`, keeping all messages; `path` names
    /// it in errors.
    pub fn read_from(source: impl Read, path: &Path) -> Result<Recording, ReadError> {
        Recording::read_with(source, path, Keep::All)
    }

    /// Reads a recording from `source`, keeping the messages `keep` asks for.
    pub fn read_with(
        mut source: impl Read,
        path: &Path,
        keep: Keep<'_>,
    ) -> Result<Recording, ReadError> {
        let mut rec = Recording {
            path: path.to_path_buf(),
            ..Default::default()
        };
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(RECORD_LENGTH_LIMIT),
        );
        let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
        let mut bytes_read: u64 = 0;
        let mut message_count: u64 = 0;
        // Channel id -> whether its messages are kept.
        let mut kept: BTreeMap<u16, bool> = BTreeMap::new();
        let mut saw_magic = false;
        let mut saw_footer = false;
        let mut failure: Option<String> = None;
        while let Some(event) = reader.next_event() {
            let event = match event {
                Ok(e) => e,
                Err(e) => {
                    failure = Some(e.to_string());
                    break;
                }
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let buf = reader.insert(need.min(1 << 20));
                    match source.read(buf) {
                        Ok(n) => {
                            bytes_read += n as u64;
                            reader.notify_read(n);
                        }
                        Err(e) => {
                            reader.notify_read(0);
                            failure = Some(format!("read error: {e}"));
                            break;
                        }
                    }
                }
                LinearReadEvent::Record { opcode, data } => {
                    saw_magic = true;
                    // Only the records used here are parsed: mcap 0.26's
                    // parse_record panics on an attachment shorter than its
                    // header (found by fuzz/replay_reader), and indexes and
                    // attachments carry nothing a linear read needs.
                    use mcap::records::op;
                    if !matches!(
                        opcode,
                        op::HEADER
                            | op::FOOTER
                            | op::SCHEMA
                            | op::CHANNEL
                            | op::MESSAGE
                            | op::METADATA
                    ) {
                        continue;
                    }
                    let record = match mcap::parse_record(opcode, data) {
                        Ok(r) => r,
                        Err(e) => {
                            failure = Some(format!("bad record (opcode 0x{opcode:02x}): {e}"));
                            break;
                        }
                    };
                    match record {
                        Record::Header(h) => {
                            rec.profile = h.profile;
                            rec.library = h.library;
                        }
                        Record::Schema { header, data } => {
                            schemas.insert(
                                header.id,
                                (header.name, header.encoding, data.into_owned()),
                            );
                        }
                        Record::Channel(c) => {
                            let (schema_name, schema_encoding, schema_data) =
                                schemas.get(&c.schema_id).cloned().unwrap_or_default();
                            kept.entry(c.id).or_insert(match keep {
                                Keep::All => true,
                                Keep::Topics(t) => t.contains(&c.topic.as_str()),
                            });
                            rec.channels.entry(c.id).or_insert(ChannelInfo {
                                id: c.id,
                                topic: c.topic,
                                message_encoding: c.message_encoding,
                                metadata: c.metadata,
                                schema_name,
                                schema_encoding,
                                schema_data,
                            });
                        }
                        Record::Message { header, data } => {
                            message_count += 1;
                            let t = header.log_time;
                            let c = rec.counts.entry(header.channel_id).or_insert(ChannelCount {
                                count: 0,
                                first_log_time: t,
                                last_log_time: t,
                            });
                            c.count += 1;
                            c.first_log_time = c.first_log_time.min(t);
                            c.last_log_time = c.last_log_time.max(t);
                            // Messages of unknown channels are kept too, so
                            // that nothing is silently lost.
                            if kept.get(&header.channel_id).copied().unwrap_or(true) {
                                rec.messages.push(StoredMessage {
                                    channel_id: header.channel_id,
                                    sequence: header.sequence,
                                    log_time: header.log_time,
                                    publish_time: header.publish_time,
                                    data: data.into_owned(),
                                });
                            }
                        }
                        Record::Metadata(m) => rec.metadata.push((m.name, m.metadata)),
                        Record::Footer(_) => saw_footer = true,
                        _ => {}
                    }
                }
            }
        }
        if !saw_magic {
            let reason = match (&failure, bytes_read) {
                (_, 0) => "the file is empty".to_string(),
                (Some(f), n) if n < 8 => format!("only {n} bytes ({f})"),
                (Some(f), _) => format!("it does not start with the MCAP magic bytes ({f})"),
                (None, n) => format!("{n} bytes and no MCAP record"),
            };
            return Err(ReadError::NotMcap {
                path: path.to_path_buf(),
                reason,
            });
        }
        if let Some(f) = failure {
            rec.damage = Some(format!(
                "the file is truncated or damaged after {message_count} messages ({f}); \
                 only the complete chunks before that point were read (was the recorder killed?)"
            ));
        } else if !saw_footer {
            rec.damage = Some(format!(
                "the file ends without a footer after {message_count} messages; \
                 it is truncated (was the recorder killed?) but all its records were read"
            ));
        }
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

    /// Log-time span of all messages [ns].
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

    /// Decodes every message on `topic` as `T`, with its log time [ns], in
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

    /// As [`Recording::decode`], but at least one message is required.
    pub fn decode_nonempty<T: RosMessage>(&self, topic: &str) -> Result<Vec<(u64, T)>, ReadError> {
        let all = self.decode::<T>(topic)?;
        if all.is_empty() {
            return Err(ReadError::NoMessages {
                path: self.path.clone(),
                topic: topic.to_string(),
                expected: T::type_name(),
            });
        }
        Ok(all)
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
                        || l.contains("reaction_")))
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
