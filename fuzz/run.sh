#!/usr/bin/env bash
# Fuzz one target for a while, one process, from the committed inputs.
#   fuzz/run.sh TARGET [SECONDS [MORE LIBFUZZER FLAGS]]   (default 600 s)
# New inputs go to fuzz/corpus/TARGET (not committed); crashes, hangs and
# excessive allocations to fuzz/artifacts/TARGET. docs/fuzzing.md says how
# to turn either into committed regression inputs.
set -euo pipefail
cd "$(dirname "$0")/.."
target=$1
seconds=${2:-600}
shift $(($# < 2 ? $# : 2))
source fuzz/targets.sh
mkdir -p "fuzz/corpus/$target"
dirs=("fuzz/corpus/$target")
for d in seeds corpus regressions; do
    if [ -d "$data/$d/$target" ]; then dirs+=("$data/$d/$target"); fi
done
# Inputs of up to max_len bytes (fuzz/targets.sh); a hang is 10 s on one
# input; one allocation of 256 MB, or 2 GB resident, is excessive for such
# an input.
exec cargo +nightly fuzz run "$target" "${dirs[@]}" -- \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=256 \
    -max_len="$max_len" -print_final_stats=1 "$@"
