#!/usr/bin/env bash
# Contact-stiffness study (issue 13 item 1): the seed's point (N = 250, phi = 0.51, CLM mu = 1,
# gammadot = 0.74 gammadot0, legs of 3 strain, REVERSALS reversals after 3 strain of pre-shear)
# at rate-scaled kn = 1e4, 3e4, 1e5 (LF_DEM's "h" units), one run after the other (--jobs 1, so
# the CPU figures are per run). Prints, per kn: the largest and mean overlap (over the steady
# samples, in abar), the read-off eta_H, eta_C, eta_inf of the virtual DAQ trace (lib/reversal,
# as `shearrev simulate` reports it), the direct parts by force type (hydrodynamic = all
# lubrication incl. the touching pairs' dashpots; contact = springs), and CPU seconds per unit
# strain. Run by hand (about an hour of CPU at the defaults); not part of the test suite.
#   bench/stiffness_study.sh [path/to/shearrev] [OUT_DIR] [REVERSALS] [KN_LIST] [extra --set ...]
#   e.g. bench/stiffness_study.sh build/release/apps/shearrev/shearrev /tmp/stiff 8 "1e4,3e4,1e5"
set -euo pipefail
bin=${1:-build/release/apps/shearrev/shearrev}
out=${2:-$(mktemp -d)}
reversals=${3:-8}
kn_list=${4:-1.0e4,3.0e4,1.0e5}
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
"$bin" sweep "$out/stiffness.toml" --out "$out/sweep" --jobs 1 --no-progress "$@" > "$out/sweep.log"
python3 - "$out/sweep" <<'PY'
import json, pathlib, sys
root = pathlib.Path(sys.argv[1])
runs = json.loads((root / "sweep.json").read_text())["runs"]
print("| kn (rate-scaled) | max overlap | mean overlap | eta_H read-off | eta_C read-off "
      "| eta_inf read-off | hydro after (direct) | contact before (direct) | eta_r before "
      "| hydro before | dashpots before / after | CPU-s per strain |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for run in runs:
    s = json.loads((root / run["dir"] / "summary.json").read_text())
    st = s["steady"][0]
    ro = s["reversal"]["readoff"] or {}
    d = s["reversal"]["direct"]
    kn = s["provenance"]["options"]["kn"]
    cpu = s["run"]["cpu_s"] / s["run"]["strain"]
    f = lambda v, e: f"{v:.1f} ± {e:.1f}"
    print(f"| {kn:.0e} | {s['run']['max_overlap']:.4f} (steady {st['max_overlap']:.4f}) "
          f"| {st['mean_overlap']:.4f} "
          f"| {f(ro.get('eta_H', float('nan')), ro.get('eta_H_stderr', float('nan')))} "
          f"| {f(ro.get('eta_C', float('nan')), ro.get('eta_C_stderr', float('nan')))} "
          f"| {f(ro.get('eta_inf', float('nan')), ro.get('eta_inf_stderr', float('nan')))} "
          f"| {f(d['eta_hydro_after'], d['eta_hydro_after_stderr'])} "
          f"| {f(d['eta_contact_before'], d['eta_contact_before_stderr'])} "
          f"| {f(d['eta_r_before'], d['eta_r_before_stderr'])} | {d['eta_hydro_before']:.1f} "
          f"| {d['eta_contact_dashpot_before']:.1f} / {d['eta_contact_dashpot_after']:.1f} "
          f"| {cpu:.1f} |")
PY
