#!/usr/bin/env python3
"""A Cyclone DDS peer for the boomsim node, as rmw_cyclonedds would see it.

It uses the exact ROS 2 DDS names (topic `rt/boom/deploy_speed`, type
`std_msgs::msg::dds_::Float64_`, ...) and the rmw_cyclonedds service layout
(a 16-byte request header in front of the body) for the parameter services,
so it checks interoperability with an independent DDS implementation.
It commands a deployment, then asserts on what the node publishes.
Exit status 0 on success; an assertion message and status 1 otherwise.

Run it only inside a loopback-only network namespace (tests/dds_peers.sh
does that) with CYCLONEDDS_URI restricting Cyclone to `lo`.
"""

import argparse
import math
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float32, float64, int32, int64, sequence, uint8, uint32, uint64
from cyclonedds.util import duration


# --- ROS 2 message types, fields in .msg order ------------------------------

@dataclass
class Float64_(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: float64


@dataclass
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_
    frame_id: str


@dataclass
class Point_(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion_(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose_(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point_
    orientation: Quaternion_


@dataclass
class PoseStamped_(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header_
    pose: Pose_


@dataclass
class Path_(IdlStruct, typename="nav_msgs::msg::dds_::Path_"):
    header: Header_
    poses: sequence[PoseStamped_]


@dataclass
class Clock_(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time_


@dataclass
class BoomState_(IdlStruct, typename="boomsim_msgs::msg::dds_::BoomState_"):
    header: Header_
    step: uint64
    deployed_length: float64
    applied_speed: float64
    commanded_speed: float64
    phase: uint8
    x: sequence[float64]
    y: sequence[float64]
    theta: sequence[float64]
    axial_force: sequence[float64]
    shear_force: sequence[float64]
    bending_moment: sequence[float64]
    kinetic_energy: float64
    strain_energy: float64
    gravitational_energy: float64
    energy_change: float64
    gravity_work: float64
    grid_kinetic_work: float64
    grid_strain_work: float64
    grid_gravity_work: float64
    dissipated_energy: float64
    hub_work: float64
    energy_residual: float64
    reaction_axial_force: float64
    reaction_transverse_force: float64
    reaction_moment: float64
    hub_angle: float64
    hub_rate: float64
    commanded_hub_rate: float64
    newton_iterations: uint32
    newton_residual: float64
    rejected_commands: uint64
    clamped_commands: uint64
    z: sequence[float64]
    qw: sequence[float64]
    qx: sequence[float64]
    qy: sequence[float64]
    qz: sequence[float64]
    lateral_shear_force: sequence[float64]
    torsional_moment: sequence[float64]
    lateral_bending_moment: sequence[float64]
    reaction_lateral_force: float64
    reaction_torsional_moment: float64
    reaction_lateral_moment: float64
    numerical_dissipation: float64


@dataclass
class Log_(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time_
    level: uint8
    name: str
    msg: str
    file: str
    function: str
    line: uint32


@dataclass
class KeyValue_(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str
    value: str


@dataclass
class DiagnosticStatus_(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue_]


@dataclass
class DiagnosticArray_(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header_
    status: sequence[DiagnosticStatus_]


@dataclass
class Vector3_(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Transform_(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3_
    rotation: Quaternion_


@dataclass
class TransformStamped_(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header_
    child_frame_id: str
    transform: Transform_


@dataclass
class TFMessage_(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped_]


@dataclass
class JointState_(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header_
    name: sequence[str]
    position: sequence[float64]
    velocity: sequence[float64]
    effort: sequence[float64]


@dataclass
class ColorRGBA_(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: float32
    g: float32
    b: float32
    a: float32


@dataclass
class Duration_(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32
    nanosec: uint32


@dataclass
class CompressedImage_(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header_
    format: str
    data: sequence[uint8]


@dataclass
class UVCoordinate_(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: float32
    v: float32


@dataclass
class MeshFile_(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str
    data: sequence[uint8]


# visualization_msgs/msg/Marker as ROS 2 Iron and later define it.
@dataclass
class Marker_(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header_
    ns: str
    id: int32
    type: int32
    action: int32
    pose: Pose_
    scale: Vector3_
    color: ColorRGBA_
    lifetime: Duration_
    frame_locked: bool
    points: sequence[Point_]
    colors: sequence[ColorRGBA_]
    texture_resource: str
    texture: CompressedImage_
    uv_coordinates: sequence[UVCoordinate_]
    text: str
    mesh_resource: str
    mesh_file: MeshFile_
    mesh_use_embedded_materials: bool


@dataclass
class MarkerArray_(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: sequence[Marker_]


# rcl_interfaces, with the rmw_cyclonedds request/reply header in front.

@dataclass
class ParameterValue_(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8
    bool_value: bool
    integer_value: int64
    double_value: float64
    string_value: str
    byte_array_value: sequence[uint8]
    bool_array_value: sequence[bool]
    integer_array_value: sequence[int64]
    double_array_value: sequence[float64]
    string_array_value: sequence[str]


@dataclass
class GetParametersRequest_(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    guid: uint64
    seq: int64
    names: sequence[str]


@dataclass
class GetParametersResponse_(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    guid: uint64
    seq: int64
    values: sequence[ParameterValue_]


@dataclass
class FloatingPointRange_(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: float64
    to_value: float64
    step: float64


@dataclass
class IntegerRange_(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: int64
    to_value: int64
    step: uint64


@dataclass
class ParameterDescriptor_(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str
    type: uint8
    description: str
    additional_constraints: str
    read_only: bool
    dynamic_typing: bool
    floating_point_range: sequence[FloatingPointRange_, 1]
    integer_range: sequence[IntegerRange_, 1]


@dataclass
class DescribeParametersRequest_(IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Request_"):
    guid: uint64
    seq: int64
    names: sequence[str]


@dataclass
class DescribeParametersResponse_(IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Response_"):
    guid: uint64
    seq: int64
    descriptors: sequence[ParameterDescriptor_]


@dataclass
class Parameter_(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str
    value: ParameterValue_


@dataclass
class SetParametersRequest_(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    guid: uint64
    seq: int64
    parameters: sequence[Parameter_]


@dataclass
class SetParametersResult_(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool
    reason: str


@dataclass
class SetParametersResponse_(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    guid: uint64
    seq: int64
    results: sequence[SetParametersResult_]


@dataclass
class SetParametersAtomicallyRequest_(IdlStruct,
                                      typename="rcl_interfaces::srv::dds_::SetParametersAtomically_Request_"):
    guid: uint64
    seq: int64
    parameters: sequence[Parameter_]


@dataclass
class SetParametersAtomicallyResponse_(IdlStruct,
                                       typename="rcl_interfaces::srv::dds_::SetParametersAtomically_Response_"):
    guid: uint64
    seq: int64
    result: SetParametersResult_


# std_srvs, with the rmw_cyclonedds request/reply header in front.

@dataclass
class TriggerRequest_(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Request_"):
    guid: uint64
    seq: int64
    structure_needs_at_least_one_member: uint8


@dataclass
class TriggerResponse_(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Response_"):
    guid: uint64
    seq: int64
    success: bool
    message: str


@dataclass
class SetBoolRequest_(IdlStruct, typename="std_srvs::srv::dds_::SetBool_Request_"):
    guid: uint64
    seq: int64
    data: bool


@dataclass
class SetBoolResponse_(IdlStruct, typename="std_srvs::srv::dds_::SetBool_Response_"):
    guid: uint64
    seq: int64
    success: bool
    message: str


# --- helpers -----------------------------------------------------------------

def fail(msg):
    print(f"cyclone_peer: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def stamp_s(t):
    return t.sec + 1e-9 * t.nanosec


class Inbox:
    """Keeps every valid sample of a reader."""

    def __init__(self, reader, cls):
        self.reader = reader
        self.cls = cls
        self.samples = []

    def poll(self):
        for s in self.reader.take(N=1000):
            # After a remote writer leaves, take() can return an invalid
            # sample (no data): skip anything that is not the type.
            if isinstance(s, self.cls):
                self.samples.append(s)
        return self.samples


def wait_until(what, timeout, cond, inboxes):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        for i in inboxes:
            i.poll()
        if cond():
            return
        time.sleep(0.02)
    fail(f"timed out after {timeout} s waiting for {what}")


def stamp_key(h):
    return (h.stamp.sec, h.stamp.nanosec)


def moment_colour(s):
    """The documented colour scale of /boom/markers (README, src/wire/markers.rs)."""
    s = 0.0 if math.isnan(s) else max(-1.0, min(1.0, s))
    zero, pos, neg = (0.55, 0.55, 0.55), (0.85, 0.10, 0.10), (0.10, 0.30, 0.90)
    end = pos if s >= 0 else neg
    t = abs(s)
    return tuple((1 - t) * z + t * e for z, e in zip(zero, end))


def check_joints_and_markers(states, joints, markers, args):
    by_stamp = {stamp_key(s.header): s for s in states.samples}
    matched = 0
    for j in joints.samples:
        s = by_stamp.get(stamp_key(j.header))
        if s is None:
            continue
        matched += 1
        check(list(j.name) == ["boom_deploy"], f"joint names {j.name}")
        check((j.position[0], j.velocity[0], j.effort[0])
              == (s.deployed_length, s.applied_speed, s.reaction_axial_force),
              f"joint state {j} differs from the state's length, speed and axial reaction")
    check(matched > 10, f"only {matched} joint states matched a state by stamp")
    moving = [j for j in joints.samples if j.velocity[0] > 0]
    check(moving and all(math.isfinite(j.effort[0]) and j.effort[0] != 0 for j in moving),
          "the drive force (effort) of a deploying boom is not a finite non-zero number")
    matched = 0
    for m in markers.samples:
        s = by_stamp.get(stamp_key(m.markers[0].header))
        if s is None:
            continue
        matched += 1
        beam, guide, tip, ribbon = m.markers
        check((beam.type, guide.type, tip.type, ribbon.type) == (4, 1, 0, 11),
              f"marker types {beam.type}, {guide.type}, {tip.type}, {ribbon.type}: "
              "expected LINE_STRIP, CUBE, ARROW, TRIANGLE_LIST")
        check_ribbon(ribbon, s, beam.scale.x)
        check(all(x.header.frame_id == "boom_base" and x.ns == "boom" for x in m.markers),
              "markers not in frame boom_base, namespace boom")
        check([(p.x, p.y) for p in beam.points] == list(zip(s.x, s.y)),
              "the beam's points are not the state's nodes")
        check(beam.scale.x == 0.025, f"line width {beam.scale.x}, expected the 25 mm section")
        bm = list(s.bending_moment)
        largest = max(abs(v) for v in bm)
        n = len(bm)
        for i, c in enumerate(beam.colors):
            mi = bm[0] if i == 0 else bm[n - 1] if i >= n else 0.5 * (bm[i - 1] + bm[i])
            want = moment_colour(mi / largest if largest > 0 else 0.0)
            # float32 channels: within half an ulp of 1.
            check(all(abs(a - b) < 1e-6 for a, b in zip((c.r, c.g, c.b), want)) and c.a == 1.0,
                  f"colour of node {i}: {c}, the scale gives {want}")
        check((tip.pose.position.x, tip.pose.position.y) == (s.x[-1], s.y[-1]),
              "the tip arrow is not at the tip")
    check(matched > 10, f"only {matched} marker arrays matched a state by stamp")
    print(f"cyclone_peer: {len(joints.samples)} joint states and {len(markers.samples)} marker arrays "
          "agree with the states of the same stamp")


def quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def rotate(q, v):
    """q v q* with quaternions (w, x, y, z)."""
    w, x, y, z = quat_mul(quat_mul(q, (0.0,) + tuple(v)), (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


def check_planar_3d(s):
    """The planar node's 3-D fields: z = 0 and the rotation about z by theta
    (qw = cos(theta/2), qz = sin(theta/2)), zero lateral and torsional terms."""
    n, e = len(s.x), len(s.axial_force)
    check(all(len(a) == n for a in (s.z, s.qw, s.qx, s.qy, s.qz)), "3-D node arrays not one per node")
    check(all(len(a) == e for a in (s.lateral_shear_force, s.torsional_moment, s.lateral_bending_moment)),
          "3-D element arrays not one per element")
    for t, w, z in zip(s.theta, s.qw, s.qz):
        check(abs(w - math.cos(0.5 * t)) < 1e-15 and abs(z - math.sin(0.5 * t)) < 1e-15,
              f"quaternion ({w}, {z}) is not the rotation about z by theta = {t}")
    check(not any(s.z) and not any(s.qx) and not any(s.qy), "a planar state leaves the plane")
    check(not any(s.lateral_shear_force) and not any(s.torsional_moment)
          and not any(s.lateral_bending_moment), "a planar state has lateral or torsional resultants")
    check((s.reaction_lateral_force, s.reaction_torsional_moment, s.reaction_lateral_moment) == (0, 0, 0),
          "a planar state has a lateral reaction")


def check_ribbon(ribbon, s, width):
    """The ribbon (README, src/wire/markers.rs): per element, the two triangles
    (l_i, r_i, l_i+1), (r_i, r_i+1, l_i+1) of the edges p_i -/+ (w/2) e3_i,
    e3 the section's 3-axis from the state's quaternion."""
    n = len(s.x)
    check(len(ribbon.points) == 6 * (n - 1) and len(ribbon.colors) == 0,
          f"ribbon of {len(ribbon.points)} points for {n} nodes")

    def edge(i, sign):
        e3 = rotate((s.qw[i], s.qx[i], s.qy[i], s.qz[i]), (0.0, 0.0, 1.0))
        return tuple(p + sign * 0.5 * width * c for p, c in zip((s.x[i], s.y[i], s.z[i]), e3))

    for i in range(n - 1):
        want = [edge(i, -1), edge(i, 1), edge(i + 1, -1), edge(i, 1), edge(i + 1, 1), edge(i + 1, -1)]
        got = [(p.x, p.y, p.z) for p in ribbon.points[6 * i:6 * i + 6]]
        check(all(abs(a - b) < 1e-12 for gp, wp in zip(got, want) for a, b in zip(gp, wp)),
              f"ribbon of element {i}: {got}, expected {want}")


def check_tf_static(msg, args):
    check(len(msg.transforms) == 1, f"/tf_static has {len(msg.transforms)} transforms")
    t = msg.transforms[0]
    check((t.header.frame_id, t.child_frame_id) == (args.parent_frame, "boom_base"),
          f"/tf_static goes {t.header.frame_id} -> {t.child_frame_id}")
    tr, r = t.transform.translation, t.transform.rotation
    check((tr.x, tr.y, tr.z) == (0.0, 0.0, args.mount_z), f"mount translation {tr}")
    q = (r.w, r.x, r.y, r.z)
    # REP 103: gravity (-y in the model plane, the default config) points
    # along -z of the parent frame, and the guide (model x) is the
    # horizontal direction at the mount's heading.
    down = rotate(q, (0.0, -1.0, 0.0))
    guide = rotate(q, (1.0, 0.0, 0.0))
    want = (math.cos(args.mount_yaw), math.sin(args.mount_yaw), 0.0)
    check(all(abs(a - b) < 1e-12 for a, b in zip(down, (0.0, 0.0, -1.0))), f"gravity maps to {down}")
    check(all(abs(a - b) < 1e-12 for a, b in zip(guide, want)), f"the guide maps to {guide}, not {want}")
    print(f"cyclone_peer: late subscriber got /tf_static {t.header.frame_id} -> {t.child_frame_id}: "
          f"gravity -> {tuple(round(c, 12) for c in down)}, guide -> {tuple(round(c, 12) for c in guide)}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--namespace", default="")
    ap.add_argument("--node", default="boom")
    ap.add_argument("--max-speed", type=float, required=True)
    ap.add_argument("--elements", type=int, required=True)
    ap.add_argument("--parent-frame", default="world")
    ap.add_argument("--initial-length", type=float, required=True)
    ap.add_argument("--mount-z", type=float, default=0.0)
    ap.add_argument("--mount-yaw", type=float, default=0.0)
    args = ap.parse_args()
    ns = args.namespace.rstrip("/")

    qos = Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
    )
    deep = Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(2000),
    )
    dp = DomainParticipant(args.domain)

    def reader(name, cls):
        return Inbox(DataReader(dp, Topic(dp, name, cls, qos=qos), qos=deep), cls)

    cmd = DataWriter(dp, Topic(dp, f"rt{ns}/boom/deploy_speed", Float64_, qos=qos), qos=qos)
    states = reader(f"rt{ns}/boom/state", BoomState_)
    poses = reader(f"rt{ns}/boom/tip_pose", PoseStamped_)
    shapes = reader(f"rt{ns}/boom/shape", Path_)
    clocks = reader("rt/clock", Clock_)
    joints = reader(f"rt{ns}/joint_states", JointState_)
    markers = reader(f"rt{ns}/boom/markers", MarkerArray_)
    logs = reader("rt/rosout", Log_)
    diags = reader("rt/diagnostics", DiagnosticArray_)
    inboxes = [states, poses, shapes, clocks, joints, markers, logs, diags]

    wait_until("the first /boom/state", 30, lambda: len(states.samples) > 0, inboxes)
    wait_until("the node to match the command writer", 10,
               lambda: cmd.get_matched_subscriptions() != [], [])
    print(f"cyclone_peer: node discovered; first state at t = {stamp_s(states.samples[-1].header.stamp):.3f} s")

    # 1. Deploy at a speed within the limit: the node must take it.
    v = 0.5 * args.max_speed
    l0 = states.samples[-1].deployed_length
    t_end = time.monotonic() + 2.0
    while time.monotonic() < t_end:
        cmd.write(Float64_(data=v))
        for i in inboxes:
            i.poll()
        time.sleep(0.1)
    wait_until(f"commanded_speed == {v}", 10,
               lambda: states.samples[-1].commanded_speed == v, inboxes)
    last = states.samples[-1]
    check(last.deployed_length > l0, f"deployed length did not grow: {l0} -> {last.deployed_length}")
    check(abs(last.applied_speed) <= args.max_speed * (1 + 1e-12),
          f"applied speed {last.applied_speed} beyond max_speed {args.max_speed}")
    print(f"cyclone_peer: deploying, L = {last.deployed_length:.6f} m, v = {last.applied_speed:.6f} m/s")

    # 2. A NaN is refused and counted; the previous command stays.
    before = states.samples[-1].rejected_commands
    cmd.write(Float64_(data=math.nan))
    wait_until("rejected_commands to count the NaN", 10,
               lambda: states.samples[-1].rejected_commands == before + 1, inboxes)
    check(states.samples[-1].commanded_speed == v, "a NaN command replaced the previous one")
    # ... and said so on /rosout (rcl_interfaces/msg/Log, WARN = 30).
    wait_until("the refusal on /rosout", 10,
               lambda: any(l.level == 30 and "refused" in l.msg and l.name == args.node
                           for l in logs.samples), inboxes)
    refusal = next(l for l in logs.samples if "refused" in l.msg)
    print(f"cyclone_peer: /rosout: [{refusal.level}] {refusal.name}: {refusal.msg}")

    # 3. Over the limit: clamped to max_speed.
    cmd.write(Float64_(data=10.0 * args.max_speed))
    wait_until("the over-limit command to be clamped", 10,
               lambda: states.samples[-1].commanded_speed == args.max_speed, inboxes)
    check(states.samples[-1].clamped_commands == 1,
          "the clamped command is counted in the state")
    cmd.write(Float64_(data=0.0))
    wait_until("the hold command", 10,
               lambda: states.samples[-1].commanded_speed == 0.0, inboxes)

    # 4. Stamps, clock and the other topics agree.
    for i in inboxes:
        i.poll()
    ts = [stamp_s(c.clock) for c in clocks.samples]
    check(len(ts) > 10, f"only {len(ts)} /clock messages")
    check(all(b > a for a, b in zip(ts, ts[1:])), "/clock is not strictly increasing")
    by_stamp = {(s.header.stamp.sec, s.header.stamp.nanosec): s for s in states.samples}
    matched = 0
    for p in poses.samples:
        check(p.header.frame_id == "boom_base", f"tip_pose frame_id is {p.header.frame_id!r}")
        s = by_stamp.get((p.header.stamp.sec, p.header.stamp.nanosec))
        if s is None:
            continue
        matched += 1
        check((p.pose.position.x, p.pose.position.y, p.pose.position.z) == (s.x[-1], s.y[-1], s.z[-1]),
              "tip_pose and state disagree on the tip position at the same stamp")
        q = p.pose.orientation
        check((q.w, q.x, q.y, q.z) == (s.qw[-1], s.qx[-1], s.qy[-1], s.qz[-1]),
              "tip_pose orientation != the state's tip quaternion")
        check(abs(2 * math.atan2(q.z, q.w) - s.theta[-1]) < 1e-9, "tip_pose orientation != state tip theta")
        check_planar_3d(s)
    check(matched > 10, f"only {matched} tip poses matched a state by stamp")
    shape = shapes.samples[-1]
    check(len(states.samples[-1].x) == args.elements + 1, "state x has not elements + 1 nodes")
    check(len(shape.poses) == args.elements + 1,
          f"shape has {len(shape.poses)} poses, expected elements + 1 = {args.elements + 1}")
    print(f"cyclone_peer: {len(clocks.samples)} clocks, {len(states.samples)} states, "
          f"{matched} tip poses matched, shape of {len(shape.poses)} nodes")

    # 5. /joint_states and /boom/markers against the state of the same stamp.
    check_joints_and_markers(states, joints, markers, args)

    # 5b. /diagnostics: its level is the documented function of its own
    # values, and it counts the refused NaN.
    n_diag = len(diags.samples)
    wait_until("two more /diagnostics", 10, lambda: len(diags.samples) >= n_diag + 2, inboxes)
    for d in diags.samples:
        check(len(d.status) == 1 and d.status[0].name == "boomsim: simulation",
              f"/diagnostics status {d.status}")
        st = d.status[0]
        v = {kv.key: kv.value for kv in st.values}
        for key in ("real_time_factor", "real_time_factor_target", "newton_iterations", "step_cuts",
                    "energy_residual_J", "watchdog", "refused_commands", "clamped_commands", "paused"):
            check(key in v, f"/diagnostics lacks {key}: {v}")
        slow = float(v["real_time_factor"]) < 0.9 * float(v["real_time_factor_target"]) \
            and v["paused"] == "false"
        want = 1 if slow or v["watchdog"] == "tripped" else 0
        check(st.level == want, f"/diagnostics level {st.level} with {v}: expected {want} ({st.message})")
    last = diags.samples[-1].status[0]
    lv = {kv.key: kv.value for kv in last.values}
    check(lv["refused_commands"] == "1" and lv["watchdog"] == "off",
          f"/diagnostics after one refused NaN, watchdog off: {lv}")
    print(f"cyclone_peer: {len(diags.samples)} /diagnostics, last level {last.level} ({last.message}): "
          f"rtf {lv['real_time_factor']}, newton {lv['newton_iterations']}, refused {lv['refused_commands']}")

    # 6. /tf_static reaches a subscriber that joins now, long after the
    # node published it once (transient local, depth 1, as tf2_ros's
    # static broadcaster and listeners use).
    static_qos = Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(1),
    )
    late = Inbox(DataReader(dp, Topic(dp, "rt/tf_static", TFMessage_, qos=static_qos),
                            qos=static_qos), TFMessage_)
    wait_until("/tf_static for a late-joining subscriber", 10, lambda: len(late.samples) > 0, [late])
    check_tf_static(late.samples[-1], args)

    # 7. Parameters through the rmw_cyclonedds service layout.
    guid = 0x1122334455667788

    def call(service, request_cls, response_cls, seq, **fields):
        """One request in the rmw_cyclonedds layout; returns the reply."""
        svc = f"{ns}/{args.node}/{service}"
        rq = DataWriter(dp, Topic(dp, f"rq{svc}Request", request_cls, qos=qos), qos=qos)
        rr = DataReader(dp, Topic(dp, f"rr{svc}Reply", response_cls, qos=qos), qos=deep)
        t0 = time.monotonic()
        while not rq.get_matched_subscriptions() or not rr.get_matched_publications():
            check(time.monotonic() - t0 < 10, f"the Cyclone-layout {service} service was not discovered")
            time.sleep(0.05)
        t0 = time.monotonic()
        next_send = 0.0
        while time.monotonic() - t0 < 10:
            if time.monotonic() >= next_send:
                rq.write(request_cls(guid=guid, seq=seq, **fields))
                next_send = time.monotonic() + 1.0
            for r in rr.take(N=10):
                if isinstance(r, response_cls) and r.guid == guid and r.seq == seq:
                    return r
            time.sleep(0.05)
        fail(f"no reply to a {service} request in the rmw_cyclonedds layout")

    names = ["real_time_factor", "publish_rate", "deployment.max_speed"]
    reply = call("get_parameters", GetParametersRequest_, GetParametersResponse_, 7, names=names)
    got = {n: v for n, v in zip(names, reply.values)}
    check(got["deployment.max_speed"].type == 3 and got["deployment.max_speed"].double_value == args.max_speed,
          f"deployment.max_speed parameter is {got['deployment.max_speed']}")
    check(got["real_time_factor"].type == 3, f"real_time_factor parameter is {got['real_time_factor']}")
    print("cyclone_peer: get_parameters answered: "
          + ", ".join(f"{n} = {v.double_value}" for n, v in got.items()))

    reply = call("describe_parameters", DescribeParametersRequest_, DescribeParametersResponse_, 8,
                 names=["deployment.max_speed", "time_step", "no_such_parameter"])
    known, fixed, unknown = reply.descriptors
    check(known.name == "deployment.max_speed" and known.type == 3 and not known.read_only
          and "clamped" in known.description and len(known.floating_point_range) == 1
          and (known.floating_point_range[0].from_value, known.floating_point_range[0].to_value)
          == (0.001, 10.0), f"descriptor of deployment.max_speed: {known}")
    check(fixed.read_only and "--set solver.time_step" in fixed.additional_constraints,
          f"descriptor of time_step: {fixed}")
    check(unknown.type == 0, f"descriptor of an undeclared name: {unknown}")
    print(f"cyclone_peer: describe_parameters answered: {known.name}: {known.description}, range "
          f"[{known.floating_point_range[0].from_value}, {known.floating_point_range[0].to_value}]")

    def double(x):
        return ParameterValue_(type=3, bool_value=False, integer_value=0, double_value=x, string_value="",
                               byte_array_value=[], bool_array_value=[], integer_array_value=[],
                               double_array_value=[], string_array_value=[])
    # An atomic set with one value out of range sets none of them.
    reply = call("set_parameters_atomically", SetParametersAtomicallyRequest_,
                 SetParametersAtomicallyResponse_, 19,
                 parameters=[Parameter_(name="publish_rate", value=double(5.0)),
                             Parameter_(name="deployment.max_speed", value=double(50.0))])
    check(not reply.result.successful and "deployment.max_speed" in reply.result.reason,
          f"an atomic set with max_speed 50 was not refused naming it: {reply.result}")
    after = call("get_parameters", GetParametersRequest_, GetParametersResponse_, 20, names=names)
    check([v.double_value for v in after.values] == [got[n].double_value for n in names],
          f"a refused atomic set changed parameters: {after.values}")
    print(f"cyclone_peer: set_parameters_atomically refused whole ({reply.result.reason}); "
          "nothing changed")
    new_limit = 0.5 * args.max_speed
    reply = call("set_parameters", SetParametersRequest_, SetParametersResponse_, 9,
                 parameters=[Parameter_(name="time_step", value=double(0.001)),
                             Parameter_(name="deployment.max_speed", value=double(50.0)),
                             Parameter_(name="deployment.max_speed", value=double(new_limit)),
                             Parameter_(name="publish_rate", value=double(5.0))])
    fixed, too_fast, limit, rate = reply.results
    check(not fixed.successful and "read-only" in fixed.reason,
          f"a set of time_step was not refused as read-only: {fixed}")
    check(not too_fast.successful and "range" in too_fast.reason,
          f"deployment.max_speed = 50 was not refused as out of range: {too_fast}")
    check(limit.successful and rate.successful, f"in-range sets refused: {limit}, {rate}")
    print(f"cyclone_peer: set_parameters answered: time_step refused ({fixed.reason}); "
          f"max_speed 50 refused ({too_fast.reason}); max_speed {new_limit} and publish_rate 5 accepted")
    # The new limit is in force: a command at the old limit is clamped to
    # the new one, and the boom does not go faster; states come every 0.2 s.
    # Samples published before the set are still in the reader: take them
    # first, and judge the interval on the last of several later ones.
    time.sleep(0.3)
    for i in inboxes:
        i.poll()
    n = len(states.samples)
    cmd.write(Float64_(data=args.max_speed))
    wait_until("the command to be clamped to the new limit", 10,
               lambda: states.samples[-1].commanded_speed == new_limit, inboxes)
    wait_until("five states at the new rate", 10, lambda: len(states.samples) > n + 5, inboxes)
    late = states.samples[n:]
    check(all(abs(s.applied_speed) <= new_limit * (1 + 1e-12) for s in late),
          f"applied speeds {[s.applied_speed for s in late]} beyond the new limit {new_limit}")
    gaps = [stamp_s(b.header.stamp) - stamp_s(a.header.stamp) for a, b in zip(late[-3:], late[-2:])]
    check(all(abs(g - 0.2) < 1e-6 for g in gaps), f"publication interval {gaps}, expected 0.2 s")
    cmd.write(Float64_(data=0.0))
    print(f"cyclone_peer: new limit in force (commanded {states.samples[-1].commanded_speed} m/s), "
          f"states every {gaps[-1]:.3f} s")

    # 8. ~/set_paused holds /clock and /boom/state; releasing it lets them go on.
    reply = call("set_paused", SetBoolRequest_, SetBoolResponse_, 10, data=True)
    check(reply.success and "paused" in reply.message, f"set_paused(true) answered {reply}")
    time.sleep(0.3)
    for i in inboxes:
        i.poll()
    held = stamp_s(clocks.samples[-1].clock)
    n_before = len(clocks.samples)
    time.sleep(2.5)
    for i in inboxes:
        i.poll()
    during = [stamp_s(c.clock) for c in clocks.samples[n_before:]]
    check(during and all(t == held for t in during),
          f"/clock while paused: {during}, expected it republished and held at {held}")
    check(stamp_s(states.samples[-1].header.stamp) == held, "/boom/state moved while paused")
    print(f"cyclone_peer: set_paused(true): {reply.message}; /clock held at {held:.3f} s "
          f"({len(during)} republications in 2.5 s)")
    reply = call("set_paused", SetBoolRequest_, SetBoolResponse_, 11, data=False)
    check(reply.success and "resumed" in reply.message, f"set_paused(false) answered {reply}")
    wait_until("/clock to go on after the pause", 10,
               lambda: stamp_s(clocks.samples[-1].clock) > held + 0.2, inboxes)
    print(f"cyclone_peer: set_paused(false): {reply.message}")

    # 9. ~/reset: the boom back at its initial length, the clock going on.
    cmd.write(Float64_(data=args.max_speed))
    wait_until("the boom to deploy before the reset", 10,
               lambda: states.samples[-1].deployed_length > args.initial_length + 0.05, inboxes)
    before = states.samples[-1]
    t_before = stamp_s(before.header.stamp)
    reply = call("reset", TriggerRequest_, TriggerResponse_, 12, structure_needs_at_least_one_member=0)
    check(reply.success and "reset" in reply.message, f"reset answered {reply}")
    wait_until("a state after the reset", 10,
               lambda: stamp_s(states.samples[-1].header.stamp) > t_before + 0.5, inboxes)
    after = [s for s in states.samples if stamp_s(s.header.stamp) > t_before]
    shortest = min(after, key=lambda s: s.deployed_length)
    # Back to the initial length, then at most the configured initial
    # speed (0.05 m/s, the speed a reset commands) for the time since the
    # reset, which came after `before`: bounded by the state's stamp, not
    # by one publication interval, since a loaded machine may drop the
    # first state after the reset (seen once: 0.3175 m, 0.35 s after).
    since = stamp_s(shortest.header.stamp) - t_before
    grown = shortest.deployed_length - args.initial_length
    check(-1e-9 <= grown <= 0.05 * since + 1e-9
          and shortest.deployed_length < before.deployed_length,
          f"after the reset the shortest length is {shortest.deployed_length} "
          f"{since:.3f} s after the last state before it, initial "
          f"{args.initial_length} (was {before.deployed_length})")
    stamps = [stamp_s(s.header.stamp) for s in states.samples]
    check(all(b >= a for a, b in zip(stamps, stamps[1:])), "/boom/state stamps went back in time")
    print(f"cyclone_peer: reset: {reply.message}; length {before.deployed_length:.4f} -> "
          f"{shortest.deployed_length:.4f} m at t = {stamp_s(shortest.header.stamp):.3f} s")
    print("cyclone_peer: OK")


if __name__ == "__main__":
    main()
