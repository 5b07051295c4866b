//! The ROS 2 node over real DDS, against a second ros2-client participant.
//!
//! Invariant checked: the node is a transport shell. Given the commands it
//! reports having applied (the state message carries the step number and
//! the commanded speed), an offline `Simulation` fed the same speeds before
//! the same steps produces the same deployed length, applied speed and tip
//! position. Both run the same code on the same machine in the same order
//! of floating-point operations, so the match is exact; the tolerance
//! (1e-12 relative) only absorbs a different inlining choice between the two
//! binaries.
//!
//! # Nothing leaves loopback
//! DDS discovers peers by UDP multicast. Every test here that opens a DDS
//! participant first re-executes itself (`current_exe() --exact NAME`)
//! inside a private network namespace (`unshare --net --map-root-user`)
//! whose only interface is `lo`, with multicast on and 224.0.0.0/4 routed to
//! it, and `BOOMSIM_NETNS=1` set; the node binary it starts inherits that
//! namespace. The child checks that `lo` is its only interface before it
//! opens anything. It never runs DDS outside one. Where the machine cannot
//! make one (Ubuntu 24.04's AppArmor restriction, an unprivileged
//! container) each test is SKIPPED with a line that says why, or fails
//! under `BOOMSIM_REQUIRE_NETNS=1` / `BOOMSIM_REQUIRE_ALL=1` (CI). The
//! harness (the namespace, the peer participant, the node process, the
//! waits) is `tests/common/dds.rs`.

#![cfg(feature = "ros2")]

use std::{
    path::Path,
    process::Command,
    time::{Duration, Instant},
};

use boomsim::wire;
use ros2_client::{Publisher, Subscription};

mod common;

use common::dds::*;

/// Issue 23: where no private network namespace can be made, a DDS test is
/// SKIPPED with a line saying which, why and how to run it, passes, and the
/// binary says at its exit how many it skipped; under
/// `BOOMSIM_REQUIRE_NETNS=1` (CI sets `BOOMSIM_REQUIRE_ALL=1`) it fails.
/// Two stand-in `unshare`s first on `PATH`: one refused outright (Docker
/// without `--privileged`), one that makes the "namespace" but whose `ip`
/// cannot bring `lo` up (Ubuntu 24.04 for an unprivileged user). Neither
/// ever runs a test: the harness probes with `true` first, and a setup that
/// fails never reaches its `exec`.
#[test]
fn without_a_private_namespace_dds_tests_skip_loudly_and_fail_when_required() {
    use std::os::unix::fs::PermissionsExt;
    let stubs = scratch("netns-stubs");
    let script = |path: &Path, body: &str| {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, format!("#!/bin/sh\n{body}\n")).unwrap();
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
    };
    script(
        &stubs.join("refused/unshare"),
        "echo 'unshare: unshare failed: Operation not permitted' >&2; exit 1",
    );
    script(
        &stubs.join("no-loopback/unshare"),
        "while [ \"${1#--}\" != \"$1\" ]; do shift; done\n\
         PATH=\"$(dirname \"$0\")/ip:$PATH\" exec \"$@\"",
    );
    script(
        &stubs.join("no-loopback/ip/ip"),
        "echo 'RTNETLINK answers: Operation not permitted' >&2; exit 2",
    );
    let two_dds_tests = [
        "node_follows_speed_commands_like_the_offline_core",
        "watchdog_zeroes_the_command_and_says_so_once",
    ];
    let run = |stub: &str, required: bool| {
        let path = format!(
            "{}:{}",
            stubs.join(stub).display(),
            std::env::var("PATH").unwrap_or_default()
        );
        let mut cmd = Command::new(std::env::current_exe().unwrap());
        cmd.args(["--exact", "--test-threads=1"])
            .args(two_dds_tests)
            .env("PATH", path)
            .env_remove("BOOMSIM_NETNS")
            .env_remove("BOOMSIM_REQUIRE_ALL")
            .env_remove("BOOMSIM_REQUIRE_NETNS");
        if required {
            cmd.env("BOOMSIM_REQUIRE_NETNS", "1");
        }
        let out = cmd.output().unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        (out.status, text)
    };
    for (stub, why) in [
        ("refused", "unshare failed: Operation not permitted"),
        ("no-loopback", "its loopback could not be set up"),
    ] {
        let (status, text) = run(stub, false);
        assert!(status.success(), "{stub}: {status}\n{text}");
        for test in two_dds_tests {
            let line = text
                .lines()
                .find(|l| l.starts_with(&format!("dds harness: SKIPPED `{test}`")))
                .unwrap_or_else(|| panic!("{stub}: no skip line for {test}:\n{text}"));
            assert!(line.contains(why), "{stub}: {line}");
            assert!(
                line.contains("sudo sysctl kernel.apparmor_restrict_unprivileged_userns=0"),
                "{line}"
            );
        }
        assert!(text.contains("test result: ok. 2 passed"), "{text}");
        assert!(
            text.contains("dds harness: SKIPPED 2 DDS test(s) of this binary"),
            "{stub}: no summary:\n{text}"
        );

        let (status, text) = run(stub, true);
        assert!(!status.success(), "{stub} required: {status}\n{text}");
        assert!(text.contains("is not skipped"), "{text}");
        assert!(text.contains(why), "{text}");
        assert!(text.contains("2 failed"), "{text}");
    }
}

#[test]
fn node_follows_speed_commands_like_the_offline_core() {
    if !in_private_netns("node_follows_speed_commands_like_the_offline_core") {
        return;
    }
    let sets = sets(&[]);
    let cfg = boomsim::config::load(None, &sets).unwrap();
    let h = cfg.params.solver.time_step;
    let stop_time = 2.5;
    let mut peer = Peer::new();
    let states = peer.states();
    let clocks = peer.clocks();
    let poses = peer.tip_poses();
    let cmd = peer.command_publisher("/boom/deploy_speed");

    let record = fresh_scratch("follow.mcap");
    let mut args = recording_node_args(&record, &sets, stop_time);
    args.extend(["--real-time-factor".to_owned(), "1".to_owned()]);
    let node = NodeProcess::start(&args);

    let mut got = Vec::new();
    let (mut clock_msgs, mut pose_msgs) = (Vec::new(), Vec::new());
    // Returns the stamp of the last state [s].
    let mut poll = || {
        drain(&states, &mut got);
        drain(&clocks, &mut clock_msgs);
        drain(&poses, &mut pose_msgs);
        got.last().map_or(-1.0, |s| stamp_s(&s.header.stamp))
    };
    wait_for(Duration::from_secs(30), "the first /boom/state", || {
        (poll() >= 0.0).then_some(())
    });
    // Taking the samples while waiting for the command writer's match (not
    // the graph's reader count: a command sent before the match is lost,
    // `Peer::wait_for_readers`): the test asks for every state.
    wait_for(
        Duration::from_secs(10),
        "the node to match the command publisher",
        || {
            poll();
            (peer.matched_readers(cmd.guid()) > 0).then_some(())
        },
    );
    let sent = [0.12, -0.05, 0.0];
    let mut n_sent = command_for(&cmd, sent[0], Duration::from_millis(700), &mut poll);
    n_sent += command_for(&cmd, sent[1], Duration::from_millis(500), &mut poll);
    n_sent += command_for(&cmd, sent[2], Duration::from_millis(300), &mut poll);
    node.run_to_its_stop_time(|| poll() >= stop_time - 0.5 * h);
    poll();

    let first = got[0].step;
    let last_step = got.last().unwrap().step;
    every_step_is_published_to_the_stop_time(&got, stop_time, h, &sent);
    let compared = the_offline_core_fed_the_same_speeds_agrees(&cfg.params, &got);
    let clocks = clock_advances_and_tip_poses_match_the_states(&clock_msgs, &pose_msgs, &got);
    the_recording_holds_every_state_and_command(&record, &got, stop_time, h, n_sent);
    eprintln!(
        "compared {compared} states (steps {first}..={last_step}) with the offline core; \
         {clocks} clocks"
    );
}

/// Every step from the first one seen to `stop_time` was published, without
/// gaps, and each command sent was applied.
fn every_step_is_published_to_the_stop_time(
    got: &[wire::BoomState],
    stop_time: f64,
    h: f64,
    sent: &[f64],
) {
    // Every step from the first one seen to the end, without gaps.
    let first = got[0].step;
    for (i, s) in got.iter().enumerate() {
        assert_eq!(
            s.step,
            first + i as u64,
            "state of step {} missing",
            first + i as u64
        );
    }
    let last = got.last().unwrap();
    assert!(
        (stamp_s(&last.header.stamp) - stop_time).abs() < 1.5 * h,
        "last state at {} s, stop_time {stop_time}",
        stamp_s(&last.header.stamp)
    );
    for &v in sent {
        assert!(
            got.iter().any(|s| s.commanded_speed == v),
            "command {v} never applied"
        );
    }
}

/// An offline core fed the same speeds before the same steps computes the
/// same states (the node is a transport shell); returns how many were compared.
fn the_offline_core_fed_the_same_speeds_agrees(
    params: &boomsim::core::Params,
    got: &[wire::BoomState],
) -> usize {
    // Offline replay: the same speeds before the same steps.
    let mut sim = boomsim::core::Simulation::new(params.clone()).unwrap();
    let mut snap = sim.snapshot();
    let mut compared = 0;
    for s in got {
        while snap.step + 1 < s.step {
            sim.step().unwrap();
            sim.write_snapshot(&mut snap);
        }
        if snap.step + 1 == s.step {
            if s.commanded_speed != snap.commanded_speed {
                sim.set_commanded_speed(s.commanded_speed).unwrap();
            }
            sim.step().unwrap();
            sim.write_snapshot(&mut snap);
        }
        assert_eq!(snap.step, s.step);
        for (what, a, b) in [
            ("time", snap.time, stamp_s(&s.header.stamp)),
            ("deployed_length", snap.deployed_length, s.deployed_length),
            ("applied_speed", snap.applied_speed, s.applied_speed),
            ("tip x", snap.tip.x, *s.x.last().unwrap()),
            ("tip y", snap.tip.y, *s.y.last().unwrap()),
            ("tip theta", snap.tip.theta, *s.theta.last().unwrap()),
        ] {
            let tol = if what == "time" { 1e-9 } else { 0.0 };
            assert!(
                close(a, b) || (a - b).abs() <= tol,
                "step {}: {what} offline {a} vs node {b}",
                s.step
            );
        }
        compared += 1;
    }
    assert!(compared > 100, "only {compared} states compared");
    compared
}

/// `/clock` advances strictly; tip poses agree with the states of the same
/// stamp; returns the number of clock messages.
fn clock_advances_and_tip_poses_match_the_states(
    clock_msgs: &[wire::Clock],
    pose_msgs: &[wire::PoseStamped],
    got: &[wire::BoomState],
) -> usize {
    // /clock advances; tip poses agree with the states of the same stamp.
    let ts: Vec<f64> = clock_msgs.iter().map(|c| stamp_s(&c.clock)).collect();
    assert!(ts.len() > 100, "{} /clock messages", ts.len());
    assert!(
        ts.windows(2).all(|w| w[1] > w[0]),
        "/clock not strictly increasing"
    );
    let mut matched = 0;
    for p in pose_msgs {
        assert_eq!(p.header.frame_id, "boom_base");
        if let Some(s) = got.iter().find(|s| s.header.stamp == p.header.stamp) {
            assert_eq!(
                (p.pose.position.x, p.pose.position.y),
                (*s.x.last().unwrap(), *s.y.last().unwrap())
            );
            matched += 1;
        }
    }
    assert!(matched > 100, "only {matched} tip poses matched states");
    ts.len()
}

/// The node's recording holds every state published (one per step from
/// step 0), the other topics at the same rate, and every command received;
/// it was finished cleanly.
fn the_recording_holds_every_state_and_command(
    record: &Path,
    got: &[wire::BoomState],
    stop_time: f64,
    h: f64,
    n_sent: usize,
) {
    // The recording holds every state published (one per step from step 0)
    // and every command received, and was finished cleanly.
    let rec = boomsim::record::Recording::open(record).unwrap();
    assert_eq!(rec.damage, None);
    let recorded: Vec<(u64, wire::BoomState)> = rec.decode("/boom/state").unwrap();
    // (The last sample on the wire could be lost when the node exits right
    // after publishing it; the node now lingers before leaving, which made
    // it arrive in 6 of 6 runs against 3 of 4 before, but the check stays
    // on the recording, which has it regardless.)
    assert_eq!(
        recorded.len() as u64,
        (stop_time / h).round() as u64 + 1,
        "states in the recording"
    );
    for s in got {
        let (t, r) = &recorded[s.step as usize];
        assert_eq!(
            r, s,
            "recorded state of step {} differs from the one received",
            s.step
        );
        assert_eq!(*t, wire::sim_time_nanos(stamp_s(&s.header.stamp)));
    }
    for topic in ["/clock", "/boom/tip_pose", "/boom/shape", "/tf"] {
        let n = rec
            .topic_stats()
            .iter()
            .find(|t| t.topic == topic)
            .map_or(0, |t| t.count);
        assert_eq!(
            n,
            recorded.len() as u64,
            "messages on {topic} in the recording"
        );
    }
    let commands: Vec<(u64, wire::Float64)> = rec.decode("/boom/deploy_speed").unwrap();
    assert_eq!(commands.len(), n_sent, "commands in the recording");
    assert!(
        commands.windows(2).all(|w| w[0].0 <= w[1].0),
        "command times not in order"
    );
}

#[test]
fn bad_commands_are_refused_or_clamped_counted_and_logged_at_most_once_a_second() {
    if !in_private_netns(
        "bad_commands_are_refused_or_clamped_counted_and_logged_at_most_once_a_second",
    ) {
        return;
    }
    let mut peer = Peer::new();
    let states = peer.states();
    let rosout = peer.rosout();
    let cmd = peer.command_publisher("/boom/deploy_speed");
    let sets = sets(&[]);
    let args = ["--real-time-factor", "1", "--watchdog-timeout", "0"];
    let node = NodeProcess::start_with_sets(&args, &sets);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    wait_for_command_subscriber(&peer);
    cmd.publish(wire::Float64 { data: 0.05 }).unwrap();
    for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
        cmd.publish(wire::Float64 { data: v }).unwrap();
    }
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(10),
        "4 rejected commands in the state",
        |s| s.rejected_commands == 4,
    );
    assert_eq!(
        got.last().unwrap().commanded_speed,
        0.05,
        "a refused command replaced 0.05"
    );
    for _ in 0..50 {
        cmd.publish(wire::Float64 { data: 3.0 }).unwrap();
    }
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(10),
        "the clamped command",
        |s| s.commanded_speed == 0.2,
    );
    std::thread::sleep(Duration::from_millis(1500));
    drain(&states, &mut got);
    // Counted in the state; a keep-last-10 reader may drop some of a burst.
    let clamped_in_state = got.last().unwrap().clamped_commands;
    assert!(
        (1..=50).contains(&clamped_in_state),
        "clamped_commands = {clamped_in_state}"
    );
    let lines = rosout_lines(&rosout);
    let said = |what: &str| lines.iter().filter(|l| l.contains(what)).count();
    assert_eq!(
        (said("refused: not a finite"), said("clamped to")),
        (1, 1),
        "rosout: {lines:?}"
    );
    node.terminate_cleanly();
}

/// Issue 12: a `std_msgs/String` sent under Float64's type name used to
/// be read as a speed (a 1000-character string as 2.07e284 m/s, clamped,
/// full-speed deployment), and a refused NaN started a `--start-paused`
/// node. The oracle is the held clock (it must stay at 0 until the good
/// command) and the counts: both bad samples refused and counted, recorded
/// as the refused NaN the replay refuses too, then the good one applied.
#[test]
fn malformed_payloads_and_a_refused_nan_neither_move_nor_start_a_paused_boom() {
    if !in_private_netns(
        "malformed_payloads_and_a_refused_nan_neither_move_nor_start_a_paused_boom",
    ) {
        return;
    }
    #[derive(Debug, serde::Serialize)]
    struct StringMsg {
        data: String,
    }
    let mut peer = Peer::new();
    let states = peer.states();
    let clocks = peer.clocks();
    let rosout = peer.rosout();
    let cmd = peer.command_publisher("/boom/deploy_speed");
    let impostor: Publisher<StringMsg> =
        peer.publisher("/boom/deploy_speed", "std_msgs", "Float64");
    let record = fresh_scratch("malformed.mcap");
    let record_arg = record.display().to_string();
    let sets = sets(&[]);
    let args = [
        "--start-paused",
        "--record",
        &record_arg,
        "--real-time-factor",
        "1",
        "--watchdog-timeout",
        "0",
    ];
    let node = NodeProcess::start_with_sets(&args, &sets);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    wait_for_command_subscriber(&peer);
    cmd.publish(wire::Float64 { data: f64::NAN }).unwrap();
    impostor
        .publish(StringMsg {
            data: "x".repeat(1000),
        })
        .unwrap();
    // Held for 2.5 s of wall time: the clock republished, never advanced.
    let mut ticks = Vec::new();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(2500) {
        drain(&clocks, &mut ticks);
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!ticks.is_empty(), "no /clock while held");
    assert!(
        ticks.iter().all(|c| stamp_s(&c.clock) == 0.0),
        "a refused command started the clock: {:?}",
        ticks.iter().map(|c| stamp_s(&c.clock)).collect::<Vec<_>>()
    );
    cmd.publish(wire::Float64 { data: 0.05 }).unwrap();
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(10),
        "the good command applied",
        |s| s.commanded_speed == 0.05 && stamp_s(&s.header.stamp) > 0.2,
    );
    let last = got.last().unwrap();
    assert_eq!(last.rejected_commands, 2, "both bad samples counted");
    // the boom never moved faster than the good command allows
    assert!(got.iter().all(|s| s.applied_speed.abs() <= 0.05 + 1e-12));
    std::thread::sleep(Duration::from_millis(300));
    let lines = rosout_lines(&rosout);
    assert!(
        lines.iter().any(|l| l.contains(
            "deploy_speed sample refused: more than 8 bytes after the encapsulation header"
        )),
        "rosout: {lines:?}"
    );
    node.terminate_cleanly();
    let commands = recorded_commands(&record, "/boom/deploy_speed");
    assert_eq!(commands.len(), 3, "{commands:?}");
    assert!(commands[..2].iter().all(|&(t, v)| t == 0.0 && v.is_nan()));
    assert_eq!(commands[2], (0.0, 0.05));
}

/// Issue 12: SIGHUP (the terminal closed) killed the node with exit 129
/// and a recording without its footer; a closed stderr made the first log
/// line panic. The oracle is the recording read back whole (no damage, a
/// footer) after both, and the exit status 0.
#[test]
fn sighup_and_a_closed_stderr_leave_the_node_and_its_recording_whole() {
    if !in_private_netns("sighup_and_a_closed_stderr_leave_the_node_and_its_recording_whole") {
        return;
    }
    let mut peer = Peer::new();
    let states = peer.states();
    let cmd = peer.command_publisher("/boom/deploy_speed");
    let record = fresh_scratch("sighup.mcap");
    let record_arg = record.display().to_string();
    let sets = sets(&[]);
    let args = node_args(&["--record", &record_arg, "--real-time-factor", "1"], &sets);
    let mut node = NodeProcess::start_with_stderr(&args, std::process::Stdio::piped());
    drop(node.take_stderr());
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    wait_for_command_subscriber(&peer);
    // Refused and clamped commands: log lines onto the closed stderr.
    for v in [f64::NAN, 5.0, 0.02] {
        cmd.publish(wire::Float64 { data: v }).unwrap();
    }
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(10),
        "the commands applied",
        |s| s.commanded_speed == 0.02,
    );
    std::thread::sleep(Duration::from_millis(500));
    assert!(!node.has_exited(), "the node died on its closed stderr");
    let status = node.signal("-HUP");
    assert!(status.success(), "SIGHUP: {status}");
    let rec = boomsim::record::Recording::open(&record).unwrap();
    assert_eq!(rec.damage, None, "the recording is not whole");
    assert!(recorded_states(&record).len() > 10);
}

/// Regression test for the recording of a held node that no flush closed:
/// the node flushed its recording only between steps, so one killed
/// (SIGKILL) while its clock was held (`--start-paused`, as `replay
/// --publish` starts it) lost its `/tf_static`, its first state and every
/// `/diagnostics` since the start: the file held its header alone. The
/// oracle is the killed node's file read back by the reader of complete
/// chunks: the static transform, state 0 and the diagnostics of the first
/// second are there (the wall-clock flush every 0.5 s closed them).
#[test]
fn a_node_killed_while_its_clock_is_held_keeps_what_it_recorded() {
    if !in_private_netns("a_node_killed_while_its_clock_is_held_keeps_what_it_recorded") {
        return;
    }
    let mut peer = Peer::new();
    let states = peer.states();
    let record = fresh_scratch("held-kill.mcap");
    let record_arg = record.display().to_string();
    let sets = sets(&[]);
    let args = ["--record", &record_arg, "--start-paused"];
    let node = NodeProcess::start_with_sets(&args, &sets);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    // /diagnostics once a wall second, then a flush within 0.5 s.
    std::thread::sleep(Duration::from_millis(2500));
    let _ = node.signal("-KILL");
    let rec = boomsim::record::Recording::open(&record).unwrap();
    let count = |topic: &str| {
        rec.channel(topic).map_or(0, |ch| {
            rec.messages
                .iter()
                .filter(|m| m.channel_id == ch.id)
                .count()
        })
    };
    assert_eq!(count("/tf_static"), 1, "the static transform was lost");
    assert_eq!(count("/boom/state"), 1, "state 0 was lost (held: no step)");
    assert!(count("/diagnostics") >= 1, "the diagnostics were lost");
}

/// Issue 12: a node whose recording failed on a full disk kept publishing
/// (right) but said nothing and exited 0. The full disk is real: a 64 KiB
/// tmpfs mounted in a private mount namespace of the node (inside the
/// test's network namespace, where the mapped root may mount one).
#[test]
fn a_recording_on_a_full_disk_is_said_at_once_and_at_exit_and_fails_the_run() {
    if !in_private_netns("a_recording_on_a_full_disk_is_said_at_once_and_at_exit_and_fails_the_run")
    {
        return;
    }
    let mut peer = Peer::new();
    let states = peer.states();
    let disk = scratch("full-disk");
    std::fs::create_dir_all(&disk).unwrap();
    let record = disk.join("run.mcap");
    let record_arg = record.display().to_string();
    let sets = sets(&[]);
    let args = node_args(
        &[
            "node",
            "--record",
            &record_arg,
            "--real-time-factor",
            "1",
            "--stop-time",
            "4",
        ],
        &sets,
    );
    let child = Command::new("unshare")
        .args([
            "--mount",
            "sh",
            "-c",
            "mount -t tmpfs -o size=64k tmpfs \"$0\" && exec \"$@\"",
        ])
        .arg(&disk)
        .arg(env!("CARGO_BIN_EXE_boomsim"))
        .args(&args)
        .env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .env("ROS_LOCALHOST_ONLY", "1")
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start the node under unshare --mount");
    let mut node = NodeProcess::from_child(child);
    let mut stderr = node.take_stderr().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut text).unwrap();
        text
    });
    let mut got = Vec::new();
    let t0 = Instant::now();
    while !node.has_exited() && t0.elapsed() < Duration::from_secs(60) {
        drain(&states, &mut got);
        std::thread::sleep(Duration::from_millis(20));
    }
    drain(&states, &mut got);
    let status = node.wait(Duration::from_secs(5));
    let text = reader.join().unwrap();
    assert_eq!(status.code(), Some(1), "{status}: {text}");
    let at_once = text
        .lines()
        .position(|l| l.contains(&format!("recording to {record_arg} stopped at t = ")))
        .unwrap_or_else(|| panic!("not said at once: {text}"));
    let at_exit = text.lines().last().unwrap();
    assert!(
        at_exit.starts_with("boomsim: error: recording to ") && at_once + 1 < text.lines().count(),
        "not said at exit: {text}"
    );
    assert!(text.contains("No space left on device"), "{text}");
    // published to the stop time all the same
    let last = got.last().expect("states were published");
    assert!(
        stamp_s(&last.header.stamp) > 3.9,
        "last state at {}",
        stamp_s(&last.header.stamp)
    );
}

#[test]
fn watchdog_zeroes_the_command_and_says_so_once() {
    if !in_private_netns("watchdog_zeroes_the_command_and_says_so_once") {
        return;
    }
    let mut peer = Peer::new();
    let states = peer.states();
    let rosout = peer.rosout();
    let cmd = peer.command_publisher("/boom/deploy_speed");
    let sets = sets(&[]);
    let args = ["--watchdog-timeout", "0.3"];
    let node = NodeProcess::start_with_sets(&args, &sets);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    wait_for_command_subscriber(&peer);
    cmd.publish(wire::Float64 { data: 0.1 }).unwrap();
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(10),
        "the command to be applied",
        |s| s.commanded_speed == 0.1,
    );
    let applied_at = Instant::now();
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(10),
        "the watchdog to zero the command",
        |s| s.commanded_speed == 0.0,
    );
    let waited = applied_at.elapsed();
    assert!(
        waited >= Duration::from_millis(200),
        "watchdog fired after {waited:?}"
    );
    std::thread::sleep(Duration::from_millis(1000));
    assert_said_once(&rosout, "watchdog:");
    node.terminate_cleanly();
}

#[test]
fn remapped_node_publishes_under_its_namespace_and_serves_parameters() {
    if !in_private_netns("remapped_node_publishes_under_its_namespace_and_serves_parameters") {
        return;
    }
    let mut peer = Peer::new();
    let states = peer.states_on("/sat1/boom/state");
    let sets = sets(&[]);
    let record = fresh_scratch("remapped.mcap");
    let record_arg = record.display().to_string();
    let mut args = node_args(&["--record", &record_arg], &sets);
    args.extend(
        [
            "--ros-args",
            "-r",
            "__ns:=/sat1",
            "-r",
            "__node:=boom2",
            "-p",
            "publish_rate:=10",
        ]
        .map(String::from),
    );
    let node = NodeProcess::start(&args);
    let mut got = Vec::new();
    wait_for_states(
        &states,
        &mut got,
        Duration::from_secs(30),
        "/sat1/boom/state",
        |got| (got.len() >= 3).then_some(()),
    );
    // 10 Hz of simulated time at a real-time factor of 1.
    let dt = stamp_s(&got[2].header.stamp) - stamp_s(&got[1].header.stamp);
    assert!((dt - 0.1).abs() < 1e-6, "publication interval {dt} s");

    // The built-in (enhanced-mapping) parameter service, as a Fast DDS
    // client would call it.
    use ros2_client::rcl_interfaces::*;
    let client = peer.get_parameters_client("/sat1/boom2");
    let names = vec![
        "publish_rate".to_owned(),
        "watchdog_timeout".to_owned(),
        "nope".to_owned(),
    ];
    let reply = call(&client, "get_parameters", || GetParametersRequest {
        names: names.clone(),
    });
    assert_eq!(reply.values.len(), 3);
    assert_eq!(
        (reply.values[0].ptype, reply.values[0].double_value),
        (3, 10.0)
    );
    assert_eq!(
        (reply.values[1].ptype, reply.values[1].double_value),
        (3, 2.0)
    );
    assert_eq!(reply.values[2].ptype, 0, "an undeclared name is NOT_SET");

    // A set that changes a value is refused, naming how to set it at start.
    let client = peer.set_parameters_client("/sat1/boom2");
    let param = double_parameter;
    // Refused sets change nothing (the run below still replays bit for
    // bit); an accepted one is checked in
    // `pause_and_reset_answer_enhanced_layout_clients`.
    let reply = call(&client, "set_parameters", || SetParametersRequest {
        parameter: vec![
            param("time_step", 0.001),
            param("deployment.max_speed", 50.0),
        ],
    });
    let [fixed, too_fast] = &reply.results[..] else {
        panic!("two results: {reply:?}")
    };
    assert!(
        !fixed.successful && fixed.reason.contains("--set solver.time_step=VALUE"),
        "{fixed:?}"
    );
    assert!(
        !too_fast.successful && too_fast.reason.contains("out of its range [0.001, 10] m/s"),
        "{too_fast:?}"
    );
    // The descriptor gives the range, in this (enhanced) layout too.
    let client = peer.service_client::<DescribeParametersRequest, DescribeParametersResponse>(
        "/sat1/boom2/describe_parameters",
        "rcl_interfaces",
        "DescribeParameters",
    );
    let reply = call(&client, "describe_parameters", || {
        DescribeParametersRequest {
            names: vec!["deployment.max_speed".into(), "time_step".into()],
        }
    });
    let d = &reply.values[0];
    assert!(!d.read_only && d.floating_point_range.len() == 1, "{d:?}");
    assert_eq!(
        (
            d.floating_point_range[0].from_value,
            d.floating_point_range[0].to_value
        ),
        (0.001, 10.0)
    );
    assert!(reply.values[1].read_only, "{:?}", reply.values[1]);

    // SIGTERM: the recording is finished and the node leaves the domain
    // (its writers disappear from discovery well before any lease expires).
    assert!(peer.node.publisher_count("/sat1/boom/state") > 0);
    node.terminate_cleanly();
    wait_for(
        Duration::from_secs(5),
        "the node's writers to leave",
        || (peer.node.publisher_count("/sat1/boom/state") == 0).then_some(()),
    );
    let rec = boomsim::record::Recording::open(&record).unwrap();
    assert_eq!(rec.damage, None, "recording not finished cleanly");
    assert!(
        rec.topic_names().contains(&"/sat1/boom/state"),
        "{:?}",
        rec.topic_names()
    );
    // The namespaced run replays bit for bit, given its state topic: the
    // command topic is the one under the same namespace (issue 22: the
    // README's example lacked `--topic` and failed).
    assert_replays_bit_for_bit(&record, &["--state-topic", "/sat1/boom/state"]);
}

#[test]
fn solver_failure_stops_deployment_and_keeps_the_node_up() {
    if !in_private_netns("solver_failure_stops_deployment_and_keeps_the_node_up") {
        return;
    }
    let mut peer = Peer::new();
    let states = peer.states();
    let rosout = peer.rosout();
    // One Newton iteration allowed, a tolerance no iterate meets, no step
    // cutting: the first step cannot converge.
    let node = NodeProcess::start(&[
        "--set",
        "solver.elements=4",
        "--set",
        "solver.time_step=0.01",
        "--set",
        "solver.min_time_step=0.01",
        "--set",
        "solver.max_newton_iterations=1",
        "--set",
        "solver.newton_tolerance=1e-15",
    ]);
    let mut got = Vec::new();
    wait_for_states(
        &states,
        &mut got,
        Duration::from_secs(30),
        "two states a second apart",
        |got| (got.len() >= 3).then_some(()),
    );
    assert!(
        got.iter().all(|s| s.step == 0),
        "steps {:?}",
        got.iter().map(|s| s.step).collect::<Vec<_>>()
    );
    std::thread::sleep(Duration::from_millis(200));
    assert_said_once(&rosout, "solver failure");
    node.terminate_cleanly();
}

#[test]
fn bad_arguments_are_refused_at_start_naming_them() {
    if !in_private_netns("bad_arguments_are_refused_at_start_naming_them") {
        return;
    }
    let missing = scratch("no-such-boom.toml");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--ros-args".into(), "-r".into(), "__ns:=/sat-1".into()],
            "__ns:=/sat-1",
        ),
        (
            vec!["--ros-args".into(), "-p".into(), "publish_rate:=-1".into()],
            "-p publish_rate",
        ),
        (
            vec!["--ros-args".into(), "-p".into(), "colour:=red".into()],
            "colour",
        ),
        (
            vec!["--ros-args".into(), "--params-file".into(), "p.yaml".into()],
            "--params-file",
        ),
        (
            vec!["--real-time-factor".into(), "-2".into()],
            "--real-time-factor",
        ),
        (
            vec!["--config".into(), missing.display().to_string()],
            "no-such-boom.toml",
        ),
    ];
    for (args, expected) in cases {
        assert_refused("node", &args, expected);
    }
    let out = Command::new(env!("CARGO_BIN_EXE_boomsim"))
        .arg("node")
        .env("ROS_DOMAIN_ID", "999")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("ROS_DOMAIN_ID"));
}

/// `boomsim replay --publish` against a live node held with
/// `--start-paused`: the node applies the recorded commands, in order, at
/// their recorded simulated times up to the pacing's lateness, and its run
/// is the offline run with those application times.
///
/// Oracles: (1) the command values and order are the recording's; (2) the
/// node's recording replays bit for bit offline (`replay --check`), so its
/// trajectory is the solver's response to the applied commands; (3) the
/// drive kinematics: with symmetric acceleration ramps, the length at rest
/// after `extend at v from t0, stop at t1` is `L0 + v (t1 - t0)` whatever
/// the ramps, so the node's plateau differs from the recording's by exactly
/// `v` times the difference of the two extension intervals, and both end
/// braked at the minimum length.
#[test]
fn replay_publish_drives_a_live_node_through_a_recorded_run() {
    if !in_private_netns("replay_publish_drives_a_live_node_through_a_recorded_run") {
        return;
    }
    // Paced by the node's /clock: never early.
    publish_into_a_live_node("clock", &[], -1e-9..=0.1);
}

/// The same with `--wall-clock` pacing (as `ros2 bag play`): the node runs
/// at real time, so the commands land near their times, early or late by
/// the drift between the two clocks.
#[test]
fn replay_publish_by_wall_clock_drives_a_live_node_too() {
    if !in_private_netns("replay_publish_by_wall_clock_drives_a_live_node_too") {
        return;
    }
    publish_into_a_live_node("wall", &["--wall-clock"], -0.1..=0.1);
}

/// Starts a node held with `--start-paused` (recording to `node_rec`,
/// stopping at `end` s, watchdog off, publishing every step), runs
/// `boomsim replay --publish FILE` into it, waits for the node to stop;
/// returns the player's stdout.
fn publish_into_paused_node(
    file: &Path,
    node_rec: &Path,
    sets: &[String],
    end: f64,
    pacing: &[&str],
) -> String {
    let _ = std::fs::remove_file(node_rec);
    let mut args = recording_node_args(node_rec, sets, end);
    args.push("--start-paused".to_owned());
    let node = NodeProcess::start(&args);
    let replay = Command::new(env!("CARGO_BIN_EXE_boomsim"))
        .args(["replay", "--publish", "--wait", "60"])
        .args(pacing)
        .arg(file)
        .env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .env("ROS_LOCALHOST_ONLY", "1")
        .output()
        .unwrap();
    let replay_out = String::from_utf8_lossy(&replay.stdout).into_owned();
    assert!(
        replay.status.success(),
        "replay --publish failed: {}{}",
        replay_out,
        String::from_utf8_lossy(&replay.stderr)
    );
    let status = node.wait(Duration::from_secs(60));
    assert!(status.success(), "node exit: {status}");
    replay_out
}

fn publish_into_a_live_node(tag: &str, pacing: &[&str], lateness: std::ops::RangeInclusive<f64>) {
    let sets = sets(&["deployment.max_acceleration=0.5"]);
    let (v, t_extend, t_stop, t_retract, end) = (0.2, 0.0, 0.8, 1.4, 3.0);
    let drive = boomsim::config::load(None, &sets)
        .unwrap()
        .params
        .deployment;
    let max_acceleration = drive.max_acceleration;
    let recorded = fresh_scratch(&format!("publish-source-{tag}.mcap"));
    let mut args = set_args(&sets);
    args.extend([
        "--set".to_owned(),
        format!("solver.duration={end}"),
        "--command".to_owned(),
        format!("{t_extend}={v}"),
        "--command".to_owned(),
        format!("{t_stop}=0"),
        "--command".to_owned(),
        format!("{t_retract}=-{v}"),
        "--record-every".to_owned(),
        "1".to_owned(),
    ]);
    simulate_to(&recorded, &args);
    // The recording opens with the configured initial speed at t = 0,
    // then the profile.
    let source = recorded_commands(&recorded, "/boom/deploy_speed");
    let initial = drive.speed;
    let values: Vec<f64> = source.iter().map(|c| c.1).collect();
    assert_eq!(values, vec![initial, v, 0.0, -v]);
    let time_of = |commands: &[(f64, f64)], speed: f64| {
        commands.iter().rev().find(|c| c.1 == speed).unwrap().0
    };

    let node_rec = scratch(&format!("publish-node-{tag}.mcap"));
    let replay_out = publish_into_paused_node(&recorded, &node_rec, &sets, end, pacing);
    assert!(
        replay_out.contains("published 4 speed commands"),
        "{replay_out}"
    );

    // (1) Same commands, same order; the first ends the pause at t = 0 and
    // the others land within the pacing's lateness (DDS delivery plus a
    // step or two; generous for a loaded 2-core machine: it is timing, not
    // physics, and the oracles below hold for whatever times were applied).
    let applied = recorded_commands(&node_rec, "/boom/deploy_speed");
    assert_eq!(
        applied.iter().map(|c| c.1).collect::<Vec<_>>(),
        values,
        "commands applied by the node: {applied:?}"
    );
    assert_eq!(applied[0].0, 0.0, "the pause ends with the first command");
    for (a, s) in applied.iter().zip(&source) {
        let late = a.0 - s.0;
        println!(
            "command {} m/s: recorded t = {:.3} s, applied t = {:.3} s",
            s.1, s.0, a.0
        );
        assert!(
            lateness.contains(&late),
            "command {} m/s recorded at {} s was applied at {} s",
            s.1,
            s.0,
            a.0
        );
    }

    // (2) The node's run is the offline solver's response to them.
    assert_replays_bit_for_bit(&node_rec, &[]);

    // (3) Kinematics: the plateau between the stop and the retraction, and
    // the end at the minimum length.
    let plateau = |states: &[wire::BoomState], t_stop: f64, t_retract: f64| -> f64 {
        // At rest: after the stop's braking ramp (v / a), before retraction.
        let t = 0.5 * (t_stop + v / max_acceleration + t_retract);
        let s = states
            .iter()
            .min_by(|a, b| {
                (stamp_s(&a.header.stamp) - t)
                    .abs()
                    .total_cmp(&(stamp_s(&b.header.stamp) - t).abs())
            })
            .unwrap();
        assert_eq!(s.applied_speed, 0.0, "at rest at t = {t}");
        s.deployed_length
    };
    let source_states = recorded_states(&recorded);
    let node_states = recorded_states(&node_rec);
    let l_source = plateau(&source_states, time_of(&source, 0.0), time_of(&source, -v));
    let l_node = plateau(&node_states, time_of(&applied, 0.0), time_of(&applied, -v));
    // (A start at the initial speed a step before the full one changes
    // nothing: both are beyond what the acceleration limit reaches in a step.)
    let interval = |c: &[(f64, f64)]| time_of(c, 0.0) - time_of(c, v);
    let predicted = v * (interval(&applied) - interval(&source));
    assert!(
        (l_node - l_source - predicted).abs() < 1e-9,
        "plateau: node {l_node} m, recording {l_source} m, predicted difference {predicted} m"
    );
    let min_length = drive.min_length;
    for (who, states) in [("recording", &source_states), ("node", &node_states)] {
        let last = states.last().unwrap();
        assert!(
            (last.deployed_length - min_length).abs() < 1e-12 && last.applied_speed == 0.0,
            "{who} ends at L = {} m, V = {} m/s",
            last.deployed_length,
            last.applied_speed
        );
    }
}

/// `replay --publish` with nothing to publish, or nobody to publish to,
/// says which and exits non-zero; nothing hangs past `--wait`.
#[test]
fn replay_publish_refuses_bad_input_naming_it() {
    if !in_private_netns("replay_publish_refuses_bad_input_naming_it") {
        return;
    }
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/stop-and-retract.mcap");
    let fixture = fixture.display().to_string();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        // No node on the domain: the wait ends with the topic and domain.
        (
            vec!["--publish", "--wait", "1", &fixture],
            "no subscriber on `/boom/deploy_speed` within 1 s (ROS domain 17, loopback only)",
        ),
        // A topic the file does not have.
        (
            vec!["--publish", "--topic", "/teleop/speed", &fixture],
            "/teleop/speed",
        ),
        // A topic of another type.
        (
            vec!["--publish", "--topic", "/boom/state", &fixture],
            "/boom/state",
        ),
        // Offline options make no sense with a live node.
        (vec!["--publish", "--check", &fixture], "--check"),
        (
            vec!["--publish", "--config", "config/default.toml", &fixture],
            "--config",
        ),
        (vec!["--wall-clock", &fixture], "--publish"),
        (vec!["--publish", "--wait", "0", &fixture], "--wait"),
    ];
    for (args, expected) in cases {
        assert_refused("replay", &args, expected);
    }
}

/// A node's own recording (its first command comes after t = 0; the boom
/// started at the configured speed) republished into a second, paused
/// node: the player sends the configured initial speed at t = 0, then the
/// recorded commands at their simulated times.
///
/// Oracle: the drive kinematics. Every command lands on a step boundary in
/// both runs and the acceleration-limited ramps are the same, so the
/// second run's final length differs from the first's by exactly
/// `-sum (v_i - v_{i-1}) (t2_i - t1_i)` over the commands that change the
/// speed (t1, t2: the times the two nodes applied them).
#[test]
fn replay_publish_reproduces_a_node_recording() {
    if !in_private_netns("replay_publish_reproduces_a_node_recording") {
        return;
    }
    let sets = sets(&[]);
    let initial = boomsim::config::load(None, &sets)
        .unwrap()
        .params
        .deployment
        .speed;
    let end = 2.0;
    let first_rec = fresh_scratch("node-run-1.mcap");
    let args = recording_node_args(&first_rec, &sets, end);
    let mut peer = Peer::new();
    let states = peer.states();
    let cmd = peer.command_publisher("/boom/deploy_speed");
    let node = NodeProcess::start(&args);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    wait_for_command_subscriber(&peer);
    // The node is stepping before the first command is sent, so that it
    // is handed over after step 1 at the earliest: on a loaded machine the
    // node was still at t = 0 when the writer matched, and the command was
    // recorded at 0 (the assertion below).
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(30),
        "a state after t = 0",
        |s| stamp_s(&s.header.stamp) > 0.0,
    );
    let mut poll = || 0.0;
    command_for(&cmd, 0.2, Duration::from_millis(400), &mut poll);
    command_for(&cmd, 0.0, Duration::from_millis(200), &mut poll);
    assert!(node.wait(Duration::from_secs(60)).success());

    let first = recorded_commands(&first_rec, "/boom/deploy_speed");
    assert!(first[0].0 > 0.0, "the first run's first command is at 0");
    let second_rec = scratch("node-run-2.mcap");
    publish_into_paused_node(&first_rec, &second_rec, &sets, end, &[]);
    let second = recorded_commands(&second_rec, "/boom/deploy_speed");
    assert_eq!(
        second[0],
        (0.0, initial),
        "the initial speed opens the replay"
    );
    assert_eq!(
        second[1..].iter().map(|c| c.1).collect::<Vec<_>>(),
        first.iter().map(|c| c.1).collect::<Vec<_>>(),
        "the same commands in the same order"
    );
    let mut predicted = 0.0;
    let mut previous = initial;
    for (a, b) in first.iter().zip(&second[1..]) {
        assert!(
            (b.0 - a.0).abs() <= 0.1,
            "command {} m/s applied at {} s, recorded at {} s",
            a.1,
            b.0,
            a.0
        );
        predicted -= (a.1 - previous) * (b.0 - a.0);
        previous = a.1;
    }
    let length = |p: &Path| recorded_states(p).last().unwrap().deployed_length;
    let (l1, l2) = (length(&first_rec), length(&second_rec));
    println!(
        "{} commands; final length {l1} m and {l2} m, predicted difference {predicted} m",
        first.len()
    );
    assert!(
        (l2 - l1 - predicted).abs() < 1e-9,
        "final length {l2} m against {l1} m; predicted difference {predicted} m"
    );
}

/// A turning hub over DDS: the node takes hub rate commands on
/// `/boom/base_rate` with the rules of the speed commands (a NaN refused
/// and counted, an over-limit rate clamped to `base.max_rate` and
/// counted), publishes the hub in `/boom/state`, records what it handed
/// over, and its recording replays bit for bit offline (the oracle: the
/// offline core fed the recorded commands by the replay contract).
#[test]
fn node_turns_its_hub_on_base_rate_commands_and_replays() {
    if !in_private_netns("node_turns_its_hub_on_base_rate_commands_and_replays") {
        return;
    }
    let mut peer = Peer::new();
    let states = peer.states();
    let rate_cmd = peer.command_publisher("/boom/base_rate");
    let sets = sets(&[
        "base.mode=prescribed",
        "base.hub_radius=0.2",
        "base.max_rate=3",
        "base.max_angular_acceleration=5",
    ]);
    let record = fresh_scratch("hub.mcap");
    let record_arg = record.display().to_string();
    let args = ["--record", &record_arg, "--watchdog-timeout", "0"];
    let node = NodeProcess::start_with_sets(&args, &sets);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    peer.wait_for_readers("/boom/base_rate");
    rate_cmd.publish(wire::Float64 { data: 1.5 }).unwrap();
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(10),
        "the hub to reach 1.5 rad/s",
        |s| s.commanded_hub_rate == 1.5 && s.hub_rate == 1.5,
    );
    rate_cmd.publish(wire::Float64 { data: f64::NAN }).unwrap();
    rate_cmd.publish(wire::Float64 { data: 50.0 }).unwrap();
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(10),
        "the clamped rate",
        |s| s.commanded_hub_rate == 3.0 && s.hub_rate == 3.0,
    );
    let last = got.last().unwrap().clone();
    assert_eq!((last.rejected_commands, last.clamped_commands), (1, 1));
    assert!(last.hub_angle > 0.5, "{last:?}");
    node.terminate_cleanly();
    let rates = recorded_commands(&record, "/boom/base_rate");
    let values: Vec<f64> = rates.iter().map(|&(_, v)| v).collect();
    assert_eq!(values.len(), 3, "{rates:?}");
    assert!(values[0] == 1.5 && values[1].is_nan() && values[2] == 50.0);
    assert_replays_bit_for_bit(&record, &[]);
}

/// Not a test of its own: the stalled reader of
/// `a_stalled_reliable_reader_leaves_the_node_memory_flat`, run by it as a
/// second process (this binary, `BOOMSIM_STALLED_READER=1`, inside the same
/// private network namespace). It subscribes reliably to the two large
/// topics, says so on stdout, and is then stopped with SIGSTOP: a matched
/// reliable reader that never acknowledges again (a RustDDS participant
/// announces an infinite lease, so the node never drops it).
#[test]
#[ignore = "run by a_stalled_reliable_reader_leaves_the_node_memory_flat"]
fn stalled_reader_process() {
    if std::env::var_os("BOOMSIM_STALLED_READER").is_none()
        || !in_private_netns("stalled_reader_process")
    {
        return;
    }
    let mut peer = Peer::new();
    let _states = peer.states();
    let _shape: Subscription<wire::NavPath> = peer.subscribe("/boom/shape", "nav_msgs", "Path");
    println!("STALLED_READER_SUBSCRIBED");
    loop {
        std::thread::sleep(Duration::from_secs(1));
    }
}

/// Resident memory of process `pid` [bytes] (VmRSS of /proc/PID/status).
fn resident_bytes(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().strip_suffix("kB"))
        .and_then(|v| v.trim().parse().ok())
        .expect("VmRSS in /proc/PID/status");
    kb * 1024
}

/// Issue 12: the node's memory grew without bound while a reliable
/// subscriber stopped reading (+350 kB/s; a 20,000-element node 56 -> 353
/// MB in 28 s). RustDDS keeps every unacknowledged sample of a reliable
/// writer up to 8192 of them, whatever the KEEP_LAST depth; the node's
/// writers now state a resource limit of their depth. Oracle: the node's
/// resident memory, read from the kernel, over a minute of a stalled
/// reader, against the bound the depth gives (depth x one tick's large
/// messages, doubled for the allocator), where the unbounded cache would
/// have grown by the whole minute's traffic.
#[test]
fn a_stalled_reliable_reader_leaves_the_node_memory_flat() {
    if !in_private_netns("a_stalled_reliable_reader_leaves_the_node_memory_flat") {
        return;
    }
    let elements = 1500usize;
    let rate = 50.0;
    let elements_set = format!("solver.elements={elements}");
    let sets = sets(&[&elements_set]);
    let rate_arg = rate.to_string();
    let args = [
        "--real-time-factor",
        "1",
        "--publish-rate",
        &rate_arg,
        "--watchdog-timeout",
        "0",
    ];
    let node = NodeProcess::start_with_sets(&args, &sets);
    let node_pid = node.pid();
    let mut reader = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "stalled_reader_process",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("BOOMSIM_NETNS", "1")
        .env("BOOMSIM_STALLED_READER", "1")
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = std::io::BufReader::new(reader.stdout.take().unwrap());
    let mut line = String::new();
    while !line.contains("STALLED_READER_SUBSCRIBED") {
        line.clear();
        assert!(
            std::io::BufRead::read_line(&mut out, &mut line).unwrap() > 0,
            "reader ended"
        );
    }
    // Matched and reading for a few seconds, then stalled.
    std::thread::sleep(Duration::from_secs(5));
    let stop = Command::new("kill")
        .args(["-STOP", &reader.id().to_string()])
        .status()
        .unwrap();
    assert!(stop.success());
    std::thread::sleep(Duration::from_secs(5));
    let before = resident_bytes(node_pid);
    let mut peak = before;
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_secs(1));
        peak = peak.max(resident_bytes(node_pid));
    }
    let _ = reader.kill();
    let _ = reader.wait();
    // One tick's large messages: the state's six per-node arrays and the
    // shape's poses (7 doubles, header and frame per pose), CDR-encoded.
    let nodes = elements as u64 + 1;
    let tick = nodes * 6 * 8 + nodes * (7 * 8 + 24);
    let depth = u64::from(boomsim::wire::Topic::State.qos().depth);
    let bound = 2 * depth * tick + (8 << 20);
    let minute_of_traffic = (60.0 * rate) as u64 * tick;
    eprintln!(
        "node memory over a minute of a stalled reader: {:.1} MB -> peak {:.1} MB (bound +{:.1} MB)",
        before as f64 / 1e6,
        peak as f64 / 1e6,
        bound as f64 / 1e6
    );
    assert!(
        peak - before <= bound,
        "node memory grew by {} MB over a minute with a stalled reader (bound {} MB; the \
         minute's traffic is {} MB)",
        (peak - before) >> 20,
        bound >> 20,
        minute_of_traffic >> 20
    );
    node.terminate_cleanly();
}

/// `~/set_paused` and `~/reset` through the enhanced (rmw_fastrtps)
/// request layout, with ros2-client's own client as the Fast DDS-layout
/// caller (`tests/cyclone_peer.py` calls them in the rmw_cyclonedds
/// layout). Oracles: the node's own `/clock` (held while paused, exactly
/// at the paused state's stamp, then going on) and the configured initial
/// length (what a reset returns to), with the clock never going back.
#[test]
fn pause_and_reset_answer_enhanced_layout_clients() {
    if !in_private_netns("pause_and_reset_answer_enhanced_layout_clients") {
        return;
    }
    use boomsim::node::services::TriggerRequest;
    let mut peer = Peer::new();
    let states = peer.states();
    let clocks = peer.clocks();
    let node = start_resettable_node();
    let mut got = Vec::new();
    wait_for_states(
        &states,
        &mut got,
        Duration::from_secs(30),
        "/boom/state",
        |got| (got.len() >= 3).then_some(()),
    );
    let (pause, reset) = pause_and_reset_clients(&mut peer);
    let held = pause_and_read_the_held_clock(&pause, &clocks);
    let mut seen = Vec::new();
    std::thread::sleep(Duration::from_millis(2500));
    drain(&clocks, &mut seen);
    assert!(
        !seen.is_empty() && seen.iter().all(|c| stamp_s(&c.clock) == held),
        "/clock while paused: {:?}, expected it held at {held}",
        seen.iter().map(|c| stamp_s(&c.clock)).collect::<Vec<_>>()
    );
    set_paused(&pause, false, "resumed");
    wait_for(Duration::from_secs(10), "/clock to go on", || {
        drain(&clocks, &mut seen);
        (stamp_s(&seen.last()?.clock) > held + 0.2).then_some(())
    });

    drain(&states, &mut got);
    let before = got.last().unwrap().clone();
    assert!(
        before.deployed_length > 0.2 + 0.01,
        "{}",
        before.deployed_length
    );
    let reply = call(&reset, "reset", TriggerRequest::default);
    assert!(
        reply.success && reply.message.contains("reset"),
        "{reply:?}"
    );
    let t_before = stamp_s(&before.header.stamp);
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(10),
        "a state after the reset",
        |s| stamp_s(&s.header.stamp) > t_before + 0.3,
    );
    let after: Vec<_> = got
        .iter()
        .filter(|s| stamp_s(&s.header.stamp) > t_before)
        .collect();
    let shortest = after
        .iter()
        .map(|s| s.deployed_length)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(shortest, 0.2, "the reset state is the initial length");
    let stamps: Vec<f64> = got.iter().map(|s| stamp_s(&s.header.stamp)).collect();
    assert!(
        stamps.windows(2).all(|w| w[1] >= w[0]),
        "the clock went back"
    );

    // A run-time set of the speed limit (enhanced layout) takes effect: a
    // command at the old limit is clamped to the new one, the drive brakes
    // to it and never goes faster from then on.
    let client = peer.set_parameters_client("/boom");
    let reply = set_double(&client, "deployment.max_speed", 0.05);
    assert!(reply.results[0].successful, "{reply:?}");
    let commands = peer.command_publisher("/boom/deploy_speed");
    let n = got.len();
    wait_for(
        Duration::from_secs(10),
        "the command clamped to 0.05",
        || {
            let _ = commands.publish(wire::Float64 { data: 0.2 });
            std::thread::sleep(Duration::from_millis(200));
            drain(&states, &mut got);
            (got.last()?.commanded_speed == 0.05).then_some(())
        },
    );
    let clamped_at = n + got[n..]
        .iter()
        .position(|s| s.commanded_speed == 0.05)
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    drain(&states, &mut got);
    assert!(
        got[clamped_at..]
            .windows(2)
            .all(|w| w[1].applied_speed <= w[0].applied_speed.max(0.05)),
        "the applied speed rose above the new limit"
    );
    let last = got.last().unwrap();
    assert!(
        (last.applied_speed - 0.05).abs() < 1e-12,
        "{}",
        last.applied_speed
    );
    node.terminate_cleanly();
}

/// Issue 20: the requests to the run (`~/reset`, a run-time parameter
/// set) wait in the node's inbox beside the commands and are acted on by
/// one match wherever the node polls, its pause included. A paused node
/// answers a reset and publishes the initial state at once (its length
/// the configured `deployment.initial_length`, 0.2 m, with `/clock`
/// still held), and says a parameter set applied on `/rosout` at the held
/// time; neither moves the clock. The oracles are the configuration's
/// value, the service's answer and `/rosout`, all outside the loop. A
/// goal sent while paused is accepted at the held time too, and reached
/// exactly (`final_length` the target) once the node is resumed.
#[test]
fn a_paused_node_acts_on_a_reset_a_parameter_set_and_a_goal_with_its_clock_held() {
    if !in_private_netns(
        "a_paused_node_acts_on_a_reset_a_parameter_set_and_a_goal_with_its_clock_held",
    ) {
        return;
    }
    use boomsim::node::deploy_to::DeployToGoal;
    use boomsim::node::services::TriggerRequest;
    use ros2_client::action_msgs::GoalStatusEnum;
    let mut peer = Peer::new();
    let states = peer.states();
    let clocks = peer.clocks();
    let rosout = peer.rosout();
    let node = start_resettable_node();
    let mut got = Vec::new();
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(30),
        "the boom deployed past 0.21 m",
        |s| s.deployed_length > 0.21,
    );
    let (pause, reset) = pause_and_reset_clients(&mut peer);
    // (Made now: discovered by the time the goal is sent.)
    let goals = peer.goal_client("/boom/deploy_to");
    let held = pause_and_read_the_held_clock(&pause, &clocks);
    let mut ticks = Vec::new();
    got.clear();
    let reply = call(&reset, "reset", TriggerRequest::default);
    assert!(
        reply.success && reply.message.contains("reset"),
        "{reply:?}"
    );
    let initial = wait_for_states(
        &states,
        &mut got,
        Duration::from_secs(10),
        "the reset state",
        |got| got.iter().find(|s| s.deployed_length == 0.2).cloned(),
    );
    assert_eq!(
        stamp_s(&initial.header.stamp),
        held,
        "the reset moved the clock"
    );
    let params = peer.set_parameters_client("/boom");
    let reply = set_double(&params, "real_time_factor", 2.0);
    assert!(reply.results[0].successful, "{reply:?}");
    let said = format!("parameter real_time_factor set to 2 at t = {held:.6} s");
    let mut logs = Vec::new();
    wait_for(
        Duration::from_secs(10),
        "the set applied while paused",
        || {
            drain(&rosout, &mut logs);
            logs.iter().any(|l| l.msg.contains(&said)).then_some(())
        },
    );
    // A goal while paused: accepted at once (at the held time), reached
    // exactly once resumed.
    wait_for(Duration::from_secs(10), "the action server", || {
        peer.action_server_seen("/boom/deploy_to").then_some(())
    });
    let (request, id) = goals
        .send_goal(DeployToGoal {
            target_length: 0.4,
            max_speed: 0.0,
        })
        .unwrap();
    let answer = wait_for(Duration::from_secs(10), "the goal's answer", || {
        goals.receive_goal_response(request).ok().flatten()
    });
    assert!(
        answer.accepted,
        "the goal to 0.4 m was rejected while paused"
    );
    let at = format!(" m/s, t = {held:.6} s");
    let taken =
        |l: &ros2_client::Log| l.msg.contains("from 0.2 m to 0.4 m") && l.msg.ends_with(&at);
    wait_for(
        Duration::from_secs(10),
        "the goal taken while paused",
        || {
            drain(&rosout, &mut logs);
            logs.iter().any(taken).then_some(())
        },
    );
    ticks.clear();
    std::thread::sleep(Duration::from_millis(500));
    drain(&clocks, &mut ticks);
    assert!(
        ticks.iter().all(|c| stamp_s(&c.clock) == held),
        "/clock moved while paused: {:?}",
        ticks.iter().map(|c| stamp_s(&c.clock)).collect::<Vec<_>>()
    );
    set_paused(&pause, false, "resumed");
    let request = goals.request_result(id).unwrap();
    let (status, result) = wait_for(Duration::from_secs(30), "the goal's result", || {
        goals.receive_result(request).ok().flatten()
    });
    assert_eq!(status, GoalStatusEnum::Succeeded, "{result:?}");
    assert_eq!(result.final_length, 0.4, "{result:?}");
    node.terminate_cleanly();
}

/// A node deploying at 0.1 m/s from 0.2 m (what a reset returns to),
/// without a watchdog.
fn start_resettable_node() -> NodeProcess {
    let sets = sets(&["deployment.initial_length=0.2", "deployment.speed=0.1"]);
    NodeProcess::start_with_sets(&["--watchdog-timeout", "0"], &sets)
}

/// Pauses the node through `pause` (the reply says "paused"); returns the
/// simulated time its `/clock` holds (the last sample 300 ms later).
fn pause_and_read_the_held_clock(
    pause: &SetPausedClient,
    clocks: &Subscription<wire::Clock>,
) -> f64 {
    set_paused(pause, true, "paused");
    std::thread::sleep(Duration::from_millis(300));
    let mut ticks = Vec::new();
    drain(clocks, &mut ticks);
    stamp_s(&ticks.last().expect("a /clock sample").clock)
}

/// `~/set_paused` and `~/reset` clients of the node `/boom` (enhanced
/// layout).
fn pause_and_reset_clients(peer: &mut Peer) -> (SetPausedClient, ResetClient) {
    (peer.set_paused_client("/boom"), peer.reset_client("/boom"))
}

/// Issue 22: 200 `~/set_paused` toggles sent quickly made the recording
/// unreplayable (`state of step 1404 follows step 1404`): each pause
/// recorded the held state, and two pauses with no step between recorded
/// the same step twice. A pause must change nothing in what is recorded.
/// Oracles: the publication grid (every recorded state is on it, each grid
/// step once, in order: steps 0, 4, 8, ... at 50 Hz with h = 5 ms), and
/// `boomsim replay --check`, which recomputes the run offline from the
/// recorded commands and compares every recorded state bit for bit.
#[test]
fn a_burst_of_set_paused_toggles_leaves_the_recording_on_its_grid_and_replayable() {
    if !in_private_netns(
        "a_burst_of_set_paused_toggles_leaves_the_recording_on_its_grid_and_replayable",
    ) {
        return;
    }
    use boomsim::node::services::SetBoolRequest;
    let mut peer = Peer::new();
    let states = peer.states();
    let record = fresh_scratch("pause_burst.mcap");
    let record_arg = record.display().to_string();
    let sets = sets(&["deployment.speed=0.05"]);
    let args = [
        "--watchdog-timeout",
        "0",
        "--publish-rate",
        "50",
        "--record",
        &record_arg,
    ];
    let node = NodeProcess::start_with_sets(&args, &sets);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    let pause = peer.set_paused_client("/boom");
    // One call first, so that the service is matched before the burst.
    let reply = call(&pause, "set_paused", || SetBoolRequest { data: false });
    assert!(reply.success, "{reply:?}");
    let toggles = 200;
    let mut replies = 0;
    for i in 0..toggles {
        pause
            .send_request(SetBoolRequest { data: i % 2 == 0 })
            .unwrap();
        std::thread::sleep(Duration::from_millis(3));
        while let Ok(Some(_)) = pause.receive_response() {
            replies += 1;
        }
    }
    wait_for(Duration::from_secs(20), "the burst's replies", || {
        while let Ok(Some(_)) = pause.receive_response() {
            replies += 1;
        }
        (replies >= toggles).then_some(())
    });
    // The last toggle resumed: the run goes on.
    drain(&states, &mut got);
    let n = got.len();
    wait_for_states(
        &states,
        &mut got,
        Duration::from_secs(10),
        "states after the burst",
        |got| (got.len() > n + 10).then_some(()),
    );
    node.terminate_cleanly();

    let steps: Vec<u64> = recorded_states(&record).iter().map(|s| s.step).collect();
    assert!(steps.len() > 20, "{} states recorded", steps.len());
    let off_grid: Vec<&[u64]> = steps.windows(2).filter(|w| w[1] != w[0] + 4).collect();
    assert!(
        steps[0] == 0 && off_grid.is_empty(),
        "recorded states off the publication grid (step pairs): {:?}",
        &off_grid[..off_grid.len().min(10)]
    );
    assert_replays_bit_for_bit(&record, &[]);
}

/// Issue 22: two sets ros2-client's parameter store took before the
/// node's validator saw them. `use_sim_time := true` was accepted at run
/// time (at start it is refused: the node is the clock); a 100 kB
/// parameter name made a reply that never arrived, and no later set of
/// that client was answered. Both are refused with their reason, and the
/// client's next set is answered (in both request layouts' servers, here
/// the rmw_fastrtps one). Oracle: the replies themselves and `get`.
#[test]
fn use_sim_time_and_an_over_long_parameter_name_are_refused_and_replies_go_on() {
    if !in_private_netns(
        "use_sim_time_and_an_over_long_parameter_name_are_refused_and_replies_go_on",
    ) {
        return;
    }
    use ros2_client::rcl_interfaces::*;
    let mut peer = Peer::new();
    let states = peer.states();
    let sets = sets(&[]);
    let args = ["--watchdog-timeout", "0"];
    let node = NodeProcess::start_with_sets(&args, &sets);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    let set = peer.set_parameters_client("/boom");
    let get = peer.get_parameters_client("/boom");
    let one = |name: &str, value: ros2_client::ParameterValue| SetParametersRequest {
        parameter: vec![ros2_client::parameters::raw::Parameter {
            name: name.into(),
            value: value.into(),
        }],
    };
    let reply = call(&set, "set_parameters", || {
        one("use_sim_time", ros2_client::ParameterValue::Boolean(true))
    });
    let r = &reply.results[0];
    assert!(
        !r.successful && r.reason.contains("only false") && r.reason.contains("/clock"),
        "{r:?}"
    );
    let reply = call(&get, "get_parameters", || GetParametersRequest {
        names: vec!["use_sim_time".into()],
    });
    assert_eq!(
        (reply.values[0].ptype, reply.values[0].boolean_value),
        (1, false),
        "use_sim_time after the refused set"
    );
    let long = "p".repeat(100_000);
    let reply = call(&set, "set_parameters with a 100 kB name", || {
        one(&long, ros2_client::ParameterValue::Double(1.0))
    });
    let r = &reply.results[0];
    assert!(
        !r.successful && r.reason.contains("MAX_PARAMETER_NAME_BYTES") && r.reason.len() < 1000,
        "{}",
        &r.reason[..r.reason.len().min(300)]
    );
    // The same client is answered afterwards: a set that changes nothing.
    let reply = call(&set, "a later set_parameters", || {
        one("watchdog_timeout", ros2_client::ParameterValue::Double(0.0))
    });
    assert!(reply.results[0].successful, "{reply:?}");
    node.terminate_cleanly();
}

/// Issue 20: ros2-client's spinner put a best-effort reader of type
/// `builtin_interfaces/msg/Time` on `/clock` beside the node's
/// `rosgraph_msgs/msg/Clock` writer, so the graph showed `/clock` with two
/// types. Oracle: the peer participant's DDS discovery data (what any DDS
/// tool sees): every endpoint on `rt/clock` has the one type of the
/// node's writer, and the node has no reader there at all.
#[test]
fn clock_has_one_type_in_the_graph() {
    if !in_private_netns("clock_has_one_type_in_the_graph") {
        return;
    }
    let mut peer = Peer::new();
    let states = peer.states();
    let node = NodeProcess::start(&["--watchdog-timeout", "0"]);
    wait_for_first_state(&states, &mut Vec::new());
    let dp = peer.context.domain_participant();
    // Discovery of the node's endpoints goes on after its first state: wait
    // until its `/clock` writer and `/rosout` writer are known, then a
    // little more for the rest.
    wait_for(Duration::from_secs(10), "the node's discovery", || {
        (peer.node.publisher_count("/rosout") > 0 && peer.node.publisher_count("/clock") > 0)
            .then_some(())
    });
    std::thread::sleep(Duration::from_millis(1000));
    let writers: Vec<String> = dp
        .discovered_writers()
        .iter()
        .filter(|w| w.publication_topic_data.topic_name == "rt/clock")
        .map(|w| w.publication_topic_data.type_name.clone())
        .collect();
    let readers: Vec<String> = dp
        .discovered_readers()
        .iter()
        .filter(|r| r.subscription_topic_data.topic_name() == "rt/clock")
        .map(|r| r.subscription_topic_data.type_name().clone())
        .collect();
    assert_eq!(writers, ["rosgraph_msgs::msg::dds_::Clock_"]);
    assert_eq!(readers, Vec::<String>::new(), "readers on /clock");
    node.terminate_cleanly();
}

/// Issue 20: `~/set_parameters_atomically` was not served (rclpy's
/// `AsyncParameterClient` waits for all six parameter services). Through
/// the enhanced (rmw_fastrtps) layout here, the rmw_fastrtps client of
/// `tests/rclpy_colcon.sh` and the Cyclone one of `tests/cyclone_peer.py`
/// elsewhere: one refused value refuses the whole request and nothing
/// changes (read back with `get_parameters`); a valid request sets all.
#[test]
fn set_parameters_atomically_sets_all_or_none() {
    if !in_private_netns("set_parameters_atomically_sets_all_or_none") {
        return;
    }
    use ros2_client::{parameters::raw, rcl_interfaces::*};
    let mut peer = Peer::new();
    let states = peer.states();
    let node = NodeProcess::start(&["--watchdog-timeout", "0", "--publish-rate", "20"]);
    wait_for_first_state(&states, &mut Vec::new());
    let atomic = peer.service_client::<SetParametersRequest, SetParametersAtomicallyResponse>(
        "/boom/set_parameters_atomically",
        "rcl_interfaces",
        "SetParametersAtomically",
    );
    let get = peer.get_parameters_client("/boom");
    let values = || -> Vec<f64> {
        call(&get, "get_parameters", || GetParametersRequest {
            names: vec!["publish_rate".into(), "deployment.max_speed".into()],
        })
        .values
        .iter()
        .map(|v| v.double_value)
        .collect()
    };
    let before = values();
    let param = |name: &str, v: f64| raw::Parameter {
        name: name.into(),
        value: ros2_client::ParameterValue::Double(v).into(),
    };
    let reply = call(&atomic, "set_parameters_atomically", || {
        SetParametersRequest {
            parameter: vec![
                param("publish_rate", 10.0),
                param("deployment.max_speed", 50.0),
            ],
        }
    });
    assert!(!reply.result.successful, "{reply:?}");
    assert!(
        reply.result.reason.contains("`deployment.max_speed`")
            && reply.result.reason.contains("none of the 2 parameters"),
        "{reply:?}"
    );
    assert_eq!(values(), before, "a refused atomic set changed a value");
    let reply = call(&atomic, "set_parameters_atomically", || {
        SetParametersRequest {
            parameter: vec![
                param("publish_rate", 10.0),
                param("deployment.max_speed", 0.05),
            ],
        }
    });
    assert!(reply.result.successful, "{reply:?}");
    assert_eq!(values(), [10.0, 0.05]);
    // And the loop applied them: the state comes at 10 Hz.
    let mut got = Vec::new();
    wait_for_states(
        &states,
        &mut got,
        Duration::from_secs(10),
        "states at 10 Hz",
        |got| {
            let n = got.len();
            (n >= 3
                && (stamp_s(&got[n - 1].header.stamp) - stamp_s(&got[n - 2].header.stamp) - 0.1)
                    .abs()
                    < 1e-6)
                .then_some(())
        },
    );
    node.terminate_cleanly();
}

/// Issue 20: the node's range of a parameter that mirrors the
/// configuration (`deployment.max_speed`, 0.001..10 m/s) was checked by
/// `boomsim node`'s front end only, so a library call of
/// `boomsim::node::run` with `--set deployment.max_speed=20` started a node
/// whose own parameter services refuse that value. Refused now by the
/// node's start, before any DDS participant is opened, naming the key and
/// the accepted range (the oracle: the parameter table's row, the message
/// `boomsim node` gives for the same configuration). Before the fix the
/// call ran the node to its `stop_time` and returned a summary.
#[test]
fn a_library_node_run_refuses_a_configuration_beyond_the_nodes_range() {
    if !in_private_netns("a_library_node_run_refuses_a_configuration_beyond_the_nodes_range") {
        return;
    }
    let mut sets = sets(&[]);
    sets.push("deployment.max_speed=20.0".to_owned());
    let config = boomsim::config::load(None, &sets).unwrap();
    let request = boomsim::settings::NodeRequest {
        stop_time: Some(0.01),
        ros_args: vec!["--ros-args".into(), "-r".into(), "__node:=refused".into()],
        ..Default::default()
    };
    let env = |k: &str| (k == "ROS_DOMAIN_ID").then(|| DOMAIN.to_string());
    let settings = boomsim::settings::NodeSettings::resolve(&request, &env).unwrap();
    let stop = boomsim::run::StopFlag::manual();
    let refused = boomsim::node::run(&config, &settings, None, &stop);
    let e = match refused {
        Err(e) => boomsim::error_text(&e),
        Ok(summary) => panic!("the node ran to t = {} s", summary.final_time),
    };
    assert!(
        e.contains("deployment.max_speed")
            && e.contains("from 0.001 to 10.0 m/s")
            && e.contains("20.0"),
        "{e}"
    );
}
