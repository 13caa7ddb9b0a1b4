#!/usr/bin/env bash
# Starts LOOPS loops side by side, each running RUNS short recorded platoon runs one after the
# other (2, 5 or 8 followers, 20 steps), and counts the runs that failed or took longer than
# 30 s (killed 5 s later if they ignore the SIGTERM). Parallel short runs on a busy host are
# where start-up races show: this is how the lost records ("the record of vehicle 2 for step 0
# did not arrive") and the hangs of a recorder that connected too late were found.
#
#   scripts/parallel-runs.sh [LOOPS=6] [RUNS=200] [PLATOON=target/release/platoon]
set -u
loops=${1:-6}
runs=${2:-200}
platoon=${3:-target/release/platoon}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
loop() {
  local id=$1 followers=$2 failed=0
  for i in $(seq 1 "$runs"); do
    if ! timeout -k 5 30 "$platoon" run --duration 0.02 --followers "$followers" --quiet \
      --out "$dir/run$id.mcap" > "$dir/out$id" 2>&1; then
      failed=$((failed + 1))
      echo "loop $id, run $i ($followers followers) failed:" >&2
      grep -v '^\s*$' "$dir/out$id" | tail -3 >&2
    fi
  done
  echo "$failed" > "$dir/failed$id"
}
start=$(date +%s)
for j in $(seq 1 "$loops"); do
  loop "$j" $((2 + j % 3 * 3)) &
done
wait
failed=$(cat "$dir"/failed* | awk '{s += $1} END {print s}')
echo "$((loops * runs)) runs in $(($(date +%s) - start)) s, $loops at a time: $failed failed"
[ "$failed" -eq 0 ]
