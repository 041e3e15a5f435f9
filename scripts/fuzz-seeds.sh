#!/usr/bin/env bash
# Regenerates tests/fuzz/corpus/, the fuzz targets' seeds (docs/fuzzing.md), from what btfkit
# itself writes for small simulated rigs: sessions, sets, models, cameras, radiometry, photos and
# zips, plus the example rig files and small UBO2014 .btf files. Needs build/btfkit and
# build/tests/test_input (scripts/build.sh), jq and zip. A few minutes; only for when a file format
# changes (the corpus is committed).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
b=$root/build/btfkit
for tool in "$b" jq zip; do command -v "$tool" >/dev/null || { echo "fuzz-seeds: needs $tool" >&2; exit 1; }; done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
out=$root/tests/fuzz/corpus
rm -rf "$out"
mkdir -p "$out"/{model_file,json_readers,image_decode,zip_archive,ubo_btf}

# json_readers seeds: the reader's index byte (tests/fuzz/fuzz_json_readers.cpp, kReaders), then
# its files joined by NUL.
seed() {
  local name=$1 index=$2
  shift 2
  {
    printf "\\x$(printf %02x "$index")"
    local first=1
    for f in "$@"; do
      ((first)) || printf '\0'
      first=0
      cat "$f"
    done
  } >"$out/json_readers/$name"
}

cd "$work"
cat >rig.json <<'JSON'
{"name": "seed rig", "sim": {"material": {"name": "pebbles"}, "noise_seed": 1,
  "camera": {"width": 480, "height": 360, "supersampling": 1},
  "sensor": {"black_level": 0.01},
  "views": {"count": 2, "theta_max_deg": 40},
  "lights": {"count": 3, "theta_max_deg": 60, "intensity_spread": 0.1},
  "truth": {"texels_per_mm": 1, "supersampling": 1}},
 "plan": {"exposures_us": [10000, 20000], "dark_frames": 1}}
JSON
"$b" capture --rig rig.json --out session -q
"$b" rectify session --out set --size 16 -q
"$b" build set --out model.btfm >/dev/null
cat >white.json <<'JSON'
{"name": "seed white", "sim": {"material": {"name": "white"}, "noise_seed": 2,
  "camera": {"width": 480, "height": 360, "supersampling": 1},
  "views": {"count": 2, "theta_max_deg": 40},
  "lights": {"count": 3, "theta_max_deg": 60},
  "truth": {"texels_per_mm": 1, "supersampling": 1}},
 "plan": {"exposures_us": [20000], "dark_frames": 1}}
JSON
"$b" capture --rig white.json --out white -q
"$b" calibrate radiometry session --white white --out radiometry.json -q
cat >calibration.json <<'JSON'
{"seed": 3, "camera": {"width": 640, "height": 480, "focal_px": 560, "supersampling": 1,
  "distortion": {"k1": -0.2, "k2": 0.05, "k3": 0, "p1": 0, "p2": 0}},
 "calibration": {"photos": 6, "target": "grid", "grid": {"columns": 6, "rows": 4, "tag_size_mm": 30, "gap_mm": 9}}}
JSON
"$b" sim --config calibration.json --out calib -q
"$b" calibrate camera --images calib/photos --board calib/board.json --out camera.json -q
jq -c '{format: "btfkit-lights", version: 1, frame: "sample",
        leds: [range(3) as $i | {led: $i, located: true, direction: [0, 0.6, 0.8], position_mm: [0, 180, 240]}]}' \
  -n >lights.json

seed session.json 0 session/session.json
seed board 1 session/board.json
seed camera 2 camera.json
seed radiometry 3 radiometry.json
seed session 4 session/session.json session/journal.jsonl session/board.json
seed set 5 set/manifest.json set/records.jsonl
seed truth 6 session/truth/truth.json session/truth/frames.jsonl
seed calibration-truth 7 calib/truth.json calib/board.json
cp "$root/examples/rigs/"{uvc-camera.json,dome8.lp,board.json} .
jq '.cameras[0].model_file = "camera.json" | .dome.lp_file = "lights.lp"' "$root/examples/rigs/uvc-gpio-dome.json" >rig-real.json
seed rig-real 8 rig-real.json uvc-camera.json board.json dome8.lp
seed rig-sim 8 "$root/examples/rigs/sim-rig.json"
seed lp 9 dome8.lp
seed lights 10 lights.json
seed sim-config 11 "$root/examples/sim/radiometry.json"
jq .calibration calibration.json >calibration-only.json
seed calibration-config 12 calibration-only.json

cp model.btfm "$out/model_file/tiny.btfm"

# image_decode seeds: the format's index byte (fuzz_image_decode.cpp, kNames: png jpg exr tif hdr ppm bmp).
image_seed() { { printf "\\x$(printf %02x "$2")"; cat "$1"; } >"$out/image_decode/$3"; }
photo=$(find session/frames -name '*.png' | sort | head -1)
texture=$(find set -name '*.exr' | sort | head -1)
oiiotool "$photo" --resize 64x48 -o small.png
image_seed small.png 0 small.png
image_seed "$texture" 2 texture.exr
oiiotool small.png -d half --compression zip -o small-zip.exr     # the OpenEXRCore path (core/exr_decode)
oiiotool small.png -d float --compression none -o small-raw.exr
image_seed small-zip.exr 2 small-zip.exr
image_seed small-raw.exr 2 small-raw.exr
oiiotool small.png -d uint8 -o small.jpg
oiiotool small.png -o small.tif
oiiotool small.png -d float -o small.hdr
oiiotool small.png -d uint8 -o small.ppm
oiiotool small.png -d uint8 -o small.bmp
image_seed small.jpg 1 small.jpg
image_seed small.tif 3 small.tif
image_seed small.hdr 4 small.hdr
image_seed small.ppm 5 small.ppm
image_seed small.bmp 6 small.bmp

# zip_archive seeds: a Bonn-named archive (stored and deflated) and the session's photos.
mkdir bonn
cp small.jpg "bonn/tl015 pl000 tv000 pv000.jpg"
cp small.jpg "bonn/tl030 pl090 tv015 pv000.jpg"
zip -q -0 "$out/zip_archive/bonn-stored.zip" bonn/*.jpg
zip -q -9 "$out/zip_archive/bonn-deflated.zip" bonn/*.jpg small.png
# ubo_btf seeds: small UBO2014 .btf files from the tests' writer (tests/support/ubo_btf_writer.hpp).
BTFKIT_FUZZ_SEED_DIR=$out/ubo_btf "$root/build/tests/test_input" "write the UBO2014 .btf fuzz seeds" >/dev/null
echo "fuzz-seeds: $(find "$out" -type f | wc -l) seeds, $(du -sh "$out" | cut -f1), in $out"
