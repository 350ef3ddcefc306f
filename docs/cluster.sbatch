#!/usr/bin/env bash
# A soot ensemble as a Slurm job array: each of the M tasks runs its share
# of the --seeds list (--member-of K/M: the members at positions K, K + M,
# ...) into one shared directory. Submit:
#     sbatch --array=0-7 docs/cluster.sbatch             # M = 8 tasks
# A task stopped at its time limit (SIGTERM) pauses its running member with
# a checkpoint (exit code 130); submit the same command again and every task
# keeps its complete members and resumes the paused one. At any time:
#     soot ensemble "$OUT"                                # statistics of what is complete
# Settings through the environment: SOOT (the binary), OUT (the shared
# directory), SEEDS, ARGS (the scene and its flags, the same for every task).
#SBATCH --job-name=soot-ensemble
#SBATCH --array=0-7
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
SOOT=${SOOT:-soot}
OUT=${OUT:-$PWD/runs/ensemble}
SEEDS=${SEEDS:-1-200}
ARGS=${ARGS:-restructure --necking 0.7 --checkpoint-every 1000000}
M=$(( SLURM_ARRAY_TASK_MAX - SLURM_ARRAY_TASK_MIN + 1 ))
K=$(( SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN ))
# exec: soot receives Slurm's SIGTERM itself and pauses.
# shellcheck disable=SC2086 # ARGS is a list of words
exec "$SOOT" $ARGS --seeds "$SEEDS" --member-of "$K/$M" --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet --out "$OUT"
