"""Decode every message of boomsim recordings with the Python readers a ROS 2
user has: `mcap` + `mcap-ros2-support` and `rosbags`.

Oracles, none of them boomsim code:
* each reader decodes every message without error, using only the schemas
  stored in the file (rosbags: a type store built from those schemas, no
  built-in types);
* per topic, the message counts of the `mcap` reader, of the rosbags reader
  and of the file's summary statistics (counted by the mcap writer) agree;
* every message decodes to the same values with both decoders;
* every channel's `topic_type_hash` metadata equals the REP-2011 hash that
  rosbags (`Typestore.hash_rihs01`, its own implementation) computes from
  the schema stored in the file, and, for a standard type, the hash of
  rosbags' built-in ROS 2 Jazzy definition of it;
* the nine run topics are present with their standard types, every stamp
  equals the message's log time, and a BoomState has one x, y, theta per
  node and one force triple per element (nodes = elements + 1); where it has
  the 3-D fields (a recording of this build), they are the planar model's
  closed form: z = 0, qw = cos(theta/2), qz = sin(theta/2), zero lateral
  terms.

Any failure exits non-zero. Usage: python external_readers.py FILE.mcap...

With `--recover FILE N`: FILE is a recording whose writer was killed; the
`mcap` streaming reader (which, like boomsim's reader, needs no footer)
must find exactly N messages before the damage, N being what
`boomsim info` recovered.
"""

import dataclasses
import math
import sys

from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ruamel.yaml import YAML  # a dependency of rosbags

EXPECTED_TOPICS = {
    "/boom/state": "boomsim_msgs/msg/BoomState",
    "/boom/tip_pose": "geometry_msgs/msg/PoseStamped",
    "/boom/shape": "nav_msgs/msg/Path",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/boom/deploy_speed": "std_msgs/msg/Float64",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/boom/markers": "visualization_msgs/msg/MarkerArray",
}

failures = []


def fail(msg):
    failures.append(msg)
    print(f"FAIL: {msg}", file=sys.stderr)


def plain(value):
    """Decoded message -> nested dicts/lists of Python numbers and strings."""
    if hasattr(value, "tolist"):  # numpy arrays of rosbags
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, bytes):  # uint8[]: bytes in mcap-ros2, an array in rosbags
        return list(value)
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if dataclasses.is_dataclass(value):
        # rosbags' generated types also carry `__msgtype__` and the .msg
        # constants (PHASE_*) as fields; ROS field names are lower case,
        # constant names upper case.
        names = [
            f.name
            for f in dataclasses.fields(value)
            if not f.name.startswith("__") and f.name != f.name.upper()
        ]
    else:
        names = list(getattr(value, "__slots__", ()))
    if not names:
        raise TypeError(f"cannot flatten {type(value)!r}")
    return {n: plain(getattr(value, n)) for n in names}


def same(a, b):
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


def stamp_ns(stamp):
    return stamp["sec"] * 1_000_000_000 + stamp["nanosec"]


def read_mcap(path):
    """topic -> list of (log_time, plain message); plus summary counts."""
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        if header.profile != "ros2":
            fail(f"{path}: header profile {header.profile!r}, expected 'ros2'")
        summary = reader.get_summary()
        stats = {}
        if summary is None or summary.statistics is None:
            fail(f"{path}: no summary statistics")
        else:
            for cid, count in summary.statistics.channel_message_counts.items():
                stats[summary.channels[cid].topic] = count
            for ch in summary.channels.values():
                schema = summary.schemas[ch.schema_id]
                if ch.message_encoding != "cdr" or schema.encoding != "ros2msg":
                    fail(f"{path}: {ch.topic}: encodings {ch.message_encoding}/{schema.encoding}")
                if "offered_qos_profiles" not in ch.metadata:
                    fail(f"{path}: {ch.topic}: no offered_qos_profiles metadata")
                    continue
                profiles = YAML(typ="safe").load(ch.metadata["offered_qos_profiles"])
                keys = {"history", "depth", "reliability", "durability", "deadline",
                        "lifespan", "liveliness", "liveliness_lease_duration",
                        "avoid_ros_namespace_conventions"}
                # rosbag2 (bag version >= 9) reads these policies as rmw strings.
                values = {"history": {"keep_last", "keep_all"},
                          "reliability": {"reliable", "best_effort"},
                          "durability": {"volatile", "transient_local"},
                          "liveliness": {"automatic", "manual_by_topic"}}
                if not (isinstance(profiles, list) and profiles
                        and all(isinstance(p, dict) and set(p) == keys
                                and all(p[k] in v for k, v in values.items())
                                for p in profiles)):
                    fail(f"{path}: {ch.topic}: offered_qos_profiles is not a rosbag2 QoS list: {profiles!r}")
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, plain(decoded), schema.name))
    return out, stats


def check_type_hashes(path):
    """topic_type_hash of every channel against rosbags' RIHS01 hash."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    store = get_typestore(Stores.EMPTY)
    types = {}
    for schema in summary.schemas.values():
        types.update(get_types_from_msg(schema.data.decode(), schema.name))
    store.register(types)
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for ch in summary.channels.values():
        name = summary.schemas[ch.schema_id].name
        want = store.hash_rihs01(name)
        got = ch.metadata.get("topic_type_hash")
        if got != want:
            fail(f"{path}: {ch.topic}: topic_type_hash {got!r}, rosbags computes {want!r} for {name}")
        # A standard type's fields must be ROS 2 Jazzy's: rosbags' own
        # built-in definition of it gives the same hash.
        if name in jazzy.fielddefs and jazzy.hash_rihs01(name) != got:
            fail(f"{path}: {ch.topic}: {name} hashes to {got!r}, ROS 2 Jazzy's definition "
                 f"(rosbags' built-in store) to {jazzy.hash_rihs01(name)!r}")
    return len(summary.channels)


def read_rosbags(path):
    out = {}
    with RosbagsReader(path) as reader:
        store = get_typestore(Stores.EMPTY)
        types = {}
        for conn in reader.connections:
            types.update(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        store.register(types)
        for conn, timestamp, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if conn.msgtype == "boomsim_msgs/msg/BoomState" and not (
                msg.PHASE_DEPLOYING, msg.PHASE_HOLDING, msg.PHASE_RETRACTING, msg.PHASE_RELEASED
            ) == (0, 1, 2, 3):
                fail(f"{path}: BoomState phase constants in the stored schema are wrong")
            out.setdefault(conn.topic, []).append((timestamp, plain(msg), conn.msgtype))
    return out


def check_file(path):
    failures_before = len(failures)
    try:
        by_mcap, stats = read_mcap(path)
    except Exception as e:  # noqa: BLE001 - any decode error fails the check
        fail(f"{path}: mcap/mcap-ros2-support: {type(e).__name__}: {e}")
        return
    try:
        by_rosbags = read_rosbags(path)
        hashed = check_type_hashes(path)
    except Exception as e:  # noqa: BLE001
        fail(f"{path}: rosbags: {type(e).__name__}: {e}")
        return
    print(f"{path}: topic_type_hash of {hashed} channels equals rosbags' RIHS01 hash")

    for topic, msgtype in EXPECTED_TOPICS.items():
        msgs = by_mcap.get(topic, [])
        if not msgs:
            fail(f"{path}: no messages on {topic}")
        elif msgs[0][2] != msgtype:
            fail(f"{path}: {topic} has type {msgs[0][2]}, expected {msgtype}")

    topics = set(by_mcap) | set(by_rosbags) | set(stats)
    total = 0
    for topic in sorted(topics):
        a, b = by_mcap.get(topic, []), by_rosbags.get(topic, [])
        n_stats = stats.get(topic, 0)
        if not (len(a) == len(b) == n_stats):
            fail(f"{path}: {topic}: counts mcap {len(a)}, rosbags {len(b)}, summary {n_stats}")
            continue
        total += len(a)
        for i, ((ta, ma, _), (tb, mb, _)) in enumerate(zip(a, b)):
            if ta != tb:
                fail(f"{path}: {topic}[{i}]: log time {ta} vs {tb}")
            if not same(ma, mb):
                fail(f"{path}: {topic}[{i}]: decoders disagree:\n  {ma}\n  {mb}")
                break
            stamps = []
            if "header" in ma:
                stamps.append(ma["header"]["stamp"])
            if "clock" in ma:
                stamps.append(ma["clock"])
            for t in ma.get("transforms", []):
                stamps.append(t["header"]["stamp"])
            if any(stamp_ns(s) != ta for s in stamps):
                fail(f"{path}: {topic}[{i}]: stamp differs from log time {ta}")
            if topic == "/boom/state":
                n_nodes = len(ma["x"])
                n_el = len(ma["axial_force"])
                if not (n_nodes == len(ma["y"]) == len(ma["theta"]) == n_el + 1
                        and n_el == len(ma["shear_force"]) == len(ma["bending_moment"])
                        and n_el >= 1):
                    fail(f"{path}: /boom/state[{i}]: array lengths {n_nodes} nodes, {n_el} elements")
                if ma["header"]["frame_id"] != "boom_base":
                    fail(f"{path}: /boom/state[{i}]: frame {ma['header']['frame_id']!r}")
                if "z" in ma:
                    check_planar_3d(path, i, ma)
        print(f"{path}: {topic}: {len(a)} messages decoded by mcap-ros2-support and rosbags")
    if len(failures) == failures_before:
        print(f"{path}: {total} messages, all decoded and equal across readers")


def check_planar_3d(path, i, ma):
    """A planar model's 3-D fields of BoomState (msg/msg/BoomState.msg): z = 0
    and the rotation about z by theta (qw = cos(theta/2), qz = sin(theta/2))
    per node, zero lateral and torsional resultants per element, zero
    lateral reaction; numerical_dissipation >= 0."""
    n, e = len(ma["x"]), len(ma["axial_force"])
    where = f"{path}: /boom/state[{i}]"
    if any(len(ma[k]) != n for k in ("z", "qw", "qx", "qy", "qz")):
        fail(f"{where}: z, qw..qz are not one per node")
        return
    if any(len(ma[k]) != e for k in ("lateral_shear_force", "torsional_moment", "lateral_bending_moment")):
        fail(f"{where}: the lateral resultants are not one per element")
        return
    for t, w, z in zip(ma["theta"], ma["qw"], ma["qz"]):
        if abs(w - math.cos(0.5 * t)) > 1e-15 or abs(z - math.sin(0.5 * t)) > 1e-15:
            fail(f"{where}: quaternion ({w}, {z}) is not the rotation about z by theta {t}")
            return
    out_of_plane = [ma[k] for k in ("z", "qx", "qy", "lateral_shear_force", "torsional_moment",
                                     "lateral_bending_moment")]
    if any(v != 0.0 for a in out_of_plane for v in a) or any(
            ma[k] != 0.0 for k in ("reaction_lateral_force", "reaction_torsional_moment",
                                   "reaction_lateral_moment")):
        fail(f"{where}: a planar state leaves the plane")
    if not ma["numerical_dissipation"] >= 0.0:
        fail(f"{where}: numerical_dissipation {ma['numerical_dissipation']} < 0")


def recover(path, expected):
    count = 0
    error = None
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Message):
                    count += 1
        except Exception as e:  # noqa: BLE001 - the damage ends the stream
            error = f"{type(e).__name__}: {e}"
    if error is None:
        fail(f"{path}: the stream reader found no damage in a killed recording")
    if count != expected:
        fail(f"{path}: the stream reader recovered {count} messages, boomsim {expected}")
    else:
        print(f"{path}: {count} messages recovered by both readers (stream ended: {error})")


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--recover":
        recover(sys.argv[2], int(sys.argv[3]))
        return 1 if failures else 0
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    for path in sys.argv[1:]:
        check_file(path)
    if failures:
        print(f"external readers: {len(failures)} failures", file=sys.stderr)
        return 1
    print("external readers: all files decoded")
    return 0


if __name__ == "__main__":
    sys.exit(main())
