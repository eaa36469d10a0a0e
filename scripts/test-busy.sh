#!/usr/bin/env bash
# The whole test suite on a machine that looks like a robotics developer's: another ROS 2
# graph running (the suite itself, real time, on a domain inside the tests' range, which the
# tests must notice and avoid), stale Fast DDS files in /dev/shm (processes killed with
# SIGKILL), and two CPU-bound processes. Runs the suite RUNS times (default 3) and prints each
# run's result and wall time; each run's log is kept in runs/busy-<time>/.
# Usage: bash scripts/test-busy.sh [RUNS] [pytest args...]
set -uo pipefail
cd "$(dirname "$0")/.."
runs="${1:-3}"
shift || true
bash scripts/setup.sh >/dev/null
source scripts/env.sh
work="$(mktemp -d)"
logs="runs/busy-$(date +%Y%m%d-%H%M%S)"
mkdir -p "$logs"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT -- "-$p" 2>/dev/null || kill -INT "$p" 2>/dev/null; done
  sleep 2
  for p in "${pids[@]}"; do kill -KILL -- "-$p" 2>/dev/null || kill -KILL "$p" 2>/dev/null; done
  cp "$work/other.log" "$logs/other-graph.log" 2>/dev/null
  # remove the stale files made above (only those: nothing else's)
  [ -f "$work/shm-stale" ] && (cd /dev/shm && xargs -r rm -f <"$work/shm-stale")
  rm -rf "$work"
}
trap cleanup EXIT

# 1. another graph: the suite in real time on domain 50 (the first of the tests' 50..89)
( export ROS_DOMAIN_ID=50 ROS_HOME="$work/other" ROS_LOG_DIR="$work/other/log"
  exec setsid arm_selforg up --no-record --config config/tp.yaml ) >"$work/other.log" 2>&1 &
pids+=($!)
# 2. stale Fast DDS files: participants killed with SIGKILL leave their segments behind
ls /dev/shm >"$work/shm-before"
for d in 91 92; do
  ( export ROS_DOMAIN_ID=$d ROS_HOME="$work/stale$d" ROS_LOG_DIR="$work/stale$d/log"
    exec .venv/bin/python benchmarks/load_publisher.py --wait-subs 0 --duration 60 ) \
    >/dev/null 2>&1 &
  stale=$!
  sleep 4
  kill -KILL "$stale" 2>/dev/null
done
ls /dev/shm | grep -vxF -f "$work/shm-before" >"$work/shm-stale"
echo "busy: $(ls /dev/shm | grep -c fastdds) Fast DDS files in /dev/shm"
# 3. two CPU-bound processes
for i in 1 2; do
  ( exec setsid .venv/bin/python -c 'while True: pass' ) &
  pids+=($!)
done
sleep 5
echo "busy: load average $(cut -d' ' -f1 /proc/loadavg); other graph: $(grep -c . "$work/other.log") log lines"

status=0
for i in $(seq 1 "$runs"); do
  start=$(date +%s)
  if bash scripts/test.sh -q -p no:cacheprovider "$@" >"$logs/run$i.log" 2>&1; then
    result=passed
  else
    result=FAILED
    status=1
  fi
  end=$(date +%s)
  echo "busy run $i: $result in $((end - start)) s: $(grep -E '[0-9]+ (passed|failed)' "$logs/run$i.log" | tail -1)"
  if [ "$result" = FAILED ]; then
    grep -E '^(FAILED|ERROR)' "$logs/run$i.log" | head -20
  fi
done
exit $status
