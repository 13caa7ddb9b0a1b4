#!/usr/bin/env bash
# Runs the README's test command ROUNDS times in a row beside BUSY busy-looping processes (each
# a shell spinning on one core, at the same priority as the tests), and stops at the first
# failing round. This is how the suite is checked to hold on a loaded host: a test that measures
# time must pass here, so its bound is a hang guard, not a speed claim (speed belongs in
# `platoon bench`). Each round's log is kept in LOGDIR.
#
#   scripts/loaded-suite.sh [ROUNDS=3] [BUSY=2] [LOGDIR=target/loaded-suite]
set -u
cd "$(dirname "$0")/.."
rounds=${1:-3}
busy=${2:-2}
logdir=${3:-target/loaded-suite}
mkdir -p "$logdir"
pids=()
stop_loops() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; }
trap stop_loops EXIT
# build first (not timed, not loaded), so that the rounds measure the tests
cargo test --release --workspace --features platoon/zenoh --no-run >"$logdir/build.log" 2>&1 || {
  echo "build failed: $logdir/build.log"; exit 1; }
for _ in $(seq 1 "$busy"); do
  sh -c 'while :; do :; done' &
  pids+=($!)
done
echo "busy loops: ${pids[*]} (nproc $(nproc))"
for r in $(seq 1 "$rounds"); do
  start=$(date +%s)
  if cargo test --release --workspace --features platoon/zenoh >"$logdir/round$r.log" 2>&1; then
    status=passed
  else
    status=FAILED
  fi
  passed=$(grep -Eo '[0-9]+ passed' "$logdir/round$r.log" | awk '{s+=$1} END {print s+0}')
  failed=$(grep -Eo '[0-9]+ failed' "$logdir/round$r.log" | awk '{s+=$1} END {print s+0}')
  echo "round $r: $status, $passed passed, $failed failed, $(( $(date +%s) - start )) s, load $(cut -d' ' -f1-3 /proc/loadavg)"
  if [ "$status" = FAILED ]; then
    grep -E '^test .* FAILED|panicked at' "$logdir/round$r.log" | head -20
    exit 1
  fi
done
