#!/usr/bin/env bash
# Quick start, second command: install what is missing, build, and run the whole test suite
# (release build, GCC; under CI=true warnings are errors). Then the whole suite again under
# AddressSanitizer + UndefinedBehaviorSanitizer with asserts kept (but the [heavy] accuracy
# tests), with the five fuzz targets (20 s each), and the threaded suites (capture session,
# rectify batch, parallel_for, renderer, the tensor's assembly) under ThreadSanitizer
# (docs/fuzzing.md). Arguments go to the release ctest (e.g. -R core:).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
(cd "$root/build" && ctest --output-on-failure -j "${BTFKIT_JOBS:-2}" "$@")
"$root/scripts/sanitize.sh" address
"$root/scripts/sanitize.sh" thread
