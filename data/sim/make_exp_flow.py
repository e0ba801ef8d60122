#!/usr/bin/env python3
"""A synthetic experimental flow curve with known truth from a simulated flow-curve table.

Reads a `shearrev sweep` flowcurve.csv (stress_reduced, eta_r), maps it to SI with a chosen
stress scale sigma0 [Pa] and solvent viscosity eta0 [Pa s], interpolates log eta_r linearly in
log stress onto a rheometer-like grid of stresses inside the simulated range, adds 2 % noise
(seeded), and writes a flow-curve CSV as `shearrev onset` reads it, plus the truth as JSON.
  python3 data/sim/make_exp_flow.py FLOWCURVE.csv OUT.csv TRUTH.json [SIGMA0_PA] [ETA0_PA_S] [RADIUS_M]
(defaults: sigma0 = 2 Pa, eta0 = 1.78 Pa s, a = 0.7e-6 m; README.md runs it on
data/sim/seed_fig3c_flowcurve.csv, the measured flow curve of data/sim/seed_fig3c.toml)
"""
import csv, json, math, os, random, sys

src, out, truth = sys.argv[1:4]
sigma0 = float(sys.argv[4]) if len(sys.argv) > 4 else 2.0
eta0 = float(sys.argv[5]) if len(sys.argv) > 5 else 1.78
radius = float(sys.argv[6]) if len(sys.argv) > 6 else 0.7e-6
rows = list(csv.DictReader(open(src)))
for path in (out, truth):
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
pts = sorted((float(r["stress_reduced"]), float(r["eta_r"])) for r in rows)
ls = [math.log(p[0]) for p in pts]
le = [math.log(p[1]) for p in pts]
rng = random.Random(1)
n = 16
with open(out, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["shear rate [1/s]", "shear stress [Pa]", "viscosity [Pa s]", "temperature [C]"])
    for i in range(n):
        x = ls[0] + (ls[-1] - ls[0]) * i / (n - 1)
        k = min(max(sum(1 for v in ls if v <= x) - 1, 0), len(ls) - 2)
        t = (x - ls[k]) / (ls[k + 1] - ls[k])
        eta_r = math.exp(le[k] + t * (le[k + 1] - le[k])) * math.exp(0.02 * rng.gauss(0, 1))
        stress = sigma0 * math.exp(x)
        eta = eta0 * eta_r
        w.writerow([f"{stress / eta:.10g}", f"{stress:.10g}", f"{eta:.10g}", "20.0"])
json.dump({"sigma0_Pa": sigma0, "eta0_Pa_s": eta0, "radius_m": radius,
           "critical_load_N": sigma0 * radius * radius, "noise": 0.02, "source": src},
          open(truth, "w"), indent=2)
