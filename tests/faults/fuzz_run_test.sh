#!/bin/bash
# Runs one libFuzzer target (fuzz/) for a bounded time; any crash, leak, sanitizer report or
# property violation fails the test (libFuzzer exits non-zero and writes the input to ARTIFACTS).
#
#   fuzz_run_test.sh FUZZER SECONDS ARTIFACT_DIR
set -euo pipefail
fuzzer=$1
seconds=$2
artifacts=$3
mkdir -p "$artifacts"
corpus=$(mktemp -d /tmp/attsim-fuzz-corpus.XXXXXX)
trap 'rm -rf "$corpus"' EXIT
# -seed fixed: the same inputs every run (reproducible); -rss_limit_mb bounds a runaway input.
"$fuzzer" -max_total_time="$seconds" -seed=1 -rss_limit_mb=1024 -timeout=10 -print_final_stats=1 -len_control=0 -max_len=4096 \
  -artifact_prefix="$artifacts/" "$corpus" 2>&1 | tail -25
