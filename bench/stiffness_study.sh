#!/usr/bin/env bash
# Contact-stiffness study (issue 13 item 1): the seed's point (N = 250, phi = 0.51, CLM mu = 1,
# gammadot = 0.74 gammadot0, legs of 3 strain, REVERSALS reversals after 3 strain of pre-shear)
# at rate-scaled kn = 1e4, 3e4, 5e4, 1e5 (LF_DEM's "h" units), one run after the other (--jobs 1, so
# the CPU figures are per run). Prints, per kn: the largest and mean overlap (over the steady
# samples, in abar), the read-off eta_H, eta_C, eta_inf of the virtual DAQ trace (lib/reversal,
# as `shearrev simulate` reports it, and the same trace read by `shearrev reversal` like an
# experiment's), the direct parts by force type (hydrodynamic = all lubrication incl. the
# touching pairs' dashpots; contact = springs), and CPU seconds per unit strain. Run by hand
# (about 75 CPU-minutes at 10 reversals: 10, 13, 18 and 32 per kn); not part of the test suite.
#   bench/stiffness_study.sh [path/to/shearrev] [OUT_DIR] [REVERSALS] [KN_LIST] [extra --set ...]
#   e.g. bench/stiffness_study.sh build/release/apps/shearrev/shearrev /tmp/stiff 10 "1e4,5e4,1e5"
# STIFFNESS_TABLE_ONLY=1 bench/stiffness_study.sh BIN OUT_DIR SWEEP_DIR... only prints the table
# of finished sweep directories (e.g. one sweep per kn run at different times); runs of the same
# kn (a sweep over seed as well) are then also pooled in a second table.
set -euo pipefail
bin=${1:-build/release/apps/shearrev/shearrev}
out=${2:-$(mktemp -d)}
here=$(cd "$(dirname "$0")/.." && pwd)
if [[ "${STIFFNESS_TABLE_ONLY:-0}" == 1 ]]; then
  shift 2
  sweeps=("$@")
else
  reversals=${3:-10}
  kn_list=${4:-1.0e4,3.0e4,5.0e4,1.0e5}
  shift $(( $# < 4 ? $# : 4 ))
  mkdir -p "$out"
  cat > "$out/stiffness.toml" <<TOML
[simulation]
n_particles = 250
phi = 0.51
seed = 1
friction = "clm"
mu = 1.0
stiffness_scaling = "rate"
protocol = "reversal"
shear_rate = 0.74
strain = 3.0
reversals = $reversals
equilibration_strain = 3.0
output_interval = 0.05
[sweep]
kn = [$kn_list]
TOML
  "$bin" sweep "$out/stiffness.toml" --out "$out/sweep" --jobs 1 --no-progress "$@" \
    > "$out/sweep.log"
  sweeps=("$out/sweep")
fi
# Every run's virtual DAQ trace read like an experiment's (direct stress/strain profile).
for sweep in "${sweeps[@]}"; do
  for run in "$sweep"/runs/*/; do
    [[ -f "$run/summary.json" ]] || continue
    python3 - "$run" > "$run/readoff.args" <<'PY'
import json, sys
s = json.load(open(sys.argv[1] + "/summary.json"))
v = s["virtual_daq"]
rate = s["steady"][0]["shear_rate"] if s.get("steady") else s["provenance"]["options"]["shear_rate"]
print(v["eta0_Pa_s"], abs(rate) * v["rate_unit_per_s"])
PY
    read -r eta0 rate_si < "$run/readoff.args"
    # --no-offset-removal: a simulated trace has no torque offset; the offset model would fit a
    # line to the simulation's fluctuating steady stresses (data/sim/README.md).
    # --across-reversal-errors spread: the errors from the reversals' spread, as the simulator's
    # own read-off takes them (no instrument noise to model).
    "$bin" reversal "$run/virtual_daq.csv" --profile "$here/calibration/direct_stress_strain.toml" \
      --eta0 "$eta0" --rate "$rate_si" --no-offset-removal --across-reversal-errors spread \
      --out "$run/readoff_cli" > /dev/null
  done
done
python3 - "${sweeps[@]}" <<'PY'
import json, pathlib, sys
print("| kn (rate-scaled) | reversals | max overlap (steady) | mean overlap | eta_H read-off "
      "| eta_H by `reversal` | eta_C read-off | eta_inf read-off | hydro after (direct) "
      "| contact after | contact before (direct) | eta_r before | hydro before "
      "| dashpots before / after | CPU-s per strain |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for root in map(pathlib.Path, sys.argv[1:]):
    # Every finished run (a sweep stopped part way has no sweep.json yet).
    for d_run in sorted((root / "runs").glob("*/"), key=lambda p: p.name):
        if not (d_run / "summary.json").exists():
            continue
        s = json.loads((d_run / "summary.json").read_text())
        st = s["steady"][0]
        ro = s["reversal"]["readoff"] or {}
        cli = json.loads((d_run / "readoff_cli" / "virtual_daq" / "summary.json").read_text())
        cli = cli["summary"]
        d = s["reversal"]["direct"]
        kn = s["run"].get("kn", s["provenance"]["options"]["kn"])
        cpu = s["run"]["cpu_s"] / s["run"]["strain"]
        f = lambda v, e: f"{v:.1f} ± {e:.1f}"
        g = lambda m, k: f(m.get(k, float("nan")) or float("nan"),
                           m.get(k + "_stderr", float("nan")) or float("nan"))
        print(f"| {kn:.0e} | {d['reversals']} "
              f"| {s['run']['max_overlap']:.4f} ({st['max_overlap']:.4f}) "
              f"| {st['mean_overlap']:.4f} | {g(ro, 'eta_H')} | {g(cli, 'eta_H')} "
              f"| {g(ro, 'eta_C')} | {g(ro, 'eta_inf')} "
              f"| {f(d['eta_hydro_after'], d['eta_hydro_after_stderr'])} "
              f"| {d['eta_contact_after']:.1f} "
              f"| {f(d['eta_contact_before'], d['eta_contact_before_stderr'])} "
              f"| {f(d['eta_r_before'], d['eta_r_before_stderr'])} | {d['eta_hydro_before']:.1f} "
              f"| {d['eta_contact_dashpot_before']:.1f} / {d['eta_contact_dashpot_after']:.1f} "
              f"| {cpu:.1f} |")
# Runs of the same kn (different seeds: independent packings) pooled: the read-off over all
# their reversals (mean of the per-reversal values of `reversal`, standard error from their
# spread), the direct parts weighted by each run's number of reversals.
pooled = {}
for root in map(pathlib.Path, sys.argv[1:]):
    for d_run in sorted((root / "runs").glob("*/"), key=lambda p: p.name):
        if not (d_run / "summary.json").exists():
            continue
        s = json.loads((d_run / "summary.json").read_text())
        cli = json.loads((d_run / "readoff_cli" / "virtual_daq" / "summary.json").read_text())
        kn = s["provenance"]["options"]["kn"]
        p = pooled.setdefault(kn, {"H": [], "C": [], "inf": [], "runs": [], "cpu": [0.0, 0.0],
                                   "overlap": 0.0})
        used = [r for r in cli["reversals"] if r.get("used", True)]
        p["H"] += [r["eta_H"] for r in used]
        p["C"] += [r["eta_C"] for r in used]
        p["inf"] += [r["eta_inf"] for r in used]
        p["runs"].append(s["reversal"]["direct"])
        p["cpu"][0] += s["run"]["cpu_s"]
        p["cpu"][1] += s["run"]["strain"]
        p["overlap"] = max(p["overlap"], s["run"]["max_overlap"])
if any(len(p["runs"]) > 1 for p in pooled.values()):
    import math
    def mean_se(v):
        m = sum(v) / len(v)
        sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else float("nan")
        return m, sd / math.sqrt(len(v))
    def direct(runs, key, se_key=None):
        n = [r["reversals"] for r in runs]
        m = sum(k * r[key] for k, r in zip(n, runs)) / sum(n)
        if se_key is None:
            return f"{m:.2f}"
        se = math.sqrt(sum((k * r[se_key]) ** 2 for k, r in zip(n, runs))) / sum(n)
        return f"{m:.2f} ± {se:.2f}"
    print()
    print("| kn (rate-scaled) | runs | reversals | max overlap | eta_H by `reversal` "
          "| eta_C by `reversal` | eta_inf by `reversal` | hydro after (direct) "
          "| contact before (direct) | eta_r before (direct) | CPU-s per strain |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for kn in sorted(pooled):
        p = pooled[kn]
        (h, he), (c, ce), (i, ie) = mean_se(p["H"]), mean_se(p["C"]), mean_se(p["inf"])
        r = p["runs"]
        print(f"| {kn:.0e} | {len(r)} | {len(p['H'])} | {p['overlap']:.4f} "
              f"| {h:.2f} ± {he:.2f} ({100 * he / h:.1f} %) | {c:.2f} ± {ce:.2f} "
              f"| {i:.2f} ± {ie:.2f} | {direct(r, 'eta_hydro_after', 'eta_hydro_after_stderr')} "
              f"| {direct(r, 'eta_contact_before', 'eta_contact_before_stderr')} "
              f"| {direct(r, 'eta_r_before', 'eta_r_before_stderr')} "
              f"| {p['cpu'][0] / p['cpu'][1]:.1f} |")
PY
