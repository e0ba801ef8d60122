#!/usr/bin/env bash
# The cost of checkpoints (issue 17): a production-size run (N = 500, phi = 0.51, CLM, the seed's
# rate 0.74 gammadot0, reversal protocol) with a checkpoint every INTERVAL seconds of wall time
# (default 2 s, 300x more often than the default 600 s), then the same run without periodic
# checkpoints. Prints the checkpoints written, their mean wall time and size, their share of the
# run's wall time at INTERVAL, and that share projected to the default interval (mean cost /
# 600 s). Run by hand (a few CPU-minutes); not part of the test suite.
#   bench/checkpoint_cost.sh [path/to/shearrev] [OUT_DIR] [INTERVAL_S] [STRAIN]
set -euo pipefail
bin=${1:-build/release/apps/shearrev/shearrev}
out=${2:-$(mktemp -d)}
interval=${3:-2}
strain=${4:-0.5}
mkdir -p "$out"
cat > "$out/cost.toml" <<TOML
[simulation]
n_particles = 500
phi = 0.51
friction = "clm"
protocol = "reversal"
shear_rate = 0.74
strain = $strain
reversals = 1
equilibration_strain = 0.2
output_interval = 0.01
TOML
for mode in often none; do
  rm -rf "$out/$mode"
  if [[ $mode == often ]]; then set_interval=$interval; else set_interval=0; fi
  "$bin" simulate "$out/cost.toml" --out "$out/$mode" --no-progress \
    --set checkpoint_interval_s="$set_interval" > "$out/$mode.log"
done
python3 - "$out" "$interval" <<'PY'
import json, os, sys
out, interval = sys.argv[1], float(sys.argv[2])
often = json.load(open(os.path.join(out, "often", "summary.json")))["run"]
none = json.load(open(os.path.join(out, "none", "summary.json")))["run"]
size = os.path.getsize(os.path.join(out, "often", "restart.h5"))
n, cost = often["checkpoints"], often["checkpoint_s"]
mean = cost / max(n, 1)
print(f"N = 500, {often['steps']} steps, strain {often['strain']:.3g}")
print(f"checkpoint every {interval:g} s: {n} checkpoints, {cost:.3f} s in all, mean {1e3*mean:.1f} ms, "
      f"final restart.h5 {size/1e6:.2f} MB")
print(f"share of the run's wall time at {interval:g} s: {100*cost/often['wall_s']:.3f} % "
      f"(wall {often['wall_s']:.1f} s; without periodic checkpoints {none['wall_s']:.1f} s)")
print(f"projected share at the default 600 s: {100*mean/600:.4f} %")
PY
