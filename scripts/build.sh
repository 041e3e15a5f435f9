#!/usr/bin/env bash
# Configures and builds btfkit into build/ (Release, Ninja, two jobs: this machine has two cores).
# Under CI (CI=true) warnings are errors. Arguments are build targets (default: everything).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
werror=OFF
if [[ "${CI:-}" == "true" ]]; then werror=ON; fi
cmake -S "$root" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DBTFKIT_WERROR=$werror >/dev/null
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build "$root/build" -j "${BTFKIT_JOBS:-2}" "${targets[@]}"
