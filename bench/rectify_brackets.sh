#!/usr/bin/env bash
# Rectification throughput of a bracketed session (3 exposures per LED, 1 dark frame per view and
# exposure: merged in the photo, rectified once per bracket) against the same rig with one
# exposure, in the same run: the demo's rig (12 cameras x 24 LEDs, 640x480) with a black level
# and dark current. Peak memory from /usr/bin/time.
#   bench/rectify_brackets.sh [build-dir] [scratch-dir]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
scratch=${2:-$(mktemp -d)}
mkdir -p "$scratch"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
sim='"material": {"name": "pebbles"}, "camera": {"width": 640, "height": 480},
  "sensor": {"black_level": 0.01, "dark_current_e_per_s": 50, "dark_current_spread": 0.5},
  "views": {"count": 12, "theta_max_deg": 60}, "lights": {"count": 24, "theta_max_deg": 75}'
echo "{\"name\": \"single\", \"sim\": {$sim}, \"plan\": {\"exposures_us\": [20000], \"dark_frames\": 1}}" >"$scratch/single.json"
echo "{\"name\": \"bracket\", \"sim\": {$sim}, \"plan\": {\"exposures_us\": [5000, 20000, 80000], \"dark_frames\": 1}}" >"$scratch/bracket.json"
for plan in single bracket; do
  [[ -f "$scratch/$plan/journal.jsonl" ]] || "$build/btfkit" capture --rig "$scratch/$plan.json" --out "$scratch/$plan" -q >/dev/null
  frames=$(wc -l <"$scratch/$plan/journal.jsonl")
  rm -rf "$scratch/$plan-out"
  /usr/bin/time -f "%e %M" -o "$scratch/time" "$build/btfkit" rectify "$scratch/$plan" --out "$scratch/$plan-out" -q >/dev/null
  read -r seconds peak_kib <"$scratch/time"
  textures=$(wc -l <"$scratch/$plan-out/records.jsonl")
  echo "$plan: $frames frames -> $textures textures in $seconds s ($(echo "$textures / $seconds" | bc -l | xargs printf '%.2f') textures/s, $(echo "$frames / $seconds" | bc -l | xargs printf '%.1f') frames/s), peak RSS $((peak_kib / 1024)) MiB"
done
