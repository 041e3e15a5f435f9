#!/usr/bin/env bash
# The model build at the UBO2003 size, btfkit and the numpy reference one after the other in the
# same session (docs/benchmarks.md): bench/model_speed.sh [illum_rank view_rank]
# Needs a release build (scripts/build.sh) and Debian's python3-numpy; each run holds 5.2 GB.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
rl=${1:-16} rv=${2:-16}
echo "== $(date -u +%F) $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE:-(unset: detected)}"
echo "== btfkit: build/bench/bench_model $rl $rv sthosvd"
"$root/build/bench/bench_model" "$rl" "$rv" sthosvd
echo "== numpy $(/usr/bin/python3 -c 'import numpy; print(numpy.__version__)'): bench/model_numpy.py $rl $rv"
/usr/bin/python3 "$root/bench/model_numpy.py" "$rl" "$rv"
echo "== numpy, both Grams of D (the reference issue 14 measured): bench/model_numpy.py $rl $rv --both-grams"
/usr/bin/python3 "$root/bench/model_numpy.py" "$rl" "$rv" --both-grams
