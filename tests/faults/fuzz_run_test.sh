#!/bin/bash
# Runs one libFuzzer target (fuzz/) for a bounded time; any crash, leak, sanitizer report or
# property violation fails the test (libFuzzer exits non-zero and writes the input to ARTIFACTS).
#
#   fuzz_run_test.sh FUZZER SECONDS ARTIFACT_DIR
#
# What it checks is the same on every run: libFuzzer first executes every input of the committed
# corpus fuzz/corpus/<target>/ (the inputs of every bug the fuzzers found, crash-*, plus a small
# seed corpus), and only then explores from there for the rest of SECONDS. The corpus is copied,
# so the inputs the exploration adds never change the source tree.
set -euo pipefail
fuzzer=$1
seconds=$2
artifacts=$3
target=$(basename "$fuzzer")
committed="$(cd "$(dirname "$0")/../.." && pwd)/fuzz/corpus/$target"
if [ ! -d "$committed" ] || [ -z "$(ls -A "$committed")" ]; then
  echo "no committed corpus at $committed" >&2
  exit 1
fi
mkdir -p "$artifacts"
corpus=$(mktemp -d /tmp/attsim-fuzz-corpus.XXXXXX)
trap 'rm -rf "$corpus"' EXIT
cp "$committed"/* "$corpus"/
echo "replaying $(ls "$corpus" | wc -l) committed inputs of $committed, then exploring"
# -seed fixed: the same mutations every run; -rss_limit_mb bounds a runaway input.
"$fuzzer" -max_total_time="$seconds" -seed=1 -rss_limit_mb=1024 -timeout=10 -print_final_stats=1 -len_control=0 -max_len=4096 \
  -artifact_prefix="$artifacts/" "$corpus" 2>&1 | tail -25
