# Sourced by scripts/sanitize.sh and scripts/fuzz.sh: sanitizer_build MODE [TARGET...] configures
# the sanitizer tree of MODE (address: build-sanitize/, ASan + UBSan and the libFuzzer targets;
# thread: build-tsan/, TSan) with clang, asserts kept (RelWithDebInfo at -O2, without NDEBUG),
# builds TARGETs (all when none), sets $build to the tree and exports the sanitizers' options.
# Under CI=true warnings are errors. btfkit-mpi is not built there (BTFKIT_MPI=OFF): Open MPI is
# not instrumented, and the release tree runs the MPI test.
sanitizer_build() {
  local mode=$1
  shift
  local root
  root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
  local werror=OFF
  [[ "${CI:-}" == "true" ]] && werror=ON
  local common=(-G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only"
                -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DBTFKIT_BUILD_BENCH=OFF -DBTFKIT_MPI=OFF -DBTFKIT_WERROR=$werror)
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
    export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$root/scripts/tsan-suppressions.txt"
  fi
  local targets=()
  for t in "$@"; do targets+=(--target "$t"); done
  cmake --build "$build" -j "${BTFKIT_JOBS:-2}" "${targets[@]}"
}
