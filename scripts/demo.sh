#!/usr/bin/env bash
# Quick start, first command: install what is missing, build, and run the demo pipeline on the
# simulated rig. Output goes to demo/ (or $BTFKIT_DEMO_DIR).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" btfkit
out=${BTFKIT_DEMO_DIR:-$root/demo}
btfkit="$root/build/btfkit"
rm -rf "$out/session" "$out/rectified" "$out/model.btfm"
"$btfkit" sim --config "$root/examples/sim/demo.json" --out "$out/session"
"$btfkit" info "$out/session"
"$btfkit" rectify "$out/session" --out "$out/rectified"
"$btfkit" build "$out/rectified" --out "$out/model.btfm" --ranks 0,12,8
"$btfkit" eval "$out/model.btfm" "$out/rectified"
