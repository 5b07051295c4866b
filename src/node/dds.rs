//! The ROS 2 side of the node, on ros2-client (RustDDS).
//!
//! Everything the node exchanges with DDS goes through [`RosIo`]: the two
//! command subscriptions (`boom/deploy_speed`, `boom/base_rate`), the nine
//! publishers (the seven of a step's topics, `/clock`, `boom/tip_pose`,
//! `boom/shape`, `boom/state`, `/tf`, `joint_states`, `boom/markers`,
//! which publish the bytes encoded once for the recorder and the live
//! view, [`crate::wire::encoded`]; `/tf_static` and `/diagnostics`),
//! `/rosout`, the parameter services, `~/reset` and `~/set_paused`
//! ([`super::services`]) and `~/deploy_to` ([`super::deploy_to`]). The
//! table's goal and cancel rows (`length_goal`, `length_goal_cancel`) have
//! no DDS endpoint: goals come in through `~/deploy_to`, and the rows are
//! what the recording holds of them. The player of `boomsim publish` is
//! [`crate::publish::player`], on the same helpers.
//!
//! # QoS
//! Every endpoint is set explicitly to the QoS of its topic in the table of
//! [`crate::wire::topics`] (the one place it is stated, which the
//! recordings declare too): reliable, volatile, keep-last 10 for every
//! topic but `/tf_static` (transient local, keep-last 1, so that a late
//! subscriber gets it), the `rmw_qos_profile_default` that `ros2 topic pub/echo`, rclcpp/rclpy,
//! RViz and Foxglove use unless told otherwise (ros2-client's own defaults
//! are best-effort depth 1 for readers and depth 1 for writers). A reliable
//! writer also matches best-effort readers (e.g. a `/clock` subscriber with
//! `rclcpp::ClockQoS`); the command reader, being reliable, does not match a
//! best-effort command publisher. Publishers never block the simulation: a
//! full send window fails the write at once ([`WhenFull::Fail`]) and the
//! sample is counted as dropped.
//!
//! # Memory
//! A writer keeps at most its topic's keep-last depth of samples
//! ([`writer_resource_limits`]): RustDDS would otherwise keep every sample
//! a reliable reader has not acknowledged (up to 8192), so a subscriber
//! that stops reading, or a process stopped with its participant still
//! announced, grew the node without bound (`tests/node_dds.rs`,
//! `a_stalled_reliable_reader_leaves_the_node_memory_flat`).
//!
//! # Parameters and the two service mappings
//! rmw_fastrtps clients use the "enhanced" RPC mapping (request id in the
//! RTPS inline QoS); rmw_cyclonedds puts a 16-byte header (client GUID
//! half, sequence number) in front of the request body instead.
//! ros2-client's built-in parameter services understand only the first,
//! and their `describe` carries neither descriptions nor ranges, so they
//! are turned off and the node serves `get_parameters`,
//! `get_parameter_types`, `list_parameters`, `describe_parameters`,
//! `set_parameters` and `set_parameters_atomically` itself, once per mapping on the same service topics
//! ([`super::params::ParamServers`]), polled from the simulation loop. A
//! request meant for one mapping is expected to fail to deserialize in the
//! other server (a Cyclone header read as a sequence length is out of
//! range; an enhanced request read as a Cyclone header leaves too few
//! bytes or a wild length), and a stray reply would carry a request id no
//! client is waiting for. Measured: the enhanced servers answer
//! ros2-client's enhanced-mapping client (tests/node_dds.rs), the Cyclone
//! ones a Cyclone DDS peer sending the rmw_cyclonedds layout
//! (tests/cyclone_peer.py). Every set goes through the node's validator
//! ([`super::params::check_set`]): a run-time parameter within its range
//! is accepted and queued for the loop ([`RosIo::take_parameter_changes`]),
//! anything else refused with its reason. (`~/reset` and `~/set_paused`,
//! whose bodies are one byte, need more care: [`super::services`].)
//!
//! # No spinner
//! ros2-client's `Spinner` is not run for the node. What it does
//! (ros2-client 0.12.1, `node.rs`): the built-in parameter services (off
//! here, the node serves its own), a reader of `ros_discovery_info` and of
//! the participant's match events (the bookkeeping behind
//! `get_subscription_count` and `wait_for_reader`, which the node never
//! asks), the `ParameterEvent`s of a set made through them, and the
//! simulated time, read from a best-effort reader of `/clock` that it
//! creates with type `builtin_interfaces/msg/Time`. That reader put a
//! second type on `/clock` beside the node's `rosgraph_msgs/msg/Clock`
//! writer (tools refuse or warn on such a topic; issue 20), and the node,
//! being the clock, never reads it. Everything the node does use needs no
//! spinner: `/rosout` and `/parameter_events` are written by the `Node`
//! itself, `ros_discovery_info` by the `Context` when an endpoint is
//! created, requests are taken from the servers by the loop. The spinner
//! cannot be run without its `/clock` reader (`Spinner::spin` creates it
//! unconditionally), so it is not run at all (`tests/node_dds.rs`,
//! `clock_has_one_type_in_the_graph`). A participant's match events then
//! go unread; RustDDS keeps them in a bounded channel that drops what does
//! not fit (`statusevents.rs`), so nothing grows.
//!
//! # No type hash
//! Jazzy's rmw implementations advertise each endpoint's REP-2011 type hash
//! as `typehash=RIHS01_<hex>;` in the USER_DATA QoS of its discovery
//! announcement, and rclpy's graph shows `hash=INVALID` without it. The
//! node computes the hashes (the recordings' `topic_type_hash`,
//! [`crate::wire::schema`]) but cannot advertise them: RustDDS 0.15.1 has
//! no USER_DATA policy (`QosPolicies` has none, its `UserData` is commented
//! out in `dds/qos.rs`), the announcements of its own readers and writers
//! are built with an empty `user_data` (`discovery_db.rs`) and their
//! serializer skips the field (`user_data: _` in `sedp_messages.rs`
//! `to_parameter_list`, for readers and writers alike): only a remote
//! endpoint's USER_DATA is read (what RustDDS's pull request 403 added; it
//! leaves a local endpoint's to a QoS policy RustDDS does not have yet).
//! ros2-client 0.12.1 sets no QoS beyond what RustDDS has. So the hashes
//! stay in the recordings and the live view until RustDDS can send
//! USER_DATA; `tests/rclpy_colcon.sh` holds them to rosidl's.

use std::{
    sync::{Arc, Mutex},
    thread::JoinHandle,
};

use ros2_client::{
    dds::rustdds::{DomainParticipant, DomainParticipantBuilder, TopicKind},
    log::LogLevel as RosLevel,
    qos::{Durability, History, QosProfile, Reliability, WhenFull},
    ros2::{policy, QosPolicies, QosPolicyBuilder},
    Context, MessageTypeName, Node, NodeName, NodeOptions, ParameterValue, Publisher, RosoutRaw,
    Subscription,
};

use crate::settings::args::LogLevel;
// (Re-exported for the player, which opens its endpoints with this
// module's helpers; the servers import them from `endpoint`.)
pub use super::endpoint::DdsError;
pub(crate) use super::endpoint::{endpoint, topic_name};
use super::params::{self, ParamServers};
use super::services::{NodeServices, ReplyTo, ServiceRequest};
use crate::run::Command;
use crate::wire::{self, CdrBody, Qos, RosMessage, StepEncoding, Topic, TopicNames};

/// The ros2-client profile of a topic's [`Qos`]; a reliable writer never
/// blocks (see the module doc).
pub const fn qos_profile(qos: Qos) -> QosProfile {
    let profile = QosProfile::publisher_default();
    let profile = match qos.reliability {
        wire::Reliability::Reliable => profile.reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        }),
        wire::Reliability::BestEffort => profile.reliability(Reliability::BestEffort),
    };
    let profile = match qos.durability {
        wire::Durability::Volatile => profile.durability(Durability::Volatile),
        wire::Durability::TransientLocal => profile.durability(Durability::TransientLocal),
    };
    profile.history(History::KeepLast {
        depth: qos.depth as usize,
    })
}

/// The profile of the ROS default topic QoS, [`Qos::DEFAULT`]: that of
/// every row of the table but `/tf_static` (transient local, depth 1), and
/// what a peer's endpoints and service clients use.
pub const TOPIC_QOS: QosProfile = qos_profile(Qos::DEFAULT);

/// How long the DDS side stays up after the last write before it leaves
/// (see [`RosIo::shutdown`]).
pub const LINGER: std::time::Duration = std::time::Duration::from_millis(300);

/// Resolved names and settings the DDS layer needs.
#[derive(Debug, Clone)]
pub struct DdsSettings {
    pub namespace: String,
    pub node_name: String,
    pub domain_id: u16,
    pub localhost_only: bool,
    pub topics: TopicNames,
    /// Declared read-only parameters, with their values.
    pub parameters: Vec<(String, ParameterValue)>,
    pub log_level: LogLevel,
}

/// Run-time parameter changes (name, value) accepted by the validator and
/// not yet applied by the loop.
type ParameterChanges = Arc<Mutex<Vec<(String, f64)>>>;

pub struct RosIo {
    node: Option<Node>,
    context: Option<Context>,
    commands: Subscription<wire::Float64Command>,
    /// Hub rate commands (`boom/base_rate`).
    hub_rates: Subscription<wire::Float64Command>,
    /// Malformed command payloads since the start, and their log limit.
    malformed: MalformedCommands,
    /// The writers of a step's topics ([`Topic::streamed`]), in table
    /// order, publishing the step's bytes as encoded once
    /// ([`crate::wire::encoded`]).
    steps: Vec<(Topic, Publisher<CdrBody>)>,
    tf_static: Publisher<wire::TFMessage>,
    diagnostics: Publisher<wire::DiagnosticArray>,
    /// Parameter servers, enhanced and Cyclone layouts.
    param_servers: Vec<ParamServers>,
    /// Run-time parameter changes accepted and not yet applied.
    parameter_changes: ParameterChanges,
    services: Option<NodeServices>,
    /// `~/deploy_to` in both layouts.
    deploy_to: Option<super::deploy_to::DeployToServer>,
    log_level: LogLevel,
    /// Samples not written (send window full or other write errors).
    dropped: std::cell::Cell<u64>,
    last_write_error: Arc<Mutex<Option<String>>>,
}

/// The rate limit of the log line of malformed command payloads (they are
/// counted by the core, as the refused NaN each becomes).
#[derive(Debug, Default)]
struct MalformedCommands {
    log: crate::run::driver::LogRateLimit,
}

/// The ROS topic `name` of message type `M`, with the QoS of `which`.
fn ros_topic<M: RosMessage>(
    node: &mut Node,
    name: &str,
    which: Topic,
) -> Result<ros2_client::dds::rustdds::Topic, DdsError> {
    node.create_topic(
        &topic_name(name)?,
        MessageTypeName::new(M::PACKAGE, M::NAME),
        &qos_profile(which.qos()),
    )
    .map_err(endpoint("topic", name))
}

/// A publisher of `M` on `name` with the QoS of `which`, its writer's
/// history bounded to the topic's depth (see "Memory" in the module docs).
pub(crate) fn publisher<M: RosMessage>(
    node: &mut Node,
    context: &Context,
    name: &str,
    which: Topic,
) -> Result<Publisher<M>, DdsError> {
    typed_publisher(
        node,
        context,
        name,
        which,
        MessageTypeName::new(M::PACKAGE, M::NAME),
    )
}

/// A publisher of `which`'s pre-encoded messages on `name`, as
/// [`publisher`] of its table type.
fn encoded_publisher(
    node: &mut Node,
    context: &Context,
    name: &str,
    which: Topic,
) -> Result<Publisher<CdrBody>, DdsError> {
    let (package, type_name) = which.spec().package_and_type();
    typed_publisher(
        node,
        context,
        name,
        which,
        MessageTypeName::new(package, type_name),
    )
}

fn typed_publisher<D: serde::Serialize>(
    node: &mut Node,
    context: &Context,
    name: &str,
    which: Topic,
    type_name: MessageTypeName,
) -> Result<Publisher<D>, DdsError> {
    let ros_name = topic_name(name)?;
    let in_namespace = NodeName::new(node.namespace(), "boomsim").map_err(|e| DdsError::Name {
        name: node.namespace().to_owned(),
        reason: e.to_string(),
    })?;
    let dds_qos = QosPolicies::from(&qos_profile(which.qos())).modify_by(
        &QosPolicyBuilder::new()
            .resource_limits(writer_resource_limits(which.qos()))
            .build(),
    );
    // As ros2-client's own `create_topic` does, with the resource limit
    // its QosProfile cannot express; the writer's QoS is the topic's
    // modified by the profile, so the limit stays.
    let t = context
        .domain_participant()
        .create_topic(
            ros_name.to_dds_name("rt", &in_namespace, ""),
            type_name.dds_msg_type(),
            &dds_qos,
            TopicKind::NoKey,
        )
        .map_err(|e| DdsError::Endpoint {
            what: "topic",
            topic: name.to_owned(),
            reason: e.to_string(),
        })?;
    node.create_publisher(&t, Some(qos_profile(which.qos())))
        .map_err(endpoint("publisher", name))
}

/// The resource limit of a writer of `qos`: as many samples as its
/// keep-last depth. RustDDS otherwise keeps every sample a reliable reader
/// has not acknowledged, up to 8192 of them, whatever the depth (a stalled
/// reader of a 1500-element node's state and shape grew the node by 500 MB
/// in a minute); with the limit it keeps the last `depth`, which is what
/// KEEP_LAST promises a late or slow reader and no more.
pub const fn writer_resource_limits(qos: Qos) -> policy::ResourceLimits {
    policy::ResourceLimits {
        max_samples: qos.depth as i32,
        max_instances: 1,
        max_samples_per_instance: qos.depth as i32,
    }
}

fn participant(domain_id: u16, localhost_only: bool) -> Result<DomainParticipant, DdsError> {
    let mut builder = DomainParticipantBuilder::new(domain_id);
    if localhost_only {
        builder = builder.with_only_networks([std::net::Ipv4Addr::LOCALHOST]);
    }
    builder.build().map_err(|e| DdsError::Participant {
        domain_id,
        reason: e.to_string(),
    })
}

/// A subscription of `M` on `name` with the QoS of `which`.
pub(crate) fn subscription<M: RosMessage + 'static>(
    node: &mut Node,
    name: &str,
    which: Topic,
) -> Result<Subscription<M>, DdsError> {
    subscription_read_as::<M, M>(node, name, which)
}

/// A command subscription on `name` (type `std_msgs/msg/Float64`), read
/// as [`wire::Float64Command`] so that a payload that is not one double is
/// seen as such (issue 12), with the QoS of `which`.
fn command_subscription(
    node: &mut Node,
    name: &str,
    which: Topic,
) -> Result<Subscription<wire::Float64Command>, DdsError> {
    subscription_read_as::<wire::Float64, _>(node, name, which)
}

/// A subscription on `name` of the topic type `T`, its samples read as
/// `M`, with the QoS of `which`.
fn subscription_read_as<T: RosMessage, M: serde::de::DeserializeOwned + 'static>(
    node: &mut Node,
    name: &str,
    which: Topic,
) -> Result<Subscription<M>, DdsError> {
    let t = ros_topic::<T>(node, name, which)?;
    node.create_subscription(&t, Some(qos_profile(which.qos())))
        .map_err(endpoint("subscription", name))
}

/// Leaves the DDS domain: the node (stopping its spinner), the spinner
/// thread, then the participant, whose drop announces the departure.
pub(crate) fn leave_domain(
    node: &mut Option<Node>,
    spinner: &mut Option<JoinHandle<()>>,
    context: &mut Option<Context>,
) {
    if let Some(node) = node.take() {
        node.stop_spinner();
        drop(node);
    }
    if let Some(h) = spinner.take() {
        let _ = h.join();
    }
    *context = None;
}

pub(crate) fn open_context(domain_id: u16, localhost_only: bool) -> Result<Context, DdsError> {
    Context::from_domain_participant(participant(domain_id, localhost_only)?).map_err(|e| {
        DdsError::Participant {
            domain_id,
            reason: e.to_string(),
        }
    })
}

/// The node's options: `/rosout` on; the built-in parameter services off
/// (the node serves them in both layouts with descriptors,
/// [`params::ParamServers`]); `parameters` declared; and the validator
/// that judges every set, in either layout ([`params::check_set`]), and
/// queues each accepted change in the list returned for the loop to apply.
fn node_options(parameters: &[(String, ParameterValue)]) -> (NodeOptions, ParameterChanges) {
    let current = Mutex::new(parameters.to_vec());
    let parameter_changes = Arc::new(Mutex::new(Vec::new()));
    let changes = Arc::clone(&parameter_changes);
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(false)
        .allow_undeclared_parameters(false);
    for (name, value) in parameters {
        options = options.declare_parameter(name, value.clone());
    }
    let options = options.parameter_validator(Box::new(move |name, value| {
        let mut current = current.lock().unwrap_or_else(|p| p.into_inner());
        let slot = current.iter_mut().find(|(n, _)| n == name);
        let verdict = params::check_set(name, value, slot.as_ref().map(|(_, v)| v))?;
        if let (Some(v), Some((_, held))) = (verdict, slot) {
            *held = value.clone();
            changes
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .push((name.to_owned(), v));
        }
        Ok(())
    }));
    (options, parameter_changes)
}

/// What opens the node's topics of the table: its node, its context and
/// the topics' resolved names, so that each endpoint is named by its
/// [`Topic`] alone.
struct TableEndpoints<'a> {
    node: &'a mut Node,
    context: &'a Context,
    names: &'a TopicNames,
}

impl TableEndpoints<'_> {
    /// [`publisher`] of `M` on `which`.
    fn publisher<M: RosMessage>(&mut self, which: Topic) -> Result<Publisher<M>, DdsError> {
        publisher(self.node, self.context, &self.names[which], which)
    }

    /// [`encoded_publisher`] on `which`.
    fn encoded(&mut self, which: Topic) -> Result<Publisher<CdrBody>, DdsError> {
        encoded_publisher(self.node, self.context, &self.names[which], which)
    }

    /// [`command_subscription`] on `which`.
    fn command(&mut self, which: Topic) -> Result<Subscription<wire::Float64Command>, DdsError> {
        command_subscription(self.node, &self.names[which], which)
    }
}

impl RosIo {
    pub fn open(s: &DdsSettings) -> Result<RosIo, DdsError> {
        let context = open_context(s.domain_id, s.localhost_only)?;
        let node_name = NodeName::new(&s.namespace, &s.node_name).map_err(|e| DdsError::Name {
            name: format!("{}/{}", s.namespace.trim_end_matches('/'), s.node_name),
            reason: e.to_string(),
        })?;
        let fq_name = node_name.fully_qualified_name();
        let (options, parameter_changes) = node_options(&s.parameters);
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| DdsError::Node {
                name: fq_name.clone(),
                reason: e.to_string(),
            })?;

        let mut table = TableEndpoints {
            node: &mut node,
            context: &context,
            names: &s.topics,
        };
        let steps = Topic::streamed()
            .map(|topic| Ok((topic, table.encoded(topic)?)))
            .collect::<Result<Vec<_>, DdsError>>()?;
        let tf_static = table.publisher::<wire::TFMessage>(Topic::TfStatic)?;
        let diagnostics = table.publisher::<wire::DiagnosticArray>(Topic::Diagnostics)?;
        let commands = table.command(Topic::DeploySpeed)?;
        let hub_rates = table.command(Topic::BaseRate)?;

        let param_servers = vec![
            ParamServers::open(&mut node, &fq_name, ros2_client::ServiceMapping::Enhanced)?,
            ParamServers::open(&mut node, &fq_name, ros2_client::ServiceMapping::Cyclone)?,
        ];
        let services = NodeServices::open(&mut node, &fq_name)?;
        let deploy_to = super::deploy_to::DeployToServer::open(&mut node, &fq_name)?;
        // No spinner (see "No spinner" in the module docs).

        Ok(RosIo {
            node: Some(node),
            context: Some(context),
            commands,
            hub_rates,
            steps,
            tf_static,
            diagnostics,
            param_servers,
            parameter_changes,
            services: Some(services),
            deploy_to: Some(deploy_to),
            log_level: s.log_level,
            malformed: MalformedCommands::default(),
            dropped: std::cell::Cell::new(0),
            last_write_error: Arc::new(Mutex::new(None)),
        })
    }

    /// Appends every queued command to `out`: the deployment speeds, then
    /// the hub rates, each oldest first (the two set different things).
    pub fn drain_commands(&mut self, out: &mut Vec<Command>) {
        let bad = Self::drain(&self.commands, Command::Speed, out);
        self.report_malformed("deploy_speed", bad);
        let bad = Self::drain(&self.hub_rates, Command::HubRate, out);
        self.report_malformed("base_rate", bad);
    }

    /// Appends every queued sample of `from` to `out`, oldest first, and
    /// returns how many were malformed (and why the first was). A payload
    /// that is not one double goes in as NaN: the core refuses it and
    /// counts it in `rejected_commands`, the recording holds the NaN at
    /// that boundary, and a replay refuses it the same way.
    fn drain(
        from: &Subscription<wire::Float64Command>,
        command: fn(f64) -> Command,
        out: &mut Vec<Command>,
    ) -> (u64, Option<String>) {
        let (mut bad, mut why) = (0, None);
        loop {
            match from.take() {
                Ok(Some((sample, _info))) => match sample.value() {
                    Ok(v) => out.push(command(v)),
                    Err(reason) => {
                        bad += 1;
                        why.get_or_insert_with(|| reason.to_owned());
                        out.push(command(f64::NAN));
                    }
                },
                Ok(None) => break,
                Err(e) => {
                    // Float64Command's decoder never fails; a reader error
                    // is still said, not swallowed.
                    why.get_or_insert_with(|| format!("the reader failed: {e}"));
                    break;
                }
            }
        }
        (bad, why)
    }

    /// Counts malformed commands and logs them at most once a second.
    fn report_malformed(&mut self, topic: &str, (bad, why): (u64, Option<String>)) {
        let Some(why) = why else { return };
        let now = std::time::Instant::now();
        let mut line = None;
        for _ in 0..bad.max(1) {
            if let Some(n) = self.malformed.log.event(now) {
                line = Some(n);
            }
        }
        if let Some(n) = line {
            self.log(
                LogLevel::Warn,
                &format!(
                    "{topic} sample refused: {why} (accepted: {}); counted in \
                     rejected_commands{}",
                    wire::Float64Command::ACCEPTED,
                    crate::run::driver::suppressed_note(n)
                ),
            );
        }
    }

    fn write<M: serde::Serialize>(&self, p: &Publisher<M>, m: M) {
        if let Err(e) = p.publish(m) {
            self.dropped.set(self.dropped.get() + 1);
            *self
                .last_write_error
                .lock()
                .unwrap_or_else(|p| p.into_inner()) = Some(e.to_string());
        }
    }

    /// Samples not published since the start.
    pub fn dropped(&self) -> u64 {
        self.dropped.get()
    }

    /// Publishes one tick's messages, as encoded for the recorder and the
    /// live view (the DDS writer copies each body once).
    pub fn publish(&self, out: &StepEncoding) {
        for (topic, publisher) in &self.steps {
            self.write(publisher, CdrBody::copy_of(out.body(*topic)));
        }
    }

    /// Publishes a `/diagnostics` message.
    pub fn publish_diagnostics(&self, msg: wire::DiagnosticArray) {
        self.write(&self.diagnostics, msg);
    }

    /// Publishes the static transform (once: the writer is transient
    /// local, late subscribers get it from its history).
    pub fn publish_tf_static(&self, msg: wire::TFMessage) {
        self.write(&self.tf_static, msg);
    }

    /// Publishes only the state (while frozen after a solver failure).
    pub fn publish_state_only(&self, out: &StepEncoding) {
        for (topic, publisher) in &self.steps {
            if *topic == Topic::State {
                self.write(publisher, CdrBody::copy_of(out.body(*topic)));
            }
        }
    }

    /// The reason of the last failed write, once.
    pub fn take_write_error(&self) -> Option<String> {
        self.last_write_error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
    }

    /// A line on /rosout (if at or above the `--log-level`).
    pub fn log(&self, level: LogLevel, msg: &str) {
        if level < self.log_level {
            return;
        }
        let Some(node) = &self.node else { return };
        let ros_level = match level {
            LogLevel::Debug => RosLevel::Debug,
            LogLevel::Info => RosLevel::Info,
            LogLevel::Warn => RosLevel::Warn,
            LogLevel::Error => RosLevel::Error,
            LogLevel::Fatal => RosLevel::Fatal,
        };
        node.rosout_raw(
            ros2_client::builtin_interfaces::Time::now(),
            ros_level,
            node.base_name(),
            msg,
            file!(),
            "boomsim::node",
            line!(),
        );
    }

    /// Answers pending parameter requests (both layouts).
    pub fn serve_parameters(&mut self) {
        if let Some(node) = &self.node {
            for srv in &self.param_servers {
                srv.serve(node);
            }
        }
    }

    /// Run-time parameter changes accepted since the last call, in order.
    pub fn take_parameter_changes(&self) -> Vec<(String, f64)> {
        std::mem::take(
            &mut *self
                .parameter_changes
                .lock()
                .unwrap_or_else(|p| p.into_inner()),
        )
    }

    /// Takes the `~/reset` and `~/set_paused` requests that arrived.
    pub fn poll_services(&mut self, now: std::time::Instant) {
        if let Some(srv) = self.services.as_mut() {
            srv.poll(now);
        }
    }

    /// The service requests to act on now, in arrival order.
    pub fn due_services(&mut self, now: std::time::Instant) -> Vec<(ServiceRequest, ReplyTo)> {
        self.services.as_mut().map_or_else(Vec::new, |s| s.due(now))
    }

    /// The `~/deploy_to` action's endpoints.
    pub fn deploy_to(&mut self) -> Option<&mut super::deploy_to::DeployToServer> {
        self.deploy_to.as_mut()
    }

    /// Replies to a request of [`RosIo::due_services`].
    pub fn answer_service(
        &self,
        request: ServiceRequest,
        to: ReplyTo,
        success: bool,
        message: String,
    ) {
        if let Some(srv) = &self.services {
            srv.answer(request, to, success, message);
        }
    }

    /// Leaves the DDS domain: the node, then the participant, whose drop announces the departure to the peers.
    ///
    /// First it lingers [`LINGER`]: a sample written just before (the
    /// state at `stop_time`) is still on its way through RustDDS's event
    /// loop, and dropping the writer at once lost it about one time in
    /// four (measured with tests/node_dds.rs); reliable resends need the
    /// writer alive.
    pub fn shutdown(mut self) {
        std::thread::sleep(LINGER);
        self.param_servers.clear();
        self.services = None;
        self.deploy_to = None;
        leave_domain(&mut self.node, &mut None, &mut self.context);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression test for `/clock`'s QoS stated in three places (the
    /// node offered it reliable, offline recordings declared it
    /// best-effort): every topic's endpoint is made from its row of the
    /// table, and each is what the README promises for the node: reliable
    /// (never blocking), volatile, keep-last 10, but `/tf_static`:
    /// transient local, keep-last 1. `tests/cli_record.rs` checks that
    /// recordings declare the same.
    #[test]
    fn clock_qos_is_stated_once_for_dds_and_recordings() {
        let p = qos_profile(Topic::TfStatic.qos());
        assert_eq!(p.durability, Durability::TransientLocal);
        assert_eq!(p.history, History::KeepLast { depth: 1 });
        for spec in wire::TOPICS.iter().filter(|s| s.topic != Topic::TfStatic) {
            let p = qos_profile(spec.qos);
            assert_eq!(
                p.reliability,
                Reliability::Reliable {
                    when_full: WhenFull::Fail
                },
                "{}",
                spec.name
            );
            assert_eq!(p.durability, Durability::Volatile, "{}", spec.name);
            assert_eq!(p.history, History::KeepLast { depth: 10 }, "{}", spec.name);
            assert_eq!(p, TOPIC_QOS, "{}", spec.name);
        }
    }
}
