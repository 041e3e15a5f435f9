#!/usr/bin/env bash
# Quick start, second command: install what is missing, build, and run the whole test suite
# (release build, GCC; under CI=true warnings are errors). Then, in CI's time, the sanitizers on
# the parts that read outside files or run threads of their own (docs/fuzzing.md): the core,
# model and acquisition suites and the four fuzz targets (20 s each) under AddressSanitizer +
# UndefinedBehaviorSanitizer, the capture session and parallel_for under ThreadSanitizer.
# scripts/sanitize.sh runs every suite under ASan + UBSan (about an hour on two cores).
# Arguments go to the release ctest (e.g. -R core:).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
(cd "$root/build" && ctest --output-on-failure -j "${BTFKIT_JOBS:-2}" "$@")
BTFKIT_SANITIZE_TARGETS="test_core test_model test_acquisition fuzz_model_file fuzz_json_readers fuzz_image_decode fuzz_zip_archive" \
  "$root/scripts/sanitize.sh" address -R "^(core|model|acquisition|fuzz):"
BTFKIT_SANITIZE_TARGETS="test_core test_acquisition" "$root/scripts/sanitize.sh" thread
