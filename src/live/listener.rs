//! Client input of the live view: the server listener that sorts client
//! messages into commands and refusals (rules in [`super`]), the bounded
//! inbox the run drains at step boundaries, and the read-only parameters.

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use foxglove::websocket::{
    AnyClient, Client, ClientChannel, GetParametersResponder, Parameter, ParameterHandler,
    ServerListener, SetParametersResponder,
};

use super::MAX_PENDING_COMMANDS;
use crate::run::{Command, CommandTarget};
use crate::wire::{Float64, RosMessage, Topic, TopicNames};

/// Why a client message was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Refusal {
    /// Not the run's deployment speed or hub rate topic.
    UnknownTopic,
    /// A channel encoding other than `cdr`.
    WrongEncoding,
    /// A schema other than `std_msgs/msg/Float64`.
    WrongType,
    /// Not a CDR `std_msgs/msg/Float64` (see [`decode_command`]).
    Malformed,
    /// More than [`MAX_PENDING_COMMANDS`] waiting for the next step.
    InboxFull,
    /// The run takes no commands (a replay).
    ViewOnly,
}

impl Refusal {
    const ALL: [Refusal; 6] = [
        Refusal::UnknownTopic,
        Refusal::WrongEncoding,
        Refusal::WrongType,
        Refusal::Malformed,
        Refusal::InboxFull,
        Refusal::ViewOnly,
    ];

    fn index(self) -> usize {
        Refusal::ALL.iter().position(|r| *r == self).unwrap_or(0)
    }
}

// One rule for a command payload, with the MCAP path: see
// [`crate::wire::command`].
pub use crate::wire::command::{decode_float64_payload as decode_command, MalformedCommand};

/// What a client channel's messages are: commands on `target`, or refused.
pub fn route(
    names: &TopicNames,
    topic: &str,
    encoding: &str,
    schema_name: &str,
) -> Result<CommandTarget, Refusal> {
    let target = if topic == &names[Topic::DeploySpeed] {
        CommandTarget::DeploySpeed
    } else if topic == &names[Topic::BaseRate] {
        CommandTarget::HubRate
    } else {
        return Err(Refusal::UnknownTopic);
    };
    if encoding != "cdr" {
        return Err(Refusal::WrongEncoding);
    }
    // ROS 2 spells it pkg/msg/Type; ROS 1 style pkg/Type names the same.
    let float64 = Float64::type_name();
    if schema_name != float64 && schema_name != "std_msgs/Float64" {
        return Err(Refusal::WrongType);
    }
    Ok(target)
}

/// Counts of client input since the server started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiveCounts {
    /// Client messages received on advertised channels.
    pub received: u64,
    /// Of those, well-formed commands put in the inbox.
    pub accepted: u64,
    pub unknown_topic: u64,
    pub wrong_encoding: u64,
    pub wrong_type: u64,
    pub malformed: u64,
    pub inbox_full: u64,
    pub view_only: u64,
    /// Connections the gate refused or cut off ([`super::gate`]): with
    /// [`super::MAX_LIVE_CLIENTS`] open, for a late or oversized
    /// handshake, for a message or advertisement over the limits; and the
    /// accept errors it went on after.
    pub connections_full: u64,
    pub handshakes_refused: u64,
    pub clients_over_limit: u64,
    pub accept_errors: u64,
}

impl LiveCounts {
    /// All refused messages.
    pub fn refused(&self) -> u64 {
        self.unknown_topic
            + self.wrong_encoding
            + self.wrong_type
            + self.malformed
            + self.inbox_full
            + self.view_only
    }
}

impl std::fmt::Display for LiveCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} client messages: {} commands accepted, {} refused (unknown topic {}, wrong \
             encoding {}, wrong type {}, malformed {}, inbox full {}, view only {})",
            self.received,
            self.accepted,
            self.refused(),
            self.unknown_topic,
            self.wrong_encoding,
            self.wrong_type,
            self.malformed,
            self.inbox_full,
            self.view_only
        )?;
        let gate = self.connections_full
            + self.handshakes_refused
            + self.clients_over_limit
            + self.accept_errors;
        if gate > 0 {
            write!(
                f,
                "; connections refused: {} (clients at MAX_LIVE_CLIENTS), {} (handshake late or \
                 too large), {} cut off (a message or advertisement over the limits); {} \
                 accept errors survived",
                self.connections_full,
                self.handshakes_refused,
                self.clients_over_limit,
                self.accept_errors
            )?;
        }
        Ok(())
    }
}

/// Commands waiting for the next step boundary, and the counters.
pub(super) struct Inbox {
    names: TopicNames,
    accept_commands: bool,
    pending: Mutex<VecDeque<Command>>,
    received: AtomicU64,
    accepted: AtomicU64,
    refused: [AtomicU64; 6],
    /// When each kind of refusal was last told to each client (per
    /// client: issue 22, one client's refusals suppressed another's).
    last_told: Mutex<HashMap<(u32, Refusal), Instant>>,
    /// A client subscribed to `/tf_static` since the latched message was
    /// last sent ([`super::LiveServer::publish_message`]).
    pub(super) latched_due: std::sync::atomic::AtomicBool,
}

impl Inbox {
    pub(super) fn new(names: &TopicNames, accept_commands: bool) -> Inbox {
        Inbox {
            names: names.clone(),
            accept_commands,
            pending: Mutex::new(VecDeque::new()),
            received: AtomicU64::new(0),
            accepted: AtomicU64::new(0),
            refused: Default::default(),
            last_told: Mutex::new(HashMap::new()),
            latched_due: std::sync::atomic::AtomicBool::new(false),
        }
    }

    /// Sorts one client message; the refusal, if any, with what to tell.
    pub(super) fn receive(
        &self,
        channel: &ClientChannel,
        payload: &[u8],
    ) -> Result<(), (Refusal, String)> {
        self.received.fetch_add(1, Ordering::Relaxed);
        let refuse = |r: Refusal, why: String| {
            self.refused[r.index()].fetch_add(1, Ordering::Relaxed);
            Err((r, why))
        };
        if !self.accept_commands {
            return refuse(
                Refusal::ViewOnly,
                format!(
                    "message on {} refused: this run is view-only (a replay takes no commands)",
                    channel.topic
                ),
            );
        }
        let target = match route(
            &self.names,
            &channel.topic,
            &channel.encoding,
            &channel.schema_name,
        ) {
            Ok(t) => t,
            Err(r) => {
                let accepted = format!(
                    "accepted: std_msgs/msg/Float64 in cdr on {} or {}",
                    &self.names[Topic::DeploySpeed],
                    &self.names[Topic::BaseRate]
                );
                let why = match r {
                    Refusal::UnknownTopic => {
                        format!("topic {} is not a command topic", channel.topic)
                    }
                    Refusal::WrongEncoding => {
                        format!(
                            "encoding {} on {} is not cdr",
                            channel.encoding, channel.topic
                        )
                    }
                    _ => format!(
                        "schema {} on {} is not std_msgs/msg/Float64",
                        channel.schema_name, channel.topic
                    ),
                };
                return refuse(r, format!("message refused: {why}; {accepted}"));
            }
        };
        let value = match decode_command(payload) {
            Ok(v) => v,
            Err(e) => {
                return refuse(
                    Refusal::Malformed,
                    format!("command on {} refused: {e}", channel.topic),
                )
            }
        };
        let mut pending = self.pending.lock().unwrap_or_else(|p| p.into_inner());
        if pending.len() >= MAX_PENDING_COMMANDS {
            drop(pending);
            return refuse(
                Refusal::InboxFull,
                format!(
                    "command on {} refused: {MAX_PENDING_COMMANDS} commands already wait for \
                     the next step",
                    channel.topic
                ),
            );
        }
        pending.push_back(Command::new(target, value));
        self.accepted.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// Whether a refusal of this kind is to be told to `client` now (once
    /// a second per client and kind). Entries older than the interval are
    /// forgotten when the table grows, so it holds at most the clients that
    /// were refused within the last second.
    pub(super) fn tell_now(&self, client: u32, kind: Refusal, now: Instant) -> bool {
        const INTERVAL: Duration = Duration::from_secs(1);
        let mut last = self.last_told.lock().unwrap_or_else(|p| p.into_inner());
        if last.len() >= 4 * Refusal::ALL.len() {
            last.retain(|_, t| now.duration_since(*t) < INTERVAL);
        }
        match last.get(&(client, kind)) {
            Some(t) if now.duration_since(*t) < INTERVAL => false,
            _ => {
                last.insert((client, kind), now);
                true
            }
        }
    }

    pub(super) fn drain_into(&self, out: &mut Vec<Command>) {
        let mut pending = self.pending.lock().unwrap_or_else(|p| p.into_inner());
        out.extend(pending.drain(..));
    }

    pub(super) fn counts(&self) -> LiveCounts {
        let r = |k: Refusal| self.refused[k.index()].load(Ordering::Relaxed);
        LiveCounts {
            received: self.received.load(Ordering::Relaxed),
            accepted: self.accepted.load(Ordering::Relaxed),
            unknown_topic: r(Refusal::UnknownTopic),
            wrong_encoding: r(Refusal::WrongEncoding),
            wrong_type: r(Refusal::WrongType),
            malformed: r(Refusal::Malformed),
            inbox_full: r(Refusal::InboxFull),
            view_only: r(Refusal::ViewOnly),
            ..LiveCounts::default()
        }
    }
}

/// The server listener: client messages into the [`Inbox`].
pub(super) struct Listener(pub(super) std::sync::Arc<Inbox>);

impl ServerListener for Listener {
    fn on_subscribe(&self, _client: Client, channel: foxglove::websocket::ChannelView) {
        if channel.topic() == &self.0.names[Topic::TfStatic] {
            self.0.latched_due.store(true, Ordering::SeqCst);
        }
    }

    fn on_message_data(&self, client: Client, channel: &ClientChannel, payload: &[u8]) {
        if let Err((kind, why)) = self.0.receive(channel, payload) {
            if self.0.tell_now(client.id().into(), kind, Instant::now()) {
                client.send_status(foxglove::websocket::Status::warning(why));
            }
        }
    }
}

/// The run's parameters, read-only for clients: a set is answered with
/// the values unchanged and a warning. The run itself may change one
/// ([`ReadOnlyParameters::update`]: the node's run-time sets).
pub(super) struct ReadOnlyParameters {
    parameters: std::sync::Mutex<Vec<Parameter>>,
}

impl ReadOnlyParameters {
    pub(super) fn new(parameters: Vec<Parameter>) -> ReadOnlyParameters {
        ReadOnlyParameters {
            parameters: std::sync::Mutex::new(parameters),
        }
    }

    /// Replaces the parameter of the same name (none: nothing changes).
    pub(super) fn update(&self, parameter: Parameter) {
        let mut parameters = self.parameters.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(held) = parameters.iter_mut().find(|p| p.name == parameter.name) {
            *held = parameter;
        }
    }

    fn named(&self, names: &[String]) -> Vec<Parameter> {
        self.parameters
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .iter()
            .filter(|p| names.is_empty() || names.contains(&p.name))
            .cloned()
            .collect()
    }
}

impl ParameterHandler for ReadOnlyParameters {
    fn get(
        &self,
        _client: AnyClient,
        names: Vec<String>,
        _request_id: Option<String>,
        responder: GetParametersResponder,
    ) {
        responder.respond(self.named(&names));
    }

    fn set(
        &self,
        client: AnyClient,
        parameters: Vec<Parameter>,
        _request_id: Option<String>,
        responder: SetParametersResponder,
    ) {
        let names: Vec<String> = parameters.into_iter().map(|p| p.name).collect();
        client.send_warning(format!(
            "parameters are read-only while the run goes on: {} unchanged",
            names.join(", ")
        ));
        responder.respond(self.named(&names));
    }
}

#[cfg(test)]
mod tests {
    //! The payload rule against payloads written by hand from the CDR
    //! specification (encapsulation header, then the double in the byte
    //! order the header names), not by the project's encoder.
    use super::*;

    fn le(value: f64) -> Vec<u8> {
        let mut p = vec![0x00, 0x01, 0x00, 0x00];
        p.extend_from_slice(&value.to_le_bytes());
        p
    }

    #[test]
    fn a_cdr_float64_in_either_byte_order_is_a_command() {
        assert_eq!(decode_command(&le(0.125)), Ok(0.125));
        let mut be = vec![0x00, 0x00, 0x00, 0x00];
        be.extend_from_slice(&(-0.5f64).to_be_bytes());
        assert_eq!(decode_command(&be), Ok(-0.5));
        // NaN is well-formed: the core refuses it, not the decoder.
        assert!(decode_command(&le(f64::NAN)).unwrap().is_nan());
    }

    #[test]
    fn any_other_payload_is_refused_whole() {
        assert_eq!(
            decode_command(&le(1.0)[..11]),
            Err(MalformedCommand::Length { len: 11 })
        );
        let mut long = le(1.0);
        long.extend_from_slice(&[0, 0, 0, 0]);
        assert_eq!(
            decode_command(&long),
            Err(MalformedCommand::Length { len: 16 })
        );
        assert_eq!(
            decode_command(&[]),
            Err(MalformedCommand::Length { len: 0 })
        );
        let mut xcdr2 = le(1.0);
        xcdr2[1] = 0x07;
        assert!(matches!(
            decode_command(&xcdr2),
            Err(MalformedCommand::Header { .. })
        ));
        let mut json = br#"{"data": 1.0}"#.to_vec();
        json.truncate(12);
        assert!(decode_command(&json).is_err());
    }

    /// Issue 22: refusal statuses were throttled across all clients, so
    /// one client's refusals silenced another's. Per client and kind now,
    /// once a second; the table forgets clients quiet for a second.
    #[test]
    fn refusals_are_told_once_a_second_per_client_not_across_clients() {
        let inbox = Inbox::new(&TopicNames::default(), true);
        let t0 = Instant::now();
        let kind = Refusal::UnknownTopic;
        assert!(inbox.tell_now(1, kind, t0));
        assert!(!inbox.tell_now(1, kind, t0 + Duration::from_millis(500)));
        assert!(inbox.tell_now(2, kind, t0 + Duration::from_millis(500)));
        assert!(inbox.tell_now(1, Refusal::Malformed, t0 + Duration::from_millis(500)));
        assert!(inbox.tell_now(1, kind, t0 + Duration::from_millis(1000)));
        // A thousand clients refused over ten seconds: the table stays small.
        for i in 0..1000u32 {
            let now = t0 + Duration::from_millis(2000 + 10 * u64::from(i));
            assert!(inbox.tell_now(100 + i, kind, now));
        }
        let held = inbox.last_told.lock().unwrap().len();
        assert!(held <= 4 * Refusal::ALL.len() + 100, "{held} entries");
    }

    #[test]
    fn only_float64_in_cdr_on_a_command_topic_is_routed() {
        let names = TopicNames::default();
        let f = "std_msgs/msg/Float64";
        assert_eq!(
            route(&names, "/boom/deploy_speed", "cdr", f),
            Ok(CommandTarget::DeploySpeed)
        );
        assert_eq!(
            route(&names, "/boom/base_rate", "cdr", "std_msgs/Float64"),
            Ok(CommandTarget::HubRate)
        );
        assert_eq!(
            route(&names, "/boom/state", "cdr", f),
            Err(Refusal::UnknownTopic)
        );
        assert_eq!(
            route(&names, "/boom/deploy_speed", "json", f),
            Err(Refusal::WrongEncoding)
        );
        assert_eq!(
            route(
                &names,
                "/boom/deploy_speed",
                "cdr",
                "geometry_msgs/msg/Twist"
            ),
            Err(Refusal::WrongType)
        );
    }
}
