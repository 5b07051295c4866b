//! MCAP recording of runs in the form ROS 2 tools read, and reading back.
//!
//! A recording is an MCAP file in rosbag2's form: profile `ros2`, schemas
//! `pkg/msg/Type` with encoding `ros2msg` (generated from the `.msg` files,
//! see [`crate::wire::schema`]), channels with message encoding `cdr` and
//! the `offered_qos_profiles` and `topic_type_hash` (REP-2011) metadata,
//! zstd-compressed chunks. Log time and publish time are the simulated time
//! in nanoseconds.
//!
//! A metadata record named [`RUN_METADATA`] holds what reproduces the run:
//! the exact effective TOML configuration, where it came from, and the
//! solver version. It is written first, before any chunk, so it survives
//! any crash.
//!
//! Crash safety: a chunk is closed (its header completed) when it reaches
//! the chunk size and on every [`Recorder::flush`]; a process killed
//! mid-run loses only the open chunk. [`Recorder::finish`] writes the
//! summary and footer. A recorder that saw a write error refuses further
//! writes (the file may still be read up to its last complete chunk).

pub mod reader;

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use crate::core::Snapshot;
use crate::wire::topics::{self as table, Topic, TopicNames};
use crate::wire::{
    self, convert, schema, sim_time_nanos, RosMessage, SchemaError, StepEncoding, TFMessage,
    WireError,
};

pub use crate::wire::qos::{Durability, Qos, Reliability};
pub use reader::{
    decompressed_bytes_allowed, ChannelCount, Keep, ReadError, Recording, RecordingStream,
    TopicStats, TopicStream, DECOMPRESSED_BYTES_SLACK, MAX_EXPANSION_RATIO, MAX_RECORD_BYTES,
};

/// The topic names of an offline recording, by name: each is the default
/// name of its row of the topic table ([`crate::wire::topics`]).
pub mod topic_names {
    use crate::wire::Topic;

    /// `boomsim_msgs/msg/BoomState`
    pub const STATE: &str = Topic::State.default_name();
    /// `geometry_msgs/msg/PoseStamped`
    pub const TIP_POSE: &str = Topic::TipPose.default_name();
    /// `nav_msgs/msg/Path`
    pub const SHAPE: &str = Topic::Shape.default_name();
    /// `tf2_msgs/msg/TFMessage`
    pub const TF: &str = Topic::Tf.default_name();
    /// `rosgraph_msgs/msg/Clock`
    pub const CLOCK: &str = Topic::Clock.default_name();
    /// `std_msgs/msg/Float64`: deployment speed commands actually applied \[m/s\].
    pub const DEPLOY_SPEED: &str = Topic::DeploySpeed.default_name();
    /// `std_msgs/msg/Float64`: hub rate commands actually applied \[rad/s\].
    pub const BASE_RATE: &str = Topic::BaseRate.default_name();
    /// `tf2_msgs/msg/TFMessage`, once at the start (transient local).
    pub const TF_STATIC: &str = Topic::TfStatic.default_name();
    /// `sensor_msgs/msg/JointState`
    pub const JOINT_STATES: &str = Topic::JointStates.default_name();
    /// `visualization_msgs/msg/MarkerArray`
    pub const MARKERS: &str = Topic::Markers.default_name();
    /// `diagnostic_msgs/msg/DiagnosticArray` (the node's recordings only).
    pub const DIAGNOSTICS: &str = Topic::Diagnostics.default_name();
    /// `boomsim_msgs/msg/LengthGoal`: `~/deploy_to` goals handed to the
    /// core (only if a goal was taken).
    pub const LENGTH_GOAL: &str = Topic::LengthGoal.default_name();
    /// `boomsim_msgs/msg/GoalCancel`: `~/deploy_to` cancels that braked a
    /// goal (only if one did).
    pub const GOAL_CANCEL: &str = Topic::GoalCancel.default_name();
}

/// Name of the metadata record describing the run.
pub const RUN_METADATA: &str = "boomsim_run";
/// Keys of the [`RUN_METADATA`] record.
pub mod run_keys {
    /// The effective TOML configuration, verbatim.
    pub const CONFIG_TOML: &str = "config_toml";
    /// Where the configuration came from (file path, overrides).
    pub const CONFIG_SOURCE: &str = "config_source";
    /// `boomsim <crate version>`.
    pub const SOLVER_VERSION: &str = "solver_version";
    /// How often states were recorded.
    pub const RECORD_EVERY: &str = "record_every";
}

/// `boomsim <version>` of this build.
pub fn solver_version() -> String {
    format!("boomsim {}", env!("CARGO_PKG_VERSION"))
}

/// How often a run's recorder ([`crate::run::CrashSafeRecorder`]) records
/// a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RecordEvery {
    /// Every k-th step (k >= 1), counting from step 0.
    Steps(u64),
    /// At most once per this much simulated time \[s\] (> 0): the first
    /// snapshot at or after each multiple of it.
    SimSeconds(f64),
}

impl Default for RecordEvery {
    fn default() -> Self {
        RecordEvery::Steps(1)
    }
}

impl std::fmt::Display for RecordEvery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordEvery::Steps(k) => write!(f, "every {k} steps"),
            RecordEvery::SimSeconds(dt) => write!(f, "every {dt} s of simulated time"),
        }
    }
}

/// The [`RecordEvery`] a recording stores under [`run_keys::RECORD_EVERY`]
/// that does not read back.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("recording rate `{0}` is not `every K steps` (K >= 1) or `every DT s of simulated time` (DT > 0)")]
pub struct RecordEveryError(pub String);

/// Reads back what [`Display`](std::fmt::Display) writes.
impl std::str::FromStr for RecordEvery {
    type Err = RecordEveryError;

    fn from_str(text: &str) -> Result<RecordEvery, RecordEveryError> {
        let bad = || RecordEveryError(text.to_string());
        let words: Vec<&str> = text.split_whitespace().collect();
        match words.as_slice() {
            ["every", k, "steps"] => match k.parse::<u64>() {
                Ok(k) if k >= 1 => Ok(RecordEvery::Steps(k)),
                _ => Err(bad()),
            },
            ["every", dt, "s", "of", "simulated", "time"] => match dt.parse::<f64>() {
                Ok(dt) if dt.is_finite() && dt > 0.0 => Ok(RecordEvery::SimSeconds(dt)),
                _ => Err(bad()),
            },
            _ => Err(bad()),
        }
    }
}

/// Which states a recording keeps under a [`RecordEvery`]: the first one,
/// then those the rate asks for, each step at most once. The recorder
/// uses it, and so does the live view ([`crate::live`]), so that a live
/// stream holds the very states of the recording made in the same run.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSampler {
    every: RecordEvery,
    next_record_time: f64,
    last_taken_step: Option<u64>,
}

impl StateSampler {
    pub fn new(every: RecordEvery) -> StateSampler {
        StateSampler {
            every,
            next_record_time: 0.0,
            last_taken_step: None,
        }
    }

    /// Whether the rate asks for `snap` (the first state always). Call
    /// [`StateSampler::taken`] when it is taken.
    pub fn is_due(&self, snap: &Snapshot) -> bool {
        match self.last_taken_step {
            None => true,
            Some(last) if last == snap.step => false,
            Some(_) => match self.every {
                RecordEvery::Steps(k) => snap.step.is_multiple_of(k),
                // A relative slack keeps round-off in t = n h from skipping
                // a multiple of the interval.
                RecordEvery::SimSeconds(dt) => snap.time >= self.next_record_time - 1e-9 * dt,
            },
        }
    }

    /// Whether `snap`, the last state of a run, is still to be taken (it
    /// is, unless its step was taken already).
    pub fn is_final_due(&self, snap: &Snapshot) -> bool {
        self.last_taken_step != Some(snap.step)
    }

    /// `snap` was taken.
    pub fn taken(&mut self, snap: &Snapshot) {
        self.last_taken_step = Some(snap.step);
        if let RecordEvery::SimSeconds(dt) = self.every {
            while self.next_record_time <= snap.time + 1e-9 * dt {
                self.next_record_time += dt;
            }
        }
    }
}

/// Recorder settings. The defaults record every step in 1 MiB chunks.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordOptions {
    /// Default: every step.
    pub every: RecordEvery,
    /// Target uncompressed chunk size \[bytes\]; a chunk is closed when it
    /// grows past it. Default: 1 MiB (the mcap crate's default).
    pub chunk_size: u64,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            every: RecordEvery::default(),
            chunk_size: mcap::WriteOptions::DEFAULT_CHUNK_SIZE,
        }
    }
}

/// What reproduces a run, stored in the [`RUN_METADATA`] record.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunMetadata {
    pub config_toml: String,
    pub config_source: String,
}

/// A recording that cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot create recording `{}`: {source} (give a path in a writable directory)", path.display())]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("recording option {option} = {value} is not accepted: {accepted}")]
    BadOption {
        option: &'static str,
        value: String,
        accepted: &'static str,
    },
    #[error("writing recording `{file}`: {source}")]
    Mcap {
        file: String,
        source: mcap::McapError,
    },
    #[error("recording `{file}`: topic `{topic}` already carries {existing}, cannot write a {requested} on it")]
    TopicType {
        file: String,
        topic: String,
        existing: String,
        requested: String,
    },
    #[error("recording `{file}`: no schema for {type_name}: {source}")]
    Schema {
        file: String,
        type_name: String,
        source: SchemaError,
    },
    #[error("recording `{file}`, topic `{topic}`: {source}")]
    Encode {
        file: String,
        topic: String,
        source: WireError,
    },
    #[error("recording `{file}` failed earlier and accepts no more writes (its complete chunks are readable)")]
    Poisoned { file: String },
}

/// A registered channel of a table topic.
#[derive(Debug, Clone, Copy)]
struct Channel {
    id: u16,
    sequence: u32,
}

/// A registered channel of a topic outside the table (a file written by
/// hand, by a test or a tool, on topics of its own).
struct OtherChannel {
    channel: Channel,
    /// `pkg/msg/Type`, formatted once, for errors.
    type_name: String,
    /// The package and type within it, compared per message.
    type_parts: (&'static str, &'static str),
}

/// Counts of a finished recording of a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordSummary {
    pub message_count: u64,
    pub states_recorded: u64,
}

/// An MCAP writer in rosbag2 form with a typed, general API
/// ([`Recorder::write`]: a message of a wire type on a topic at a time) and
/// [`Recorder::write_step_encoding`] for the messages of a step, encoded
/// once by the run ([`crate::wire::PublishedStep`]). Which states are
/// recorded, and when the chunk is closed, is the run's recorder's
/// ([`crate::run::CrashSafeRecorder`]).
///
/// A topic of the table ([`Topic`]) has its channel by row: registered on
/// first use (or up front, [`Recorder::add_topics`], but the rows
/// registered on first write: the `~/deploy_to` goals and cancels) under
/// the recorder's [`TopicNames`], then written to by its id (mcap's
/// `write_to_known_channel`), with no name formatted or looked up per
/// message. Topics outside the table ([`Recorder::write`] on a name of its
/// own) are found by name.
pub struct Recorder<W: Write + Seek = BufWriter<File>> {
    writer: mcap::Writer<W>,
    file: String,
    schemas: HashMap<String, u16>,
    /// The channel of each table topic, by row, once registered.
    table: [Option<Channel>; Topic::COUNT],
    /// Channels of topics outside the table, by name.
    others: HashMap<String, OtherChannel>,
    buf: Vec<u8>,
    names: TopicNames,
    message_count: u64,
    poisoned: bool,
}

impl Recorder<BufWriter<File>> {
    /// Creates (truncates) `path` and writes the header and run metadata.
    /// Fails at once if the path cannot be written, so callers can check
    /// before a long simulation starts.
    pub fn create(
        path: &Path,
        options: &RecordOptions,
        run: &RunMetadata,
    ) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let mut rec = Recorder::new(
            BufWriter::new(file),
            path.display().to_string(),
            options,
            run,
        )?;
        // Make the header and metadata reach the file now.
        rec.flush()?;
        Ok(rec)
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// A recorder on any seekable writer; `file` names it in errors.
    pub fn new(
        writer: W,
        file: String,
        options: &RecordOptions,
        run: &RunMetadata,
    ) -> Result<Self, RecordError> {
        match options.every {
            RecordEvery::Steps(0) => {
                return Err(RecordError::BadOption {
                    option: "record every (steps)",
                    value: "0".into(),
                    accepted: "an integer >= 1",
                })
            }
            RecordEvery::SimSeconds(dt) if !(dt.is_finite() && dt > 0.0) => {
                return Err(RecordError::BadOption {
                    option: "record interval (simulated seconds)",
                    value: format!("{dt}"),
                    accepted: "a finite number > 0",
                })
            }
            _ => {}
        }
        if options.chunk_size == 0 {
            return Err(RecordError::BadOption {
                option: "chunk size (bytes)",
                value: "0".into(),
                accepted: "an integer >= 1",
            });
        }
        let mcap_err = |source| RecordError::Mcap {
            file: file.clone(),
            source,
        };
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("{} (mcap-rs)", solver_version()))
            .compression(Some(mcap::Compression::Zstd))
            // The simulation thread is the one to use; no zstd worker pool.
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size))
            .create(writer)
            .map_err(mcap_err)?;
        let mut rec = Recorder {
            writer,
            file: file.clone(),
            schemas: HashMap::new(),
            table: [None; Topic::COUNT],
            others: HashMap::new(),
            buf: Vec::new(),
            names: TopicNames::default(),
            message_count: 0,
            poisoned: false,
        };
        let mut metadata = BTreeMap::new();
        metadata.insert(run_keys::CONFIG_TOML.to_string(), run.config_toml.clone());
        metadata.insert(
            run_keys::CONFIG_SOURCE.to_string(),
            run.config_source.clone(),
        );
        metadata.insert(run_keys::SOLVER_VERSION.to_string(), solver_version());
        metadata.insert(
            run_keys::RECORD_EVERY.to_string(),
            options.every.to_string(),
        );
        rec.writer
            .write_metadata(&mcap::records::Metadata {
                name: RUN_METADATA.to_string(),
                metadata,
            })
            .map_err(mcap_err)?;
        Ok(rec)
    }

    fn check(&self) -> Result<(), RecordError> {
        if self.poisoned {
            Err(RecordError::Poisoned {
                file: self.file.clone(),
            })
        } else {
            Ok(())
        }
    }

    fn mcap<T>(&mut self, r: mcap::McapResult<T>) -> Result<T, RecordError> {
        r.map_err(|source| {
            self.poisoned = true;
            RecordError::Mcap {
                file: self.file.clone(),
                source,
            }
        })
    }

    /// Takes `names` for the table's topics and registers those of them
    /// registered up front ([`table::Registration::UpFront`]: all but the goals
    /// and cancels, which come on first write) with the table's QoS, in
    /// table order (the node registers its remapped names up front). Call
    /// it before writing: a table topic already registered keeps its
    /// channel.
    pub fn add_topics(&mut self, names: &TopicNames) -> Result<(), RecordError> {
        self.names = names.clone();
        for topic in Topic::registered_up_front() {
            self.table_channel(topic)?;
        }
        Ok(())
    }

    /// The schema id of the type `type_name` (`pkg/msg/Type`), registered
    /// on first use.
    fn schema_id(&mut self, type_name: &str) -> Result<u16, RecordError> {
        if let Some(&id) = self.schemas.get(type_name) {
            return Ok(id);
        }
        let text = schema::ros2msg_schema(type_name).map_err(|source| RecordError::Schema {
            file: self.file.clone(),
            type_name: type_name.to_owned(),
            source,
        })?;
        let r = self
            .writer
            .add_schema(type_name, "ros2msg", text.as_bytes());
        let id = self.mcap(r)?;
        self.schemas.insert(type_name.to_owned(), id);
        Ok(id)
    }

    /// Registers a channel of type `type_name` (`pkg/msg/Type`) on `name`
    /// with rosbag2's metadata for `qos`.
    fn add_channel(
        &mut self,
        name: &str,
        type_name: &str,
        qos: Qos,
    ) -> Result<Channel, RecordError> {
        self.check()?;
        let schema_id = self.schema_id(type_name)?;
        let type_hash =
            schema::rihs01_type_hash(type_name).map_err(|source| RecordError::Schema {
                file: self.file.clone(),
                type_name: type_name.to_owned(),
                source,
            })?;
        let mut metadata = BTreeMap::new();
        metadata.insert(
            "offered_qos_profiles".to_string(),
            qos.offered_qos_profiles_yaml(),
        );
        metadata.insert("topic_type_hash".to_string(), type_hash);
        let r = self.writer.add_channel(schema_id, name, "cdr", &metadata);
        let id = self.mcap(r)?;
        Ok(Channel { id, sequence: 0 })
    }

    /// The channel of a table topic, registered on first use under the
    /// recorder's name for it, with its row's type and QoS.
    fn table_channel(&mut self, topic: Topic) -> Result<&mut Channel, RecordError> {
        if self.table[topic.index()].is_none() {
            let spec = topic.spec();
            let name = self.names.name(topic).to_owned();
            if let Some(other) = self.others.get(&name) {
                return Err(self.type_error(&name, &other.type_name, spec.type_name.to_owned()));
            }
            self.table[topic.index()] = Some(self.add_channel(&name, spec.type_name, spec.qos)?);
        }
        Ok(self.table[topic.index()]
            .as_mut()
            .expect("registered just now"))
    }

    /// Registers `topic` for messages of type `T` with the given QoS.
    /// [`Recorder::write`] does this on first use with the table's QoS
    /// ([`crate::wire::topics::qos_of`]);
    /// calling it again for the same topic and type is a no-op. A topic
    /// named as a table topic of this recorder, with the row's type, is
    /// that topic's channel; with another type (a file made to be refused
    /// by its readers, say) it is a topic of its own, unless the table
    /// topic has its channel already.
    pub fn add_topic<T: RosMessage>(&mut self, topic: &str, qos: Qos) -> Result<u16, RecordError> {
        self.add_topic_with::<T>(topic, || qos)
    }

    /// [`Recorder::add_topic`] with the QoS asked for only when a channel
    /// is registered (no type name formatted, no QoS looked up, for a
    /// topic registered already).
    fn add_topic_with<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: impl FnOnce() -> Qos,
    ) -> Result<u16, RecordError> {
        self.check()?;
        if let Some(t) = self.names.topic_named(topic) {
            if t.spec().carries::<T>() || self.table[t.index()].is_some() {
                self.check_type::<T>(t)?;
                return Ok(self.table_channel(t)?.id);
            }
        }
        if let Some(ch) = self.others.get(topic) {
            return if ch.type_parts == (T::PACKAGE, T::NAME) {
                Ok(ch.channel.id)
            } else {
                Err(self.type_error(topic, &ch.type_name, T::type_name()))
            };
        }
        let type_name = T::type_name();
        let channel = self.add_channel(topic, &type_name, qos())?;
        let type_parts = (T::PACKAGE, T::NAME);
        self.others.insert(
            topic.to_string(),
            OtherChannel {
                channel,
                type_name,
                type_parts,
            },
        );
        Ok(channel.id)
    }

    fn type_error(&self, topic: &str, existing: &str, requested: String) -> RecordError {
        RecordError::TopicType {
            file: self.file.clone(),
            topic: topic.to_string(),
            existing: existing.to_owned(),
            requested,
        }
    }

    /// Refuses a `T` on a table topic of another type.
    fn check_type<T: RosMessage>(&self, topic: Topic) -> Result<(), RecordError> {
        if topic.spec().carries::<T>() {
            Ok(())
        } else {
            Err(self.type_error(
                self.names.name(topic),
                topic.spec().type_name,
                T::type_name(),
            ))
        }
    }

    /// Writes `data` (encapsulation header + CDR body) on `channel`.
    fn write_on(
        &mut self,
        channel: Channel,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let header = mcap::records::MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time,
            publish_time: log_time,
        };
        let r = self.writer.write_to_known_channel(&header, data);
        self.mcap(r)?;
        self.message_count += 1;
        Ok(())
    }

    /// Writes the encoded message `data` (encapsulation header + CDR body,
    /// see [`crate::wire::encode`]) on the table topic `topic` at
    /// `log_time` \[ns\].
    pub fn write_encoded(
        &mut self,
        topic: Topic,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        self.check()?;
        let channel = self.table_channel(topic)?;
        channel.sequence = channel.sequence.wrapping_add(1);
        let channel = *channel;
        self.write_on(channel, log_time, data)
    }

    /// Writes one message on the table topic `topic` at `log_time` \[ns\]
    /// (also its publish time).
    pub fn write_topic<T: RosMessage>(
        &mut self,
        topic: Topic,
        log_time: u64,
        msg: &T,
    ) -> Result<(), RecordError> {
        self.check()?;
        self.check_type::<T>(topic)?;
        let mut buf = std::mem::take(&mut self.buf);
        let encoded = wire::encode_into(msg, &mut buf).map_err(|source| RecordError::Encode {
            file: self.file.clone(),
            topic: self.names.name(topic).to_owned(),
            source,
        });
        let result = encoded.and_then(|()| self.write_encoded(topic, log_time, &buf));
        self.buf = buf;
        result
    }

    /// Writes one message on `topic` at `log_time` \[ns\] (also its publish
    /// time): a table topic by its name here, or any other topic.
    pub fn write<T: RosMessage>(
        &mut self,
        topic: &str,
        log_time: u64,
        msg: &T,
    ) -> Result<(), RecordError> {
        if let Some(t) = self.names.topic_named(topic) {
            if t.spec().carries::<T>() {
                return self.write_topic(t, log_time, msg);
            }
        }
        self.add_topic_with::<T>(topic, || table::qos_of(topic))?;
        wire::encode_into(msg, &mut self.buf).map_err(|source| RecordError::Encode {
            file: self.file.clone(),
            topic: topic.to_string(),
            source,
        })?;
        let entry = self
            .others
            .get_mut(topic)
            .expect("add_topic registered the channel");
        entry.channel.sequence = entry.channel.sequence.wrapping_add(1);
        let channel = entry.channel;
        let buf = std::mem::take(&mut self.buf);
        let result = self.write_on(channel, log_time, &buf);
        self.buf = buf;
        result
    }

    /// Writes one step's encoded messages ([`StepEncoding`]) on their
    /// topics, in the table's order, at `log_time` \[ns\]: the node's
    /// recording of what it published, the bytes it published.
    pub fn write_step_encoding(
        &mut self,
        log_time: u64,
        step: &StepEncoding,
    ) -> Result<(), RecordError> {
        for (topic, bytes) in step.iter() {
            self.write_encoded(topic, log_time, bytes)?;
        }
        Ok(())
    }

    /// Records the static transform of the run (`/tf_static`, see
    /// [`crate::wire::frames`]) at simulated time `time` \[s\]: once, before
    /// the first state.
    pub fn write_tf_static(&mut self, time: f64, msg: &TFMessage) -> Result<(), RecordError> {
        self.write_topic(Topic::TfStatic, sim_time_nanos(time), msg)
    }

    /// Records a deployment speed command \[m/s\] handed to the core at
    /// simulated time `time` \[s\] (before the step that starts then) on
    /// `/boom/deploy_speed`; see [`crate::run`] for the contract.
    pub fn write_command(&mut self, time: f64, speed: f64) -> Result<(), RecordError> {
        self.write_command_on(Topic::DeploySpeed, time, speed)
    }

    /// Records a hub rate command \[rad/s\] handed to the core at simulated
    /// time `time` \[s\] on `/boom/base_rate`, by the same contract.
    pub fn write_hub_rate_command(&mut self, time: f64, rate: f64) -> Result<(), RecordError> {
        self.write_command_on(Topic::BaseRate, time, rate)
    }

    /// Records a `~/deploy_to` goal handed to the core at simulated time
    /// `time` \[s\] (before the commands of that boundary) on
    /// [`Topic::LengthGoal`] (beside the speed command topic), registered
    /// with the first goal.
    pub fn write_length_goal(
        &mut self,
        time: f64,
        goal: &crate::wire::LengthGoal,
    ) -> Result<(), RecordError> {
        self.write_topic(Topic::LengthGoal, sim_time_nanos(time), goal)
    }

    /// Records a `~/deploy_to` cancel that braked the running goal, at
    /// the simulated time `time` \[s\] of the boundary where its brake (a 0
    /// m/s command, recorded with [`Recorder::write_command`]) was handed
    /// over, on [`Topic::GoalCancel`] (beside the goals), registered with
    /// the first cancel; the core is handed nothing more than that command.
    pub fn write_goal_cancel(
        &mut self,
        time: f64,
        cancel: &crate::wire::GoalCancel,
    ) -> Result<(), RecordError> {
        self.write_topic(Topic::GoalCancel, sim_time_nanos(time), cancel)
    }

    fn write_command_on(&mut self, topic: Topic, time: f64, value: f64) -> Result<(), RecordError> {
        self.write_topic(
            topic,
            sim_time_nanos(time),
            &convert::float64_command(value),
        )
    }

    /// Closes the open chunk and flushes it to the file: everything written
    /// so far survives a crash. Cheap enough for about once a second (the
    /// node's wall-clock flush, an offline run's `FLUSH_ELEMENT_STEPS`).
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.check()?;
        let r = self.writer.flush();
        self.mcap(r)
    }

    /// Writes the summary and footer and flushes the file; returns the
    /// number of messages written.
    pub fn finish(self) -> Result<u64, RecordError> {
        self.finish_into_inner().map(|(messages, _)| messages)
    }

    /// As [`Recorder::finish`], handing back the underlying writer.
    pub fn finish_into_inner(mut self) -> Result<(u64, W), RecordError> {
        self.check()?;
        let r = self.writer.finish();
        self.mcap(r)?;
        let summary = self.message_count;
        let mut inner = self.writer.into_inner();
        inner.flush().map_err(|e| RecordError::Mcap {
            file: self.file.clone(),
            source: e.into(),
        })?;
        Ok((summary, inner))
    }

    /// The file name used in errors.
    pub fn file(&self) -> &str {
        &self.file
    }

    pub fn message_count(&self) -> u64 {
        self.message_count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ROS 2 node may record from a thread of its own.
    /// The stored rate reads back as written (it replaces a re-parse of
    /// the text by hand in `replay`).
    #[test]
    fn record_every_reads_back_what_it_displays() {
        for every in [
            RecordEvery::Steps(1),
            RecordEvery::Steps(10),
            RecordEvery::SimSeconds(0.005),
            RecordEvery::SimSeconds(1e-7),
        ] {
            assert_eq!(every.to_string().parse::<RecordEvery>(), Ok(every));
        }
        for bad in [
            "whenever",
            "every 0 steps",
            "every -1 s of simulated time",
            "every 2 s",
        ] {
            assert!(bad.parse::<RecordEvery>().is_err(), "{bad}");
        }
    }

    /// The channels of a finished in-memory recording, in id order, as the
    /// mcap crate's own reader lists them: (topic, schema name).
    fn channels_of(file: &[u8]) -> Vec<(String, String)> {
        let summary = mcap::Summary::read(file).unwrap().expect("a summary");
        let mut channels: Vec<_> = summary.channels.values().collect();
        channels.sort_by_key(|c| c.id);
        channels
            .iter()
            .map(|c| {
                let schema = c.schema.as_ref().expect("a schema");
                (c.topic.clone(), schema.name.clone())
            })
            .collect()
    }

    /// A node's recording (remapped names registered up front), with
    /// `goals` goals each followed by a cancel.
    fn node_recording(goals: usize) -> Vec<(String, String)> {
        let mut rec = Recorder::new(
            std::io::Cursor::new(Vec::new()),
            "in memory".into(),
            &RecordOptions::default(),
            &RunMetadata::default(),
        )
        .unwrap();
        let names = TopicNames::from_table(|spec| match spec.topic {
            Topic::DeploySpeed => "/sat1/cmd".to_owned(),
            _ => format!("/sat1{}", spec.name),
        });
        rec.add_topics(&names).unwrap();
        rec.write_command(0.1, 0.05).unwrap();
        for k in 0..goals {
            let goal = crate::wire::LengthGoal {
                target_length: 0.3 + 0.1 * k as f64,
                max_speed: 0.0,
            };
            rec.write_length_goal(0.2 + k as f64, &goal).unwrap();
            let cancel = crate::wire::GoalCancel {
                target_length: goal.target_length,
                max_speed: goal.max_speed,
            };
            rec.write_goal_cancel(0.3 + k as f64, &cancel).unwrap();
        }
        let (_, file) = rec.finish_into_inner().unwrap();
        channels_of(file.get_ref())
    }

    /// The goal and cancel topics are rows registered on first write: a
    /// recording without a goal has neither; with goals they come after
    /// every topic registered up front, beside the (remapped) speed topic,
    /// once each however many goals were written.
    #[test]
    fn goal_topics_are_registered_on_first_write_beside_the_speed_topic() {
        let up_front: Vec<(String, String)> = Topic::registered_up_front()
            .map(|t| {
                let name = match t {
                    Topic::DeploySpeed => "/sat1/cmd".to_owned(),
                    _ => format!("/sat1{}", t.spec().name),
                };
                (name, t.spec().type_name.to_owned())
            })
            .collect();
        assert_eq!(node_recording(0), up_front);
        let mut with_goals = up_front;
        with_goals.push((
            "/sat1/length_goal".into(),
            "boomsim_msgs/msg/LengthGoal".into(),
        ));
        with_goals.push((
            "/sat1/length_goal_cancel".into(),
            "boomsim_msgs/msg/GoalCancel".into(),
        ));
        assert_eq!(node_recording(1), with_goals);
        assert_eq!(node_recording(3), with_goals);
    }

    #[test]
    fn a_recorder_can_move_to_another_thread() {
        fn assert_send<T: Send>() {}
        assert_send::<Recorder>();
        assert_send::<Recording>();
    }
}
