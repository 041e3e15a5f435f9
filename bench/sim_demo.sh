#!/usr/bin/env bash
# End-to-end figure for the demo capture: wall time, peak memory and disk use of
# `btfkit sim --config examples/sim/demo.json`, with 1 and 2 threads.
#   bench/sim_demo.sh [build-dir]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
for threads in 1 2; do
  rm -rf "$out/s"
  /usr/bin/time -f "%e %M" -o "$out/time" "$build/btfkit" sim --config "$root/examples/sim/demo.json" \
    --threads "$threads" --out "$out/s" -q >/dev/null
  read -r seconds peak_kib <"$out/time"
  frames=$(wc -l <"$out/s/journal.jsonl")
  echo "threads $threads: $frames frames in $seconds s ($(echo "$frames / $seconds" | bc -l | xargs printf '%.1f') frames/s)," \
       "peak RSS $((peak_kib / 1024)) MiB, on disk $(du -sm "$out/s" | cut -f1) MiB"
done
