//! The node's waits poll every input (issue 20). The node waits in three
//! places: for the pacing's next step, with its clock held until the first
//! command (`--start-paused`), and paused (`~/set_paused`). Each used to
//! poll another subset of its inputs, so that what came in during one of
//! them was answered late, or not at all, or lost:
//!
//! * held: `/boom/base_rate` was not read, `~/set_paused` and `~/reset`
//!   were not answered, a parameter set was not applied;
//! * between two slow steps: `~/set_paused`, `~/reset` and `~/deploy_to`
//!   were taken but acted on and answered only at the next boundary (a
//!   minute later at a slow pace), commands read only then;
//! * paused: the live view's commands were not taken, so that its bounded
//!   inbox ([`boomsim::live::MAX_PENDING_COMMANDS`]) turned the rest away.
//!
//! The oracles are counts and answers from outside the node's loop: every
//! NaN sent is a command the core refuses and counts in `/boom/state`'s
//! `rejected_commands` (the core's counter, which the node does not
//! compute), a service call is answered or times out, a parameter set is
//! said applied on `/rosout` while `/clock` is still at 0. Commands are
//! sent 20-30 ms apart, each well inside the node's 2-20 ms polling, so
//! that a DDS writer's keep-last history never drops one on the way.
//! The DDS tests run in a private network namespace
//! (`tests/common/dds.rs`).

#![cfg(feature = "ros2")]

use std::time::Duration;

use boomsim::node::services::SetBoolRequest;
use boomsim::wire;
use ros2_client::{Publisher, Subscription};

mod common;

use common::dds::*;

/// Commands sent in a DDS test: more than a reader's keep-last depth (10).
const BURST: usize = 30;

fn start(flags: &[&str], extra_sets: &[&str]) -> NodeProcess {
    NodeProcess::start_with_sets(flags, &sets(extra_sets))
}

/// Waits for a state after t = `after` [s]; returns the last one.
fn state_after(
    states: &Subscription<wire::BoomState>,
    got: &mut Vec<wire::BoomState>,
    after: f64,
) -> wire::BoomState {
    let what = "a state after the wait";
    wait_for_last_state(states, got, Duration::from_secs(30), what, |s| {
        stamp_s(&s.header.stamp) > after
    })
}

/// Issue 20: a `--start-paused` node held its clock without reading
/// `/boom/base_rate`, answering `~/set_paused` or applying a parameter
/// set. Held, it now answers `~/set_paused` (the client here gives up
/// after 20 s), applies `watchdog_timeout` before the first command, and
/// hands all 30 hub rate commands sent (NaNs: each refused and counted)
/// to the core at the first boundary.
#[test]
fn a_held_clock_reads_base_rate_answers_set_paused_and_applies_parameters() {
    if !in_private_netns("a_held_clock_reads_base_rate_answers_set_paused_and_applies_parameters") {
        return;
    }
    let mut peer = Peer::new();
    let states: Subscription<wire::BoomState> =
        peer.subscribe("/boom/state", "boomsim_msgs", "BoomState");
    let clocks: Subscription<wire::Clock> = peer.subscribe("/clock", "rosgraph_msgs", "Clock");
    let rosout: Subscription<ros2_client::Log> = peer.subscribe("/rosout", "rcl_interfaces", "Log");
    let speed: Publisher<wire::Float64> =
        peer.publisher("/boom/deploy_speed", "std_msgs", "Float64");
    let rate: Publisher<wire::Float64> = peer.publisher("/boom/base_rate", "std_msgs", "Float64");
    let record = scratch("held_waits.mcap");
    let _ = std::fs::remove_file(&record);
    let record_arg = record.display().to_string();
    let node = start(
        &[
            "--start-paused",
            "--record",
            &record_arg,
            "--watchdog-timeout",
            "0",
        ],
        &[],
    );
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    peer.wait_for_readers("/boom/base_rate");
    for _ in 0..BURST {
        rate.publish(wire::Float64 { data: f64::NAN }).unwrap();
        std::thread::sleep(Duration::from_millis(30));
    }
    // Answered while held (it used to wait for the first command).
    let reply = call(&peer.set_paused_client("/boom"), "set_paused", || {
        SetBoolRequest { data: false }
    });
    assert!(
        reply.success && reply.message.contains("not paused"),
        "{reply:?}"
    );
    let params = peer.set_parameters_client("/boom");
    let reply = set_double(&params, "watchdog_timeout", 5.0);
    assert!(reply.results[0].successful, "{reply:?}");
    let mut logs = Vec::new();
    let said = |l: &ros2_client::Log| {
        l.msg
            .contains("parameter watchdog_timeout set to 5 at t = 0.000000 s")
    };
    let t0 = std::time::Instant::now();
    while t0.elapsed() < Duration::from_secs(10) && !logs.iter().any(said) {
        std::thread::sleep(Duration::from_millis(10));
        drain(&rosout, &mut logs);
    }
    assert!(
        logs.iter().any(said),
        "the set not applied while held; /rosout: {:?}",
        logs.iter().map(|l| &l.msg).collect::<Vec<_>>()
    );
    let mut ticks = Vec::new();
    drain(&clocks, &mut ticks);
    assert!(
        ticks.iter().all(|c| stamp_s(&c.clock) == 0.0),
        "the clock moved while held"
    );
    peer.wait_for_readers("/boom/deploy_speed");
    speed.publish(wire::Float64 { data: 0.05 }).unwrap();
    let last = state_after(&states, &mut got, 0.1);
    assert_eq!(last.commanded_speed, 0.05);
    assert_eq!(
        last.rejected_commands, BURST as u64,
        "every hub rate NaN sent while held reached the core"
    );
    let status = node.terminate();
    assert!(status.success(), "node exited with {status}");
    let rates = recorded_commands(&record, "/boom/base_rate");
    assert_eq!(rates.len(), BURST, "{rates:?}");
    assert!(rates.iter().all(|&(t, v)| t == 0.0 && v.is_nan()));
}

/// Issue 20: between two steps the node took its service requests but
/// acted on them, and read commands, only at the next boundary; at a slow
/// pace (h = 50 ms at a real-time factor of 0.001: a step every 50 s
/// of wall time) `~/set_paused` went unanswered for up to 50 s (the
/// client here gives up after 20). It is now answered at once, before
/// step 1; the 30 commands sent before it, a parameter set while paused
/// (`real_time_factor` 1) and the resume all take effect at the first
/// boundary after it.
#[test]
fn a_node_between_two_slow_steps_answers_set_paused_and_keeps_every_command() {
    if !in_private_netns("a_node_between_two_slow_steps_answers_set_paused_and_keeps_every_command")
    {
        return;
    }
    let mut peer = Peer::new();
    let states: Subscription<wire::BoomState> =
        peer.subscribe("/boom/state", "boomsim_msgs", "BoomState");
    let speed: Publisher<wire::Float64> =
        peer.publisher("/boom/deploy_speed", "std_msgs", "Float64");
    let node = start(
        &[
            "--real-time-factor",
            "0.001",
            "--publish-rate",
            "20",
            "--watchdog-timeout",
            "0",
        ],
        &["solver.time_step=0.05"],
    );
    // (Not the state of step 0: published once, before the peer may have
    // matched, and the next one is 50 s away.)
    let mut got = Vec::new();
    wait_for_command_subscriber(&peer);
    for _ in 0..BURST {
        speed.publish(wire::Float64 { data: f64::NAN }).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let pause = peer.set_paused_client("/boom");
    let reply = call(&pause, "set_paused", || SetBoolRequest { data: true });
    assert!(
        reply.success && reply.message.contains("paused at t = 0.000000 s"),
        "{reply:?}"
    );
    let params = peer.set_parameters_client("/boom");
    let reply = set_double(&params, "real_time_factor", 1.0);
    assert!(reply.results[0].successful, "{reply:?}");
    let reply = call(&pause, "set_paused", || SetBoolRequest { data: false });
    assert!(
        reply.success && reply.message.contains("resumed"),
        "{reply:?}"
    );
    let last = state_after(&states, &mut got, 0.0);
    assert_eq!(last.step, 1);
    assert_eq!(
        last.rejected_commands, BURST as u64,
        "every NaN sent before step 1 reached the core at its boundary"
    );
    let status = node.terminate();
    assert!(status.success(), "node exited with {status}");
}

/// A WebSocket client of the node's live view that advertises
/// `/boom/deploy_speed` (CDR `std_msgs/msg/Float64`) as channel 1.
fn live_publisher(port: u16) -> tungstenite::WebSocket<std::net::TcpStream> {
    use tungstenite::client::IntoClientRequest;
    let mut request = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .unwrap();
    request
        .headers_mut()
        .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
    let stream = wait_for(Duration::from_secs(30), "the live view", || {
        std::net::TcpStream::connect(("127.0.0.1", port)).ok()
    });
    let (mut ws, _) = tungstenite::client(request, stream).unwrap();
    let channel = serde_json::json!({"id": 1, "topic": "/boom/deploy_speed", "encoding": "cdr",
                                     "schemaName": "std_msgs/msg/Float64"});
    ws.send(tungstenite::Message::text(
        serde_json::json!({"op": "advertise", "channels": [channel]}).to_string(),
    ))
    .unwrap();
    ws
}

/// A client message on channel 1: a little-endian CDR Float64.
fn live_command(value: f64) -> tungstenite::Message {
    let mut b = vec![1u8];
    b.extend(1u32.to_le_bytes());
    b.extend([0, 1, 0, 0]);
    b.extend(value.to_le_bytes());
    tungstenite::Message::binary(b)
}

/// Issue 20: a paused node read its DDS commands but not the live view's,
/// whose inbox holds [`boomsim::live::MAX_PENDING_COMMANDS`] (1024) and
/// refuses the rest. 1100 NaNs sent from a GUI while paused now all
/// reach the core when it resumes.
#[test]
fn a_paused_node_takes_every_live_view_command() {
    if !in_private_netns("a_paused_node_takes_every_live_view_command") {
        return;
    }
    const LIVE_BURST: usize = 1100;
    const { assert!(LIVE_BURST > boomsim::live::MAX_PENDING_COMMANDS) };
    let mut peer = Peer::new();
    let states: Subscription<wire::BoomState> =
        peer.subscribe("/boom/state", "boomsim_msgs", "BoomState");
    let port = 8765;
    let addr = format!("127.0.0.1:{port}");
    let node = start(&["--live", &addr, "--watchdog-timeout", "0"], &[]);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    let mut ws = live_publisher(port);
    let pause = peer.set_paused_client("/boom");
    let reply = call(&pause, "set_paused", || SetBoolRequest { data: true });
    assert!(reply.success, "{reply:?}");
    drain(&states, &mut got);
    let paused_at = stamp_s(&got.last().unwrap().header.stamp);
    for batch in 0..LIVE_BURST / 100 + 1 {
        for _ in (batch * 100)..((batch + 1) * 100).min(LIVE_BURST) {
            ws.send(live_command(f64::NAN)).unwrap();
        }
        std::thread::sleep(Duration::from_millis(30));
    }
    // Time for the node to take the last batch while still paused.
    std::thread::sleep(Duration::from_millis(500));
    let reply = call(&pause, "set_paused", || SetBoolRequest { data: false });
    assert!(
        reply.success && reply.message.contains("resumed"),
        "{reply:?}"
    );
    let last = state_after(&states, &mut got, paused_at + 0.05);
    assert_eq!(
        last.rejected_commands, LIVE_BURST as u64,
        "every live view NaN sent while paused reached the core"
    );
    let _ = ws.close(None);
    let status = node.terminate();
    assert!(status.success(), "node exited with {status}");
}

/// Issue 20 (one recording path): a `~/reset` is a new state of the run,
/// recorded even when no step came since the tick before it, though it
/// has that tick's step number (the clock goes on). Held at its start
/// (`--start-paused`), the node has recorded state 0; a reset then is a
/// state at step 0 again, which the recorder's sampler alone would drop as
/// a step kept already (the node records it as a forced tick). Oracles:
/// the service's answer (the reset was acted on while held) and the
/// recording read back: every state at step 0 and t = 0 (the clock never
/// ran), the reset's beside state 0. (`call` may send the request again
/// when an answer is slow: each reset acted on is one more state.)
#[test]
fn a_reset_while_held_is_recorded_at_the_step_number_of_the_state_before_it() {
    if !in_private_netns("a_reset_while_held_is_recorded_at_the_step_number_of_the_state_before_it")
    {
        return;
    }
    let mut peer = Peer::new();
    let states: Subscription<wire::BoomState> =
        peer.subscribe("/boom/state", "boomsim_msgs", "BoomState");
    let record = fresh_scratch("held_reset.mcap");
    let record_arg = record.display().to_string();
    let node = start(&["--start-paused", "--record", &record_arg], &[]);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    let reset = peer.reset_client("/boom");
    let reply = call(
        &reset,
        "reset",
        boomsim::node::services::TriggerRequest::default,
    );
    assert!(
        reply.success
            && reply
                .message
                .contains("reset to the initial state at t = 0.000000 s"),
        "{reply:?}"
    );
    let status = node.terminate();
    assert!(status.success(), "node exited with {status}");
    let rec = boomsim::record::Recording::open(&record).unwrap();
    let recorded: Vec<(u64, u64)> = rec
        .decode::<wire::BoomState>("/boom/state")
        .unwrap()
        .into_iter()
        .map(|(t, s)| (t, s.step))
        .collect();
    assert!(
        recorded.len() >= 2 && recorded.iter().all(|&r| r == (0, 0)),
        "state 0 and the reset's, both at step 0 and t = 0: {recorded:?}"
    );
}
