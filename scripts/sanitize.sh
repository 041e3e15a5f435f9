#!/usr/bin/env bash
# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer, asserts kept
# (RelWithDebInfo without NDEBUG), in build-sanitize/. Arguments go to ctest (e.g. -R core:);
# BTFKIT_SANITIZE_TARGETS="test_core test_model" builds only those (then also pass -R "^(core|model):").
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/install-deps.sh"
cmake -S "$root" -B "$root/build-sanitize" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DBTFKIT_SANITIZE=ON -DBTFKIT_BUILD_BENCH=OFF >/dev/null
targets=()
for t in ${BTFKIT_SANITIZE_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$root/build-sanitize" -j "${BTFKIT_JOBS:-2}" "${targets[@]}"
cd "$root/build-sanitize"
# Leaks are reported too (but for the libraries' own, scripts/lsan-suppressions.txt); a test that
# reports anything fails.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$root/scripts/lsan-suppressions.txt
ctest --output-on-failure -j "${BTFKIT_JOBS:-2}" "$@"
