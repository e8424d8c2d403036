#!/usr/bin/env bash
# Runs every libFuzzer target of a `fuzz` preset build for SECONDS each
# (docs/fuzzing.md). Usage: tests/fuzz/run-fuzzers.sh BUILD_DIR [SECONDS]
set -euo pipefail
build=${1:?usage: run-fuzzers.sh BUILD_DIR [SECONDS]}
seconds=${2:-60}
src=$(cd "$(dirname "$0")" && pwd)
status=0
for corpus in "$src"/corpus/*/; do
  name=$(basename "$corpus")
  bin="$build/tests/fuzz/fuzz_$name"
  [ -x "$bin" ] || { echo "run-fuzzers: $bin not built" >&2; status=1; continue; }
  found="$build/tests/fuzz/found/$name"
  mkdir -p "$found"
  echo "== fuzz_$name: $seconds s"
  if ! TMPDIR="$build/tests/fuzz" "$bin" -max_total_time="$seconds" -timeout=10 \
      -rss_limit_mb=3072 -max_len=65536 -artifact_prefix="$build/tests/fuzz/" \
      -print_final_stats=1 "$found" "$corpus" 2>&1 | tail -n 15; then
    status=1
  fi
done
exit $status
