#!/usr/bin/env bash
# Fuzz soak (issue 17): every libFuzzer target in tests/fuzz/ for SECONDS each (default 600),
# side by side on all cores, seeded as in CI and growing build/fuzz/corpus/<target>. Prints the
# executions per target; non-zero exit on any finding (crash, leak, timeout, OOM; the log of the
# target is build/fuzz/<target>.log and the input that failed is saved beside the corpus).
# Usage: bash bench/fuzz-soak.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
exec bash .ci/run-fuzzers --parallel "${1:-600}"
