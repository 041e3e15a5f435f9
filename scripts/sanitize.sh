#!/usr/bin/env bash
# btfkit's tests under the sanitizers, built by clang with asserts kept (RelWithDebInfo at -O2,
# without NDEBUG; docs/fuzzing.md):
#   scripts/sanitize.sh [address] [ctest args]  AddressSanitizer + UndefinedBehaviorSanitizer, in
#       build-sanitize/: every test suite, and the libFuzzer targets (tests/fuzz/), each for
#       BTFKIT_FUZZ_SECONDS (default 20) from its seed corpus.
#   scripts/sanitize.sh thread [ctest args]     ThreadSanitizer, in build-tsan/: the suites whose
#       code runs threads of its own (capture session, rectify batch, parallel_for).
# BTFKIT_SANITIZE_TARGETS builds only those targets (then pass the matching -R). Arguments go to
# ctest (e.g. -R core:). Any report fails the test that met it.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
mode=address
if [[ "${1:-}" == address || "${1:-}" == thread ]]; then mode=$1; shift; fi
"$root/scripts/install-deps.sh"
werror=OFF
if [[ "${CI:-}" == "true" ]]; then werror=ON; fi
common=(-G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only"
        -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DBTFKIT_BUILD_BENCH=OFF -DBTFKIT_WERROR=$werror)
jobs=${BTFKIT_JOBS:-2}
targets=()
if [[ $mode == address ]]; then
  build=$root/build-sanitize
  cmake -S "$root" -B "$build" "${common[@]}" -DBTFKIT_SANITIZE=address -DBTFKIT_FUZZ=ON \
    -DBTFKIT_FUZZ_SECONDS="${BTFKIT_FUZZ_SECONDS:-20}" >/dev/null
  # Leaks are reported too (but for the libraries' own, scripts/lsan-suppressions.txt).
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  export LSAN_OPTIONS=suppressions=$root/scripts/lsan-suppressions.txt
else
  build=$root/build-tsan
  cmake -S "$root" -B "$build" "${common[@]}" -DBTFKIT_SANITIZE=thread >/dev/null
  BTFKIT_SANITIZE_TARGETS=${BTFKIT_SANITIZE_TARGETS:-test_core test_acquisition test_rectify}
  # Left out: under TSan a child's second raise()d stop signal never reaches its handler (the
  # child exits 3, not 143; without TSan it passes), a limit of the test there, not a race.
  set -- -R "^(acquisition:|core:parallel|rectify:(batch|cameras that differ))" -E "a second stop signal" "$@"
  export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$root/scripts/tsan-suppressions.txt"
fi
for t in ${BTFKIT_SANITIZE_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build" -j "$jobs" "${targets[@]}"
cd "$build"
ctest --output-on-failure -j "$jobs" "$@"
