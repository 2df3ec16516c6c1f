#!/bin/bash
# flarerig synth as a Slurm array: task i of N writes shard i/N into OUT (items k with k mod N == i; item k
# depends only on (seed, k)), then one `flarerig synth merge OUT` joins them into the manifest of one
# unsharded run. The same script runs on a lab cluster and in `./run.sh test-cluster`.
#
#   sbatch --array=0-49 scripts/synth_array.sbatch OUT --backgrounds bg/ --scattering catalog:/data/rig \
#          --reflective sim --variant mrp --count 50000 --seed 7
#   flarerig synth merge OUT        # after the array has finished (sbatch --wait, or a dependent job)
#
# FLARERIG: the flarerig binary (default: flarerig on PATH). Every task needs OUT and the inputs on a
# filesystem all nodes share; a task that dies is re-run by submitting the same index again (done items
# are skipped).
#SBATCH --job-name=flarerig-synth
#SBATCH --cpus-per-task=1
set -euo pipefail
out=$1
shift
: "${SLURM_ARRAY_TASK_ID:?run this with sbatch --array=0-(N-1)}"
exec "${FLARERIG:-flarerig}" synth "$@" --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --out "$out" --quiet
