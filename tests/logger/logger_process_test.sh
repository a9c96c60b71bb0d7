#!/bin/bash
# Multi-process tests of attsim-logger and the log tools, with real processes over udpm.
# usage: logger_process_test.sh CASE LOGGER LOG_CLI PUBLISHER [DYNAMICS GYRO STAR_TRACKER]
# Must run inside the private network namespace made by scripts/netns-run (DESIGN.md §6).
set -euo pipefail
case_name=$1 logger=$2 cli=$3 publisher=$4
dynamics=${5:-} gyro=${6:-} star_tracker=${7:-}
if [[ "${ATTSIM_NETNS:-}" != 1 ]]; then
  echo "logger_process_test.sh: refusing to send LCM traffic outside scripts/netns-run" >&2
  exit 3
fi
work=$(mktemp -d /tmp/attsim_logger_test.XXXXXX)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill -9 "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
url="udpm://239.255.76.67:7667?ttl=0"
# The logger asks for a 16 MB receive buffer; the kernel caps it at rmem_max (best effort: the
# sysctl is per network namespace on recent kernels).
sysctl -qw net.core.rmem_max=16777216 2>/dev/null || true

fail() {
  echo "FAIL [$case_name]: $*" >&2
  [[ -f "$work/logger.err" ]] && tail -n 40 "$work/logger.err" >&2
  exit 1
}
# bc does the arithmetic below; without it a condition such as the freeze case's would be
# silently false (a fresh Debian 12 chroot had no bc before scripts/setup named it).
command -v bc > /dev/null || fail "bc is not installed (scripts/setup installs it)"
check() { # check DESCRIPTION ACTUAL OP EXPECTED
  if ! [ "$2" "$3" "$4" ]; then fail "$1: got $2, want $3 $4"; fi
  echo "ok: $1 = $2"
}
# start_logger LOGFILE ARGS...: starts attsim-logger, returns once it has subscribed.
start_logger() {
  local out=$1; shift
  "$logger" --lcm-url "$url" --log-level info -o "$out" "$@" 2>"$work/logger.err" &
  logger_pid=$!
  pids+=("$logger_pid")
  for _ in $(seq 100); do grep -q "recording" "$work/logger.err" && return 0; sleep 0.05; done
  cat "$work/logger.err" >&2
  fail "attsim-logger did not start"
}
stop_logger() {
  kill -TERM "$logger_pid"
  local status=0
  wait "$logger_pid" || status=$?
  check "attsim-logger exit status after SIGTERM" "$status" -eq 0
}
channel_field() { # channel_field INFO_JSON CHANNEL FIELD
  jq -r --arg c "$2" --arg f "$3" '[.channels[] | select(.channel == $c) | .[$f]] | first // 0' "$1"
}
lossy() { # drop a fraction of LCM datagrams at input (no netem here; nft works in a namespace)
  nft add table inet lossy
  nft add chain inet lossy in '{ type filter hook input priority 0; }'
  nft add rule inet lossy in udp dport 7667 numgen random mod 100 "<" "$1" drop
}

# lcm-logger says nothing once it has subscribed, so the test plays only once it has recorded a
# probe (a fixed 0.5 s sleep could race with its start on a loaded machine).
# wait_lcm_logger_recording LOG SOURCE_LOG: plays the LCM_SELF_TEST events of SOURCE_LOG (no
# attsim type: in no CSV export) until the lcm-logger writing LOG has recorded one. Its file is
# written lazily (flushed at the next event after --flush-interval), hence the repeats.
wait_lcm_logger_recording() {
  local n
  for _ in $(seq 50); do
    lcm-logplayer -l "$url" -s 100 -e '^LCM_SELF_TEST$' "$2" > /dev/null 2>&1
    sleep 0.2
    n=$("$cli" log info --json "$1" 2>/dev/null |
      jq '[.channels[] | select(.channel == "LCM_SELF_TEST") | .count] | add // 0' 2>/dev/null || echo 0)
    if [[ "${n:-0}" -gt 0 ]]; then return 0; fi
  done
  fail "lcm-logger did not start recording $1"
}
# same_payloads_in_order FULL_CSV PART_CSV: the header and every row of PART_CSV (log_utime, the
# receive time, aside) appear in FULL_CSV, in the same order. (Identical files first: a quoted
# multi-line field, the scenario text, is compared whole.)
same_payloads_in_order() {
  cmp -s <(cut -d, -f2- "$1") <(cut -d, -f2- "$2") && return 0
  awk -F, 'NR == FNR { row = substr($0, index($0, ",") + 1); if (FNR == 1) head = row;
                       else at[row] = FNR; next }
           { row = substr($0, index($0, ",") + 1)
             if (FNR == 1) { if (row != head) { print "header differs" > "/dev/stderr"; bad = 1 }; next }
             if (!(row in at) || at[row] <= last) { print "row " FNR " not in order in the original: " row > "/dev/stderr"; bad = 1; exit }
             last = at[row] }
           END { exit bad }' "$1" "$2"
}

# full_speed_lockstep_run FREEZE_S [LOGGER_ARGS...]: attsim-logger, attsim-gyro and
# attsim-star-tracker, then attsim-dynamics --duration 20 in lockstep (no controller) under 2 %
# datagram loss; FREEZE_S > 0 stops the logger (SIGSTOP) for that long while the dynamics starts.
# The start and end rules (protocol.md, what `attsim run` does): the dynamics is started once the
# others are up; in lockstep with a logger it exits only when the logger's LOG_PROGRESS says
# everything up to the final truth instant is written, so the others and the logger are stopped
# at once when it has exited, with no grace period.
full_speed_lockstep_run() {
  local freeze_s=$1; shift
  lossy 2
  local sets=(--set run.clock=lockstep --set processes.controller.enabled=false)
  start_logger "$work/log.lcm" "${sets[@]}" "$@"
  "$gyro" --lcm-url "$url" "${sets[@]}" --log-level info 2>"$work/gyro.err" &
  local gyro_pid=$!; pids+=("$gyro_pid")
  "$star_tracker" --lcm-url "$url" "${sets[@]}" --log-level info 2>"$work/st.err" &
  local st_pid=$!; pids+=("$st_pid")
  # Up: each sensor logs its configuration right before it subscribes to ATT_TRUTH (a sensor that
  # starts after the dynamics catches up in a burst the logger may not get whole; the gyro keeps
  # only 512 messages for resends: seen here as GYRO gaps at load 17 with a fixed 0.5 s sleep).
  for err in gyro st; do
    for _ in $(seq 200); do grep -q "clock, seed" "$work/$err.err" && break; sleep 0.05; done
    grep -q "clock, seed" "$work/$err.err" || fail "$err did not start"
  done
  local start end dyn_pid
  start=$(date +%s.%N)
  if (( $(echo "$freeze_s > 0" | bc -l) )); then kill -STOP "$logger_pid"; fi
  "$dynamics" --lcm-url "$url" "${sets[@]}" --duration 20 --log-level warn 2>"$work/dyn.err" &
  dyn_pid=$!; pids+=("$dyn_pid")
  if (( $(echo "$freeze_s > 0" | bc -l) )); then sleep "$freeze_s"; kill -CONT "$logger_pid"; fi
  wait "$dyn_pid" || { cat "$work/dyn.err" >&2; fail "attsim-dynamics failed"; }
  end=$(date +%s.%N)
  echo "20 s of sim time in $(echo "$end - $start" | bc -l | cut -c1-5) s of wall time"
  kill -TERM "$gyro_pid" "$st_pid"; wait "$gyro_pid" || true; wait "$st_pid" || true
  stop_logger
  cat "$work/dyn.err"
  if grep -q "without logger flow control\|may miss the end" "$work/dyn.err"; then
    fail "attsim-dynamics did not hear the logger"
  fi
  "$cli" log info "$work/log.lcm"
  "$cli" log info --json "$work/log.lcm" > "$work/info.json"
  local truth
  truth=$(channel_field "$work/info.json" ATT_TRUTH count)
  check "ATT_TRUTH messages (100 Hz over 20 s, t = 0 included)" "$truth" -eq 2001
  check "GYRO messages (one per truth instant)" "$(channel_field "$work/info.json" GYRO count)" -eq "$truth"
  check "STAR_TRACKER messages (5 Hz)" "$(channel_field "$work/info.json" STAR_TRACKER count)" -eq $(( (truth - 1) / 20 + 1 ))
  for channel in ATT_TRUTH GYRO STAR_TRACKER; do
    check "$channel seq gaps" "$(channel_field "$work/info.json" "$channel" seq_gaps)" -eq 0
  done
}

case "$case_name" in
  ScenarioEventAndZeroGapsInLockstepUnderFivePercentLoss)
    lossy 5
    start_logger "$work/log.lcm" --set run.clock=lockstep
    "$publisher" --lcm-url "$url" --count 6000 --rate 3000 --linger 1.5
    sleep 0.2
    stop_logger
    grep "sequence gaps" "$work/logger.err"
    "$cli" log info --json "$work/log.lcm" > "$work/info.json"
    "$cli" log info "$work/log.lcm"
    check "first channel" "$(jq -r .first_channel "$work/info.json")" = ATTSIM_SCENARIO
    check "attsim version in the scenario event" "$(jq -r .attsim_version "$work/info.json")" != ""
    check "GYRO messages logged" "$(channel_field "$work/info.json" GYRO count)" -eq 6000
    check "GYRO seq gaps in log" "$(channel_field "$work/info.json" GYRO seq_gaps)" -eq 0
    detected=$(grep "GYRO publisher" "$work/logger.err" | grep -o "gaps detected [0-9]*" | awk "{print \$3}")
    check "gaps detected (then recovered by resend)" "$detected" -gt 0
    "$cli" export "$work/log.lcm" --csv "$work/csv" --channels ATTSIM_SCENARIO
    grep -q "truth_rate_hz" "$work/csv/ATTSIM_SCENARIO.csv" || fail "scenario text missing"
    echo "ok: scenario event holds the resolved scenario"
    ;;
  RealtimeCountsGapsUnderLossAndAgreesWithLogInfo)
    lossy 5
    start_logger "$work/log.lcm" --clock realtime
    "$publisher" --lcm-url "$url" --count 3000 --rate 3000 --linger 0.3
    stop_logger
    missing=$(grep "GYRO publisher" "$work/logger.err" | grep -o "missing [0-9]*" | awk '{print $2}')
    "$cli" log info --json "$work/log.lcm" > "$work/info.json"
    gaps=$(channel_field "$work/info.json" GYRO seq_gaps)
    count=$(channel_field "$work/info.json" GYRO count)
    check "GYRO gaps seen under 5 % loss" "$gaps" -gt 0
    check "GYRO count + gaps" "$((count + gaps))" -le 3000
    check "logger's GYRO missing count equals log info's" "$missing" -eq "$gaps"
    ;;
  HeartbeatSeqGapsCountTheGapsOfALossyStream)
    # The logger's own HEARTBEAT (which it records too) carries the gaps its tracker found.
    lossy 5
    start_logger "$work/log.lcm" --clock realtime
    "$publisher" --lcm-url "$url" --count 3000 --rate 1500 --linger 2.5 > /dev/null
    stop_logger
    detected=$(grep "GYRO publisher" "$work/logger.err" | grep -o "gaps detected [0-9]*" | awk '{print $3}')
    check "GYRO gaps detected under 5 % loss" "$detected" -gt 0
    "$cli" export "$work/log.lcm" --csv "$work/csv" --channels HEARTBEAT > /dev/null
    # Largest seq_gaps of the logger's heartbeats (columns looked up by name).
    hb_gaps=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
      $col["process"] == "attsim-logger" && $col["seq_gaps"] > max { max = $col["seq_gaps"] }
      END { print max + 0 }' "$work/csv/HEARTBEAT.csv")
    # Heartbeats are lossy too, and the last ones may precede the last gaps: > 0 and <= total.
    check "seq_gaps in the logger's heartbeat" "$hb_gaps" -gt 0
    check "heartbeat seq_gaps vs gaps detected at exit" "$hb_gaps" -le "$detected"
    ;;
  KillNineLeavesEverythingUpToTheLastFlushReadable)
    start_logger "$work/log.lcm" --clock realtime --flush-interval 50
    "$publisher" --lcm-url "$url" --count 3000 --rate 1000 --linger 0 > /dev/null &
    publisher_pid=$!
    pids+=("$publisher_pid")
    sleep 1.5
    kill -9 "$logger_pid"
    wait "$logger_pid" || true
    wait "$publisher_pid"
    "$cli" log info --json "$work/log.lcm" > "$work/info.json"
    count=$(channel_field "$work/info.json" GYRO count)
    # 1.5 s at 1000/s; the publisher needs a few hundred ms to start, the last 50 ms may be lost.
    check "GYRO messages readable after kill -9" "$count" -ge 800
    check "GYRO seq gaps" "$(channel_field "$work/info.json" GYRO seq_gaps)" -eq 0
    check "first channel" "$(jq -r .first_channel "$work/info.json")" = ATTSIM_SCENARIO
    ;;
  SplitPartsStayUnderTheLimitAndReadBackWhole)
    start_logger "$work/log.lcm" --set run.clock=lockstep --split-mb 0.1
    "$publisher" --lcm-url "$url" --count 5000 --rate 5000 --linger 1.0
    sleep 0.2
    stop_logger
    parts=$(ls "$work"/log.lcm* | wc -l)
    check "parts" "$parts" -ge 5
    for part in "$work"/log.lcm*; do
      size=$(stat -c %s "$part")
      check "size of $(basename "$part")" "$size" -le 104858
    done
    "$cli" log info --json "$work/log.lcm" > "$work/info.json"
    check "GYRO messages over all parts" "$(channel_field "$work/info.json" GYRO count)" -eq 5000
    check "GYRO seq gaps" "$(channel_field "$work/info.json" GYRO seq_gaps)" -eq 0
    check "first channel of part 0" "$(jq -r .first_channel "$work/info.json")" = ATTSIM_SCENARIO
    ;;
  LcmLoggerAndLcmLogplayerInteroperate)
    # attsim-logger -> lcm-logplayer -> lcm-logger: same channels and payloads.
    # lcm-logger keeps LCM's default subscription queue of 30 messages and drops what does not fit:
    # when the machine stalls, lcm-logplayer catches up in a burst and lcm-logger loses part of it
    # (measured here at load 20: 3-408 of 1000 GYRO messages lost at 500/s, 37-76 at 125/s,
    # with lcm-logger at nice -15 and its file on tmpfs; the kernel delivered every datagram:
    # /proc/net/snmp InDatagrams = OutDatagrams, RcvbufErrors 0). That is lcm-logger's loss, not
    # ours: so every payload lcm-logger recorded must be identical to the logged one, in order,
    # and `attsim log info` on its log must count exactly the messages it dropped as sequence gaps.
    start_logger "$work/a.lcm" --clock realtime
    "$publisher" --lcm-url "$url" --count 1000 --rate 500 --linger 0.3 > /dev/null
    stop_logger
    lcm-logger --lcm-url="$url" -f "$work/b.lcm" > /dev/null 2>&1 &
    lcm_logger_pid=$!
    pids+=("$lcm_logger_pid")
    wait_lcm_logger_recording "$work/b.lcm" "$work/a.lcm"
    lcm-logplayer -l "$url" -s 1 "$work/a.lcm" > /dev/null
    sleep 0.5
    kill -INT "$lcm_logger_pid"; wait "$lcm_logger_pid" || true
    "$cli" export "$work/a.lcm" --csv "$work/a_csv" > /dev/null
    "$cli" export "$work/b.lcm" --csv "$work/b_csv" > /dev/null
    [[ -f "$work/b_csv/GYRO.csv" ]] || fail "no GYRO in the lcm-logger log"
    for csv in "$work"/b_csv/*.csv; do
      name=$(basename "$csv")
      [[ -f "$work/a_csv/$name" ]] || fail "$name in the lcm-logger log only"
      same_payloads_in_order "$work/a_csv/$name" "$csv" || fail "payloads differ on $name"
      echo "ok: payloads identical on $name ($(( $(wc -l < "$csv") - 1 )) of $(( $(wc -l < "$work/a_csv/$name") - 1 )) rows)"
    done
    # A log written by lcm-logger is read by every attsim log tool: info, export (above), replay.
    "$cli" log info --json "$work/b.lcm" > "$work/info_b.json"
    recorded=$(channel_field "$work/info_b.json" GYRO count)
    echo "lcm-logger recorded $recorded of 1000 GYRO messages"
    # (>= 100: enough rows to compare; 367 was the fewest seen, at load 24.)
    check "GYRO in the lcm-logger log" "$recorded" -ge 100
    # Its drops inside the stream are gaps; the first and last seq of the stream are always kept
    # here (the stream starts and ends slowly), so count + gaps = 1000 when none is lost at an end.
    first_seq=$(head -2 "$work/b_csv/GYRO.csv" | tail -1 | cut -d, -f4)
    last_seq=$(tail -1 "$work/b_csv/GYRO.csv" | cut -d, -f4)
    check "GYRO gaps in the lcm-logger log (its drops)" "$(channel_field "$work/info_b.json" GYRO seq_gaps)" -eq $(( last_seq - first_seq + 1 - recorded ))
    lcm-logger --lcm-url="$url" -f "$work/c.lcm" > /dev/null 2>&1 &
    lcm_logger_pid=$!
    pids+=("$lcm_logger_pid")
    wait_lcm_logger_recording "$work/c.lcm" "$work/a.lcm"
    # A 1 s window that starts at a message lcm-logger did keep (its middle GYRO row).
    from_s=$(awk -F, -v n=$(( recorded / 2 + 2 )) 'NR == n { printf "%.6f", $3 / 1e6 }' "$work/b_csv/GYRO.csv")
    to_s=$(echo "$from_s + 1" | bc -l)
    "$cli" replay "$work/b.lcm" --lcm-url "$url" --channels GYRO --from "$from_s" --to "$to_s" --speed 0.5
    sleep 0.5
    kill -INT "$lcm_logger_pid"; wait "$lcm_logger_pid" || true
    "$cli" log info --json "$work/c.lcm" > "$work/info_c.json"
    check "channels replayed" "$(jq -r '[.channels[].channel | select(. != "LCM_SELF_TEST")] | join(" ")' "$work/info_c.json")" = GYRO
    "$cli" export "$work/b.lcm" --csv "$work/b2_csv" --channels GYRO --from "$from_s" --to "$to_s" > /dev/null
    "$cli" export "$work/c.lcm" --csv "$work/c_csv" > /dev/null
    in_window=$(( $(wc -l < "$work/b2_csv/GYRO.csv") - 1 ))
    replayed=$(channel_field "$work/info_c.json" GYRO count)
    echo "replayed $in_window GYRO messages of [$from_s, $to_s] s, lcm-logger recorded $replayed"
    check "GYRO replayed (at most the $in_window in the window)" "$replayed" -le "$in_window"
    check "GYRO replayed (a quarter at least)" "$replayed" -ge $(( (in_window + 3) / 4 ))
    check "replayed from the window's start" "$(channel_field "$work/info_c.json" GYRO first_sim_utime)" -ge "$(printf '%.0f' "$(echo "$from_s * 1000000" | bc -l)")"
    same_payloads_in_order "$work/b2_csv/GYRO.csv" "$work/c_csv/GYRO.csv" || fail "replayed payloads differ"
    echo "ok: replayed payloads identical"
    ;;
  ReplayFastRepublishesEveryLoggedPayloadUnchanged)
    # attsim replay --fast (as fast as possible) of one channel, recorded by a second attsim-logger
    # (whose queue keeps bursts): every GYRO payload comes back, unchanged and in order.
    start_logger "$work/a.lcm" --clock realtime
    "$publisher" --lcm-url "$url" --count 1000 --rate 1000 --linger 0.3 > /dev/null
    stop_logger
    start_logger "$work/d.lcm" --clock realtime
    start=$(date +%s.%N)
    "$cli" replay "$work/a.lcm" --lcm-url "$url" --channels GYRO --fast
    end=$(date +%s.%N)
    echo "replayed 1000 GYRO messages (1 s of log time) in $(echo "$end - $start" | bc -l | cut -c1-5) s"
    sleep 0.3
    stop_logger
    "$cli" export "$work/a.lcm" --csv "$work/a_csv" --channels GYRO > /dev/null
    "$cli" export "$work/d.lcm" --csv "$work/d_csv" --channels GYRO > /dev/null
    check "GYRO rows replayed" "$(( $(wc -l < "$work/d_csv/GYRO.csv") - 1 ))" -eq 1000
    cmp -s <(cut -d, -f2- "$work/a_csv/GYRO.csv") <(cut -d, -f2- "$work/d_csv/GYRO.csv") ||
      fail "replayed payloads differ"
    echo "ok: replayed payloads identical"
    ;;
  FullSpeedLockstepRunOfDynamicsAndSensorsHasZeroGaps)
    # The real processes at full lockstep speed (controller disabled: torque-free dynamics plus
    # sensors), with 2 % datagram loss; the dynamics is held back by LOG_PROGRESS.
    full_speed_lockstep_run 0
    ;;
  FullSpeedLockstepZeroGapsWhenTheLoggerIsLateToReport)
    # The same with the logger stopped (SIGSTOP) for the first 0.3 s of the run, as a loaded
    # machine may do, and reporting seldom after that (LOG_PROGRESS every 0.5 s of wall time).
    # The dynamics must hold at its window from t = 0 until the logger's first report: before the
    # fix it ran free until then (here: all 20 s), past the gyro's 512-message resend history,
    # and the GYRO datagrams the logger lost early stayed gaps (3 of 3 runs failed: 1562-1961
    # of 2001 GYRO messages in the log).
    full_speed_lockstep_run 0.3 --progress-step 5 --flush-interval 500
    ;;
  *)
    fail "unknown case"
    ;;
esac
echo "PASS [$case_name]"
