"""Checks what tests/foxglove_client/client.mjs received from a live run
against the MCAP file the same run recorded, read with the Python `mcap`
and `mcap-ros2-support` packages (an MCAP reader and a CDR decoder that
are not the project's):

* channels: every recorded topic advertised, with the recording's schema
  name and text, `ros2msg`, `cdr`;
* messages: on every topic the stream is the end of the recording's
  messages on that topic (the client joins after the start), byte for byte
  with the same log times, and all topics interleaved in the file's order;
  the client's decoding (rosmsg2-serialization, from the advertised schema)
  of /boom/state agrees with mcap-ros2-support's decoding of the file;
* time: every broadcast time is a recorded state's log time, in order;
* the speed command published by the client is recorded once, after the
  state the client saw before sending it, and the states follow it; the
  NaN sent after it is recorded raw and refused by the core;
* the bad input is refused and counted (the run's summary line) and each
  kind told to the client in a warning status;
* the parameters are the configuration's, read-only;
* the old subprotocol name alone is refused (HTTP 400), the slow and
  vanishing clients did not cost the recording a state.

Usage: foxglove_client.py simulate|node CLIENT.json RUN.mcap RUN.out SPEED PEAK_RSS_KB

`simulate`: a 3 s `simulate --live --record-interval 0.01` (301 states,
its closing `live view:` line); `node`: a 3 s `node --live --record` at
the default 50 Hz (151 states, its closing line on stderr).
"""

import base64
import json
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

mode, client_path, mcap_path, out_path, speed_text, hwm_text = sys.argv[1:]
expected_states = {"simulate": 301, "node": 151}[mode]
speed = float(speed_text)
client = json.load(open(client_path))
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


check(client["decodeErrors"] == [], f"client errors: {client['decodeErrors'][:5]}")
check(client["subprotocol"] == "foxglove.sdk.v1", f"subprotocol {client['subprotocol']}")
check(
    client["old"] == {"offered": "foxglove.websocket.v1", "status": 400},
    f"old subprotocol: {client['old']}",
)

# ---- the recording, in file order ----
recorded = []  # (topic, log_time, bytes, decoded or None)
schemas = {}
with open(mcap_path, "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
        schemas[channel.topic] = (schema.name, schema.encoding, schema.data.decode(), channel.message_encoding)
        recorded.append((channel.topic, message.log_time, bytes(message.data), decoded))

# ---- channels ----
advertised = {c["topic"]: c for c in client["channels"]}
for topic, (name, enc, text, msg_enc) in schemas.items():
    c = advertised.get(topic)
    check(c is not None, f"{topic} not advertised")
    if c:
        check(
            (c["schemaName"], c["schemaEncoding"], c["schema"], c["encoding"]) == (name, enc, text, msg_enc),
            f"{topic}: advertised schema differs from the recording's",
        )

# ---- messages: a suffix per topic, the file's order overall ----
received = [(m["topic"], int(m["logTime"]), base64.b64decode(m["data"]), m.get("decoded")) for m in client["messages"]]
by_topic_rec, by_topic_got = {}, {}
for i, r in enumerate(recorded):
    by_topic_rec.setdefault(r[0], []).append(i)
for j, g in enumerate(received):
    by_topic_got.setdefault(g[0], []).append(j)
# /tf_static is latched: sent again when a client subscribes to it (as a
# transient-local DDS writer serves a late reader), so a client may get it
# more than once and when it asked for it, not at its log time; each copy
# is the recorded message (same bytes, same log time).
static_rec = [recorded[i] for i in by_topic_rec.get("/tf_static", [])]
static_got = [received[j] for j in by_topic_got.pop("/tf_static", [])]
check(len(static_rec) == 1, f"the recording holds {len(static_rec)} /tf_static messages, not 1")
check(len(static_got) >= 1, "nothing received on /tf_static (latched)")
for g in static_got:
    check(static_rec and (g[1], g[2]) == (static_rec[0][1], static_rec[0][2]),
          f"/tf_static received at log time {g[1]} differs from the recorded one")
# index in `recorded` of each received message
matched = [None] * len(received)
for topic, got in by_topic_got.items():
    rec = by_topic_rec.get(topic, [])
    check(len(got) <= len(rec), f"{topic}: {len(got)} received, {len(rec)} recorded")
    tail = rec[len(rec) - len(got):]
    for j, i in zip(got, tail):
        ok = received[j][1] == recorded[i][1] and received[j][2] == recorded[i][2]
        if not ok:
            failures.append(f"{topic}: received message {j} (log time {received[j][1]}) is not the recording's message at log time {recorded[i][1]}")
            break
        matched[j] = i
# every topic but the latched /tf_static keeps the file's order
in_order = [m for m, g in zip(matched, received) if m is not None and g[0] != "/tf_static"]
check(all(in_order[k] < in_order[k + 1] for k in range(len(in_order) - 1)),
      "the stream's order differs from the recording's")
states_rec = [r for r in recorded if r[0] == "/boom/state"]
states_got = [g for g in received if g[0] == "/boom/state"]
check(len(states_rec) == expected_states, f"recording holds {len(states_rec)} states, not {expected_states}")
check(len(states_got) >= expected_states // 2, f"only {len(states_got)} states streamed")
for topic in schemas:
    if topic not in ("/boom/base_rate", "/tf_static"):
        check(topic in by_topic_got, f"nothing received on {topic}")

# the client's decoding against mcap-ros2-support's
for (topic, log_time, data, dec), j in zip(received, range(len(received))):
    if topic != "/boom/state" or dec is None or matched[j] is None:
        continue
    ref = recorded[matched[j]][3]
    mine = (int(dec["step"]), dec["deployed_length"], dec["applied_speed"], dec["commanded_speed"],
            int(dec["rejected_commands"]), list(dec["x"]), dec["stamp"]["sec"] * 10**9 + dec["stamp"]["nanosec"])
    theirs = (ref.step, ref.deployed_length, ref.applied_speed, ref.commanded_speed,
              ref.rejected_commands, list(ref.x), ref.header.stamp.sec * 10**9 + ref.header.stamp.nanosec)
    if mine != theirs:
        failures.append(f"/boom/state at {log_time}: client decoded {mine[:5]}, mcap-ros2-support {theirs[:5]}")
        break

# ---- time ----
times = [int(t) for t in client["times"]]
state_times = {r[1] for r in states_rec}
check(len(times) > 0 and all(t in state_times for t in times), "a broadcast time is no state's log time")
check(times == sorted(times), "broadcast times go backwards")
check(times and times[-1] == states_rec[-1][1], "the last broadcast time is not the last state's")

# ---- the command and the NaN ----
commands = [(r[1], r[3].data) for r in recorded if r[0] == "/boom/deploy_speed"]
sent_after = int(client["command"]["afterState"])
ours = [(t, v) for t, v in commands if v == speed]
check(len(ours) == 1 and ours[0][0] > sent_after, f"command {speed}: recorded as {ours}, sent after the state at {sent_after}")
nans = [(t, v) for t, v in commands if math.isnan(v)]
check(len(nans) == 1 and ours and nans[0][0] >= ours[0][0], f"the NaN command is recorded as {nans}")
if ours:
    t_c = ours[0][0]
    before = [s[3] for s in states_rec if s[1] <= t_c]
    after = [s[3] for s in states_rec if s[1] > t_c]
    check(all(s.commanded_speed == 0.05 for s in before), "a state before the command has another commanded speed")
    check(after and after[0].commanded_speed == speed, "the state after the command boundary does not carry it")
    check(after and after[-1].applied_speed == speed, f"applied speed at the end {after[-1].applied_speed if after else None}, not {speed}")
    check(after and after[-1].rejected_commands == 1 and after[-1].commanded_speed == speed,
          "the NaN was not refused by the core (rejected_commands 1, speed kept)")
    got_after = [g[3] for g in states_got if g[1] > t_c]
    check(got_after and got_after[-1]["applied_speed"] == speed, "the client did not see the applied speed change")

# ---- refusals: counted and told ----
out = open(out_path).read()
if mode == "simulate":
    want = ("live view: 6 client messages: 2 commands accepted, 4 refused (unknown topic 1, wrong encoding 1, "
            "wrong type 1, malformed 1, inbox full 0, view only 0); 2 of them handed to the core")
else:
    want = "2 commands received (1 refused, 0 clamped, 0 watchdog stops)"
check(want in out, f"summary line missing: {want!r} in {out!r}")
told = " | ".join(s["message"] for s in client["statuses"] if s["level"] == 1)
for words in ["is not a command topic", "is not cdr", "is not std_msgs/msg/Float64", "10 bytes, not 12", "read-only"]:
    check(words in told, f"no warning status saying `{words}`: {told}")

# ---- parameters ----
params = {p["name"]: p.get("value") for p in client["parameters"] or []}
check(params.get("solver.time_step") == 0.001 and params.get("deployment.max_speed") == 0.2,
      f"parameters: {sorted(params)[:8]}")
after_set = {p["name"]: p.get("value") for p in client["parametersAfterSet"] or []}
check(after_set == {"solver.time_step": 0.001}, f"a set changed a parameter: {after_set}")

# ---- slow and vanished clients ----
check(client["stall"]["subscribed"] == len(advertised), f"stalled client: {client['stall']}")
check(client["vanish"]["cut"] and client["vanish"]["received"] > 0, f"vanishing client: {client['vanish']}")
hwm_mb = int(hwm_text) / 1024
check(0 < hwm_mb < 256, f"peak resident memory {hwm_mb:.1f} MB")

if failures:
    for f in failures:
        print("foxglove_client: FAIL:", f, file=sys.stderr)
    sys.exit(1)
print(f"foxglove_client: {len(received)} messages ({len(states_got)} states) streamed as recorded, "
      f"{len(times)} times, command {speed} applied at {ours[0][0] / 1e9:.3f} s, 4 bad inputs refused, "
      f"peak RSS {hwm_mb:.1f} MB")
