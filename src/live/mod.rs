//! The live view: a Foxglove WebSocket server on the messages of a run
//! (`simulate --live`, `replay --live`, `node --live`).
//!
//! # What it serves
//!
//! One channel per row of the topic table ([`crate::wire::topics::TOPICS`])
//! registered up front (all but the `~/deploy_to` goals and cancels, which
//! a recording registers on first write and the live view never writes),
//! under the run's topic names, with the schema and encodings the recorder
//! writes: schema name `pkg/msg/Type`, schema encoding `ros2msg` (the text
//! of [`crate::wire::schema::ros2msg_schema`]), message encoding `cdr`, and
//! the channel metadata `offered_qos_profiles` and `topic_type_hash` of an
//! MCAP channel. So Foxglove decodes the live messages exactly as it
//! decodes our recordings, and a layout made on a recording works live.
//! Channels are made by iterating the table: a topic added to it is served
//! without a change here.
//!
//! Each message is sent as the bytes the recorder writes for it: the
//! step's [`StepEncoding`], encoded once for the recorder, the live view
//! and (in the node) DDS, by the node's loop or by the offline run
//! ([`crate::run`]; [`LiveServer::publish_step`] encodes nothing itself),
//! 4-byte CDR little-endian encapsulation header, then the CDR body, with
//! the simulated time of the step \[ns\] as its log time. The protocol's
//! time capability broadcasts that time after each step, so Foxglove's
//! clock follows the simulation.
//!
//! # Commands from the GUI
//!
//! With commands accepted (`simulate`, `node`; a replay is view-only: it
//! offers no client publish, and the crate then refuses advertisements
//! and client messages itself, telling the client, so that
//! [`Refusal::ViewOnly`] only guards the listener), the
//! server offers the client-publish capability with `cdr` as its only
//! supported encoding (Foxglove's Publish panel then writes CDR, not JSON).
//! A client advertises a channel and sends messages on it; each message is
//! sorted by [`route`] and [`decode_command`]:
//!
//! * a topic other than the run's deployment speed or hub rate topic is
//!   refused ([`Refusal::UnknownTopic`]);
//! * an encoding other than `cdr` ([`Refusal::WrongEncoding`]), a schema
//!   other than `std_msgs/msg/Float64` ([`Refusal::WrongType`]);
//! * a payload that is not exactly a `std_msgs/msg/Float64` in CDR: 12
//!   bytes, the encapsulation header `00 01 00 00` (little endian) or
//!   `00 00 00 00` (big endian), then the 8-byte double
//!   ([`Refusal::Malformed`]); a longer or shorter payload is refused
//!   whole, never truncated or padded;
//! * a well-formed command waits in a bounded inbox
//!   ([`MAX_PENDING_COMMANDS`]; beyond it [`Refusal::InboxFull`]) for the
//!   next step boundary.
//!
//! A refused message never reaches the solver and is not recorded: it
//! never became a command. It is counted per reason ([`LiveCounts`], in
//! the run's closing summary) and the sending client gets a warning
//! status naming the reason and what is accepted (at most one per reason
//! and second to each client, so that a flood of bad input cannot fill
//! its control queue, and one client's refusals never silence another's). A well-formed command, NaN and infinities included,
//! goes the same typed path as a DDS command: at the next boundary it is
//! handed as received to `set_commanded_speed` / `set_commanded_hub_rate`,
//! which refuse non-finite values and clamp over-limit ones and count
//! both in the state (`rejected_commands`, `clamped_commands`), and it is
//! recorded raw at the simulated time of that boundary. So a run steered
//! live replays bit for bit (`boomsim replay --check`).
//!
//! # Slow and vanished clients
//!
//! The foxglove crate (0.30) queues the messages for each client in a
//! bounded queue of `message_backlog_size` entries ([`BACKLOG`] here) and
//! drops the oldest when it is full; control messages (time, status) have
//! a queue of the same size, and a client whose control queue fills is
//! disconnected. Logging only ever tries to enqueue (it never waits on a
//! socket), so a client that never reads costs at most [`BACKLOG`] copies
//! of the largest messages and cannot stall the simulation; one that
//! disconnects is forgotten. With no subscriber on a channel nothing is
//! encoded for it.
//!
//! # Connections
//!
//! Clients connect to our own listener ([`gate`]), which hands each one
//! to the crate's server on a loopback port within named bounds: at most
//! [`MAX_LIVE_CLIENTS`] at a time (one more is answered HTTP 503 saying
//! why), the upgrade request within [`HANDSHAKE_TIMEOUT`], a client
//! message at most [`MAX_CLIENT_MESSAGE_BYTES`] and at most
//! [`MAX_CLIENT_CHANNELS`] advertised channels per client (beyond them the
//! client is closed with a reason), and accept errors survived.
//!
//! # Subprotocols
//!
//! The crate accepts only the subprotocols `foxglove.sdk.v1` and
//! `foxglove.sdk.v1.1` (the same Foxglove WebSocket protocol as the older
//! name `foxglove.websocket.v1`); a client that offers only the older name
//! gets HTTP 400.

mod gate;
mod listener;
mod view;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use foxglove::websocket::{Capability, Parameter, ParameterHandler};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use crate::run::{Command, CommandTarget};
use crate::wire::topics::{Topic, TopicNames};
use crate::wire::{self, convert, StepEncoding, WireError};

pub use gate::{
    ACCEPT_BACKOFF, HANDSHAKE_TIMEOUT, MAX_CLIENT_CHANNELS, MAX_CLIENT_MESSAGE_BYTES,
    MAX_HANDSHAKE_BYTES, MAX_LIVE_CLIENTS, THREAD_STACK_BYTES,
};
pub use listener::{decode_command, route, LiveCounts, MalformedCommand, Refusal};
pub use view::LiveView;

use listener::{Inbox, Listener, ReadOnlyParameters};

/// The address `--live` serves on when given without one: loopback only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Messages queued per client before the oldest are dropped (the crate's
/// `message_backlog_size`; its default is 1024). A step is seven messages
/// (the streamed rows of the topic table), so this holds about 70 steps:
/// a client further behind than that sees a gap, not a growing delay.
pub const BACKLOG: usize = 512;

/// How long [`LiveServer::stop`] leaves connected clients to take what is
/// queued for them before it closes the connections.
pub const DRAIN: Duration = Duration::from_millis(250);

/// Commands received and not yet handed to the core, at most.
pub const MAX_PENDING_COMMANDS: usize = 1024;

/// A parameter of the run, shown read-only in Foxglove's Parameters panel.
#[derive(Debug, Clone, PartialEq)]
pub enum LiveParameter {
    Float(f64),
    Integer(i64),
    Bool(bool),
    Text(String),
}

impl LiveParameter {
    fn parameter(&self, name: &str) -> Parameter {
        match self {
            LiveParameter::Float(x) => Parameter::float64(name, *x),
            LiveParameter::Integer(i) => Parameter::integer(name, *i),
            LiveParameter::Bool(b) => Parameter::bool(name, *b),
            LiveParameter::Text(s) => Parameter::string(name, s),
        }
    }
}

/// What to serve.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// Where to listen (`--live`); port 0 takes any free port.
    pub addr: SocketAddr,
    /// The run's topic names.
    pub names: TopicNames,
    /// Whether clients may publish commands (client publish); false for a
    /// replay.
    pub accept_commands: bool,
    /// Name and value of each parameter, in order.
    pub parameters: Vec<(String, LiveParameter)>,
    /// The server's name, as Foxglove shows it.
    pub server_name: String,
}

/// A live view that cannot be served.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("--live {addr}: cannot serve the live view there: {reason} (give a free HOST:PORT, e.g. {DEFAULT_ADDR}, or port 0 for any free port)")]
    Bind { addr: SocketAddr, reason: String },
    #[error("live view: no channel for topic `{topic}`: {reason}")]
    Channel { topic: String, reason: String },
}

/// The running server (see the module docs).
pub struct LiveServer {
    handle: Option<foxglove::WebSocketServerHandle>,
    /// Our listener on the `--live` address, in front of the crate's
    /// server (see [`gate`]).
    gate: Option<gate::Gate>,
    addr: SocketAddr,
    /// The channel of each topic registered up front, by table row.
    channels: [Option<Arc<RawChannel>>; Topic::COUNT],
    inbox: Arc<Inbox>,
    buf: Vec<u8>,
    /// `/tf_static` as last sent (log time [ns], bytes), latched.
    latched: Option<(u64, Vec<u8>)>,
    /// The parameters clients get (see [`LiveServer::update_parameter`]).
    parameters: Arc<ReadOnlyParameters>,
    // Keeps the channels' context alive as long as the server.
    _context: Arc<Context>,
}

impl LiveServer {
    /// Binds `options.addr` and advertises the channels of the table.
    pub fn start(options: &LiveOptions) -> Result<LiveServer, LiveError> {
        let context = Context::new();
        let mut channels = [const { None }; Topic::COUNT];
        for spec in Topic::registered_up_front().map(Topic::spec) {
            let topic = options.names.name(spec.topic).to_string();
            let fail = |reason: String| LiveError::Channel {
                topic: topic.clone(),
                reason,
            };
            let schema =
                wire::schema::ros2msg_schema(spec.type_name).map_err(|e| fail(e.to_string()))?;
            let hash =
                wire::schema::rihs01_type_hash(spec.type_name).map_err(|e| fail(e.to_string()))?;
            let channel = ChannelBuilder::new(topic.clone())
                .context(&context)
                .message_encoding("cdr")
                .schema(Schema::new(spec.type_name, "ros2msg", schema.into_bytes()))
                .add_metadata(
                    "offered_qos_profiles",
                    &spec.qos.offered_qos_profiles_yaml(),
                )
                .add_metadata("topic_type_hash", &hash)
                .build_raw()
                .map_err(|e| fail(e.to_string()))?;
            channels[spec.topic.index()] = Some(channel);
        }
        let inbox = Arc::new(Inbox::new(&options.names, options.accept_commands));
        let parameters = Arc::new(ReadOnlyParameters::new(
            options
                .parameters
                .iter()
                .map(|(name, value)| value.parameter(name))
                .collect(),
        ));
        let mut capabilities = vec![Capability::Time];
        if options.accept_commands {
            capabilities.push(Capability::ClientPublish);
        }
        let mut server = WebSocketServer::new()
            .context(&context)
            .name(options.server_name.clone())
            // Loopback, any port: clients come through the gate.
            .bind("127.0.0.1", 0)
            .capabilities(capabilities)
            .message_backlog_size(BACKLOG)
            .listener(Arc::new(Listener(Arc::clone(&inbox))))
            .parameter_handler(Arc::clone(&parameters) as Arc<dyn ParameterHandler>);
        if options.accept_commands {
            server = server.supported_encodings(["cdr"]);
        }
        let bind_error = |reason: String| LiveError::Bind {
            addr: options.addr,
            reason,
        };
        let handle = server
            .start_blocking()
            .map_err(|e| bind_error(e.to_string()))?;
        let upstream = SocketAddr::from(([127, 0, 0, 1], handle.port()));
        let gate = match gate::Gate::start(options.addr, upstream) {
            Ok(g) => g,
            Err(e) => {
                let _ = handle.stop();
                return Err(bind_error(e.to_string()));
            }
        };
        let addr = gate.local_addr();
        Ok(LiveServer {
            handle: Some(handle),
            gate: Some(gate),
            addr,
            channels,
            inbox,
            buf: Vec::new(),
            latched: None,
            parameters,
            _context: context,
        })
    }

    /// A parameter's new value (a run-time set of the node's, so that the
    /// live view shows what DDS does): what a client asking from now on
    /// gets, and sent to the clients subscribed to it. A name the server
    /// was not started with changes nothing.
    pub fn update_parameter(&self, name: &str, value: &LiveParameter) {
        let parameter = value.parameter(name);
        self.parameters.update(parameter.clone());
        if let Some(handle) = &self.handle {
            handle.publish_parameter_values(vec![parameter]);
        }
    }

    /// The address it listens on (the port chosen when 0 was asked).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    /// Sends the messages of a step at `log_time` \[ns\] (the simulated time
    /// of the step), as encoded once for every output ([`StepEncoding`]),
    /// in table order, to the clients subscribed to them, then broadcasts
    /// that time.
    pub fn publish_step(&mut self, log_time: u64, step: &StepEncoding) {
        self.send_latched_if_due();
        for (topic, bytes) in step.iter() {
            self.send(topic, log_time, bytes);
        }
        if let Some(h) = &self.handle {
            h.broadcast_time(log_time);
        }
    }

    /// Sends `bytes` on `topic`'s channel if a client subscribes to it.
    fn send(&self, topic: Topic, log_time: u64, bytes: &[u8]) {
        let Some(channel) = &self.channels[topic.index()] else {
            return;
        };
        if channel.has_sinks() {
            channel.log_with_meta(
                bytes,
                PartialMetadata {
                    log_time: Some(log_time),
                },
            );
        }
    }

    /// Sends `msg` on `topic` at `log_time` \[ns\]: the messages that are not
    /// a step's (`/tf_static` once at the start, the node's `/diagnostics`).
    /// `/tf_static` is latched, as a transient-local DDS writer keeps it for
    /// late readers: kept, and sent again (with its own log time) to the
    /// channel whenever a client subscribes to it, so that a client joining
    /// a run under way has the world frame. Clients already subscribed then
    /// get it again, which a static transform allows.
    pub fn publish_message<M: wire::RosMessage>(
        &mut self,
        topic: Topic,
        log_time: u64,
        msg: &M,
    ) -> Result<(), WireError> {
        wire::encode_into(msg, &mut self.buf)?;
        if topic.spec().delivery == wire::Delivery::Latched {
            self.latched = Some((log_time, self.buf.clone()));
            self.inbox
                .latched_due
                .store(false, std::sync::atomic::Ordering::SeqCst);
        }
        self.send(topic, log_time, &self.buf);
        Ok(())
    }

    /// Sends the latched `/tf_static` again if a client subscribed to it
    /// since it was last sent.
    fn send_latched_if_due(&mut self) {
        if !self
            .inbox
            .latched_due
            .swap(false, std::sync::atomic::Ordering::SeqCst)
        {
            return;
        }
        let Some((log_time, bytes)) = self.latched.as_ref() else {
            return;
        };
        if let Some(channel) = &self.channels[Topic::TfStatic.index()] {
            channel.log_with_meta(
                bytes,
                PartialMetadata {
                    log_time: Some(*log_time),
                },
            );
        }
    }

    /// Sends a command as the recording holds it (handed to the core at
    /// `log_time` \[ns\], raw value) on its topic.
    pub fn publish_command(&mut self, log_time: u64, command: Command) -> Result<(), WireError> {
        let topic = match command.target() {
            CommandTarget::DeploySpeed => Topic::DeploySpeed,
            CommandTarget::HubRate => Topic::BaseRate,
        };
        if self.channels[topic.index()]
            .as_ref()
            .is_some_and(|c| c.has_sinks())
        {
            wire::encode_into(&convert::float64_command(command.value()), &mut self.buf)?;
            self.send(topic, log_time, &self.buf);
        }
        Ok(())
    }

    /// Moves the commands received since the last call into `out`, in
    /// arrival order, raw as received (NaN and over-limit values included:
    /// the core decides).
    pub fn take_commands(&self, out: &mut Vec<Command>) {
        self.inbox.drain_into(out);
    }

    /// What was received and refused so far.
    pub fn counts(&self) -> LiveCounts {
        let mut counts = self.inbox.counts();
        if let Some(g) = &self.gate {
            let n = |c: &std::sync::atomic::AtomicU64| c.load(std::sync::atomic::Ordering::Relaxed);
            counts.connections_full = n(&g.counts.full);
            counts.handshakes_refused = n(&g.counts.handshake);
            counts.clients_over_limit = n(&g.counts.over_limit);
            counts.accept_errors = n(&g.counts.accept_errors);
        }
        counts
    }

    /// Closes the connections; waits at most `grace` for the server's tasks
    /// (a client that never reads cannot hold the process). The crate
    /// drops what is still queued for a client when it stops, so with
    /// clients connected this first gives them [`DRAIN`] to take the run's
    /// last messages.
    pub fn stop(mut self, grace: Duration) {
        if let Some(mut g) = self.gate.take() {
            g.stop();
        }
        if let Some(h) = self.handle.take() {
            if h.client_count() > 0 {
                std::thread::sleep(DRAIN);
            }
            let shutdown = h.stop();
            let (done_tx, done_rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                shutdown.wait_blocking();
                let _ = done_tx.send(());
            });
            let _ = done_rx.recv_timeout(grace);
        }
    }
}
