#!/usr/bin/env bash
# A boomsim parameter sweep as a Slurm job array: each array task runs one
# shard (`--shard env` reads SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and
# SLURM_ARRAY_TASK_COUNT), all writing into one shared directory; no two
# shards write the same file (case-NNNNN.mcap per case,
# summary-shard-I-of-N.csv and sweep-shard-I-of-N.json per shard).
#
#   sbatch deploy/slurm/sweep.sbatch
#   # when the array is done (or: sbatch --dependency=afterany:JOBID ...):
#   boomsim sweep merge /shared/sweep      # -> /shared/sweep/summary.csv,
#                                          #    names missing and failed cases
#
# A shard that failed or was killed leaves no summary (summaries are written
# whole at the end); rerun it alone with `--shard I/N`, or resubmit that
# array index (`sbatch --array=I ...`), then merge again.
#
# Submit from the repository (the job runs in the submit directory, where
# config/ is). Adjust the array size, the resources, the sweep and SWEEP_OUT to your
# cluster; boomsim must be on PATH (e.g. `cargo install --path .`).
#SBATCH --job-name=boomsim-sweep
#SBATCH --array=0-15
#SBATCH --cpus-per-task=4
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=boomsim-sweep-%A-%a.log
set -euo pipefail

SWEEP_OUT="${SWEEP_OUT:-/shared/sweep}"
# Each case runs on one core; rayon uses the task's cores for several.
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"

exec boomsim sweep \
  --config config/paper-ex1-nu100.toml \
  --vary deployment.speed=0.5:3.0:64 \
  --vary solver.elements=6:24:4 \
  --out "$SWEEP_OUT" \
  --shard env
