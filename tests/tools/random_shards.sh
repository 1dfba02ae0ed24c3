#!/bin/sh
# The random suite run as 4 shards through GNU parallel, merged, gives
# exactly the unsharded run's summary files (summary.json with its "random"
# block, summary.md, summary.html) and the same generated worlds.
# Usage: random_shards.sh WHEELSIGHT_BINARY SCRATCH_DIR
set -eu
bin=$1
out=$2
if [ ! -x "$bin" ]; then
  # A build of a subset of the targets (make test-asan ASAN_TARGETS=...) has no wheelsight program.
  echo "SKIP: $bin is not built"
  exit 77
fi
if ! command -v parallel >/dev/null 2>&1; then
  echo "SKIP: GNU parallel is not installed (make deps installs the Debian package 'parallel')"
  exit 77
fi
rm -rf "$out"
mkdir -p "$out"
common="--random 5 --random-first 300 --sensors ideal,kinect_v1 --frames 3 --no-reports --no-sequences -q"
"$bin" suite $common --out "$out/whole" >/dev/null
parallel --will-cite --halt now,fail=1 -j 4 "$bin suite $common --shard {}/4 --out $out/shard{} >/dev/null" ::: 1 2 3 4
"$bin" merge "$out/shard1" "$out/shard2" "$out/shard3" "$out/shard4" --out "$out/merged" >/dev/null
for f in summary.json summary.md summary.html; do
  cmp "$out/whole/$f" "$out/merged/$f"
done
for f in "$out"/whole/scenes/*; do
  cmp "$f" "$out/merged/scenes/$(basename "$f")"
done
n=$(ls "$out/merged/jobs" | wc -l)
[ "$n" -eq 10 ] || { echo "expected 10 merged jobs, found $n"; exit 1; }
echo "4 shards through GNU parallel merge into the unsharded bytes ($n jobs)"
