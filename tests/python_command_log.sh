#!/usr/bin/env bash
# A command log written by a different implementation drives the simulator
# exactly like an offline run given the same command sequence:
#
#   bash tests/python_command_log.sh
#
# 1. Python `mcap` + `mcap-ros2-support` (pinned, in a venv) write a
#    rosbag2-style MCAP with std_msgs/msg/Float64 on /boom/deploy_speed at
#    wall-clock log times (tests/python_command_log.py);
# 2. `boomsim replay LOG --config ...` drives the simulator from it;
# 3. `boomsim simulate --config ... --command T=SPEED..` runs the same
#    sequence offline, with no MCAP involved;
# the two per-step CSVs (shortest round-trip f64 text) must be identical
# byte for byte, i.e. the trajectories agree to the last bit. The venv is
# shared with tests/external_readers.sh (same pins). Needs python3 with
# venv and PyPI.
set -euo pipefail

# shellcheck source=tests/python_readers_env.sh
. "$(dirname "$0")/python_readers_env.sh"

cd "$root"
cargo build --quiet --no-default-features --bin boomsim
bin="$target/debug/boomsim"

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

sets=(--set solver.elements=8 --set solver.time_step=1e-3 --set solver.duration=0.9
  --set deployment.max_acceleration=5.0)
mapfile -t commands < <("$venv/bin/python" tests/python_command_log.py "$work/teleop.mcap")
echo "python_command_log: ${#commands[@]} commands: ${commands[*]}"

"$bin" replay "$work/teleop.mcap" --config config/default.toml "${sets[@]}" \
  --csv "$work/replayed.csv"
"$bin" simulate --config config/default.toml "${sets[@]}" "${commands[@]}" \
  --csv "$work/offline.csv" >/dev/null

rows=$(($(wc -l <"$work/offline.csv") - 1))
if ! cmp "$work/replayed.csv" "$work/offline.csv"; then
  diff "$work/replayed.csv" "$work/offline.csv" | head -5 >&2
  echo "python_command_log: FAIL: the replayed trajectory differs from the offline run" >&2
  exit 1
fi
# The log must have moved the boom: deployed, stopped, retracted, redeployed.
"$venv/bin/python" - "$work/offline.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
speeds = [float(r["speed"]) for r in rows]
assert 0.19 < max(speeds) <= 0.2 and min(speeds) < -0.14, (max(speeds), min(speeds))
assert speeds[-1] > 0.0, speeds[-1]
PY
echo "python_command_log: OK: $rows steps (all states) identical to the offline run"
