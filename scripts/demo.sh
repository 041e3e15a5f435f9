#!/usr/bin/env bash
# Quick start, first command: install what is missing, build, and run the demo pipeline on the
# simulated rig. Output goes to demo/ (or $BTFKIT_DEMO_DIR).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" btfkit
out=${BTFKIT_DEMO_DIR:-$root/demo}
btfkit="$root/build/btfkit"
rm -rf "$out/calibration" "$out/camera.json" "$out/camera.residuals.svg" "$out/session" "$out/rectified" \
  "$out/model.btfm" "$out/novel-session" "$out/novel-rectified" "$out/render"
# Calibrating a camera: 20 simulated photos of an AprilTag grid through a lens with k1 = -0.25,
# then btfkit's calibration with its uncertainty, cross-validation and OpenCV's answer beside it
# (the truth is in demo/calibration/truth.json).
"$btfkit" sim --config "$root/examples/sim/calibration.json" --out "$out/calibration" -q
"$btfkit" calibrate camera --images "$out/calibration/photos" --board "$out/calibration/board.json" \
  --out "$out/camera.json" -q
"$btfkit" capture --rig "$root/examples/rigs/sim-rig.json" --out "$out/session"
"$btfkit" info "$out/session"
"$btfkit" rectify "$out/session" --out "$out/rectified"
"$btfkit" build "$out/rectified" --out "$out/model.btfm" --ranks 0,12,8
# A second, small capture of the same material at directions between the demo's: the model's
# predictions of those images are the eval's "new directions" row.
"$btfkit" sim --config "$root/examples/sim/demo-novel.json" --out "$out/novel-session" -q
"$btfkit" rectify "$out/novel-session" --out "$out/novel-rectified" -q
"$btfkit" eval "$out/model.btfm" "$out/rectified" --novel "$out/novel-rectified"
# The model on geometry: the plane with the light going round it (frames and a video), the
# cylinder and the sphere with the texture tiled over them, and the example mesh (with shadows).
render() { "$btfkit" render "$out/model.btfm" --exposure 2 -q "$@"; }
render --geometry plane --out "$out/render/plane" --frames 24 --orbit light --video "$out/render/plane/orbit.mp4"
render --geometry cylinder --out "$out/render/cylinder" --tile 3,1 --camera 70,-90 --light-dir 60,-60 --frames 24
render --geometry sphere --out "$out/render/sphere" --tile 4,2 --camera 70,-90 --light-dir 60,-60
render --geometry "$root/examples/meshes/torus.obj" --out "$out/render/torus" --camera 50,-90
# The page that shows it all: open demo/report/index.html in a browser.
"$btfkit" report "$out" -q
