#!/usr/bin/env bash
# Minimize a target's corpus (fuzz/corpus/TARGET plus the committed one) with
# cargo fuzz cmin and make the result the committed regression corpus,
# DATA/corpus/TARGET (DATA: fuzz/targets.sh; files named by their SHA-1).
#   fuzz/cmin.sh TARGET
set -euo pipefail
cd "$(dirname "$0")/.."
target=$1
source fuzz/targets.sh
committed=$data/corpus/$target
work=fuzz/corpus/$target
mkdir -p "$work" "$committed"
cp -n "$committed"/* "$work"/ 2>/dev/null || true
# Edge coverage only (no hit counters): one input per path, not per count.
cargo +nightly fuzz cmin "$target" "$work" -- -max_len="$max_len" -use_counters=0
rm -rf "$committed"
mkdir -p "$committed"
cp "$work"/* "$committed"/
echo "$(ls "$committed" | wc -l) files, $(du -sh "$committed" | cut -f1) in $committed"
