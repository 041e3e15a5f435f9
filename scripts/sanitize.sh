#!/usr/bin/env bash
# btfkit's tests under the sanitizers, built by clang with asserts kept (docs/fuzzing.md):
#   scripts/sanitize.sh [address] [ctest args]  AddressSanitizer + UndefinedBehaviorSanitizer, in
#       build-sanitize/: every test suite, and the libFuzzer targets (tests/fuzz/), each for
#       BTFKIT_FUZZ_SECONDS (default 20) from its seed corpus.
#   scripts/sanitize.sh thread [ctest args]     ThreadSanitizer, in build-tsan/: the suites whose
#       code runs threads of its own (capture session, rectify batch, parallel_for, the
#       renderer's frames, the assembly of the data tensor).
# BTFKIT_SANITIZE_TARGETS builds only those targets (then pass the matching -R). Arguments go to
# ctest (e.g. -R core:). Any report fails the test that met it.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$root/scripts/sanitizer-build.sh"
mode=address
if [[ "${1:-}" == address || "${1:-}" == thread ]]; then mode=$1; shift; fi
"$root/scripts/install-deps.sh"
if [[ $mode == thread ]]; then
  BTFKIT_SANITIZE_TARGETS=${BTFKIT_SANITIZE_TARGETS:-test_core test_acquisition test_rectify test_render test_model}
  set -- -R "^(acquisition:|core:parallel|rectify:(batch|cameras that differ)|render:(a plane seen head-on|a mesh of two)|model:BTF assembly in parallel)" "$@"
fi
# shellcheck disable=SC2086  # a list of target names
sanitizer_build "$mode" ${BTFKIT_SANITIZE_TARGETS:-}
cd "$build"
ctest --output-on-failure -j "${BTFKIT_JOBS:-2}" "$@"
