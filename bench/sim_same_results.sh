#!/usr/bin/env bash
# Do two `shearrev` binaries simulate the same? (issue 14 item 4: a change that must keep
# results to round-off, e.g. the pair walk). Runs eight fixed-seed cases (N = 60, phi = 0.51:
# a CLM reversal run and steady runs with CLM, CLM at a fixed kn and 5 gammadot0, Coulomb with
# repulsion, frictionless, implicit springs, LF_DEM's dashpot with the stresslet stress, the
# normal-only lubrication with the factorising corrector; kn = 1e4 rate-scaled throughout, so
# a change of the default does not enter) with each binary and compares every number of every
# summary.json (timings and provenance left out) and samples.csv. Prints the largest relative
# difference per case; exits 1 if any exceeds 1e-12. About 2 CPU-minutes per binary.
#   bench/sim_same_results.sh OLD_BINARY NEW_BINARY [OUT_DIR]
set -euo pipefail
old=$1
new=$2
out=${3:-$(mktemp -d)}
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
cat > "$out/base.toml" <<'TOML'
[simulation]
n_particles = 60
phi = 0.51
seed = 3
friction = "clm"
mu = 1.0
kn = 1.0e4
stiffness_scaling = "rate"
protocol = "steady"
shear_rate = 0.74
strain = 0.6
equilibration_strain = 0.3
output_interval = 0.05
TOML
cases() {
  local bin=$1 dir=$2
  run() {
    local name=$1
    shift
    "$bin" simulate "$@" --out "$dir/$name" --no-progress > "$dir/$name.log" 2>&1
  }
  run reversal_clm "$here/data/sim/reversal_quick.toml" --set kn=1e4 --set reversals=3 \
    --set strain=1.0
  run steady_clm "$out/base.toml"
  run steady_clm_fixed_kn_rate5 "$out/base.toml" --set shear_rate=5.0 \
    --set 'stiffness_scaling="fixed"' --set kn=2e4
  run steady_coulomb_repulsion "$out/base.toml" --set 'friction="coulomb"' --set repulsion=true \
    --set repulsive_force=0.5
  run steady_frictionless "$out/base.toml" --set 'friction="none"'
  run steady_clm_implicit "$out/base.toml" --set 'tangential_springs="implicit"'
  run steady_lfdem_stresslet "$out/base.toml" --set 'dashpot="lfdem"' \
    --set 'lubrication_stress="stresslet"'
  run steady_normal_factorize "$out/base.toml" --set 'corrector="factorize"' \
    --set 'lubrication="normal"'
}
mkdir -p "$out/old" "$out/new"
cases "$old" "$out/old"
cases "$new" "$out/new"
python3 - "$out/old" "$out/new" <<'PY'
import csv, json, math, pathlib, sys
a_root, b_root = map(pathlib.Path, sys.argv[1:3])
SKIP = {"cpu_s", "wall_s", "cpu_seconds", "provenance"}
def rel(x, y):
    d = abs(x - y); s = max(abs(x), abs(y))
    return 0.0 if d == 0 else (d / s if s > 0 else math.inf)
def walk(x, y, path, out):
    if isinstance(x, dict):
        if set(x) != set(y): out.append((math.inf, path + " keys differ")); return
        for k in x:
            if k not in SKIP: walk(x[k], y[k], f"{path}.{k}", out)
    elif isinstance(x, list):
        if len(x) != len(y): out.append((math.inf, path + " length differs")); return
        for i, (u, v) in enumerate(zip(x, y)): walk(u, v, f"{path}[{i}]", out)
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        if not isinstance(y, (int, float)) or isinstance(y, bool): out.append((math.inf, path))
        else: out.append((rel(x, y), path))
    elif x != y:
        out.append((math.inf, f"{path}: {x!r} vs {y!r}"))
worst_all, bad = 0.0, False
for case in sorted(p.name for p in a_root.iterdir() if p.is_dir()):
    out = []
    walk(json.loads((a_root / case / "summary.json").read_text()),
         json.loads((b_root / case / "summary.json").read_text()), "summary", out)
    ra = list(csv.reader(open(a_root / case / "samples.csv")))
    rb = list(csv.reader(open(b_root / case / "samples.csv")))
    if len(ra) != len(rb): out.append((math.inf, "samples.csv rows differ"))
    for r, (u, v) in enumerate(zip(ra, rb)):
        for c, (x, y) in enumerate(zip(u, v)):
            try: out.append((rel(float(x), float(y)), f"samples.csv[{r}][{c}]"))
            except ValueError:
                if x != y: out.append((math.inf, f"samples.csv[{r}][{c}]"))
    worst = max(out) if out else (0.0, "")
    n_diff = sum(1 for d, _ in out if d > 0)
    print(f"{case:28s} {len(out):6d} numbers, {n_diff:5d} differ, largest relative difference "
          f"{worst[0]:.3g}" + (f" ({worst[1]})" if worst[0] > 0 else ""))
    worst_all = max(worst_all, worst[0]); bad |= worst[0] > 1e-12
print(f"overall largest relative difference: {worst_all:.3g}")
sys.exit(1 if bad else 0)
PY
