#!/usr/bin/env bash
# Regenerates the recorded fixtures in tests/data/ with the current solver.
# Run from anywhere: bash tests/data/regenerate.sh
# A deliberate solver change that moves the numbers: run this, check that
# `cargo test --test replay` passes again, and say in the commit why the
# numbers moved (`boomsim replay --check --tolerance 1 OLD.mcap` before
# regenerating prints by how much each quantity moved).
#
# Chunks are closed by the run (its size and element-steps), not the clock,
# so a regenerated file is the same bytes unless the solver or recorder changed.
# paper-ex1-nu100.mcap: the paper's example 1 (nu^2 = 100, released at full
# length at t = 0.114 s, then free flight), 0.2 s of simulated time, every
# 10th step recorded, in 64 KiB chunks so that the file has several (tests
# cut it between chunks).
# Golden runs replayed bit for bit by tests/replay.rs:
# paper-ex1-nu20.mcap: example 1 at the lowest speed (nu^2 = 20), 0.35 s,
#   released at 0.255 s.
# release-free-flight.mcap: example 1 at nu^2 = 50, released at t = 0.16 s
#   and flying free to 0.4 s.
# stop-and-retract.mcap: the default strip (12 elements) commanded to full
#   speed, stopped at 1.0 s, retracted at 1.5 s until it brakes to a stop at
#   its minimum length.
# release-free-flight-before-3d.mcap is not remade here: it is
#   release-free-flight.mcap as the build before BoomState's 3-D fields
#   (z, qw..qz, the lateral resultants, numerical_dissipation) recorded it,
#   kept so that tests/wire_older_recordings.rs reads a real older layout.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
boomsim() { cargo run --quiet --no-default-features --bin boomsim -- "$@"; }
boomsim simulate --config config/paper-ex1-nu100.toml --record-every 10 --chunk-size 65536 \
  --out tests/data/paper-ex1-nu100.mcap
boomsim simulate --config config/paper-ex1-nu20.toml --record-every 20 --chunk-size 65536 \
  --out tests/data/paper-ex1-nu20.mcap
boomsim simulate --config config/paper-ex1-nu50.toml --set solver.duration=0.4 \
  --record-interval 0.005 --chunk-size 65536 --out tests/data/release-free-flight.mcap
boomsim simulate --set solver.elements=12 --set solver.duration=3.5 \
  --command 0=0.2 --command 1.0=0 --command 1.5=-0.2 \
  --record-interval 0.05 --chunk-size 65536 --out tests/data/stop-and-retract.mcap
for f in paper-ex1-nu100 paper-ex1-nu20 release-free-flight stop-and-retract; do
  boomsim info --no-config "tests/data/$f.mcap"
  boomsim replay --check "tests/data/$f.mcap"
done
