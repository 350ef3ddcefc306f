#!/usr/bin/env bash
# The test of docs/cluster.sbatch recorded in docs/cluster.md, on the
# single-node Slurm of docs/slurm_localhost.sh: a 4-member restructuring
# ensemble over a 2-task array with a 1-minute limit, so that Slurm stops
# both tasks mid-member; submitted again, they finish; the members equal a
# one-machine run of the same ensemble, byte for byte.
#     docs/slurm_localhost.sh && docs/cluster_test.sh [WORKDIR]
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$(mktemp -d)}
mkdir -p "$work"
cd "$work"
export SOOT=${SOOT:-$repo/target/release/soot}
export OUT=$work/array SEEDS=1-4
export ARGS="restructure --n 150 --duration 1.2e-8 --dt 5e-15 --checkpoint-every 200000"
wait_for() { while squeue -h -j "$1" 2>/dev/null | grep -q .; do sleep 2; done; }
echo "== first submission (time limit 1 min)"
job=$(sbatch --parsable --array=0-1 --time=1 --output="$work/slurm-%A_%a.out" "$repo/docs/cluster.sbatch")
wait_for "$job"
sacct -j "$job" -n -o JobID,State,ExitCode 2>/dev/null || true
for f in "$work"/slurm-"$job"_*.out; do echo "-- $f"; cat "$f"; done
"$SOOT" ensemble "$OUT" || true
echo "== second submission"
job=$(sbatch --parsable --array=0-1 --time=10 --output="$work/slurm-%A_%a.out" "$repo/docs/cluster.sbatch")
wait_for "$job"
for f in "$work"/slurm-"$job"_*.out; do echo "-- $f"; cat "$f"; done
"$SOOT" ensemble "$OUT"
echo "== the same ensemble on one machine"
# shellcheck disable=SC2086
"$SOOT" $ARGS --seeds "$SEEDS" --quiet --out "$work/one" > /dev/null
same=yes
for s in 1 2 3 4; do
    for f in timeseries.csv final.csv initial.csv config.toml; do
        cmp -s "$OUT/seed-$s/$f" "$work/one/seed-$s/$f" || { echo "DIFFERS: seed-$s/$f"; same=no; }
    done
done
cmp -s "$OUT/ensemble.csv" "$work/one/ensemble.csv" || { echo "DIFFERS: ensemble.csv"; same=no; }
echo "members and ensemble.csv byte for byte equal to the one-machine run: $same"
