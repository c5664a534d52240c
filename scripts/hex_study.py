#!/usr/bin/env python3
"""Resolution study of every hex run of the paper (docs/hex.md, "Resolution study").

Reads five reproductions made by `foamgrowth paper` (scripts/hex_study.sh makes them):
the shipped one and, about it, a coarser and a finer element size h and a looser and a
tighter step tolerance rtol. For every hex run and two quantities -- the final area ratio
and the peak of lambda_max - lambda_min of A over the run (`peak_eig_diff`) -- it prints
the three values of each study, the observed order, the Richardson-extrapolated limit and
the distance of the shipped value from it.

Richardson extrapolation needs the asymptotic range: the two differences of one sign and
an observed order between 0.5 and 6. Where they are not (the changes are of mixed sign,
as remeshing at step-dependent times makes them at the 0.1 % level), no limit is
extrapolated; the error bar of the shipped value is then the largest distance between the
three levels (`spread`), which bounds it as long as the finest level is closer to the
limit than the spread. One-signed changes with an order below 0.5 converge too slowly for
that: unless all of them are below a quarter of the tolerance (noise), the error bar is
unknown (`slow`) and the acceptance is not established. Standard library only:

    python3 scripts/hex_study.py CENTER H_COARSE H_FINE RTOL_COARSE RTOL_FINE > docs/results/hex_study.md
"""
import glob, json, math, os, sys

RATIO_TOL = 0.005  # the issue's acceptance: area ratio within 0.5 % of its limit
PEAK_TOL = 0.02  # peak of lambda_max - lambda_min within 2 %


def runs(root):
    out = {}
    for p in glob.glob(os.path.join(root, "runs", "*", "summary.json")):
        s = json.load(open(p))
        if s["input"]["case"].get("model") != "hex":
            continue
        o = s.get("outcome") or {}
        v = dict(zip(o.get("columns", []), o.get("final_values", [])))
        inv = {i["name"]: i["max_abs"] for i in o.get("invariants", [])}
        out[os.path.basename(os.path.dirname(p))] = {
            "status": s.get("status"),
            "h": s["input"]["case"]["mesh"]["h"],
            "rtol": s["input"]["numerics"]["rtol"],
            "ratio": v.get("area_ratio", float("nan")) if s.get("status") == "completed" else float("nan"),
            "peak": inv.get("peak_eig_diff", float("nan")),
            "steps": (o.get("solver") or {}).get("steps", 0),
            "wall": s.get("wall_time_s", float("nan")),
            "time_error": inv.get("time_error_area_ratio", float("nan")),
        }
    return out


def study(q1, q2, q3, rho, tol):
    """q1 coarse, q2 shipped, q3 fine; rho the refinement ratio. Returns
    (order or None, limit or None, relative error bar of q2, how)."""
    if any(math.isnan(q) for q in (q1, q2, q3)):
        return None, None, float("nan"), "failed"
    d1, d2 = q1 - q2, q2 - q3
    scale = abs(q3)
    if abs(d2) <= 1e-12 * scale:
        return None, q3, abs(d2) / scale, "converged"
    if d1 * d2 > 0:
        p = math.log(abs(d1) / abs(d2)) / math.log(rho)
        if 0.5 <= p <= 6:
            lim = q3 + (q3 - q2) / (rho ** p - 1)
            return p, lim, abs(q2 - lim) / abs(lim), "Richardson"
        spread = max(abs(d1), abs(d2), abs(q1 - q3)) / scale
        if p < 0.5 and spread > tol / 4:
            # One-signed, slow and not small: the limit may lie well beyond the levels.
            return p, None, float("inf"), "slow"
        if p < 0.5:
            # One-signed but all changes below a quarter of the tolerance: noise-level.
            return p, None, spread, "spread"
        return p, None, max(abs(d1), abs(d2)) / scale, "spread"
    return None, None, max(abs(d1), abs(d2), abs(q1 - q3)) / scale, "spread"


def pct(x):
    return "?" if math.isinf(x) else f"{100 * x:.3f} %"


def fmt(x, spec):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def main(argv):
    if len(argv) != 6:
        sys.exit(__doc__)
    center, hc, hf, tc, tf = (runs(d) for d in argv[1:])
    names = sorted(center, key=lambda n: (int(n[3:].split("-")[0].split("_")[0]), n))
    any_run = center[names[0]]
    lv = lambda r: next(iter(r.values()))
    h = (lv(hc)["h"], any_run["h"], lv(hf)["h"])
    t = (lv(tc)["rtol"], any_run["rtol"], lv(tf)["rtol"])
    rho_h, rho_t = h[0] / h[1], t[0] / t[1]
    print(f"Levels: h = {h[0]:g}, {h[1]:g} (shipped), {h[2]:g} at rtol = {any_run['rtol']:g}; "
          f"rtol = {t[0]:g}, {t[1]:g} (shipped), {t[2]:g} at h = {any_run['h']:g}.")
    print(f"Acceptance: area ratio within {100 * RATIO_TOL:g} % and peak within {100 * PEAK_TOL:g} % "
          "of the limit in each study. `R` = Richardson limit (order p), `s` = no asymptotic range, "
          "the error bar is the spread of the three levels; `slow` = one-signed changes with an "
          "observed order below 0.5 and a spread above a quarter of the tolerance, so the limit may lie "
          "beyond the levels and no error bar is given (below a quarter of the tolerance such changes "
          "count as noise and the spread is the error bar).\n")
    fails = []
    for qty, tol, label in (("ratio", RATIO_TOL, "Final area ratio"), ("peak", PEAK_TOL, "Peak of λ_max − λ_min over the run")):
        print(f"### {label}\n")
        print(f"| run | h = {h[0]:g} | {h[1]:g} | {h[2]:g} | p | error in h | rtol = {t[0]:g} | {t[1]:g} | {t[2]:g} | p | error in rtol | holds |")
        print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
        for n in names:
            c = center[n]
            get = lambda r: r.get(n, {}).get(qty, float("nan"))
            ph, lh, eh, how_h = study(get(hc), c[qty], get(hf), rho_h, tol)
            pt, lt, et, how_t = study(get(tc), c[qty], get(tf), rho_t, tol)
            ok = eh <= tol and et <= tol  # False for an unknown (infinite) error bar
            if not ok:
                fails.append(f"{n} ({qty})")
            mark = lambda how: {"Richardson": "R", "spread": "s", "slow": "slow", "converged": "c", "failed": "!"}[how]
            print(f"| {n} | {fmt(get(hc), '.5f')} | {c[qty]:.5f} | {fmt(get(hf), '.5f')} | {fmt(ph, '.2f')} | "
                  f"{pct(eh)} {mark(how_h)} | {fmt(get(tc), '.5f')} | {c[qty]:.5f} | {fmt(get(tf), '.5f')} | "
                  f"{fmt(pt, '.2f')} | {pct(et)} {mark(how_t)} | {'yes' if ok else '**no**'} |")
        print()
    print("### Cost of the levels (accepted steps, wall seconds; two runs at a time)\n")
    print(f"| run | h = {h[0]:g} | {h[1]:g} (shipped) | {h[2]:g} | rtol = {t[0]:g} | {t[2]:g} | time_error_area_ratio (shipped) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for n in names:
        cell = lambda r: f"{r[n]['steps']}, {r[n]['wall']:.0f} s" if n in r else "–"
        print(f"| {n} | {cell(hc)} | {cell(center)} | {cell(hf)} | {cell(tc)} | {cell(tf)} | {center[n]['time_error']:.1e} |")
    print()
    print("Every run holds." if not fails else "Not held or not established: " + ", ".join(fails) + ".")


if __name__ == "__main__":
    main(sys.argv)
