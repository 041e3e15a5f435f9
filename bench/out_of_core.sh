#!/usr/bin/env bash
# The out-of-core build of a Bonn folder at the UBO2003 size (81 x 81 textures of 256 x 256 RGB,
# uncompressed float EXR: 5.2 GB) under a memory limit, beside the time to read the folder from
# disk (docs/benchmarks.md): bench/out_of_core.sh [DIR] [LIMIT] [RANKS]
# (defaults /tmp/btfkit-ooc, 2G, 0,16,16). Needs a release build (scripts/build.sh) and 11 GB of
# disk in DIR (the folder, and the build's scratch file beside the model). As root the page cache
# is dropped before each timed read, so every read is from the disk.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
dir=${1:-/tmp/btfkit-ooc} limit=${2:-2G} ranks=${3:-0,16,16}
mkdir -p "$dir"
[[ -d $dir/bonn ]] || "$root/build/bench/make_bonn_folder" "$dir/bonn"
cold() {
  sync
  if ! echo 3 >/proc/sys/vm/drop_caches 2>/dev/null; then echo "   (the page cache could not be dropped: warm reads)"; fi
}
echo "== $(date -u +%F) $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, $(free -g | awk '/^Mem:/ {print $2}') GiB"
echo "== the folder: $(find "$dir/bonn" -name '*.exr' | wc -l) files, $(du -sb "$dir/bonn" | cut -f1) bytes"
cold
start=$(date +%s.%N)
find "$dir/bonn" -name '*.exr' -print0 | xargs -0 cat >/dev/null
read_s=$(echo "$(date +%s.%N) - $start" | bc)
echo "== one sequential read from disk: ${read_s} s (twice: $(echo "2 * $read_s" | bc) s)"
cold
echo "== btfkit build --ranks $ranks --memory-limit $limit (out of core)"
/usr/bin/time -f "   elapsed %e s, peak RSS %M KiB" "$root/build/btfkit" build "$dir/bonn" --out "$dir/model.btfm" \
  --ranks "$ranks" --memory-limit "$limit" --json -q >"$dir/build.json"
/usr/bin/python3 -c "
import json; j = json.load(open('$dir/build.json'))
print('   out of core:', j['memory']['out_of_core'], ' block rows:', j['memory']['block_rows'],
      ' peak RSS (its own count): %.0f MiB' % (j['memory']['peak_rss_bytes'] / 2**20),
      ' load %.1f s, total %.1f s' % (j['seconds']['load'], j['seconds']['total']), ' error %.5f' % j['relative_error'])"
