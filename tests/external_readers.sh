#!/usr/bin/env bash
# Decodes every message of recorded runs with the Python readers a ROS 2
# user has (mcap + mcap-ros2-support, rosbags); see external_readers.py for
# what is checked. Exits non-zero on any decode error or count mismatch.
#
#   bash tests/external_readers.sh
#
# Records two fresh runs with the built binary (example 1 every step, and
# example 2 at a sim-time recording rate), then checks them
# and the committed fixture tests/data/paper-ex1-nu100.mcap. The Python
# virtual environment lives in $CARGO_TARGET_DIR (default target/) and is
# reused while its pinned versions match. Needs python3 with venv and PyPI.
set -euo pipefail

# shellcheck source=tests/python_readers_env.sh
. "$(dirname "$0")/python_readers_env.sh"

cd "$root"
cargo build --quiet --no-default-features --bin boomsim
bin="$target/debug/boomsim"

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

"$bin" simulate --config config/paper-ex1-nu100.toml --set solver.duration=0.05 \
  --out "$work/ex1-every-step.mcap" >/dev/null
"$bin" simulate --config config/paper-ex2-v40.toml --set solver.duration=0.3 \
  --record-interval 0.005 --out "$work/ex2-interval.mcap" >/dev/null

"$venv/bin/python" tests/external_readers.py \
  "$work/ex1-every-step.mcap" "$work/ex2-interval.mcap" tests/data/paper-ex1-nu100.mcap

# The shipped Foxglove layout against a recording of the default boom
# deploying: every topic and message path it names must be there.
"$bin" simulate --set solver.duration=1.0 --record-interval 0.05 \
  --out "$work/default.mcap" >/dev/null
"$venv/bin/python" tests/foxglove_layout.py foxglove/boomsim-layout.json "$work/default.mcap"

# Crash recovery seen by another reader: kill -9 a long run once its file
# holds a few chunks; the Python stream reader must recover as many
# messages as `boomsim info` does.
"$bin" simulate --config config/paper-ex1-nu100.toml --set solver.duration=1000.0 \
  --out "$work/killed.mcap" >/dev/null 2>&1 &
pid=$!
for _ in $(seq 1 1200); do
  size=$(stat -c %s "$work/killed.mcap" 2>/dev/null || echo 0)
  [ "$size" -gt 3000000 ] && break
  sleep 0.1
done
kill -9 "$pid"
wait "$pid" || true
recovered=$("$bin" info --no-config "$work/killed.mcap" 2>/dev/null | sed -n 's/^messages: *\([0-9]*\) on.*/\1/p')
"$venv/bin/python" tests/external_readers.py --recover "$work/killed.mcap" "$recovered"
