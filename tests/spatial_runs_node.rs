//! The ROS 2 node running the spatial model (`boomsim node --config
//! config/spatial-stem-boom.toml`), in a private network namespace with
//! only `lo` (`tests/common/dds.rs`, as `tests/node_dds.rs`): the test's
//! own ros2-client subscriptions receive `BoomState` and the tip pose with
//! the rod's 3-D pose. The oracle is outside the code under test: the STEM
//! boom under gravity along -z, deployed slowly, must bend out of its
//! plane as the cantilever's closed form says (to 1 %: six elements and
//! what is left of the start's vibration), with the tip
//! pose carrying the same `z` and quaternion as the state, and the
//! recording the node wrote holding the states it published. A setting
//! the spatial model does not take is refused before the network is
//! touched, naming the key.
//!
//! `~/deploy_to` on the spatial node: a ros2-client action client sends a
//! length goal; the node's feedback follows the boom there, the goal
//! succeeds with `final_length` the target exactly and the last state's
//! deployed length the target exactly (`==`, as the planar goal tests:
//! the drive is the planar one, shared, and it arrives on the target),
//! and the recording replays bit for bit (`boomsim replay --check`: the
//! goal recorded on `length_goal` and re-simulated offline).
#![cfg(feature = "ros2")]

mod common;

use std::path::PathBuf;
use std::time::Duration;

use boomsim::node::deploy_to::{DeployToFeedback, DeployToGoal};
use common::dds::{
    assert_refused, assert_replays_bit_for_bit, drain, fresh_scratch, in_private_netns,
    recorded_states, set_args, stamp_s, wait_for, wait_for_first_state, wait_for_last_state,
    NodeProcess, Peer,
};
use ros2_client::action_msgs::GoalStatusEnum;

/// The spatial STEM boom's configuration file.
fn spatial_config() -> String {
    let config = common::root().join("config/spatial-stem-boom.toml");
    config.to_str().unwrap().to_owned()
}

/// The settings of a spatial run small and quick enough for real time on a
/// loaded machine (six elements, h = 2 ms), then `extra`.
fn spatial_sets(extra: &[&str]) -> Vec<String> {
    [
        "solver.elements=6",
        "solver.time_step=0.002",
        "solver.newton_tolerance=1e-8",
    ]
    .iter()
    .chain(extra)
    .map(|s| s.to_string())
    .collect()
}

/// Starts the spatial node with `sets`, in real time, publishing at
/// 500 Hz, with no watchdog, to `stop_time` [s], recording to the scratch
/// file `record_name` (removed first), which it returns.
fn start_spatial_node(
    sets: &[String],
    record_name: &str,
    stop_time: f64,
) -> (NodeProcess, PathBuf) {
    let config = spatial_config();
    let record = fresh_scratch(record_name);
    let (record_arg, stop) = (record.display().to_string(), stop_time.to_string());
    let args = [
        "--config",
        &config,
        "--record",
        &record_arg,
        "--real-time-factor",
        "1",
        "--publish-rate",
        "500",
        "--watchdog-timeout",
        "0",
        "--stop-time",
        &stop,
    ];
    (NodeProcess::start_with_sets(&args, sets), record)
}

#[test]
fn the_node_runs_a_spatial_boom_and_publishes_its_pose_out_of_the_plane() {
    if !in_private_netns("the_node_runs_a_spatial_boom_and_publishes_its_pose_out_of_the_plane") {
        return;
    }
    let config = spatial_config();
    // Deploying from the start at 0.1 m/s under gravity along -z.
    let sets = spatial_sets(&[
        "deployment.speed=0.1",
        "environment.gravity=[0.0, 0.0, -9.80665]",
    ]);
    let set_args = set_args(&sets);

    let mut refused: Vec<&str> = vec!["--config", &config];
    refused.extend(set_args.iter().map(String::as_str));
    refused.extend(["--set", "solver.transport=paper_literal"]);
    assert_refused("node", &refused, "solver.transport");

    let mut peer = Peer::new();
    let states = peer.states();
    let poses = peer.tip_poses();
    let stop_time = 2.0;
    let (node, record) = start_spatial_node(&sets, "spatial-node.mcap", stop_time);
    let (mut got, mut pose_msgs) = (Vec::new(), Vec::new());
    wait_for_first_state(&states, &mut got);
    let mut poll = || {
        drain(&states, &mut got);
        drain(&poses, &mut pose_msgs);
        got.last().map_or(-1.0, |s| stamp_s(&s.header.stamp))
    };
    node.run_to_its_stop_time(|| poll() >= stop_time - 0.001);
    poll();

    let last = got.last().unwrap();
    let n = last.x.len() - 1;
    assert_eq!(last.z.len(), n + 1);
    assert!(
        last.deployed_length > 0.2,
        "deployed to {}",
        last.deployed_length
    );
    // Out of the plane: the tip below it by the cantilever's closed form
    // w L^4 / (8 EI_y) + w L^2 / (2 GA_z) (the slow deployment is
    // quasi-static: the first lateral mode at 0.25 m, 930 rad/s, against a
    // length changing by 40 % a second; at h = 2 ms the step resolves it,
    // omega h = 1.9: measured 1.1e-4 off the closed form, 1 % asserted;
    // at h = 5 ms, omega h = 4.6, the ringing the start leaves in it made
    // it 2.6 %), the section turned about y.
    let doc: toml::Table = toml::from_str(&std::fs::read_to_string(&config).unwrap()).unwrap();
    let beam = |k: &str| doc["beam"][k].as_float().unwrap();
    let (w, l) = (beam("mass_per_length") * 9.80665, last.deployed_length);
    let droop = w * l.powi(4) / (8.0 * beam("lateral_bending_stiffness"))
        + w * l * l / (2.0 * beam("lateral_shear_stiffness"));
    assert!(
        (-last.z[n] / droop - 1.0).abs() < 0.01,
        "tip z {} against the closed form -{droop}",
        last.z[n]
    );
    assert!(last.qy[n] > 0.0, "tip qy {}", last.qy[n]);
    // In the plane nothing acts: y stays (nearly) zero.
    assert!(
        last.y[n].abs() < 1e-3 * last.z[n].abs(),
        "tip y {}",
        last.y[n]
    );
    // The tip pose published with each state carries the same 3-D pose:
    // every pose received against its state, the last one from the last
    // second of the run. (Not necessarily the very last state's: the node
    // leaves the domain after a linger, and on a loaded machine the last
    // tick's pose once arrived after it left, while its state had come.)
    let mut matched = 0;
    for pose in &pose_msgs {
        let Some(state) = got.iter().find(|s| s.header.stamp == pose.header.stamp) else {
            continue;
        };
        let n = state.x.len() - 1;
        assert_eq!(pose.pose.position.z, state.z[n]);
        assert_eq!(
            [pose.pose.orientation.w, pose.pose.orientation.y],
            [state.qw[n], state.qy[n]]
        );
        matched += 1;
    }
    let last_matched = pose_msgs
        .iter()
        .filter(|p| got.iter().any(|s| s.header.stamp == p.header.stamp))
        .map(|p| stamp_s(&p.header.stamp))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        matched > 0 && last_matched >= stop_time - 1.0,
        "{matched} tip poses matched a state, the last at {last_matched} s"
    );
    // What was published is what was recorded.
    let recorded = recorded_states(&record);
    let same = recorded
        .iter()
        .find(|s| s.step == last.step)
        .expect("the last published state recorded");
    assert_eq!(same, last);
}

#[test]
fn a_length_goal_sent_to_a_spatial_node_is_reached_exactly_with_feedback_and_replays() {
    if !in_private_netns(
        "a_length_goal_sent_to_a_spatial_node_is_reached_exactly_with_feedback_and_replays",
    ) {
        return;
    }
    // At rest on its 0.05 m stub at the start, gravity out of the plane.
    let sets = spatial_sets(&[
        "deployment.speed=0",
        "environment.gravity=[0.0, -6.0, -7.0]",
    ]);
    let mut peer = Peer::new();
    let states = peer.states();
    let goals = peer.goal_client("/boom/deploy_to");
    let stop_time = 3.0;
    let (node, record) = start_spatial_node(&sets, "spatial-node-goal.mcap", stop_time);
    let mut got = Vec::new();
    wait_for_first_state(&states, &mut got);
    // The goal and result requests are not lost: the peer's writers have
    // matched the node's action readers.
    peer.wait_for_action_readers("/boom/deploy_to", &["send_goal", "get_result"]);
    let (target, max_speed) = (0.15, 0.08);
    let (request, id) = goals
        .send_goal(DeployToGoal {
            target_length: target,
            max_speed,
        })
        .unwrap();
    let answer = wait_for(Duration::from_secs(10), "the goal's answer", || {
        goals.receive_goal_response(request).ok().flatten()
    });
    assert!(answer.accepted, "the goal to {target} m was rejected");
    let result_request = goals.request_result(id).unwrap();
    let mut feedback: Vec<DeployToFeedback> = Vec::new();
    let (status, result) = wait_for(Duration::from_secs(30), "the goal's result", || {
        while let Ok(Some(f)) = goals.receive_feedback(id) {
            feedback.push(f);
        }
        goals.receive_result(result_request).ok().flatten()
    });
    while let Ok(Some(f)) = goals.receive_feedback(id) {
        feedback.push(f);
    }
    // The boom stays on the target to the stop time.
    wait_for_last_state(
        &states,
        &mut got,
        Duration::from_secs(30),
        "the state at the stop time",
        |last| stamp_s(&last.header.stamp) >= stop_time - 0.001,
    );
    let exit = node.wait(Duration::from_secs(60));
    assert!(exit.success(), "node exited with {exit}");

    assert_eq!(status, GoalStatusEnum::Succeeded, "{result:?}");
    assert!(result.reached, "{result:?}");
    assert_eq!(result.final_length, target, "reached exactly");
    // Feedback followed the boom from the stub to the target, within the
    // goal's speed, and with its 3-D tip pose (below the plane: gravity's
    // z component).
    println!(
        "{} feedback messages; lengths {:.4} .. {:.4} m",
        feedback.len(),
        feedback.first().map_or(f64::NAN, |f| f.length),
        feedback.last().map_or(f64::NAN, |f| f.length)
    );
    assert!(feedback.len() >= 10, "{} feedback messages", feedback.len());
    for w in feedback.windows(2) {
        assert!(w[1].length >= w[0].length, "{:?} then {:?}", w[0], w[1]);
    }
    assert!(feedback
        .iter()
        .all(|f| f.speed <= max_speed * (1.0 + 1e-12)));
    assert!(feedback
        .iter()
        .any(|f| f.length > 0.05 && f.length < target));
    let last_feedback = feedback.last().unwrap();
    assert!(last_feedback.tip_pose.position.z < 0.0, "{last_feedback:?}");
    let last = got.last().unwrap();
    assert_eq!(last.deployed_length, target);
    assert_eq!(last.applied_speed, 0.0);
    // Re-simulated offline from the recording, bit for bit.
    assert_replays_bit_for_bit(&record, &[]);
}
