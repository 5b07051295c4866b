//! `boomsim publish` end to end over real DDS: every command stream of a
//! node's recording (speed commands, hub rates, `~/deploy_to` goals with a
//! preemption and a cancel) played into a second node, which records the
//! run again.
//!
//! Oracles, none of them the player's own code:
//! 1. the second node's recording, written by the node from what it handed
//!    its core, holds the first one's three streams, value for value, at
//!    the same log times (the step boundaries), after the configured
//!    initial speed the player sends at t = 0 to start the held node; and
//!    the cancel marker at the same log time as the first one's, beside
//!    the 0 m/s brake the second node handed over by itself (the player
//!    sends a cancel request there, not that command);
//! 2. each node, asked through its `~/deploy_to` action, ends the
//!    cancelled goal CANCELED (and the preempted one ABORTED);
//! 3. `boomsim replay --check` re-simulates each recording offline from
//!    its stored configuration and commands bit for bit, so by (1) the
//!    second recording is the offline response to the first one's
//!    commands;
//! 4. the two recordings' states are equal, step by step, to the last bit
//!    (the solver is deterministic: same parameters, same calls before
//!    the same steps), and the last goal's target is reached exactly in
//!    both.
//!
//! Where an item lands is timing: on the recorded boundary when its
//! delivery fits in the node's wait between two steps (see
//! `boomsim::publish::playback`). The second node runs at a real-time factor
//! of 0.25, a 20 ms wait per 5 ms step (at 0.5, two busy loops beside the
//! test on 2 cores made an item late by a step in about half the runs); a
//! loaded machine can still miss one, and then (1) fails on that item
//! while the run itself is fine, so the second run is repeated, at most
//! three times, saying why. The
//! second node runs under a namespace (`/sat1`), named to the player by
//! the same `--ros-args`. (It is also the regression test of `replay`
//! reading hub rates from `/boom/base_rate` whatever `--topic`: the check
//! of the `/sat1` recording diverged at step 42, its first hub rate.)
//!
//! Everything runs in the private network namespace of
//! `tests/common/dds.rs` (nothing leaves loopback).

#![cfg(feature = "ros2")]

use std::{
    path::Path,
    process::Command,
    time::{Duration, Instant},
};

use boomsim::node::deploy_to::DeployToGoal;
use boomsim::wire;
use common::dds::GoalClient;
use ros2_client::action::GoalId;
use ros2_client::action_msgs::GoalStatusEnum;
use ros2_client::Subscription;

mod common;

use common::dds::*;

/// A turning base whose hub follows rate commands.
const HUB: [&str; 4] = [
    "base.mode=prescribed",
    "base.hub_radius=0.2",
    "base.max_rate=3",
    "base.max_angular_acceleration=5",
];

/// Simulated seconds each node runs.
const END: f64 = 3.0;

/// The arguments of a node recording to `record`, publishing every step,
/// without a watchdog, stopping at [`END`]; then `extra`, then `ros`.
fn publish_node_args(record: &Path, sets: &[String], extra: &[&str], ros: &[&str]) -> Vec<String> {
    let mut args = recording_node_args(record, sets, END);
    args.extend(extra.iter().map(|s| s.to_string()));
    args.extend(ros.iter().map(|s| s.to_string()));
    args
}

/// Sends a goal and waits for the node to accept it.
fn send_goal(client: &GoalClient, target_length: f64, max_speed: f64) -> GoalId {
    let (request, id) = client
        .send_goal(DeployToGoal {
            target_length,
            max_speed,
        })
        .unwrap();
    let accepted = wait_for(Duration::from_secs(10), "the goal's answer", || {
        client.receive_goal_response(request).ok().flatten()
    });
    assert!(accepted.accepted, "goal to {target_length} m rejected");
    id
}

/// The status a goal ended with, asked through the action (the node
/// answers a result request when the goal has ended).
fn goal_result(client: &GoalClient, id: GoalId) -> GoalStatusEnum {
    let request = client.request_result(id).unwrap();
    wait_for(Duration::from_secs(10), "the goal's result", || {
        client.receive_result(request).ok().flatten()
    })
    .0
}

/// The node's time from its latest state, read from `states`.
struct NodeTime<'a> {
    states: &'a Subscription<wire::BoomState>,
    got: Vec<wire::BoomState>,
}

impl NodeTime<'_> {
    /// Waits (wall time, 30 s at most) until the node's time reaches `t`;
    /// returns the latest state.
    fn reach(&mut self, t: f64) -> wire::BoomState {
        wait_for_last_state(
            self.states,
            &mut self.got,
            Duration::from_secs(30),
            &format!("node time {t} s"),
            |s| stamp_s(&s.header.stamp) >= t,
        )
    }
}

/// The three command streams of a recording under `prefix` (`/boom` or
/// `/sat1/boom`): (log time [ns], value).
#[derive(Debug, Clone, PartialEq)]
struct Streams {
    speeds: Vec<(u64, f64)>,
    hub_rates: Vec<(u64, f64)>,
    goals: Vec<(u64, wire::LengthGoal)>,
    cancels: Vec<(u64, wire::GoalCancel)>,
}

fn streams(path: &Path, prefix: &str) -> Streams {
    let rec = boomsim::record::Recording::open(path).unwrap();
    let floats = |topic: &str| -> Vec<(u64, f64)> {
        rec.decode::<wire::Float64>(&format!("{prefix}/{topic}"))
            .unwrap()
            .into_iter()
            .map(|(t, m)| (t, m.data))
            .collect()
    };
    // (The goal and cancel topics are written from the first one on.)
    let goal_topic = format!("{prefix}/length_goal");
    let cancel_topic = format!("{prefix}/length_goal_cancel");
    Streams {
        speeds: floats("deploy_speed"),
        hub_rates: floats("base_rate"),
        goals: match rec.channel(&goal_topic) {
            Some(_) => rec.decode::<wire::LengthGoal>(&goal_topic).unwrap(),
            None => Vec::new(),
        },
        cancels: match rec.channel(&cancel_topic) {
            Some(_) => rec.decode::<wire::GoalCancel>(&cancel_topic).unwrap(),
            None => Vec::new(),
        },
    }
}

fn states(path: &Path, prefix: &str) -> Vec<wire::BoomState> {
    let rec = boomsim::record::Recording::open(path).unwrap();
    rec.decode::<wire::BoomState>(&format!("{prefix}/state"))
        .unwrap()
        .into_iter()
        .map(|(_, s)| s)
        .collect()
}

/// A node run driven over DDS by a peer, recorded to `record`: hub rates,
/// a goal preempted by a second one, that one cancelled (the node says
/// CANCELED), a speed command, a third goal reached. Returns the last
/// goal's target.
fn record_a_run_with_every_stream(record: &Path, sets: &[String]) -> f64 {
    let _ = std::fs::remove_file(record);
    let mut peer = Peer::new();
    let state_sub = peer.states();
    let speed = peer.command_publisher("/boom/deploy_speed");
    let hub = peer.command_publisher("/boom/base_rate");
    let goals = peer.goal_client("/boom/deploy_to");
    let args = publish_node_args(record, sets, &[], &[]);
    let node = NodeProcess::start(&args);
    let mut time = NodeTime {
        states: &state_sub,
        got: Vec::new(),
    };
    time.reach(0.0);
    peer.wait_for_readers("/boom/deploy_speed");
    peer.wait_for_readers("/boom/base_rate");
    peer.wait_for_action_readers(
        "/boom/deploy_to",
        &["send_goal", "cancel_goal", "get_result"],
    );
    time.reach(0.2);
    hub.publish(wire::Float64 { data: 1.0 }).unwrap();
    time.reach(0.4);
    let preempted = send_goal(&goals, 0.3, 0.15);
    time.reach(0.9);
    let preempting = send_goal(&goals, 0.28, 0.0);
    time.reach(1.05);
    let cancel = goals.cancel_goal(preempting).unwrap();
    let answer = wait_for(Duration::from_secs(10), "the cancel's answer", || {
        goals.receive_cancel_response(cancel).ok().flatten()
    });
    assert_eq!(answer.goals_canceling.len(), 1, "the cancel was refused");
    assert_eq!(goal_result(&goals, preempting), GoalStatusEnum::Canceled);
    assert_eq!(goal_result(&goals, preempted), GoalStatusEnum::Aborted);
    time.reach(1.5);
    hub.publish(wire::Float64 { data: -0.5 }).unwrap();
    time.reach(1.7);
    speed.publish(wire::Float64 { data: -0.1 }).unwrap();
    let s = time.reach(2.0);
    let last_target = (s.deployed_length - 0.04).max(0.12);
    send_goal(&goals, last_target, 0.1);
    assert!(node.wait(Duration::from_secs(60)).success());
    last_target
}

/// `boomsim publish SOURCE ROS..` on the test's domain, loopback only.
fn publish(source: &Path, ros: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_boomsim"))
        .args(["publish", "--wait", "60"])
        .arg(source)
        .args(ros)
        .env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .env("ROS_LOCALHOST_ONLY", "1")
        .output()
        .unwrap()
}

/// Starts a node held with `--start-paused` under `ros` (recording to
/// `record`, real-time factor 0.25) and plays `source` into it with
/// `boomsim publish FILE --ros-args ros..`, then calls `after` while the
/// node still runs if the player succeeded; returns the player's output.
fn publish_into_held_node(
    source: &Path,
    record: &Path,
    sets: &[String],
    ros: &[&str],
    after: impl FnOnce(),
) -> std::process::Output {
    let _ = std::fs::remove_file(record);
    let args = publish_node_args(
        record,
        sets,
        &["--start-paused", "--real-time-factor", "0.25"],
        ros,
    );
    let node = NodeProcess::start(&args);
    let out = publish(source, ros);
    let status = if out.status.success() {
        after();
        node.wait(Duration::from_secs(60))
    } else {
        node.terminate()
    };
    assert!(status.success(), "node exit: {status}");
    out
}

/// `boomsim replay --check` of `path` (states and commands under
/// `prefix`) passes: the recording is re-simulated bit for bit.
fn assert_replays_under(path: &Path, prefix: &str) {
    let (speeds, states) = (format!("{prefix}/deploy_speed"), format!("{prefix}/state"));
    let stdout = assert_replays_bit_for_bit(path, &["--topic", &speeds, "--state-topic", &states]);
    println!("replay --check {}: {stdout}", path.display());
}

#[test]
fn publish_plays_speeds_hub_rates_and_goals_into_a_node_that_records_the_same_run() {
    if !in_private_netns(
        "publish_plays_speeds_hub_rates_and_goals_into_a_node_that_records_the_same_run",
    ) {
        return;
    }
    let sets = sets(&HUB);
    let first = scratch("publish-every-stream-1.mcap");
    let last_target = record_a_run_with_every_stream(&first, &sets);
    let recorded = streams(&first, "/boom");
    println!("first run: {recorded:?}");
    // What a cancel and a preemption left: three goals, and the cancel's
    // brake as a 0 m/s command before the speed command.
    assert_eq!(recorded.goals.len(), 3, "{recorded:?}");
    let speeds: Vec<f64> = recorded.speeds.iter().map(|c| c.1).collect();
    assert_eq!(speeds, vec![0.0, -0.1]);
    // The cancel marker beside the brake, naming the goal cancelled.
    let cancelled = recorded.goals[1].1;
    assert_eq!(
        recorded.cancels,
        vec![(
            recorded.speeds[0].0,
            wire::GoalCancel {
                target_length: cancelled.target_length,
                max_speed: cancelled.max_speed
            }
        )]
    );
    let hub_rates: Vec<f64> = recorded.hub_rates.iter().map(|c| c.1).collect();
    assert_eq!(hub_rates, vec![1.0, -0.5]);
    assert_replays_under(&first, "/boom");

    let initial = boomsim::config::load(None, &sets)
        .unwrap()
        .params
        .deployment
        .speed;
    let second = scratch("publish-every-stream-2.mcap");
    let ros = ["--ros-args", "-r", "__ns:=/sat1"];
    let mut peer = Peer::new();
    let live_goals = peer.goal_client("/sat1/boom/deploy_to");
    let mut attempt = 0;
    let replayed = loop {
        attempt += 1;
        // (2) The live node's goals, by their acceptance stamps, asked how
        // they ended while it runs: the cancelled one CANCELED.
        let mut ended = Vec::new();
        let out = publish_into_held_node(&first, &second, &sets, &ros, || {
            let status = wait_for(Duration::from_secs(10), "the goals' status", || {
                let mut last = None;
                while let Ok(Some(s)) = live_goals.receive_status() {
                    last = Some(s);
                }
                last.filter(|s| s.status_list.len() >= 3)
            });
            let mut list = status.status_list;
            list.sort_by_key(|g| g.goal_info.stamp.to_nanos());
            let n = list.len();
            for g in &list[n - 3..n - 1] {
                ended.push(goal_result(&live_goals, g.goal_info.goal_id));
            }
        });
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "publish: {stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        println!("{stdout}");
        assert!(
            stdout.contains("2 speed commands on `/sat1/boom/deploy_speed`")
                && stdout.contains("2 hub rate commands on `/sat1/boom/base_rate`")
                && stdout.contains("3 goals to `/sat1/boom/deploy_to`")
                && stdout.contains("1 cancel requests to `/sat1/boom/deploy_to`"),
            "{stdout}"
        );
        assert_eq!(
            ended,
            vec![GoalStatusEnum::Aborted, GoalStatusEnum::Canceled],
            "the live node's preempted and cancelled goals"
        );
        let mut replayed = streams(&second, "/sat1/boom");
        // (1) The initial speed opens the replay, then the same streams.
        assert_eq!(replayed.speeds.first(), Some(&(0, initial)));
        replayed.speeds.remove(0);
        let values = |s: &Streams| {
            (
                s.speeds.iter().map(|c| c.1).collect::<Vec<_>>(),
                s.hub_rates.iter().map(|c| c.1).collect::<Vec<_>>(),
                s.goals.iter().map(|g| g.1).collect::<Vec<_>>(),
                s.cancels.iter().map(|g| g.1).collect::<Vec<_>>(),
            )
        };
        assert_eq!(
            values(&replayed),
            values(&recorded),
            "the same items in order"
        );
        if replayed == recorded {
            break replayed;
        }
        println!(
            "attempt {attempt}: an item landed on another boundary than recorded (a loaded \
             machine): {replayed:?}"
        );
        assert!(attempt < 3, "three runs missed a recorded boundary");
    };
    assert_eq!(replayed, recorded);
    // (3) The live run is the offline run of its recording.
    assert_replays_under(&second, "/sat1/boom");
    // (4) The same states, step by step, to the last bit.
    let (a, b) = (states(&first, "/boom"), states(&second, "/sat1/boom"));
    assert_eq!(a.len(), b.len(), "states recorded");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x, y, "step {}", x.step);
    }
    let end = b.last().unwrap();
    assert!(
        end.deployed_length == last_target && end.applied_speed == 0.0,
        "the last goal reached exactly: {} m, {} m/s (target {last_target} m)",
        end.deployed_length,
        end.applied_speed
    );
    assert!(end.hub_angle != 0.0 && end.commanded_hub_rate == -0.5);
}

/// A recording with hub rate commands played at a node with a fixed base
/// (under a namespace): refused before anything is sent, naming the
/// stream. Oracle: the node's own recording holds no command, and its
/// clock never left 0 (it was held until a first command).
#[test]
fn publish_refuses_hub_rates_for_a_fixed_base_naming_the_stream_and_sends_nothing() {
    if !in_private_netns(
        "publish_refuses_hub_rates_for_a_fixed_base_naming_the_stream_and_sends_nothing",
    ) {
        return;
    }
    let hub_sets = sets(&HUB);
    let source = scratch("publish-hub-source.mcap");
    let mut args = set_args(&hub_sets);
    args.extend(
        [
            "--set",
            "solver.duration=1",
            "--command",
            "0.2=0.1",
            "--base-command",
            "0.3=1.5",
        ]
        .map(String::from),
    );
    simulate_to(&source, &args);

    let fixed = sets(&[]);
    let record = fresh_scratch("publish-fixed-base.mcap");
    let ros = ["--ros-args", "-r", "__ns:=/sat2"];
    let args = publish_node_args(&record, &fixed, &["--start-paused"], &ros);
    let node = NodeProcess::start(&args);
    let t0 = Instant::now();
    let out = publish(&source, &ros);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "publish accepted a fixed base: {err}"
    );
    for said in [
        "1 hub rate commands on `/boom/base_rate`",
        "`/sat2/boom` has a fixed base",
        "nothing was sent",
    ] {
        assert!(err.contains(said), "`{said}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    println!("refused after {:?}: {err}", t0.elapsed());
    std::thread::sleep(Duration::from_secs(1));
    assert!(node.terminate().success());
    let rec = streams(&record, "/sat2/boom");
    assert!(
        rec.speeds.is_empty()
            && rec.hub_rates.is_empty()
            && rec.goals.is_empty()
            && rec.cancels.is_empty(),
        "{rec:?}"
    );
    let held = states(&record, "/sat2/boom");
    assert!(held.iter().all(|s| s.step == 0), "the clock moved");
}

/// A recorded goal the live node rejects (its travel ends short of the
/// target): the play stops there with an error naming the goal and the
/// action. Oracle: the node's recording holds what came before the goal
/// (the initial speed and the first hub rate) and nothing after it.
#[test]
fn publish_stops_at_a_goal_the_node_rejects_naming_it() {
    if !in_private_netns("publish_stops_at_a_goal_the_node_rejects_naming_it") {
        return;
    }
    let sets = sets(&HUB);
    let first = scratch("publish-rejected-goal-1.mcap");
    record_a_run_with_every_stream(&first, &sets);
    let recorded = streams(&first, "/boom");
    let (goal_time, goal) = recorded.goals[0];
    assert!(goal.target_length > 0.25);

    let mut short = sets.clone();
    short.push("deployment.max_length=0.25".into());
    let second = scratch("publish-rejected-goal-2.mcap");
    let out = publish_into_held_node(&first, &second, &short, &[], || {});
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a rejected goal passed: {err}");
    let said = format!(
        "(goal to {} m at up to {} m/s at t = {:.6} s) was rejected by `/boom/deploy_to`",
        goal.target_length,
        goal.max_speed,
        goal_time as f64 * 1e-9
    );
    assert!(err.contains(&said), "`{said}` not in: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let live = streams(&second, "/boom");
    let initial = boomsim::config::load(None, &sets)
        .unwrap()
        .params
        .deployment
        .speed;
    assert_eq!(live.speeds, vec![(0, initial)]);
    // (Values: where an item lands is timing, see the module docs.)
    let rates: Vec<f64> = live.hub_rates.iter().map(|c| c.1).collect();
    assert_eq!(rates, vec![recorded.hub_rates[0].1]);
    assert!(live.goals.is_empty(), "{live:?}");
}

/// Issue 20: `boomsim publish` ran ros2-client's spinner, whose
/// best-effort `builtin_interfaces/msg/Time` reader on `/clock` gave the
/// topic a second type beside `rosgraph_msgs/msg/Clock` (the node was
/// fixed alone: `clock_has_one_type_in_the_graph` in tests/node_dds.rs).
/// Oracle: a peer participant's DDS discovery data (what any DDS tool
/// sees): the publish node's endpoints on `rt/clock` are its one
/// `Clock` reader. Opened as `boomsim publish` opens it, for a play list
/// with every stream.
#[test]
fn the_publish_node_puts_one_type_on_clock() {
    if !in_private_netns("the_publish_node_puts_one_type_on_clock") {
        return;
    }
    use boomsim::publish::player::{Needs, NodePlayer, PlayerNames};
    let peer = Peer::new();
    let no_args: [&str; 0] = [];
    let ros = boomsim::settings::RosArgs::parse(&no_args).unwrap();
    let names = PlayerNames::of_node(&ros);
    let needs = Needs {
        hub_rates: true,
        goals: true,
    };
    let player = NodePlayer::open(DOMAIN, true, &names, needs).unwrap();
    let dp = peer.context.domain_participant();
    let on_clock = || -> Vec<String> {
        dp.discovered_readers()
            .iter()
            .filter(|r| r.subscription_topic_data.topic_name() == "rt/clock")
            .map(|r| r.subscription_topic_data.type_name().clone())
            .collect()
    };
    // Discovery goes on after the first endpoint is known: wait for the
    // player's speed writer and clock reader, then a little more.
    wait_for(
        Duration::from_secs(10),
        "the publish node's discovery",
        || {
            (peer.node.publisher_count("/boom/deploy_speed") > 0 && !on_clock().is_empty())
                .then_some(())
        },
    );
    std::thread::sleep(Duration::from_millis(1000));
    assert_eq!(on_clock(), ["rosgraph_msgs::msg::dds_::Clock_"]);
    let writers = dp
        .discovered_writers()
        .iter()
        .filter(|w| w.publication_topic_data.topic_name == "rt/clock")
        .count();
    assert_eq!(writers, 0, "the publish node writes no clock");
    player.shutdown();
}
