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
#![cfg(feature = "ros2")]

mod common;

use std::time::{Duration, Instant};

use boomsim::wire;
use common::dds::{
    assert_refused, drain, in_private_netns, recorded_states, scratch, set_args, stamp_s,
    wait_for_first_state, NodeProcess, Peer,
};
use ros2_client::Subscription;

#[test]
fn the_node_runs_a_spatial_boom_and_publishes_its_pose_out_of_the_plane() {
    if !in_private_netns("the_node_runs_a_spatial_boom_and_publishes_its_pose_out_of_the_plane") {
        return;
    }
    let config = common::root().join("config/spatial-stem-boom.toml");
    let config = config.to_str().unwrap();
    // Small and quick enough for real time on a loaded machine; deploying
    // from the start at 0.1 m/s under gravity along -z.
    let sets: Vec<String> = [
        "solver.elements=6",
        "solver.time_step=0.002",
        "solver.newton_tolerance=1e-8",
        "deployment.speed=0.1",
        "environment.gravity=[0.0, 0.0, -9.80665]",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let set_args = set_args(&sets);

    let mut refused: Vec<&str> = vec!["--config", config];
    refused.extend(set_args.iter().map(String::as_str));
    refused.extend(["--set", "solver.high_frequency_dissipation=0.2"]);
    assert_refused("node", &refused, "solver.high_frequency_dissipation");

    let mut peer = Peer::new();
    let states: Subscription<wire::BoomState> =
        peer.subscribe("/boom/state", "boomsim_msgs", "BoomState");
    let poses: Subscription<wire::PoseStamped> =
        peer.subscribe("/boom/tip_pose", "geometry_msgs", "PoseStamped");
    let record = scratch("spatial-node.mcap");
    let _ = std::fs::remove_file(&record);
    let record_arg = record.display().to_string();
    let stop_time = 2.0;
    let stop = stop_time.to_string();
    let mut args = vec![
        "--config",
        config,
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
    args.extend(set_args.iter().map(String::as_str));
    let mut node = NodeProcess::start(&args);
    let (mut got, mut pose_msgs) = (Vec::new(), Vec::new());
    wait_for_first_state(&states, &mut got);
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(60) {
        drain(&states, &mut got);
        drain(&poses, &mut pose_msgs);
        let last = got.last().map_or(-1.0, |s| stamp_s(&s.header.stamp));
        if last >= stop_time - 0.001 || node.has_exited() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = node.wait(Duration::from_secs(30));
    assert!(status.success(), "node exited with {status}");
    drain(&states, &mut got);
    drain(&poses, &mut pose_msgs);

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
    let doc: toml::Table = toml::from_str(&std::fs::read_to_string(config).unwrap()).unwrap();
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
    // The tip pose published with each state carries the same 3-D pose.
    let pose = pose_msgs
        .iter()
        .find(|p| p.header.stamp == last.header.stamp)
        .expect("a tip pose with the last state's stamp");
    assert_eq!(pose.pose.position.z, last.z[n]);
    assert_eq!(
        [pose.pose.orientation.w, pose.pose.orientation.y],
        [last.qw[n], last.qy[n]]
    );
    // What was published is what was recorded.
    let recorded = recorded_states(&record);
    let same = recorded
        .iter()
        .find(|s| s.step == last.step)
        .expect("the last published state recorded");
    assert_eq!(same, last);
}
