#!/usr/bin/env bash
# Batch rectification throughput and peak memory (decode and writing included), 1 and 2 threads,
# at 1280x960 (examples/sim/rectify-accuracy.json, 26 frames) and 4000x3000
# (examples/sim/rectify-12mp.json, 3 frames).
#   bench/rectify_speed.sh [build-dir] [scratch-dir]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
scratch=${2:-$(mktemp -d)}
mkdir -p "$scratch"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
for set in rectify-accuracy rectify-12mp; do
  [[ -f "$scratch/$set/journal.jsonl" ]] || "$build/btfkit" sim --config "$root/examples/sim/$set.json" --out "$scratch/$set" -q >/dev/null
  frames=$(wc -l <"$scratch/$set/journal.jsonl")
  for threads in 1 2; do
    rm -rf "$scratch/$set-out"
    /usr/bin/time -f "%e %M" -o "$scratch/time" "$build/btfkit" rectify "$scratch/$set" --out "$scratch/$set-out" \
      --threads "$threads" -q >/dev/null
    read -r seconds peak_kib <"$scratch/time"
    echo "$set, threads $threads: $frames images in $seconds s ($(echo "$frames / $seconds" | bc -l | xargs printf '%.2f') images/s), peak RSS $((peak_kib / 1024)) MiB"
  done
done
