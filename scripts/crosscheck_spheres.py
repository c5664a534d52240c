#!/usr/bin/env python3
"""Independent cross-check of the foamgrowth "spheres" model (Everitt, Harlen & Wilson 2006, §4).

Usage:  python crosscheck_spheres.py PATH/TO/foamgrowth [--quick]

Two spherical bubbles in unbounded Oldroyd-B fluid sharing one gas pressure (instantaneous
diffusion, Gamma = inf).  The conformation components A_rr and N = A_rr - A_tt are integrated
directly (no logarithms) at Gauss-Legendre nodes of the mapped Lagrangian coordinate
x = v0 * s / (1 - s), s in (0, 1), so the whole of [0, inf) is covered without truncation;
time integration is scipy's Radau with an analytic Jacobian.  The script then runs foamgrowth
on equivalent case files (written to a temporary directory) and prints a Markdown report.
Only the standard library, numpy and scipy are used; nothing is written outside the temp dir.
"""
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

RA = 0.1  # p_a / p_g0
PHI = 0.32
TIMES = [0.01, 0.1, 1.0, 10.0, 100.0]
CASES = [  # (label, beta, De, v0, X)
    ("beta=5/6, De=1.5, v0=(1, 0.3)", 5.0 / 6.0, 1.5, (1.0, 0.3), 10.0),
    ("beta=10/11, De=9/11, v0=(1, 0.05)", 10.0 / 11.0, 9.0 / 11.0, (1.0, 0.05), 10.0),
]
QUANT = ["v_1", "v_2", "P_g"]


class Spheres:
    """State y = [v_1, v_2, A_1(n), N_1(n), A_2(n), N_2(n)]."""

    def __init__(self, beta, De, v0, X, n):
        self.beta, self.De, self.v0, self.n = beta, De, np.asarray(v0, float), n
        self.PX = PHI * X
        self.S0 = self.v0.sum() + self.PX  # initial gas content (units of p_g0 * volume)
        self.c = 3.0 / (4.0 * (1.0 - beta))
        s, w = np.polynomial.legendre.leggauss(n)
        s, w = 0.5 * (s + 1.0), 0.5 * w  # nodes/weights on (0, 1)
        # per bubble: node positions x_j and quadrature weights W_j for int_0^inf f(x) dx
        self.x = [v * s / (1.0 - s) for v in self.v0]
        self.W = [v * w / (1.0 - s) ** 2 for v in self.v0]

    def y0(self):
        n = self.n
        return np.concatenate([self.v0, np.ones(n), np.zeros(n), np.ones(n), np.zeros(n)])

    def split(self, y):
        n = self.n
        return y[:2], [(y[2 + 2 * k * n: 2 + (2 * k + 1) * n], y[2 + (2 * k + 1) * n: 2 + (2 * k + 2) * n])
                       for k in range(2)]

    def pg(self, v):
        pi = self.S0 / (v.sum() + self.PX)
        return (pi - RA) / (1.0 - RA)

    def rates(self, v, AN):
        """vdot_k and the pieces needed by rhs/jac."""
        P = self.pg(v)
        out = []
        for k in range(2):
            A, N = AN[k]
            g = 1.0 / (self.x[k] + v[k])
            I = np.dot(self.W[k], N * g)
            brack = self.De * P + (2.0 / 3.0) * self.beta * I
            out.append((g, I, brack, v[k] * self.c * brack))
        return P, out

    def rhs(self, t, y):
        v, AN = self.split(y)
        _, r = self.rates(v, AN)
        dy = [np.array([r[0][3], r[1][3]])]
        for k in range(2):
            A, N = AN[k]
            g, _, _, q = r[k]
            dy.append(-(4.0 / 3.0) * q * g * A - (A - 1.0))
            dy.append((2.0 / 3.0) * q * g * (N - 3.0 * A) - N)
        return np.concatenate(dy)

    def jac(self, t, y):
        n = self.n
        v, AN = self.split(y)
        P, r = self.rates(v, AN)
        J = np.zeros((y.size, y.size))
        V = v.sum() + self.PX
        dP = -(self.S0 / V ** 2) / (1.0 - RA)  # dP_g/dv_m, same for both m
        for k in range(2):
            A, N = AN[k]
            g, I, brack, q = r[k]
            ia, iN = 2 + 2 * k * n, 2 + (2 * k + 1) * n
            dI = -np.dot(self.W[k], N * g * g)  # dI_k/dv_k
            dq_dv = v[k] * self.c * self.De * dP * np.ones(2)
            dq_dv[k] += self.c * brack + v[k] * self.c * (2.0 / 3.0) * self.beta * dI
            dq_dN = v[k] * self.c * (2.0 / 3.0) * self.beta * self.W[k] * g
            J[k, :2] = dq_dv
            J[k, iN:iN + n] = dq_dN
            # A equation
            dgv = np.zeros((n, 2))
            dgv[:, k] = -g * g  # dg/dv_m
            J[ia:ia + n, :2] = -(4.0 / 3.0) * (A * g)[:, None] * dq_dv[None, :] \
                - (4.0 / 3.0) * q * (A[:, None] * dgv)
            J[ia:ia + n, ia:ia + n] = np.diag(-(4.0 / 3.0) * q * g - 1.0)
            J[ia:ia + n, iN:iN + n] = -(4.0 / 3.0) * np.outer(A * g, dq_dN)
            # N equation
            M = N - 3.0 * A
            J[iN:iN + n, :2] = (2.0 / 3.0) * (M * g)[:, None] * dq_dv[None, :] \
                + (2.0 / 3.0) * q * (M[:, None] * dgv)
            J[iN:iN + n, ia:ia + n] = np.diag(-2.0 * q * g)
            J[iN:iN + n, iN:iN + n] = (2.0 / 3.0) * np.outer(M * g, dq_dN) \
                + np.diag((2.0 / 3.0) * q * g - 1.0)
        return J

    def solve(self, times, rtol=1e-10, atol=1e-12):
        sol = solve_ivp(self.rhs, (0.0, times[-1]), self.y0(), method="Radau", t_eval=times,
                        jac=self.jac, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(sol.message)
        res = []
        for i in range(len(times)):
            v = sol.y[:2, i]
            res.append((v[0], v[1], self.pg(v)))
        return np.array(res)  # shape (len(times), 3)


def run_foamgrowth(binary, tmp, tag, beta, De, v0, X, cells, rtol, atol, far_field=None):
    case = Path(tmp) / f"{tag}.toml"
    ff = f"far_field = {far_field!r}\n" if far_field else ""
    case.write_text(
        f'model = "spheres"\n[fluid]\nDe = {De!r}\nbeta = {beta!r}\nPhi = {PHI!r}\n'
        f"[bubbles]\nvolumes = [{v0[0]!r}, {v0[1]!r}]\nreservoir = {X!r}\n"
        f"[numerics]\ncells = {cells}\nrtol = {rtol!r}\natol = {atol!r}\nt_end = {TIMES[-1]!r}\n{ff}"
        f'sampling = {{ kind = "times", times = {TIMES!r} }}\n')
    out = Path(tmp) / tag
    subprocess.run([binary, "run", str(case), "--out", str(out), "-q"], check=True,
                   stdout=subprocess.DEVNULL)
    rows = {}
    with open(out / "timeseries.csv") as f:
        for row in csv.DictReader(f):
            rows[float(row["t"])] = (float(row["size_1"]), float(row["size_2"]), float(row["pg_1"]))
    return np.array([rows[t] for t in TIMES])


def rel(a, b):
    return np.abs(a - b) / np.abs(b)


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    binary, quick = sys.argv[1], "--quick" in sys.argv
    nodes = [16, 32, 64] if quick else [16, 32, 64, 128, 256]
    fg_runs = [("64 cells, rtol 1e-6, atol 1e-9 (production)", 64, 1e-6, 1e-9, None),
               ("64 cells, rtol 1e-8, atol 1e-11", 64, 1e-8, 1e-11, None),
               ("256 cells, rtol 1e-10, atol 1e-13", 256, 1e-10, 1e-13, None),
               ("1024 cells, rtol 1e-10, atol 1e-13", 1024, 1e-10, 1e-13, None)]
    if not quick:
        fg_runs.append(("1024 cells, rtol 1e-10, atol 1e-13, far_field 1e6", 1024, 1e-10, 1e-13, 1e6))
    richardson = ("Richardson extrapolation of 256 and 1024 cells (rtol 1e-10), order 2",
                  None, None, None, None)
    print("# Cross-check of foamgrowth `spheres` against an independent Python solver\n")
    print(f"Times: {TIMES}. Python: Gauss-Legendre in s, x = v0 s/(1-s), Radau rtol 1e-10, "
          "atol 1e-12. Relative differences |a-b|/|b|.\n")
    summary = []
    with tempfile.TemporaryDirectory() as tmp:
        for ci, (label, beta, De, v0, X) in enumerate(CASES):
            print(f"## Case {ci + 1}: {label}, X = {X}, Phi = {PHI}, p_a/p_g0 = {RA}\n")
            print("### Python self-convergence (max over times of relative change vs previous n)\n")
            print("| nodes/bubble | max rel change v_1 | v_2 | P_g | wall s |\n|---|---|---|---|---|")
            prev = None
            for n in nodes:
                t0 = time.time()
                ref = Spheres(beta, De, v0, X, n).solve(TIMES)
                dt = time.time() - t0
                if prev is None:
                    print(f"| {n} | - | - | - | {dt:.1f} |")
                else:
                    d = rel(prev, ref).max(axis=0)
                    print(f"| {n} | {d[0]:.2e} | {d[1]:.2e} | {d[2]:.2e} | {dt:.1f} |")
                prev = ref
            t0 = time.time()
            tight = Spheres(beta, De, v0, X, nodes[-1]).solve(TIMES, rtol=1e-12, atol=1e-14)
            d = rel(ref, tight).max(axis=0)
            print(f"| {nodes[-1]}, rtol 1e-12, atol 1e-14 (vs rtol 1e-10) | {d[0]:.2e} | {d[1]:.2e} "
                  f"| {d[2]:.2e} | {time.time() - t0:.1f} |")
            print(f"\n### Reference values (Python, {nodes[-1]} nodes/bubble)\n")
            print("| t | v_1 | v_2 | P_g |\n|---|---|---|---|")
            for i, t in enumerate(TIMES):
                print(f"| {t:g} | {ref[i, 0]:.12g} | {ref[i, 1]:.12g} | {ref[i, 2]:.12g} |")
            fgs = {}
            for ri, (rlabel, cells, rt, at, ff) in enumerate(fg_runs + [richardson]):
                if cells is None:  # Richardson extrapolation of the 256- and 1024-cell runs (order 2)
                    fg = fgs[1024] + (fgs[1024] - fgs[256]) / 15.0
                else:
                    fg = run_foamgrowth(binary, tmp, f"c{ci}r{ri}", beta, De, v0, X, cells, rt, at, ff)
                    if rt == 1e-10 and ff is None:
                        fgs[cells] = fg
                d = rel(fg, ref)
                summary.append((label, rlabel, d[:, :2].max(), d[:-1, 2].max(), d[-1, 2],
                                np.abs(fg[-1, 2] - ref[-1, 2])))
                print(f"\n### foamgrowth, {rlabel}: relative difference from Python\n")
                print("| t | v_1 | v_2 | P_g |\n|---|---|---|---|")
                for i, t in enumerate(TIMES):
                    print(f"| {t:g} | {d[i, 0]:.2e} | {d[i, 1]:.2e} | {d[i, 2]:.2e} |")
            print()
    print("## Summary: largest relative difference per foamgrowth run\n")
    print("| case | foamgrowth run | v_1, v_2 (all t) | P_g (t <= 10) | P_g (t = 100) "
          "| abs. diff P_g (t = 100) |\n|---|---|---|---|---|---|")
    for s in summary:
        print(f"| {s[0]} | {s[1]} | {s[2]:.2e} | {s[3]:.2e} | {s[4]:.2e} | {s[5]:.1e} |")


if __name__ == "__main__":
    main()
