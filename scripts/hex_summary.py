#!/usr/bin/env python3
"""One table of every hex run of the paper's figures (docs/results/paper/runs/*, written by
`foamgrowth paper --out docs/results/paper`).

For each member: status, final time, final P_g, final areas, the gas area per domain
against the Γ = ∞ limit of docs/model.md §6 (10 a0 + 9 Φ A_f), the run-time invariants, the
number of remeshes and the wall time. Standard library only:
    python3 scripts/hex_summary.py > docs/results/hex_runs.md
"""
import glob, json, math, os

PHI = 0.32
def limit(lattice_note, spacing, r1, r2):
    gas0 = math.pi * (r1 * r1 / 12 + r2 * r2 / 6)
    af = spacing * spacing * math.sqrt(3) / 8 - gas0
    return 10 * gas0 + 9 * PHI * af

print("| figure | member | status | t_end | P_g (1, 2) | a1 | a2 | ratio | gas area | limit | deviation | gas_defect | identity_defect | remeshes | wall s |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
paths = glob.glob("docs/results/paper/runs/*/summary.json")
def fig_number(p):
    name = p.split("/")[4]
    return int(name[3:].split("-")[0].split("_")[0])
for d in sorted(paths, key=lambda p: (fig_number(p), p)):
    s = json.load(open(d))
    if s["input"]["case"].get("model") != "hex" and "cell" not in s["input"]["case"]:
        continue
    name = d.split("/")[4]
    fig, _, member = name.partition("-")
    member = member or "–"
    o = s.get("outcome") or {}
    cols = o.get("columns", [])
    v = dict(zip(cols, o.get("final_values", [])))
    case = s["input"]["case"]
    cell = case["cell"]
    if cell.get("kind") == "bidisperse":
        lim = limit("", cell["spacing"], cell["r1"], cell["r2"])
    else:
        lim = float("nan")
    inv = {i["name"]: i["max_abs"] for i in o.get("invariants", [])}
    remeshes = sum(1 for e in o.get("events", []) if e["what"].startswith("remeshed"))
    gas = v.get("gas_area", float("nan"))
    print(f"| {fig} | {member} | {s['status']} | {o.get('t_final', float('nan')):g} | "
          f"{v.get('pg_1', float('nan')):.1e}, {v.get('pg_2', float('nan')):.1e} | {v.get('area_1', 0):.4f} | "
          f"{v.get('area_2', 0):.4f} | {v.get('area_ratio', 0):.4f} | {gas:.4f} | {lim:.4f} | "
          f"{100 * (gas - lim) / lim:+.3f} % | {inv.get('gas_defect', float('nan')):.1e} | {inv.get('identity_defect', float('nan')):.1e} | "
          f"{remeshes} | {s.get('wall_time_s', float('nan')):.0f} |")
