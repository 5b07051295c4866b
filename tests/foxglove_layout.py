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
  frame it follows is published on `/tf_static`.

Exit status 0 when all hold, 1 with the reasons otherwise.
"""

import json
import re
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

failures = []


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
