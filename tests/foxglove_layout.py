"""Checks the shipped Foxglove layout against a real recording.

    python foxglove_layout.py foxglove/boomsim-layout.json RUN.mcap

Oracle: the recording (written by `boomsim simulate --out` and decoded here
by `mcap-ros2-support` from the schemas stored in it), not the layout's
author. The layout is what Foxglove imports ("Layouts -> Import from
file"); this does not run Foxglove, it checks that what the layout names
exists:

* the panel tree (`layout`) names only panels of `configById`, and every
  configured panel is in the tree;
* every topic a panel names (3D topics, plot and state-transition paths)
  is a channel of the recording with at least one message;
* every message path (`/topic.field.sub[0]`) resolves in a decoded message
  of that topic, to a number for a plot or a state panel;
* the 3D panel shows `/boom/markers` and `/boom/shape` at a line width of
  at most the recorded beam section (the markers' own line width), and the
  frame it follows is published on `/tf_static`;
* the 3D panel shows the ribbon, the `TRIANGLE_LIST` marker that shows the
  strip's twist (src/wire/markers.rs): its namespace, as recorded, is
  listed visible under `/boom/markers`, the camera is a perspective (3-D)
  one, and it does not look at the ribbon edge-on. The camera's view
  direction is computed from `phi` and `thetaOffset` as the 3D panel
  places its perspective camera (`CameraStateSettings.ts`, `#updateCameras`,
  in Foxglove Studio's last open release and its Lichtblick fork: the
  point at spherical (distance, phi, -thetaOffset) of three.js, turned by
  +90 deg about x, looking at the target); the ribbon's normals are those
  of the recorded triangles, taken into the followed frame by the
  recorded `/tf_static`. Each triangle must be seen at least
  `MIN_RIBBON_VIEW_DEG` off edge-on (a ribbon seen at 15 deg, the old
  camera, shows a quarter of its width).

Exit status 0 when all hold, 1 with the reasons otherwise.
"""

import json
import math
import re
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

failures = []

# The smallest angle between the camera's view direction and the ribbon's
# plane, for every recorded triangle [deg]: at 30 deg the ribbon shows half
# its width.
MIN_RIBBON_VIEW_DEG = 30.0

TRIANGLE_LIST = 11  # visualization_msgs/Marker


def fail(msg):
    failures.append(msg)
    print(f"FAIL: {msg}", file=sys.stderr)


def panels_in(tree):
    if isinstance(tree, str):
        return [tree]
    return panels_in(tree["first"]) + panels_in(tree["second"])


def first_messages(path):
    """topic -> its first decoded message (each channel read once)."""
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, decoded)
    return out


def resolve(msg, field_path):
    """Follows `a.b[0].c` into a decoded message."""
    value = msg
    for part in field_path.split("."):
        m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)", part)
        if m is None:
            raise KeyError(f"cannot parse `{part}`")
        value = getattr(value, m.group(1))
        for index in re.findall(r"\[(\d+)\]", m.group(2)):
            value = value[int(index)]
    return value


def rotate(q, v):
    """`v` turned by the unit quaternion `q` (x, y, z, w): q v q*."""
    x, y, z, w = q
    # t = 2 (q_xyz x v); v' = v + w t + q_xyz x t
    t = [2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])]
    return [v[0] + w * t[0] + (y * t[2] - z * t[1]),
            v[1] + w * t[1] + (z * t[0] - x * t[2]),
            v[2] + w * t[2] + (x * t[1] - y * t[0])]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def unit(v):
    n = math.sqrt(sum(c * c for c in v))
    return [c / n for c in v] if n > 0 else None


def view_direction(camera):
    """The perspective camera's view direction in the followed frame.

    three.js's Spherical(r, phi, theta) is the point (r sin(phi) sin(theta),
    r cos(phi), r sin(phi) cos(theta)); the panel sets theta = -thetaOffset
    and turns that point by +90 deg about x ((x, y, z) -> (x, -z, y)), then
    offsets it by the target, at which the camera looks.
    """
    phi = math.radians(camera["phi"])
    theta = -math.radians(camera["thetaOffset"])
    eye = [math.sin(phi) * math.sin(theta), -math.sin(phi) * math.cos(theta), math.cos(phi)]
    return [-c for c in eye]


def check_ribbon(panel, cfg, markers, tf_static):
    """The ribbon's namespace visible, a perspective camera, not edge-on."""
    ribbons = [m for m in markers.markers if m.type == TRIANGLE_LIST]
    if not ribbons:
        fail(f"/boom/markers holds no TRIANGLE_LIST (the ribbon); its types are "
             f"{sorted({m.type for m in markers.markers})}")
        return
    settings = cfg["topics"].get("/boom/markers", {})
    namespaces = settings.get("namespaces", {})
    for ribbon in ribbons:
        if not namespaces.get(ribbon.ns, {}).get("visible"):
            fail(f"{panel}: the ribbon's namespace {ribbon.ns!r} is not listed visible under "
                 f"/boom/markers (namespaces: {namespaces or 'none'})")
    camera = cfg.get("cameraState", {})
    if camera.get("perspective") is not True:
        fail(f"{panel}: the camera is not a perspective (3-D) one: {camera.get('perspective')!r}")
        return
    if camera.get("targetOrientation", [0, 0, 0, 1]) != [0, 0, 0, 1]:
        fail(f"{panel}: targetOrientation {camera['targetOrientation']} is not the identity, "
             "which the view direction computed here assumes")
        return
    follow = cfg.get("followTf")
    into_follow = {t.child_frame_id: t.transform.rotation for t in tf_static.transforms
                   if t.header.frame_id == follow}
    view = view_direction(camera)
    for ribbon in ribbons:
        frame = ribbon.header.frame_id
        if frame == follow:
            q = [0.0, 0.0, 0.0, 1.0]
        elif frame in into_follow:
            r = into_follow[frame]
            q = [r.x, r.y, r.z, r.w]
        else:
            fail(f"{panel}: the ribbon is in frame {frame!r}, which /tf_static does not put "
                 f"under the followed frame {follow!r}")
            continue
        o = ribbon.pose.orientation
        pose = [o.x, o.y, o.z, o.w]
        p = [rotate(q, rotate(pose, [pt.x, pt.y, pt.z])) for pt in ribbon.points]
        worst = 90.0
        for i in range(0, len(p) - 2, 3):
            a, b, c = p[i], p[i + 1], p[i + 2]
            n = unit(cross([b[k] - a[k] for k in range(3)], [c[k] - a[k] for k in range(3)]))
            if n is None:
                continue
            off_edge = math.degrees(math.asin(min(1.0, abs(sum(n[k] * view[k] for k in range(3))))))
            worst = min(worst, off_edge)
        if len(p) < 3:
            fail(f"{panel}: the recorded ribbon has {len(p)} points, no triangle")
        elif worst < MIN_RIBBON_VIEW_DEG:
            fail(f"{panel}: the camera (phi {camera['phi']}, thetaOffset {camera['thetaOffset']}) "
                 f"sees the ribbon {worst:.1f} deg off edge-on, less than {MIN_RIBBON_VIEW_DEG}")
        else:
            print(f"foxglove layout: {panel} sees the ribbon ({len(p) // 3} triangles in "
                  f"{frame}) at least {worst:.1f} deg off edge-on")


def main():
    layout_path, recording = sys.argv[1], sys.argv[2]
    with open(layout_path) as f:
        layout = json.load(f)
    configs = layout["configById"]
    in_tree = panels_in(layout["layout"])
    for p in in_tree:
        if p not in configs:
            fail(f"the panel tree names {p}, which has no configuration")
    for p in configs:
        if p not in in_tree:
            fail(f"panel {p} is configured but not in the panel tree")

    first = first_messages(recording)
    named = set()

    def needs_topic(topic, panel):
        named.add(topic)
        if topic not in first:
            fail(f"{panel} names {topic}, which the recording does not hold "
                 f"(it holds {', '.join(sorted(first))})")
            return None
        return first[topic]

    for panel, cfg in configs.items():
        kind = panel.split("!")[0]
        if kind == "3D":
            for topic in cfg["topics"]:
                needs_topic(topic, panel)
            follow = cfg.get("followTf")
            tf_static = first.get("/tf_static")
            parents = {t.header.frame_id for t in tf_static.transforms} if tf_static else set()
            if follow not in parents:
                fail(f"{panel} follows frame {follow!r}; /tf_static publishes {parents or 'nothing'}")
            markers = first.get("/boom/markers")
            if markers is not None:
                section = markers.markers[0].scale.x
                for topic in ("/boom/markers", "/boom/shape"):
                    settings = cfg["topics"].get(topic, {})
                    if not settings.get("visible"):
                        fail(f"{panel}: {topic} is not visible")
                    width = settings.get("lineWidth")
                    if width is not None and not 0 < width <= section:
                        fail(f"{panel}: {topic} line width {width} m, the section is {section} m")
                if tf_static is not None:
                    check_ribbon(panel, cfg, markers, tf_static)
        elif kind in ("Plot", "StateTransitions"):
            for entry in cfg["paths"]:
                topic, _, field = entry["value"].partition(".")
                msg = needs_topic(topic, panel)
                if msg is None:
                    continue
                try:
                    value = resolve(msg, field)
                except (AttributeError, IndexError, KeyError) as e:
                    fail(f"{panel}: {entry['value']} does not resolve in a {topic} message: {e!r}")
                    continue
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    fail(f"{panel}: {entry['value']} is a {type(value).__name__}, not a number")
    if failures:
        print(f"foxglove layout: {len(failures)} failures", file=sys.stderr)
        return 1
    print(f"foxglove layout: {len(configs)} panels; every one of the {len(named)} topics it names "
          f"({', '.join(sorted(named))}) is in {recording} and every path resolves to a number")
    return 0


if __name__ == "__main__":
    sys.exit(main())
