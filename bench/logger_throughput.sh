#!/bin/bash
# Logger throughput: attsim-logger and lcm-logger record the same stream side by side, at
# increasing publish rates; prints messages kept, loss, msgs/s and MB/s of each.
# usage (builds in BUILD, e.g. build-logger):
#   scripts/netns-run -- bench/logger_throughput.sh BUILD [COUNT] [RATES...]
# Runs only inside the private namespace netns-run makes (DESIGN.md §6).
# Measured 2026-12-13 on the shared 2-core machine (load ~8), gyro_t (~96 B payload), both
# loggers at once on the same stream (the publisher tops out near 45k msgs/s):
#   rate/s   attsim-logger kept / loss / MB/s   lcm-logger kept / loss / MB/s
#     4971   20000 / 0.00 % / 0.48               19352 /  3.2 % / 0.46
#    18667   20000 / 0.00 % / 1.80               18381 /  8.1 % / 1.65
#    36593   20000 / 0.00 % / 3.52                7719 / 61.4 % / 1.36
#    44914   20000 / 0.00 % / 4.33                4700 / 76.5 % / 1.02
set -euo pipefail
build=$1; shift
count=${1:-20000}; shift || true
rates=("$@"); [[ ${#rates[@]} -gt 0 ]] || rates=(5000 20000 50000 100000)
[[ "${ATTSIM_NETNS:-}" == 1 ]] || { echo "run me through scripts/netns-run" >&2; exit 3; }
logger=$build/logger/attsim-logger
cli=$build/tests/logger/attsim_log_cli
publisher=$build/tests/logger/attsim_log_test_publisher
url="udpm://239.255.76.67:7667?ttl=0"
work=$(mktemp -d /tmp/attsim_logger_bench.XXXXXX)
trap 'rm -rf "$work"' EXIT
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true
printf "%9s %8s | %-34s | %-34s\n" "rate/s" "sent" "attsim-logger kept  loss%  MB/s" "lcm-logger kept  loss%  MB/s"
for rate in "${rates[@]}"; do
  "$logger" --lcm-url "$url" --clock realtime --channels GYRO -o "$work/a.lcm" --log-level warn 2>/dev/null &
  a=$!
  lcm-logger --lcm-url="$url" -c GYRO -f "$work/b.lcm" >/dev/null 2>&1 &
  b=$!
  sleep 0.7
  start=$(date +%s.%N)
  "$publisher" --lcm-url "$url" --count "$count" --rate "$rate" --linger 0 >/dev/null
  end=$(date +%s.%N)
  sleep 0.5
  kill -INT "$a" "$b"; wait "$a" || true; wait "$b" || true
  secs=$(echo "$end - $start" | bc -l)
  row=""
  for log in a b; do
    kept=$("$cli" log info --json "$work/$log.lcm" | jq '[.channels[] | select(.channel=="GYRO") | .count] | first // 0')
    bytes=$("$cli" log info --json "$work/$log.lcm" | jq '[.channels[] | select(.channel=="GYRO") | .payload_bytes] | first // 0')
    loss=$(echo "100 * ($count - $kept) / $count" | bc -l)
    mbs=$(echo "$bytes / $secs / 1048576" | bc -l)
    row+=$(printf "%20d %6.2f %6.2f | " "$kept" "$loss" "$mbs")
  done
  achieved=$(echo "$count / $secs" | bc -l)
  printf "%9.0f %8d | %s\n" "$achieved" "$count" "$row"
  rm -f "$work"/*.lcm*
done
