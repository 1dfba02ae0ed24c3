#!/usr/bin/env bash
# Runs each libFuzzer target for a bounded time (called by `make fuzz`).
#   fuzz/run_fuzz.sh BUILD_DIR SECONDS TARGET...
# Working corpora grow in BUILD_DIR/corpus/<target> (seeded from
# fuzz/corpus/<target>), findings land in BUILD_DIR/artifacts/<target>/,
# logs in BUILD_DIR/logs/<target>.log, and every run appends one line
# "date target seconds execs result" to BUILD_DIR/fuzz-totals.tsv (the
# cumulative figures in docs/hardening.md). Exits 1 if any target found
# something (crash, sanitizer report, leak, timeout, > 2 GB rss).
set -euo pipefail
build_dir=$1
seconds=$2
shift 2
src_dir="$(cd "$(dirname "$0")" && pwd)"
mkdir -p "$build_dir/corpus" "$build_dir/artifacts" "$build_dir/logs"
failed=()
for target in "$@"; do
  bin="$build_dir/fuzz/$target"
  [ -x "$bin" ] || { echo "fuzz: $bin missing (build fuzz_all first)"; exit 1; }
  corpus="$build_dir/corpus/$target"
  artifacts="$build_dir/artifacts/$target"
  log="$build_dir/logs/$target.log"
  mkdir -p "$corpus" "$artifacts"
  if [ -d "$src_dir/corpus/$target" ]; then cp -n "$src_dir/corpus/$target"/* "$corpus"/ 2>/dev/null || true; fi
  dict=()
  [ -f "$src_dir/dict/$target.dict" ] && dict=("-dict=$src_dir/dict/$target.dict")
  result=ok
  # -timeout: a single input taking > 25 s is a hang; -rss_limit_mb: > 2 GB is a finding;
  # -max_len: inputs up to 64 KB (the readers' interesting structure is in the first bytes).
  if ! "$bin" -max_total_time="$seconds" -timeout=25 -rss_limit_mb=2048 -max_len=65536 \
      -artifact_prefix="$artifacts/" -print_final_stats=1 "${dict[@]}" "$corpus" >"$log" 2>&1; then
    result=FINDING
    failed+=("$target")
  fi
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || true)
  [ -n "$execs" ] || execs=$(grep -o '^#[0-9]*' "$log" | tail -1 | tr -d '#' || true)
  [ -n "$execs" ] || execs=0
  printf '%s\t%s\t%s\t%s\t%s\n' "$(date -u +%FT%TZ)" "$target" "$seconds" "$execs" "$result" >>"$build_dir/fuzz-totals.tsv"
  total_s=$(awk -F'\t' -v t="$target" '$2 == t { s += $3 } END { print s + 0 }' "$build_dir/fuzz-totals.tsv")
  total_x=$(awk -F'\t' -v t="$target" '$2 == t { s += $4 } END { printf "%.0f", s }' "$build_dir/fuzz-totals.tsv")
  printf '%-24s %s: %10s execs in %ss (all runs: %s execs in %ss), corpus %s files\n' \
    "$target" "$result" "$execs" "$seconds" "$total_x" "$total_s" "$(ls "$corpus" | wc -l)"
  if [ "$result" != ok ]; then
    grep -E 'ERROR|SUMMARY|Test unit written|terminate|InputError message' "$log" | head -8 | sed 's/^/    /'
  fi
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: findings in: ${failed[*]} (inputs in $build_dir/artifacts/, logs in $build_dir/logs/)"
  exit 1
fi
