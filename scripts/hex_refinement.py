#!/usr/bin/env python3
"""Tables of the Fig. 5 (beta = 1/2) refinement study from the sweep outputs.

Run the two sweeps first:
    foamgrowth run cases/studies/fig5_beta05_refine_h.toml    --out docs/results/fig5_refine_h
    foamgrowth run cases/studies/fig5_beta05_refine_rtol.toml --out docs/results/fig5_refine_rtol
then `python3 scripts/hex_refinement.py > docs/results/fig5_refine.md`. Standard library only.

With arguments, the h-tables of the studies named (directories under docs/results/), e.g.
the fluids of docs/rheology.md:
    python3 scripts/hex_refinement.py fig5_giesekus_refine_h fig5_fene_p_refine_h
"""
import csv, glob, math, os, sys

def members(study):
    out = []
    for d in sorted(glob.glob(f"docs/results/{study}/members/*/")):
        label = os.path.basename(d.rstrip("/")).split("_", 1)[1]
        with open(os.path.join(d, "timeseries.csv")) as f:
            rows = list(csv.DictReader(f))
        out.append((label, rows))
    return out

def table(study, what):
    ms = members(study)
    if len(ms) < 3:
        sys.exit(f"{study}: expected 3 members, found {len(ms)}")
    key = lambda lab: float(lab.split("=")[1])
    ms.sort(key=lambda m: -key(m[0]))  # coarse → fine
    times = [float(r["t"]) for r in ms[0][1]]
    print(f"### {what}\n")
    heads = " | ".join(m[0] for m in ms)
    print(f"| t | {heads} | coarse − mid | mid − fine | observed order |")
    print("|---|" + "---|" * (len(ms) + 3))
    worst = [0.0, 0.0]
    for k, t in enumerate(times):
        if t == 0.0:
            continue
        v = [float(m[1][k]["area_ratio"]) for m in ms]
        d1, d2 = v[0] - v[1], v[1] - v[2]
        worst = [max(worst[0], abs(d1)), max(worst[1], abs(d2))]
        ratio = abs(d1 / d2) if d2 != 0 else float("inf")
        order = f"{math.log(ratio) / math.log(2):.2f}" if 0 < ratio < float("inf") else "–"
        print(f"| {t:g} | " + " | ".join(f"{x:.5f}" for x in v) + f" | {d1:+.2e} | {d2:+.2e} | {order} |")
    print(f"\nLargest |difference| over the curve: coarse − mid {worst[0]:.2e}, mid − fine {worst[1]:.2e}.\n")
    g = [float(m[1][-1]["gas_area"]) for m in ms]
    print("Gas area per domain at t = 10 (docs/model.md §6 limit 9.8059): " + ", ".join(f"{m[0]}: {x:.5f}" for m, x in zip(ms, g)) + "\n")

if len(sys.argv) > 1:
    for study in sys.argv[1:]:
        table(study, f"{study}: area ratio against element size h (rtol = 1e-3); h halves from column to column")
    sys.exit(0)
table("fig5_refine_h", "Area ratio against element size h (rtol = 1e-3); h halves from column to column")
table("fig5_refine_rtol", "Area ratio against step tolerance rtol (h = 0.08); rtol falls by ~3 from column to column (order column assumes a factor 2: read the differences)")
