#!/usr/bin/env bash
# Runs btfkit's libFuzzer targets long (docs/fuzzing.md): scripts/fuzz.sh [SECONDS] [TARGET...]
# runs each target (default: all five) for SECONDS (default 3600) from its seed corpus and what
# earlier runs found (build-sanitize/tests/fuzz/corpus/), with both cores (-fork=JOBS), then
# prints how many inputs it executed. A finding stops the target and leaves crash-*, leak-*,
# oom-* or timeout-* in build-sanitize/tests/fuzz/findings/; reproduce with
#   build-sanitize/tests/fuzz/fuzz_TARGET FILE
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
seconds=${1:-3600}
[[ $# -gt 0 ]] && shift
targets=("$@")
((${#targets[@]})) || targets=(model_file json_readers image_decode zip_archive ubo_btf)
source "$root/scripts/sanitizer-build.sh"
"$root/scripts/install-deps.sh"
build_targets=()
for t in "${targets[@]}"; do build_targets+=("fuzz_$t"); done
sanitizer_build address "${build_targets[@]}"
findings=$build/tests/fuzz/findings
mkdir -p "$findings"
for t in "${targets[@]}"; do
  corpus=$build/tests/fuzz/corpus/$t
  mkdir -p "$corpus"
  log=$build/tests/fuzz/$t.log
  echo "fuzz: $t for ${seconds} s (log: $log)" >&2
  status=0
  "$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
    -fork="${BTFKIT_JOBS:-2}" -artifact_prefix="$findings/$t-" "$corpus" "$root/tests/fuzz/corpus/$t" >"$log" 2>&1 || status=$?
  # -fork prints "#N ... exec/s" lines; without it the final stats say stat::number_of_executed_units.
  execs=$(grep -oE 'stat::number_of_executed_units: [0-9]+' "$log" | tail -1 | grep -oE '[0-9]+$' ||
          grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#')
  if ((status == 0)); then
    echo "fuzz: $t: ${execs:-?} executions in ${seconds} s, no finding" >&2
  else
    echo "fuzz: $t: FINDING after ${execs:-?} executions (exit $status); see $log and $findings" >&2
    exit "$status"
  fi
done
