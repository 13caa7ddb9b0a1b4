#!/usr/bin/env bash
# Seeded mutants of the recordings in tests/fixtures/fuzz/ (and a fresh finished one) through
# every command that reads a recording (info, inspect, recover, plot): N through the binary
# under a memory limit and N in process, from SEED (default 305419896). Fails on any abort,
# panic, hang, exit status outside {0,1,2} or failure message that does not name the file;
# the mutants that failed are kept in target/tmp/fuzz-findings/.
#   scripts/fuzz-recordings.sh [N] [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-10000}
export PLATOON_FUZZ_MUTANTS=$n
[ -n "${2:-}" ] && export PLATOON_FUZZ_SEED=$2
exec cargo test --release -p platoon --test fuzz_recordings -- --ignored --nocapture \
    many_mutated_recordings_never_abort_panic_or_hang
