#!/usr/bin/env bash
# Regenerates the recorded fixtures in tests/data/ with the current solver.
# Run from anywhere: bash tests/data/regenerate.sh
# paper-ex1-nu100.mcap: the paper's example 1 (nu^2 = 100, released at full
# length), 0.2 s of simulated time, every 10th step recorded, in 64 KiB
# chunks so that the file has several (tests cut it between chunks).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
cargo run --quiet --no-default-features --bin boomsim -- \
  simulate --config config/paper-ex1-nu100.toml --record-every 10 --chunk-size 65536 \
  --out tests/data/paper-ex1-nu100.mcap
cargo run --quiet --no-default-features --bin boomsim -- \
  info --no-config tests/data/paper-ex1-nu100.mcap
