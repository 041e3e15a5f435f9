#!/usr/bin/env bash
# Camera calibration time and peak memory for 20 photos (corner detection twice, the bundle
# adjustment, the covariance, cross-validation and OpenCV's calibrateCamera included), at
# 1280x960 (examples/sim/calibration.json, an AprilTag grid, and calibration-chessboard.json) and
# at 4000x3000 (the tag grid capture scaled to 12 MP), with 2 threads and with 1.
#   bench/calibration_speed.sh [build-dir] [scratch-dir]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
scratch=${2:-$(mktemp -d)}
mkdir -p "$scratch"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(date -u +%F)"
# 12 MP: the example's camera with the image 3.125 times as wide and the focal length with it.
python3 - "$root/examples/sim/calibration.json" "$scratch/calibration-12mp.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["camera"].update(width=4000, height=3000, focal_px=c["camera"]["focal_px"] * 3.125)
json.dump(c, open(sys.argv[2], "w"), indent=1)
PY
for set in calibration calibration-chessboard calibration-12mp; do
  config="$root/examples/sim/$set.json"
  [[ -f "$config" ]] || config="$scratch/$set.json"
  if [[ ! -f "$scratch/$set/truth.json" ]]; then
    rm -rf "$scratch/$set"
    /usr/bin/time -f "%e" -o "$scratch/time" "$build/btfkit" sim --config "$config" --out "$scratch/$set" -q >/dev/null
    echo "$set: rendered 20 photos in $(cat "$scratch/time") s"
  fi
  for threads in 2 1; do
    /usr/bin/time -f "%e %M" -o "$scratch/time" "$build/btfkit" calibrate camera --images "$scratch/$set/photos" \
      --board "$scratch/$set/board.json" --out "$scratch/$set-camera.json" --threads "$threads" -q >/dev/null
    read -r seconds peak_kib <"$scratch/time"
    echo "$set, threads $threads: calibrated from 20 photos in $seconds s, peak RSS $((peak_kib / 1024)) MiB"
  done
done
