#!/usr/bin/env bash
# Fuzz soak (issue 17): every libFuzzer target in tests/fuzz/ for SECONDS each (default 600),
# side by side on all cores, seeded as in CI and growing build/fuzz/corpus/<target>. Prints the
# executions per target; non-zero exit on any finding (crash, leak, timeout, OOM; the log of the
# target is build/fuzz/<target>.log and the input that failed is saved beside the corpus).
# One input may take up to SHEARREV_FUZZ_TIMEOUT seconds of wall time (default here 60, not CI's
# 10: libFuzzer's timeout is wall-clock, and a soak beside other work starves the fuzzers; a
# 10 s limit then reports starvation, as a first soak here did on a 315-byte input that takes
# 0.2 ms alone). A real hang still fails.
# A target below 10^6 executions after SECONDS runs on until it has them (issue 17's goal), for at
# most 3 x SECONDS in all (SHEARREV_FUZZ_MIN_EXECS, SHEARREV_FUZZ_MAX_SECONDS override).
# SHEARREV_FUZZ_JOBS=1 leaves a core free for other work (the soak then takes twice as long).
# Usage: bash bench/fuzz-soak.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
export SHEARREV_FUZZ_TIMEOUT="${SHEARREV_FUZZ_TIMEOUT:-60}"
export SHEARREV_FUZZ_MIN_EXECS="${SHEARREV_FUZZ_MIN_EXECS:-1000000}"
exec bash .ci/run-fuzzers --parallel "${1:-600}"
