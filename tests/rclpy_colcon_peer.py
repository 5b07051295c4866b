#!/usr/bin/env python3
"""The boomsim node driven as a ROS 2 user drives it: rclpy (ROS 2 Jazzy, the
ros-jazzy-* wheels, rmw_fastrtps_cpp) with the `boomsim_msgs` types that
`colcon build` generated from `msg/` (tests/rclpy_colcon.sh builds them and
starts the node; nothing here is hand-written CDR).

Checks, each against an oracle outside the node's code:
* /boom/state decodes with the generated BoomState; every state agrees with
  the /joint_states and /boom/tip_pose of the same stamp (joint position,
  velocity, effort = deployed length, applied speed, guide reaction; tip pose
  = the last node, its orientation the quaternion of theta computed here),
  and its energy terms balance as BoomState.msg states.
* ~/deploy_to through rclpy's ActionClient: a goal reached exactly (result
  and the states after it), feedback toward the target, a cancel (CANCELED,
  stopped short, at rest), a preemption (the old goal ABORTED naming the new
  one, the new one reached), rejections (a target beyond max_length, a
  negative speed).
* parameters through rclpy's AsyncParameterClient, which waits for all six
  standard services first: list, get, describe (the range), set, and
  set_parameters_atomically with one bad value refused naming it and
  nothing changed (read back), then a valid atomic set in force.
* the graph: /clock has exactly one type, rosgraph_msgs/msg/Clock; the
  node's /boom/state publisher's type hash, if it advertises one, equals the
  hash rosidl generated for BoomState (install/share/.../BoomState.json);
  RustDDS 0.15.1 cannot advertise one (src/node/dds.rs, "No type hash"),
  which is said, not failed.
* with --check-recording, after the node stopped: the REP-2011 hash the node
  computed for each recorded channel (its `topic_type_hash`) equals the one
  rosidl generated for that type, BoomState's by colcon here.
"""

import argparse
import json
import math
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from boomsim_msgs.action import DeployTo
from boomsim_msgs.msg import BoomState


def fail(msg):
    print(f"rclpy_colcon_peer: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def say(msg):
    print(f"rclpy_colcon_peer: {msg}", flush=True)


def stamp(header):
    return (header.stamp.sec, header.stamp.nanosec)


class Peer:
    def __init__(self, node_name):
        self.node = Node("rclpy_colcon_peer")
        self.name = node_name
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
        self.states, self.joints, self.tips = [], [], []
        self.node.create_subscription(BoomState, f"{node_name}/state", self.states.append, qos)
        self.node.create_subscription(JointState, "/joint_states", self.joints.append, qos)
        self.node.create_subscription(PoseStamped, f"{node_name}/tip_pose", self.tips.append, qos)

    def spin_until(self, what, timeout, cond):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            rclpy.spin_once(self.node, timeout_sec=0.02)
            if cond():
                return
        fail(f"timed out after {timeout} s waiting for {what}")

    def wait(self, future, what, timeout=15.0):
        self.spin_until(what, timeout, future.done)
        return future.result()


def check_state_consistency(p):
    """/boom/state against /joint_states and /boom/tip_pose of the same stamp."""
    p.spin_until("20 states", 30.0, lambda: len(p.states) >= 20)
    p.spin_until("the joint states and tip poses of those states", 10.0,
                 lambda: len(p.joints) >= 20 and len(p.tips) >= 20)
    joints = {stamp(j.header): j for j in p.joints}
    tips = {stamp(t.header): t for t in p.tips}
    matched = 0
    for s in p.states:
        j, t = joints.get(stamp(s.header)), tips.get(stamp(s.header))
        if j is None or t is None:
            continue
        matched += 1
        n = len(s.x)
        check(n >= 2 and len(s.y) == n and len(s.theta) == n
              and len(s.axial_force) == n - 1 and len(s.bending_moment) == n - 1,
              f"array lengths {n}, {len(s.y)}, {len(s.theta)}, {len(s.axial_force)}")
        check(list(j.name) == ["boom_deploy"], f"joint names {j.name}")
        check((j.position[0], j.velocity[0], j.effort[0])
              == (s.deployed_length, s.applied_speed, s.reaction_axial_force),
              f"joint state {j} against state step {s.step}")
        pos, q = t.pose.position, t.pose.orientation
        check((pos.x, pos.y, pos.z) == (s.x[-1], s.y[-1], s.z[-1]) and s.z[-1] == 0.0,
              f"tip pose {pos} against the last node ({s.x[-1]}, {s.y[-1]}, {s.z[-1]})")
        check((q.w, q.x, q.y, q.z) == (s.qw[-1], s.qx[-1], s.qy[-1], s.qz[-1]),
              f"tip orientation {q} against the state's tip quaternion")
        half = 0.5 * s.theta[-1]
        check(abs(q.z - math.sin(half)) < 1e-12 and abs(q.w - math.cos(half)) < 1e-12
              and q.x == 0.0 and q.y == 0.0, f"tip orientation {q} against theta {s.theta[-1]}")
        check(len(s.qw) == n and len(s.torsional_moment) == n - 1
              and not any(s.torsional_moment) and not any(s.lateral_bending_moment),
              f"3-D arrays of a planar state: {len(s.qw)} quaternions, torques {list(s.torsional_moment)}")
        explained = (s.grid_kinetic_work + s.grid_strain_work + s.grid_gravity_work
                     + s.hub_work - s.dissipated_energy - s.numerical_dissipation
                     + s.energy_residual)
        scale = 1e-12 * max(1.0, abs(s.kinetic_energy) + abs(s.strain_energy)
                            + abs(s.gravitational_energy))
        check(abs(s.energy_change - explained) <= scale,
              f"energy balance at step {s.step}: {s.energy_change} vs {explained}")
    check(matched >= 10, f"only {matched} states had a joint state and a tip pose")
    say(f"/boom/state decoded; {matched} states agree with /joint_states and /boom/tip_pose")


def check_parameters(p, max_speed):
    client = AsyncParameterClient(p.node, p.name)
    check(client.wait_for_services(timeout_sec=20.0),
          "AsyncParameterClient.wait_for_services(): not all six parameter services found")
    names = p.wait(client.list_parameters(), "list_parameters").result.names
    for expected in ("publish_rate", "deployment.max_speed", "time_step", "mount_yaw"):
        check(expected in names, f"{expected} not listed: {names}")

    def get(*names):
        resp = p.wait(client.get_parameters(list(names)), "get_parameters")
        return [v.double_value for v in resp.values]

    check(get("deployment.max_speed") == [max_speed], f"max_speed {get('deployment.max_speed')}")
    d = p.wait(client.describe_parameters(["deployment.max_speed"]), "describe").descriptors[0]
    r = d.floating_point_range
    check(not d.read_only and len(r) == 1 and (r[0].from_value, r[0].to_value) == (0.001, 10.0),
          f"descriptor {d}")

    resp = p.wait(client.set_parameters([Parameter("deployment.max_speed", value=0.15)]), "set")
    check(resp.results[0].successful, f"set max_speed 0.15: {resp}")
    check(get("deployment.max_speed") == [0.15], "set max_speed not in force")

    before = get("publish_rate", "deployment.max_speed", "watchdog_timeout")
    bad = [Parameter("publish_rate", value=10.0), Parameter("deployment.max_speed", value=50.0),
           Parameter("watchdog_timeout", value=1.0)]
    resp = p.wait(client.set_parameters_atomically(bad), "set_parameters_atomically")
    check(not resp.result.successful and "deployment.max_speed" in resp.result.reason,
          f"an atomic set with max_speed 50 was not refused naming it: {resp}")
    refusal = resp.result.reason
    check(get("publish_rate", "deployment.max_speed", "watchdog_timeout") == before,
          f"a refused atomic set changed values: {before} -> {get('publish_rate')}")
    good = [Parameter("publish_rate", value=25.0), Parameter("deployment.max_speed", value=0.1)]
    resp = p.wait(client.set_parameters_atomically(good), "set_parameters_atomically")
    check(resp.result.successful, f"a valid atomic set was refused: {resp}")
    check(get("publish_rate", "deployment.max_speed") == [25.0, 0.1], "atomic set not in force")
    say(f"parameters: six services, list, get, describe, set; atomic refused "
        f"({refusal!r}), nothing changed, then a valid one accepted")
    return 0.1


def send_goal(p, client, target, speed):
    goal = DeployTo.Goal(target_length=target, max_speed=speed)
    feedback = []
    handle = p.wait(client.send_goal_async(goal, feedback_callback=feedback.append),
                    f"the goal response ({target} m)")
    return handle, feedback


def at_rest_on(p, length, what):
    """The boom stays at `length` (exactly) with speed 0 in the states that follow."""
    n = len(p.states)
    p.spin_until(f"states after {what}", 10.0, lambda: len(p.states) >= n + 5)
    for s in p.states[n:]:
        check(s.deployed_length == length and s.applied_speed == 0.0,
              f"after {what}: length {s.deployed_length} speed {s.applied_speed}, "
              f"expected at rest on {length}")


def check_action(p, node_name, max_length, speed):
    client = ActionClient(p.node, DeployTo, f"{node_name}/deploy_to")
    check(client.wait_for_server(timeout_sec=20.0), "the deploy_to action server not found")
    p.spin_until("a state", 5.0, lambda: p.states)
    start = p.states[-1].deployed_length

    # Reached exactly, with feedback on the way.
    target = round(start + 0.1, 3)
    handle, feedback = send_goal(p, client, target, speed)
    check(handle.accepted, f"a goal to {target} m was rejected")
    res = p.wait(handle.get_result_async(), "the result", timeout=30.0)
    check(res.status == GoalStatus.STATUS_SUCCEEDED and res.result.reached
          and res.result.final_length == target, f"goal to {target}: {res.status} {res.result}")
    check(len(feedback) >= 3, f"{len(feedback)} feedback messages")
    lengths = [f.feedback.length for f in feedback]
    check(all(b >= a for a, b in zip(lengths, lengths[1:])) and max(lengths) <= target,
          f"feedback lengths not monotone up to the target: {lengths}")
    check(max(s.deployed_length for s in p.states) <= target, "a state went past the target")
    at_rest_on(p, target, "the goal")
    say(f"deploy_to: {start} -> {target} m reached exactly, {len(feedback)} feedback")

    # Cancelled: braked to rest short of the target.
    far = round(target + 0.3, 3)
    handle, feedback = send_goal(p, client, far, speed)
    check(handle.accepted, f"a goal to {far} m was rejected")
    p.spin_until("feedback before the cancel", 10.0, lambda: len(feedback) >= 3)
    cancel = p.wait(handle.cancel_goal_async(), "the cancel response")
    check(len(cancel.goals_canceling) == 1, f"cancel response {cancel}")
    res = p.wait(handle.get_result_async(), "the cancelled result", timeout=30.0)
    stopped = res.result.final_length
    check(res.status == GoalStatus.STATUS_CANCELED and not res.result.reached
          and target < stopped < far, f"cancelled goal: {res.status} {res.result}")
    at_rest_on(p, stopped, "the cancel")
    say(f"deploy_to: cancelled, stopped at {stopped} m short of {far} m")

    # Preempted by a new goal, which is then reached.
    first, _ = send_goal(p, client, far, speed)
    check(first.accepted, "the first goal of the preemption was rejected")
    p.spin_until("the boom moving", 10.0, lambda: p.states[-1].applied_speed > 0.0)
    second_target = round(stopped + 0.05, 3)
    second, _ = send_goal(p, client, second_target, speed)
    check(second.accepted, "the preempting goal was rejected")
    res = p.wait(first.get_result_async(), "the preempted result")
    check(res.status == GoalStatus.STATUS_ABORTED and "preempted" in res.result.reason,
          f"preempted goal: {res.status} {res.result}")
    res = p.wait(second.get_result_async(), "the second result", timeout=30.0)
    check(res.status == GoalStatus.STATUS_SUCCEEDED and res.result.final_length == second_target,
          f"preempting goal: {res.status} {res.result}")
    at_rest_on(p, second_target, "the preempting goal")
    say(f"deploy_to: preempted ({first.goal_id.uuid.tobytes().hex()[:8]}), "
        f"the new goal reached {second_target} m")

    # Rejections.
    for target, speed_, why in [(max_length + 0.5, speed, "beyond max_length"),
                                (second_target + 0.05, -1.0, "a negative speed")]:
        handle, _ = send_goal(p, client, target, speed_)
        check(not handle.accepted, f"a goal with {why} was accepted")
    say("deploy_to: goals beyond max_length and with a negative speed rejected")


def check_graph(p, node_name, install):
    p.spin_until("the graph", 5.0, lambda: any(
        n == "/clock" for n, _ in p.node.get_topic_names_and_types()))
    time.sleep(1.0)
    rclpy.spin_once(p.node, timeout_sec=0.1)
    types = dict(p.node.get_topic_names_and_types())
    check(types.get("/clock") == ["rosgraph_msgs/msg/Clock"], f"/clock types {types.get('/clock')}")
    subs = p.node.get_subscriptions_info_by_topic("/clock")
    check(subs == [], f"readers on /clock: {[(s.node_name, s.topic_type) for s in subs]}")
    with open(f"{install}/boomsim_msgs/share/boomsim_msgs/msg/BoomState.json") as f:
        rosidl = {h["type_name"]: h["hash_string"] for h in json.load(f)["type_hashes"]}
    expected = rosidl["boomsim_msgs/msg/BoomState"]
    pubs = p.node.get_publishers_info_by_topic(f"{node_name}/state")
    check(len(pubs) == 1, f"{len(pubs)} publishers of {node_name}/state")
    # The node is named in the graph (its ros_discovery_info, sent without a spinner).
    check((pubs[0].node_namespace, pubs[0].node_name) == ("/", node_name.strip("/")),
          f"the publisher of {node_name}/state belongs to {pubs[0].node_namespace} {pubs[0].node_name}")
    check((node_name.strip("/"), "/") in p.node.get_node_names_and_namespaces(),
          f"nodes in the graph: {p.node.get_node_names_and_namespaces()}")
    advertised = str(pubs[0].topic_type_hash)
    if advertised.startswith("RIHS01_"):
        check(advertised == expected, f"advertised {advertised}, rosidl {expected}")
        say(f"graph: /clock has one type; {node_name}/state advertises {advertised} (= rosidl's)")
    else:
        say(f"graph: /clock has one type; {node_name}/state advertises no type hash "
            f"({advertised}): RustDDS 0.15.1 cannot send USER_DATA (src/node/dds.rs)")


def check_recorded_hashes(recording, prefixes):
    """Every channel's topic_type_hash (the node's REP-2011 hash) against the
    hash rosidl generated for that type (share/PKG/msg/TYPE.json in the colcon
    install or the wheels), for every type rosidl was run on here."""
    from mcap.reader import make_reader
    with open(recording, "rb") as f:
        summary = make_reader(f).get_summary()
    compared = []
    for ch in summary.channels.values():
        type_name = summary.schemas[ch.schema_id].name
        pkg, _, name = type_name.partition("/msg/")
        for prefix in prefixes:
            path = f"{prefix}/share/{pkg}/msg/{name}.json"
            try:
                with open(path) as f:
                    hashes = {h["type_name"]: h["hash_string"] for h in json.load(f)["type_hashes"]}
            except FileNotFoundError:
                continue
            got = ch.metadata.get("topic_type_hash")
            check(got == hashes[type_name],
                  f"{ch.topic}: the node's hash {got}, rosidl's {hashes[type_name]} ({path})")
            compared.append(type_name)
            break
    for needed in ("boomsim_msgs/msg/BoomState", "rosgraph_msgs/msg/Clock",
                   "sensor_msgs/msg/JointState", "geometry_msgs/msg/PoseStamped"):
        check(needed in compared, f"{needed} not compared: {compared}")
    say(f"the node's RIHS01 hashes equal rosidl's on {len(compared)} channels of "
        f"{len(set(compared))} types: {', '.join(sorted(set(compared)))}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--node", default="/boom")
    ap.add_argument("--max-speed", type=float)
    ap.add_argument("--max-length", type=float)
    ap.add_argument("--install", required=True, help="the colcon install folder")
    ap.add_argument("--check-recording", help="only compare this recording's type hashes")
    ap.add_argument("--wheels", help="the venv holding the wheels' share/ (with --check-recording)")
    args = ap.parse_args()
    if args.check_recording:
        check_recorded_hashes(args.check_recording, [f"{args.install}/boomsim_msgs", args.wheels])
        return

    rclpy.init()
    p = Peer(args.node)
    check_state_consistency(p)
    check_graph(p, args.node, args.install)
    speed = check_parameters(p, args.max_speed)
    check_action(p, args.node, args.max_length, speed)
    check_graph(p, args.node, args.install)
    p.node.destroy_node()
    rclpy.shutdown()
    say("PASS")


if __name__ == "__main__":
    main()
