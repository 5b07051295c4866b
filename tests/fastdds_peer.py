#!/usr/bin/env python3
"""A real ROS 2 peer on Fast DDS for the boomsim node: rclpy (ROS 2 Jazzy)
with rmw_fastrtps_cpp, from the ros-jazzy-* wheels that tests/dds_peers.sh
installs into a venv, so every request uses the rmw_fastrtps service layout
(the request id in the inline QoS) that `ros2 param set` and `ros2 service
call` use on a stock ROS 2 installation.

Checks, against the node tests/dds_peers.sh started (with a parameter file):
describe_parameters gives deployment.max_speed's FloatingPointRange; a set out
of range is refused with the reason; a set in range takes effect (a command
beyond the new limit is followed only up to it, seen in /joint_states); a
read-only parameter is refused saying how to give it; the parameter file's
value is in force; ~/set_paused holds /clock and releasing it lets it go on;
~/reset brings the boom back to its initial length.

The deploy_to action is not driven from here: rclpy needs generated type
support for boomsim_msgs, which no wheel provides (the Cyclone peer drives it).
"""

import argparse
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger


def fail(msg):
    print(f"fastdds_peer: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def say(msg):
    print(f"fastdds_peer: {msg}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--node", default="/boom")
    ap.add_argument("--max-speed", type=float, required=True)
    ap.add_argument("--initial-length", type=float, required=True)
    ap.add_argument("--parent-frame", required=True)
    args = ap.parse_args()

    rclpy.init()
    node = Node("fastdds_peer")
    best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                             history=HistoryPolicy.KEEP_LAST)
    joints, clocks = [], []
    node.create_subscription(JointState, "/joint_states", joints.append, best_effort)
    node.create_subscription(Clock, "/clock", clocks.append, best_effort)
    cmd = node.create_publisher(Float64, f"{args.node}/deploy_speed", 10)

    def spin_until(what, timeout, cond):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            rclpy.spin_once(node, timeout_sec=0.05)
            if cond():
                return
        fail(f"timed out after {timeout} s waiting for {what}")

    def call(srv_type, name, request, timeout=10.0):
        cli = node.create_client(srv_type, f"{args.node}/{name}")
        check(cli.wait_for_service(timeout_sec=20.0), f"service {args.node}/{name} not found")
        fut = cli.call_async(request)
        spin_until(f"the reply of {name}", timeout, fut.done)
        return fut.result()

    def double(x):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=x)

    spin_until("/joint_states", 30, lambda: joints)
    spin_until("/clock", 10, lambda: clocks)
    say(f"node found; length {joints[-1].position[0]:.4f} m")

    # The parameter file given at start is in force.
    got = call(GetParameters, "get_parameters",
               GetParameters.Request(names=["parent_frame", "deployment.max_speed"]))
    check(got.values[0].string_value == args.parent_frame,
          f"parent_frame is {got.values[0].string_value!r}, the file gave {args.parent_frame!r}")
    check(got.values[1].double_value == args.max_speed, f"deployment.max_speed is {got.values[1]}")

    # describe: the range and the meaning.
    d = call(DescribeParameters, "describe_parameters",
             DescribeParameters.Request(names=["deployment.max_speed"])).descriptors[0]
    r = d.floating_point_range
    check(len(r) == 1 and (r[0].from_value, r[0].to_value) == (0.001, 10.0),
          f"deployment.max_speed range {r}")
    check("clamped" in d.description, f"deployment.max_speed description {d.description!r}")

    # set: out of range refused with its reason, read-only refused saying
    # how to give it, in range taken.
    new_limit = 0.25 * args.max_speed
    res = call(SetParameters, "set_parameters", SetParameters.Request(parameters=[
        Parameter(name="deployment.max_speed", value=double(50.0)),
        Parameter(name="time_step", value=double(1e-3)),
        Parameter(name="deployment.max_speed", value=double(new_limit)),
    ])).results
    check(not res[0].successful and "range" in res[0].reason, f"max_speed 50: {res[0]}")
    check(not res[1].successful and "read-only" in res[1].reason and "--set" in res[1].reason,
          f"time_step: {res[1]}")
    check(res[2].successful, f"max_speed {new_limit}: {res[2]}")
    say(f"set_parameters: 50 refused ({res[0].reason}); time_step refused; {new_limit} taken")

    # The new limit is in force: a command at the old limit is followed up to it.
    n = len(joints)
    cmd.publish(Float64(data=args.max_speed))
    spin_until("the boom at the new limit", 20,
               lambda: len(joints) > n and abs(joints[-1].velocity[0] - new_limit) < 1e-12)
    check(all(abs(j.velocity[0]) <= max(new_limit, abs(joints[n - 1].velocity[0])) + 1e-12
              for j in joints[n:]), "the applied speed went beyond the new limit")
    say(f"the applied speed follows the new limit {new_limit} m/s")

    # set_paused holds /clock; releasing it lets it go on.
    rep = call(SetBool, "set_paused", SetBool.Request(data=True))
    check(rep.success and "paused" in rep.message, f"set_paused(true): {rep}")
    time.sleep(0.3)
    spin_until("a /clock after the pause", 5, lambda: True)
    held = clocks[-1].clock
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.0:
        rclpy.spin_once(node, timeout_sec=0.05)
    check(clocks[-1].clock == held, f"/clock moved while paused: {held} -> {clocks[-1].clock}")
    rep = call(SetBool, "set_paused", SetBool.Request(data=False))
    check(rep.success and "resumed" in rep.message, f"set_paused(false): {rep}")
    spin_until("/clock going on", 5, lambda: clocks[-1].clock != held)
    say(f"set_paused held /clock at {held.sec}.{held.nanosec:09d} s, then released it")

    # reset: back to the initial length.
    n = len(joints)
    rep = call(Trigger, "reset", Trigger.Request())
    check(rep.success and "reset" in rep.message, f"reset: {rep}")
    spin_until("the initial length again", 10,
               lambda: any(abs(j.position[0] - args.initial_length) < 1e-12 for j in joints[n:]))
    say(f"reset: {rep.message}")
    cmd.publish(Float64(data=0.0))
    node.destroy_node()
    rclpy.shutdown()
    say("OK")


if __name__ == "__main__":
    main()
