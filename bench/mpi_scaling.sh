#!/usr/bin/env bash
# The MPI build's scaling on this machine (docs/benchmarks.md): one process against mpirun -np 2,
# one thread each, on a synthetic .btf that decodes to the UBO2003 size (5.2 GB; each process
# decodes only its slab of texel rows): bench/mpi_scaling.sh [DIR] [RANKS]
# (defaults /tmp/btfkit-mpi, 0,16,16). Needs a release build with btfkit-mpi (scripts/build.sh).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
dir=${1:-/tmp/btfkit-mpi} ranks=${2:-0,16,16}
mkdir -p "$dir"
[[ -f $dir/u.btf ]] || "$root/build/bench/make_ubo_btf" "$dir/u.btf"
[[ $(id -u) -eq 0 ]] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
echo "== $(date -u +%F) $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $(mpirun --version | head -1)"
report() {
  /usr/bin/python3 -c "
import json; j = json.load(open('$1'))
print('   %d process(es): build %.2f s (its own clock), error %.6f, peak RSS of the first %.0f MiB' %
      (j['memory']['processes'], j['seconds']['total'], j['relative_error'], j['memory']['peak_rss_bytes'] / 2**20))"
}
for run in 1 2; do
  echo "== run $run"
  "$root/build/btfkit" build "$dir/u.btf" --out "$dir/one.btfm" --ranks "$ranks" --threads 1 --out-of-core -q --json >"$dir/one.json"
  report "$dir/one.json"
  mpirun -np 2 "$root/build/btfkit-mpi" build "$dir/u.btf" --out "$dir/two.btfm" --ranks "$ranks" --threads 1 -q --json >"$dir/two.json"
  report "$dir/two.json"
done
