#!/usr/bin/env bash
# Quick start, second command: install what is missing, build, and run the whole test suite.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure -j "${BTFKIT_JOBS:-2}" "$@"
