#!/usr/bin/env bash
# Sweep speed-up (issue 5 §3): one 8-run sweep (2 phi x 2 rates x 2 seeds, N = 100 CLM, steady
# shear over 1 strain unit) on 1 rank and on 2 MPI ranks, each from an empty output directory.
# Prints the wall times and the speed-up. Run once by hand; not part of the test suite.
#   bench/sweep_benchmark.sh [path/to/shearrev]      (default build/dev/apps/shearrev/shearrev)
set -euo pipefail
bin=${1:-build/dev/apps/shearrev/shearrev}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/bench.toml" <<'TOML'
[simulation]
n_particles = 100
friction = "clm"
mu = 1.0
kn = 1.0e4
stiffness_scaling = "rate"
protocol = "steady"
strain = 1.0
equilibration_strain = 0.2
output_interval = 0.05
blocks = 4
[sweep]
phi = [0.45, 0.50]
shear_rate = [0.3, 3.0]
seed = [1, 2]
TOML
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
now() { date +%s.%N; }
t0=$(now)
"$bin" sweep "$work/bench.toml" --out "$work/one" --jobs 1 --no-progress > /dev/null
t1=$(now)
mpirun --oversubscribe -n 2 "$bin" sweep "$work/bench.toml" --out "$work/two" --no-progress \
  > /dev/null
t2=$(now)
t3=$t2
if [ "$(nproc)" -ge 2 ]; then
  "$bin" sweep "$work/bench.toml" --out "$work/threads" --jobs 2 --no-progress > /dev/null
  t3=$(now)
fi
cmp -s "$work/one/flowcurve.csv" "$work/two/flowcurve.csv" && same=yes || same=NO
awk -v a="$t0" -v b="$t1" -v c="$t2" -v d="$t3" -v same="$same" 'BEGIN {
  printf "8-run sweep, 1 rank (1 thread):  %.1f s\n", b - a
  printf "8-run sweep, 2 MPI ranks:        %.1f s  (speed-up %.2f)\n", c - b, (b - a) / (c - b)
  if (d > c) printf "8-run sweep, 1 process 2 threads: %.1f s  (speed-up %.2f)\n", d - c, (b - a) / (d - c)
  printf "tables identical (1 vs 2 ranks): %s\n", same
}'
