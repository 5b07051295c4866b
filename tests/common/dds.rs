//! The DDS harness of `tests/node_dds.rs`, `tests/node_waits.rs`,
//! `tests/spatial_runs_node.rs` and `tests/publish_dds.rs`: the private
//! network namespace every DDS test re-runs itself in, the peer
//! participant with the node's topics and service clients
//! ([`Peer::states`], [`Peer::command_publisher`], [`Peer::service_client`]
//! ...), the node process started with the test's settings
//! ([`NodeProcess::start_with_sets`], [`recording_node_args`]) and run to
//! its stop time or terminated cleanly, the waits on what the node
//! publishes ([`wait_for_states`], [`wait_for_last_state`]), `/rosout`
//! ([`rosout_lines`], [`assert_said_once`]) and the recording helpers
//! ([`assert_replays_bit_for_bit`], [`recorded_states`]). No oracle lives
//! here: each test file states its own.
//!
//! # Nothing leaves loopback
//! DDS discovers peers by UDP multicast. Every test that opens a DDS
//! participant first re-executes itself (`current_exe() --exact NAME`)
//! inside a private network namespace (`unshare --net --map-root-user`)
//! whose only interface is `lo`, with multicast on and 224.0.0.0/4 routed to
//! it, and `BOOMSIM_NETNS=1` set ([`in_private_netns`]); the node binary it
//! starts inherits that namespace. The child checks that `lo` is its only
//! interface before it opens anything. DDS is never opened outside one.
//!
//! # A machine that cannot make one
//! Ubuntu 24.04 (ROS 2 Jazzy's platform) restricts unprivileged user
//! namespaces (`kernel.apparmor_restrict_unprivileged_userns = 1`): the
//! namespace is made but `lo` cannot be brought up. Docker without
//! `--privileged` refuses `unshare` outright. The harness probes once per
//! test binary (the namespace made and its loopback set up, running
//! `true`); when that fails, each DDS test is SKIPPED: one line on stderr
//! (written past the test harness's capture) says which test, why (the
//! probe's error, and the AppArmor restriction by name where it is set) and
//! how to run it, and the test passes. At the binary's exit a summary says
//! how many were skipped. Under `BOOMSIM_REQUIRE_NETNS=1` or
//! `BOOMSIM_REQUIRE_ALL=1` (`.ci/run` sets the latter) a skip is a failure.
#![allow(dead_code)]

use std::{
    cell::RefCell,
    io::Write,
    path::{Path, PathBuf},
    process::{Child, Command, Stdio},
    time::{Duration, Instant},
};

use boomsim::node::matches::WriterMatches;
use boomsim::wire;
use ros2_client::dds::rustdds::GUID;
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher,
    Subscription,
};

// ---------------------------------------------------------------------------
// The network-namespace harness

pub const NETNS_SETUP: &str = "ip link set lo up && ip link set lo multicast on && \
     ip route add 224.0.0.0/4 dev lo || { echo 'netns harness: cannot set up lo in the \
     private namespace' >&2; exit 97; }; exec \"$@\"";

/// The exit status of [`NETNS_SETUP`] when the namespace was made but its
/// loopback could not be set up.
const LOOPBACK_SETUP_FAILED: i32 = 97;

/// Whether a skip must fail instead (CI).
fn namespace_required() -> bool {
    ["BOOMSIM_REQUIRE_NETNS", "BOOMSIM_REQUIRE_ALL"]
        .iter()
        .any(|v| std::env::var(v).is_ok_and(|s| s == "1"))
}

/// Makes a private namespace once, sets up its loopback and runs `true`
/// there: `Err` says why that cannot be done on this machine.
fn probe_private_netns() -> &'static Result<(), String> {
    static PROBE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    PROBE.get_or_init(|| {
        let out = Command::new("unshare")
            .args(["--net", "--map-root-user", "sh", "-c", NETNS_SETUP, "sh", "true"])
            .stdin(Stdio::null())
            .output();
        let why = match out {
            Err(e) => format!("`unshare` cannot be run ({e})"),
            Ok(o) if o.status.success() => return Ok(()),
            Ok(o) => {
                let stderr = String::from_utf8_lossy(&o.stderr);
                let stderr = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
                if o.status.code() == Some(LOOPBACK_SETUP_FAILED) {
                    format!("the private network namespace was made but its loopback could not be set up ({stderr})")
                } else {
                    format!("`unshare --net --map-root-user` failed ({}: {stderr})", o.status)
                }
            }
        };
        let apparmor = std::fs::read_to_string("/proc/sys/kernel/apparmor_restrict_unprivileged_userns")
            .is_ok_and(|v| v.trim() == "1");
        Err(if apparmor {
            format!("{why}; AppArmor restricts unprivileged user namespaces here (kernel.apparmor_restrict_unprivileged_userns = 1)")
        } else {
            why
        })
    })
}

/// How many DDS tests this binary skipped; said once at its exit.
static SKIPPED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

extern "C" fn say_how_many_were_skipped() {
    let n = SKIPPED.load(std::sync::atomic::Ordering::SeqCst);
    let _ = writeln!(
        std::io::stderr(),
        "dds harness: SKIPPED {n} DDS test(s) of this binary: no private network namespace \
         (see the SKIPPED lines above); set BOOMSIM_REQUIRE_NETNS=1 to make that a failure"
    );
}

/// Skips `test_name` loudly, or fails it where a skip is not allowed.
fn skip_without_a_namespace(test_name: &str, why: &str) {
    let how = "sudo sysctl kernel.apparmor_restrict_unprivileged_userns=0 (Ubuntu 24.04), \
               or run as root, or in CI";
    assert!(
        !namespace_required(),
        "`{test_name}` needs a private network namespace and cannot run here: {why} \
         (BOOMSIM_REQUIRE_NETNS or BOOMSIM_REQUIRE_ALL is set, so it is not skipped; \
         to run it: {how})"
    );
    if SKIPPED.fetch_add(1, std::sync::atomic::Ordering::SeqCst) == 0 {
        // SAFETY: registers a plain function with no captured state; it
        // only reads an atomic and writes to stderr.
        unsafe { libc::atexit(say_how_many_were_skipped) };
    }
    // Straight to the process's stderr: libtest captures `eprintln!`.
    let _ = writeln!(
        std::io::stderr(),
        "dds harness: SKIPPED `{test_name}` (it opens DDS, never outside a loopback-only \
         namespace): {why}. To run it: {how}."
    );
}

/// The node's writers keep a KEEP_LAST history of the topic's depth (issue
/// 12: a stalled reliable reader must not grow the node), so a reader that
/// falls that many samples behind loses some, as DDS allows. The tests that
/// count every published step need a reader that keeps up; the test that
/// runs a 1500-element node flat out for a minute starved them (steps
/// 17..197 lost once on 2 cores). It holds the machine alone; the others
/// share it among themselves.
static MACHINE: std::sync::RwLock<()> = std::sync::RwLock::new(());

/// The tests that hold [`MACHINE`] alone: the one that loads it, and the
/// one that asks for every one of 200 states a second through the node's
/// depth-10 writer history (it lost steps 13..194 in 3 of 6 runs on a
/// machine loaded by builds; it need not share the machine with the other
/// DDS tests too).
const LOADS_THE_MACHINE: &[&str] = &[
    "a_stalled_reliable_reader_leaves_the_node_memory_flat",
    "node_follows_speed_commands_like_the_offline_core",
];

/// A hold on [`MACHINE`] (kept alive until the test's child ends).
enum Machine {
    Alone(#[allow(dead_code)] std::sync::RwLockWriteGuard<'static, ()>),
    Shared(#[allow(dead_code)] std::sync::RwLockReadGuard<'static, ()>),
}

/// Returns true when the caller is inside the private namespace and should
/// do the real work; otherwise runs `test_name` in a fresh namespace, asserts
/// that it passed and returns false. Where no namespace can be made it skips
/// the test (says so, returns false) or, under `BOOMSIM_REQUIRE_NETNS=1` /
/// `BOOMSIM_REQUIRE_ALL=1`, fails it.
pub fn in_private_netns(test_name: &str) -> bool {
    if std::env::var_os("BOOMSIM_NETNS").is_some() {
        // /proc/self/net/dev lists the interfaces of this process's network
        // namespace (/sys/class/net would show those of the namespace
        // sysfs was mounted in).
        let interfaces: Vec<String> = std::fs::read_to_string("/proc/self/net/dev")
            .unwrap_or_default()
            .lines()
            .skip(2)
            .filter_map(|l| l.split(':').next())
            .map(|n| n.trim().to_owned())
            .collect();
        assert_eq!(
            interfaces,
            vec!["lo".to_owned()],
            "BOOMSIM_NETNS is set but this is not a loopback-only network namespace; \
             refusing to open DDS participants"
        );
        return true;
    }
    if let Err(why) = probe_private_netns() {
        skip_without_a_namespace(test_name, why);
        return false;
    }
    // A test that loads the machine runs alone (see [`MACHINE`]).
    let _machine = if LOADS_THE_MACHINE.contains(&test_name) {
        Machine::Alone(MACHINE.write().unwrap_or_else(|e| e.into_inner()))
    } else {
        Machine::Shared(MACHINE.read().unwrap_or_else(|e| e.into_inner()))
    };
    let exe = std::env::current_exe().expect("path of the test binary");
    let status = Command::new("unshare")
        .args(["--net", "--map-root-user", "sh", "-c", NETNS_SETUP, "sh"])
        .arg(&exe)
        .args(["--exact", test_name, "--nocapture", "--test-threads=1"])
        .env("BOOMSIM_NETNS", "1")
        .status();
    match status {
        Err(e) => panic!(
            "cannot create a private network namespace (`unshare --net --map-root-user`: {e}); \
             this test opens DDS participants and is never run outside one"
        ),
        Ok(s) if s.code() == Some(LOOPBACK_SETUP_FAILED) => {
            panic!("the private network namespace was made but its loopback could not be set up")
        }
        Ok(s) if !s.success() => panic!(
            "`{test_name}` failed inside its private network namespace ({s}); if the output \
             above shows an `unshare` error, the namespace could not be made (user namespaces \
             disabled?) and the test cannot run here"
        ),
        Ok(_) => false,
    }
}

// ---------------------------------------------------------------------------
// The peer participant and the node process

pub const DOMAIN: u16 = 17;

pub fn qos() -> ros2_client::QosProfile {
    // Deeper than the node's writers so that the test never drops samples.
    boomsim::node::TOPIC_QOS.history(ros2_client::qos::History::KeepLast { depth: 5000 })
}

/// The test's own participant and node. No ros2-client `Spinner` runs (it
/// would put a `builtin_interfaces/msg/Time` reader on `/clock`, which
/// `clock_has_one_type_in_the_graph` counts), so what a writer has matched
/// is read from the participant's status events, as `boomsim publish`
/// reads it ([`WriterMatches`], [`Peer::wait_for_readers`]).
pub struct Peer {
    pub context: Context,
    pub node: Node,
    /// The remote readers this peer's writers have matched.
    matches: WriterMatches,
    /// Each writer this peer opened: (its topic, its GUID).
    writers: RefCell<Vec<(String, GUID)>>,
}

/// A `~/deploy_to` action client.
pub type GoalClient = ros2_client::action::ActionClient<
    boomsim::node::deploy_to::DeployToGoal,
    boomsim::node::deploy_to::DeployToResult,
    boomsim::node::deploy_to::DeployToFeedback,
>;

impl Peer {
    pub fn new() -> Peer {
        let context = Context::with_options(ContextOptions::new().domain_id(DOMAIN)).unwrap();
        let node = context
            .new_node(
                NodeName::new("/", "boomsim_test_peer").unwrap(),
                NodeOptions::new().enable_rosout(false),
            )
            .unwrap();
        let matches = WriterMatches::new(&context);
        Peer {
            context,
            node,
            matches,
            writers: RefCell::new(Vec::new()),
        }
    }

    /// The node's `BoomState` on `topic` (`/boom/state`, or the name under
    /// a remapped namespace).
    pub fn states_on(&mut self, topic: &str) -> Subscription<wire::BoomState> {
        self.subscribe(topic, "boomsim_msgs", "BoomState")
    }

    /// The node's `/boom/state`.
    pub fn states(&mut self) -> Subscription<wire::BoomState> {
        self.states_on("/boom/state")
    }

    /// The node's `/clock`.
    pub fn clocks(&mut self) -> Subscription<wire::Clock> {
        self.subscribe("/clock", "rosgraph_msgs", "Clock")
    }

    /// `/rosout`, where the node says what it refused, clamped or did.
    pub fn rosout(&mut self) -> Subscription<ros2_client::Log> {
        self.subscribe("/rosout", "rcl_interfaces", "Log")
    }

    /// The node's `/boom/tip_pose`.
    pub fn tip_poses(&mut self) -> Subscription<wire::PoseStamped> {
        self.subscribe("/boom/tip_pose", "geometry_msgs", "PoseStamped")
    }

    /// A `std_msgs/Float64` command writer on `topic` (`/boom/deploy_speed`,
    /// `/boom/base_rate`).
    pub fn command_publisher(&mut self, topic: &str) -> Publisher<wire::Float64> {
        self.publisher(topic, "std_msgs", "Float64")
    }

    /// A client of the service `service` (e.g. `/boom/set_paused`) of type
    /// `pkg/ty` in the enhanced (rmw_fastrtps) request layout, the node's
    /// QoS both ways.
    pub fn service_client<
        Req: ros2_client::Message + Clone + 'static,
        Resp: ros2_client::Message + 'static,
    >(
        &mut self,
        service: &str,
        pkg: &str,
        ty: &str,
    ) -> ros2_client::Client<Req, Resp> {
        self.node
            .create_client(
                ros2_client::ServiceMapping::Enhanced,
                &Name::parse(service).unwrap(),
                &ros2_client::ServiceTypeName::new(pkg, ty),
                boomsim::node::TOPIC_QOS,
                boomsim::node::TOPIC_QOS,
            )
            .unwrap()
    }

    pub fn subscribe<M: serde::de::DeserializeOwned + 'static>(
        &mut self,
        topic: &str,
        pkg: &str,
        ty: &str,
    ) -> Subscription<M> {
        let t = self.topic(topic, pkg, ty);
        self.node.create_subscription(&t, Some(qos())).unwrap()
    }

    /// The DDS topic of the ROS topic `topic`, of type `pkg/ty`.
    fn topic(&mut self, topic: &str, pkg: &str, ty: &str) -> ros2_client::dds::rustdds::Topic {
        self.node
            .create_topic(
                &Name::parse(topic).unwrap(),
                MessageTypeName::new(pkg, ty),
                &qos(),
            )
            .unwrap()
    }

    pub fn publisher<M: serde::Serialize>(
        &mut self,
        topic: &str,
        pkg: &str,
        ty: &str,
    ) -> Publisher<M> {
        let t = self.topic(topic, pkg, ty);
        let publisher: Publisher<M> = self
            .node
            .create_publisher(&t, Some(boomsim::node::TOPIC_QOS))
            .unwrap();
        self.writers
            .borrow_mut()
            .push((topic.to_owned(), publisher.guid()));
        publisher
    }

    /// An action client of the `~/deploy_to` action `action` (e.g.
    /// `/boom/deploy_to`; enhanced layout, the node's QoS; its status topic
    /// transient local, depth 1, as the node offers it: a late client gets
    /// the latest).
    pub fn goal_client(&mut self, action: &str) -> GoalClient {
        use ros2_client::qos::{Durability, History};
        let qos = boomsim::node::TOPIC_QOS;
        self.node
            .create_action_client(
                ros2_client::ServiceMapping::Enhanced,
                &Name::parse(action).unwrap(),
                &ros2_client::ActionTypeName::new("boomsim_msgs", "DeployTo"),
                ros2_client::action::ActionClientQosPolicies {
                    goal_service: qos.clone(),
                    result_service: qos.clone(),
                    cancel_service: qos.clone(),
                    feedback_subscription: qos.clone(),
                    status_subscription: qos
                        .durability(Durability::TransientLocal)
                        .history(History::KeepLast { depth: 1 }),
                },
            )
            .unwrap()
    }

    /// How many readers of other participants the peer's writer `writer`
    /// has matched.
    pub fn matched_readers(&self, writer: GUID) -> usize {
        self.matches.remote_readers(writer)
    }

    /// Waits (10 s at most) until one of this peer's writers has matched a
    /// reader of another participant on the DDS topic `dds_topic` (e.g.
    /// `rq/boom/deploy_to/_action/send_goalRequest`): the wait of
    /// [`Peer::wait_for_readers`] for the request writer of a service or
    /// action client, which the client does not show. A request sent once
    /// (a goal, a cancel) is lost as a command is if sent before.
    pub fn wait_for_reader_on(&self, dds_topic: &str) {
        let dp = self.context.domain_participant();
        wait_for(
            Duration::from_secs(10),
            &format!("a writer of the peer to match the node's reader on {dds_topic}"),
            || {
                self.matches
                    .any_remote_reader_on(&dp, dds_topic)
                    .then_some(())
            },
        );
    }

    /// Whether the node's action server `action` (e.g. `/boom/deploy_to`)
    /// is there for this peer's goals: its goal request reader matched by
    /// the peer's request writer and its reply writer discovered (what
    /// `boomsim publish` waits for, [`WriterMatches::action_server_matched`]).
    pub fn action_server_seen(&self, action: &str) -> bool {
        self.matches
            .action_server_matched(&self.context.domain_participant(), action)
    }

    /// Waits (10 s at most for each) until the peer's request writers of
    /// the action `action` (e.g. `/boom/deploy_to`) have matched the node's
    /// readers of the `services` (`send_goal`, `cancel_goal`,
    /// `get_result`), as [`Peer::wait_for_reader_on`].
    pub fn wait_for_action_readers(&self, action: &str, services: &[&str]) {
        for service in services {
            self.wait_for_reader_on(&boomsim::node::matches::action_request_topic(
                action, service,
            ));
        }
    }

    /// Waits (10 s at most) until every writer this peer opened on `topic`
    /// has matched a reader of another participant (the node's), so that
    /// the sample it writes next is sent to that reader.
    ///
    /// The graph's reader count (`Node::subscription_count`, read off the
    /// discovery data) is not enough: it counts the reader as soon as its
    /// discovery data arrives, and the writer adds the reader's proxy only
    /// afterwards, in the participant's event loop. A VOLATILE writer never
    /// sends a reader the samples written before it matched it (it GAPs
    /// them), so a command sent in between was lost (issue 20: 29 of 30
    /// reached the core once under load).
    pub fn wait_for_readers(&self, topic: &str) {
        let writers: Vec<GUID> = self
            .writers
            .borrow()
            .iter()
            .filter(|(t, _)| t == topic)
            .map(|&(_, g)| g)
            .collect();
        assert!(!writers.is_empty(), "the peer has no writer on {topic}");
        wait_for(
            Duration::from_secs(10),
            &format!("the peer's {topic} writer to match the node's reader"),
            || {
                writers
                    .iter()
                    .all(|&w| self.matched_readers(w) > 0)
                    .then_some(())
            },
        );
    }
}

pub fn drain<M: serde::de::DeserializeOwned + 'static>(s: &Subscription<M>, out: &mut Vec<M>) {
    while let Ok(Some((m, _))) = s.take() {
        out.push(m);
    }
}

/// The node binary in this namespace; killed (SIGKILL) if the test panics.
pub struct NodeProcess {
    child: Option<Child>,
}

impl NodeProcess {
    /// `boomsim node ARGS` on the test's domain.
    pub fn start<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> NodeProcess {
        Self::start_with_stderr(args, Stdio::inherit())
    }

    /// `boomsim node FLAGS --set S ..` for the settings `sets` (e.g.
    /// [`sets`]`(&[])`).
    pub fn start_with_sets(flags: &[&str], sets: &[String]) -> NodeProcess {
        Self::start(&node_args(flags, sets))
    }

    /// As [`NodeProcess::start`], with stderr going to `stderr` (e.g.
    /// `Stdio::piped()`, taken with [`NodeProcess::take_stderr`]).
    pub fn start_with_stderr<S: AsRef<std::ffi::OsStr>>(args: &[S], stderr: Stdio) -> NodeProcess {
        let child = Command::new(env!("CARGO_BIN_EXE_boomsim"))
            .arg("node")
            .args(args)
            .env("ROS_DOMAIN_ID", DOMAIN.to_string())
            .env("ROS_LOCALHOST_ONLY", "1")
            .stdin(Stdio::null())
            .stderr(stderr)
            .spawn()
            .expect("start the node binary");
        NodeProcess { child: Some(child) }
    }

    /// The node started by hand (e.g. through a wrapper such as
    /// `unshare --mount`), with the test's domain in its environment.
    pub fn from_child(child: Child) -> NodeProcess {
        NodeProcess { child: Some(child) }
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().unwrap().id()
    }

    pub fn take_stderr(&mut self) -> Option<std::process::ChildStderr> {
        self.child.as_mut().unwrap().stderr.take()
    }

    /// Whether the node has exited (without reaping it for `wait`).
    pub fn has_exited(&mut self) -> bool {
        let child = self.child.as_mut().unwrap();
        matches!(child.try_wait(), Ok(Some(_)))
    }

    /// Waits for the node to exit by itself; returns its exit status.
    pub fn wait(mut self, timeout: Duration) -> std::process::ExitStatus {
        let mut child = self.child.take().unwrap();
        let t0 = Instant::now();
        loop {
            if let Some(s) = child.try_wait().unwrap() {
                return s;
            }
            if t0.elapsed() > timeout {
                let _ = child.kill();
                panic!("the node did not exit within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn terminate(self) -> std::process::ExitStatus {
        self.signal("-TERM")
    }

    /// SIGTERM, and the node exits with status 0.
    pub fn terminate_cleanly(self) {
        let status = self.terminate();
        assert!(status.success(), "node exited with {status} after SIGTERM");
    }

    /// Calls `poll` every 5 ms until it says the node's stop time was
    /// reached or the node exits (60 s of wall time at most), then waits
    /// for the node to exit by itself (30 s) with status 0.
    pub fn run_to_its_stop_time(mut self, mut poll: impl FnMut() -> bool) {
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(60) {
            if poll() || self.has_exited() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let status = self.wait(Duration::from_secs(30));
        assert!(status.success(), "node exited with {status}");
    }

    /// Sends `signal` (e.g. `-HUP`) and waits for the exit.
    pub fn signal(self, signal: &str) -> std::process::ExitStatus {
        let pid = self.child.as_ref().unwrap().id();
        let sent = Command::new("kill")
            .args([signal, &pid.to_string()])
            .status()
            .expect("run kill");
        assert!(sent.success(), "kill {signal} {pid} failed");
        self.wait(Duration::from_secs(20))
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

pub fn wait_for<T>(timeout: Duration, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let t0 = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(
            t0.elapsed() < timeout,
            "timed out after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The rcl_interfaces parameter-set service of the node `node` (for
/// example `/boom`), in the enhanced (Fast DDS) request layout.
pub type SetParametersClient = ros2_client::Client<
    ros2_client::rcl_interfaces::SetParametersRequest,
    ros2_client::rcl_interfaces::SetParametersResponse,
>;

impl Peer {
    /// A client of `NODE/set_parameters` (enhanced layout).
    pub fn set_parameters_client(&mut self, node: &str) -> SetParametersClient {
        self.service_client(
            &format!("{node}/set_parameters"),
            "rcl_interfaces",
            "SetParameters",
        )
    }

    /// A client of `NODE/get_parameters` (enhanced layout).
    pub fn get_parameters_client(&mut self, node: &str) -> GetParametersClient {
        self.service_client(
            &format!("{node}/get_parameters"),
            "rcl_interfaces",
            "GetParameters",
        )
    }

    /// A client of `NODE/set_paused` (`std_srvs/SetBool`, enhanced layout).
    pub fn set_paused_client(&mut self, node: &str) -> SetPausedClient {
        self.service_client(&format!("{node}/set_paused"), "std_srvs", "SetBool")
    }

    /// A client of `NODE/reset` (`std_srvs/Trigger`, enhanced layout).
    pub fn reset_client(&mut self, node: &str) -> ResetClient {
        self.service_client(&format!("{node}/reset"), "std_srvs", "Trigger")
    }
}

/// The rcl_interfaces parameter-get service of a node (enhanced layout).
pub type GetParametersClient = ros2_client::Client<
    ros2_client::rcl_interfaces::GetParametersRequest,
    ros2_client::rcl_interfaces::GetParametersResponse,
>;

/// The node's `~/set_paused` service.
pub type SetPausedClient = ros2_client::Client<
    boomsim::node::services::SetBoolRequest,
    boomsim::node::services::SetBoolResponse,
>;

/// The node's `~/reset` service.
pub type ResetClient = ros2_client::Client<
    boomsim::node::services::TriggerRequest,
    boomsim::node::services::TriggerResponse,
>;

/// Asks the node's `~/set_paused` (`client`) to pause (`paused`) or to
/// resume it; the reply succeeded and says `said` (e.g. `paused`,
/// `resumed`).
pub fn set_paused(client: &SetPausedClient, paused: bool, said: &str) {
    let reply = call(client, "set_paused", || {
        boomsim::node::services::SetBoolRequest { data: paused }
    });
    assert!(
        reply.success && reply.message.contains(said),
        "set_paused {paused}: {reply:?}"
    );
}

/// One double-valued parameter of a set request.
pub fn double_parameter(name: &str, value: f64) -> ros2_client::parameters::raw::Parameter {
    ros2_client::parameters::raw::Parameter {
        name: name.into(),
        value: ros2_client::ParameterValue::Double(value).into(),
    }
}

/// Sets the one double parameter `name` through `client`; the reply.
pub fn set_double(
    client: &SetParametersClient,
    name: &str,
    value: f64,
) -> ros2_client::rcl_interfaces::SetParametersResponse {
    call(client, "set_parameters", || {
        ros2_client::rcl_interfaces::SetParametersRequest {
            parameter: vec![double_parameter(name, value)],
        }
    })
}

/// Sends `request()` to `client` until a reply to it arrives (20 s).
pub fn call<Req: ros2_client::Message + 'static, Resp: ros2_client::Message + 'static>(
    client: &ros2_client::Client<Req, Resp>,
    what: &str,
    request: impl Fn() -> Req,
) -> Resp {
    wait_for(Duration::from_secs(20), &format!("a {what} reply"), || {
        let id = client.send_request(request()).ok()?;
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_millis(500) {
            if let Ok(Some((rid, resp))) = client.receive_response() {
                if rid == id {
                    return Some(resp);
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    })
}

/// Drains `states` into `got` until `done` finds what it waits for in all
/// received so far (`timeout` at most; `what` names it when it does not
/// come); returns what `done` found.
pub fn wait_for_states<T>(
    states: &Subscription<wire::BoomState>,
    got: &mut Vec<wire::BoomState>,
    timeout: Duration,
    what: &str,
    mut done: impl FnMut(&[wire::BoomState]) -> Option<T>,
) -> T {
    wait_for(timeout, what, || {
        drain(states, got);
        done(got)
    })
}

/// Waits (30 s at most) for the node's first `/boom/state` into `got`.
pub fn wait_for_first_state(
    states: &Subscription<wire::BoomState>,
    got: &mut Vec<wire::BoomState>,
) {
    wait_for_states(
        states,
        got,
        Duration::from_secs(30),
        "the first /boom/state",
        |got| (!got.is_empty()).then_some(()),
    );
}

/// Waits (`timeout` at most) until the last state received has
/// `done(last)`; returns it.
pub fn wait_for_last_state(
    states: &Subscription<wire::BoomState>,
    got: &mut Vec<wire::BoomState>,
    timeout: Duration,
    what: &str,
    mut done: impl FnMut(&wire::BoomState) -> bool,
) -> wire::BoomState {
    wait_for_states(states, got, timeout, what, |got| {
        got.last().filter(|s| done(s)).cloned()
    })
}

/// The texts of the `/rosout` lines received since the last call.
pub fn rosout_lines(rosout: &Subscription<ros2_client::Log>) -> Vec<String> {
    let mut logs = Vec::new();
    drain(rosout, &mut logs);
    logs.into_iter().map(|l| l.msg).collect()
}

/// Exactly one of the `/rosout` lines received since the last call starts
/// with `start`.
pub fn assert_said_once(rosout: &Subscription<ros2_client::Log>, start: &str) {
    let lines = rosout_lines(rosout);
    let said = lines.iter().filter(|l| l.starts_with(start)).count();
    assert_eq!(said, 1, "rosout: {lines:?}");
}

/// Waits (10 s at most) until the peer's `/boom/deploy_speed` writers have
/// matched the node's command subscription, so that a command sent next is
/// not lost ([`Peer::wait_for_readers`]).
pub fn wait_for_command_subscriber(peer: &Peer) {
    peer.wait_for_readers("/boom/deploy_speed");
}

pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("node_dds");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// [`scratch`]`(name)`, the file of an earlier run removed.
pub fn fresh_scratch(name: &str) -> PathBuf {
    let path = scratch(name);
    let _ = std::fs::remove_file(&path);
    path
}

pub fn sets(extra: &[&str]) -> Vec<String> {
    // Small and quick enough for a real-time factor of 1 on a loaded
    // machine (a few ms per 5 ms step).
    let mut v = vec![
        "solver.elements=6".to_owned(),
        "solver.time_step=0.005".to_owned(),
        "solver.newton_tolerance=1e-8".to_owned(),
        "deployment.max_speed=0.2".to_owned(),
    ];
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

pub fn set_args(sets: &[String]) -> Vec<String> {
    sets.iter()
        .flat_map(|s| ["--set".to_owned(), s.clone()])
        .collect()
}

/// `flags`, then `--set S` for each of `sets`.
pub fn node_args(flags: &[&str], sets: &[String]) -> Vec<String> {
    flags
        .iter()
        .map(|f| f.to_string())
        .chain(set_args(sets))
        .collect()
}

/// The arguments of a node that records to `record`, publishes every step
/// (of the time step `sets` give), has no watchdog and stops at
/// `stop_time` [s], with `sets`.
pub fn recording_node_args(record: &Path, sets: &[String], stop_time: f64) -> Vec<String> {
    let h = boomsim::config::load(None, sets)
        .unwrap()
        .params
        .solver
        .time_step;
    let (record, rate, stop) = (
        record.display().to_string(),
        (1.0 / h).to_string(),
        stop_time.to_string(),
    );
    node_args(
        &[
            "--record",
            &record,
            "--publish-rate",
            &rate,
            "--watchdog-timeout",
            "0",
            "--stop-time",
            &stop,
        ],
        sets,
    )
}

pub fn stamp_s(t: &wire::Time) -> f64 {
    f64::from(t.sec) + 1e-9 * f64::from(t.nanosec)
}

pub fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-3)
}

/// Sends `speed` every 100 ms for `hold` (wall time), polling meanwhile.
pub fn command_for(
    cmd: &Publisher<wire::Float64>,
    speed: f64,
    hold: Duration,
    poll: &mut dyn FnMut() -> f64,
) -> usize {
    let t0 = Instant::now();
    let mut sent = 0;
    while t0.elapsed() < hold {
        cmd.publish(wire::Float64 { data: speed }).unwrap();
        sent += 1;
        let t1 = Instant::now();
        while t1.elapsed() < Duration::from_millis(100) {
            poll();
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    sent
}

/// `boomsim SUBCOMMAND ARGS` (on the test's domain) exits non-zero, without
/// a panic, with `expected` in its stderr.
pub fn assert_refused<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(
    subcommand: &str,
    args: &[S],
    expected: &str,
) {
    let out = Command::new(env!("CARGO_BIN_EXE_boomsim"))
        .arg(subcommand)
        .args(args)
        .env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{subcommand} {args:?} accepted");
    assert!(
        err.contains(expected),
        "{subcommand} {args:?}: stderr does not name `{expected}`: {err}"
    );
    assert!(!err.contains("panicked"), "{subcommand} {args:?}: {err}");
}

/// `boomsim simulate ARGS --out OUT` succeeds (its stderr said if not):
/// the offline recording a test plays into a node.
pub fn simulate_to<S: AsRef<std::ffi::OsStr>>(out: &Path, args: &[S]) {
    let run = Command::new(env!("CARGO_BIN_EXE_boomsim"))
        .arg("simulate")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "simulate {}: {}",
        out.display(),
        String::from_utf8_lossy(&run.stderr)
    );
}

/// Commands of `topic` in a recording: (log time [s], speed), file order.
pub fn recorded_commands(path: &Path, topic: &str) -> Vec<(f64, f64)> {
    let rec = boomsim::record::Recording::open(path).unwrap();
    rec.decode::<wire::Float64>(topic)
        .unwrap()
        .into_iter()
        .map(|(t, m)| (t as f64 * 1e-9, m.data))
        .collect()
}

/// `boomsim replay --check ARGS RECORDING` re-simulates the recording
/// `path` bit for bit (exit 0 and the check's own words for every state
/// bit-identical, not the tolerance's pass); returns its stdout.
pub fn assert_replays_bit_for_bit(path: &Path, args: &[&str]) -> String {
    let check = Command::new(env!("CARGO_BIN_EXE_boomsim"))
        .args(["replay", "--check"])
        .args(args)
        .arg(path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&check.stdout).into_owned();
    assert!(
        check.status.success() && stdout.contains("are bit-identical to the re-simulation"),
        "replay --check {}: {stdout}{}",
        path.display(),
        String::from_utf8_lossy(&check.stderr)
    );
    stdout
}

pub fn recorded_states(path: &Path) -> Vec<wire::BoomState> {
    let rec = boomsim::record::Recording::open(path).unwrap();
    rec.decode::<wire::BoomState>("/boom/state")
        .unwrap()
        .into_iter()
        .map(|(_, s)| s)
        .collect()
}
