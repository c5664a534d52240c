#!/usr/bin/env python3
"""Independent cross-check of foamgrowth's finite-element solvers with scikit-fem.

Usage:  python3 scripts/crosscheck_fem.py [--h 0.1,0.05,0.02] [--no-export] [--md PATH]

`cargo run --release -- fem-export` meshes the hex cell, solves one Stokes problem and one
backward-Euler diffusion step and writes, per element size h, `target/fem-export/hex_h{h}.json`:
the six-node mesh, tagged boundary edges, the data and the Rust solutions with their timings.
This script solves the same two discrete problems again with scikit-fem's own assembly
(MeshTri2 isoparametric geometry, the exported quadrature rule), written from the mathematical
description in docs/crosscheck_fem.md and not from the Rust code, compares the solutions, and
prints and writes a Markdown report (default docs/crosscheck_fem.md).  Exit status 1 if the
agreement is worse than the tolerances (TOL below), 2 on a usage or set-up error.

The script sets up its own environment: a venv at target/crosscheck-venv with scikit-fem,
numpy, scipy and pypardiso, into which it re-executes itself.
"""
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / "target" / "crosscheck-venv"
PACKAGES = ["scikit-fem", "numpy", "scipy", "pypardiso"]


def ensure_venv():
    """Re-exec inside target/crosscheck-venv, creating it and installing the packages if needed."""
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    py = VENV / "bin" / "python"
    if not py.exists():
        print(f"creating {VENV}", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    probe = subprocess.run([str(py), "-c", "import skfem, numpy, scipy, pypardiso"],
                           capture_output=True)
    if probe.returncode != 0:
        print(f"installing {' '.join(PACKAGES)} into {VENV}", file=sys.stderr)
        subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--upgrade", "pip"], check=True)
        subprocess.run([str(py), "-m", "pip", "install", "--quiet", *PACKAGES], check=True)
    os.execv(str(py), [str(py), str(Path(__file__).resolve()), *sys.argv[1:]])


ensure_venv()

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
from importlib.metadata import version  # noqa: E402

import numpy as np  # noqa: E402
import pypardiso  # noqa: E402
import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402
from skfem import (Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementVector,  # noqa: E402
                   FacetBasis, LinearForm, MeshTri2)
from skfem.helpers import ddot, div, dot, sym_grad  # noqa: E402

# Tolerances on max|Δ| / max|value|.  The brief asked for 1e-8 on u, P, ε and 1e-10 on c, π.
# The Stokes one is tightened to 1e-10: the observed agreement is <= 1e-12 (pressure, the least
# well-determined part, at h = 0.02), while a plausible implementation slip -- a 3-point instead
# of the 4-point rule on the curved bubble edges -- changes P by only 2e-9 at h = 0.05 and 6e-11
# at h = 0.02, which 1e-8 would let through (see the edge-rule table in the report).
TOL = {"u": 1e-10, "P": 1e-10, "eps": 1e-10, "c": 1e-10, "pi": 1e-10}
# Gauss-Legendre points per curved bubble edge.  The tension integrand t·∂v/∂s ds is rational
# on a quadratic edge, so the result depends on the rule; 4 points reproduces the Rust solution
# to round-off (found by the scan in the report), EDGE_SCAN shows the others, the last entry
# being effectively exact.
EDGE_POINTS = 4
EDGE_SCAN = [2, 3, 4, 5, 6, 10]


# ----------------------------------------------------------------------------------------------
# Mesh: the exported six-node triangles as a scikit-fem MeshTri2, with node maps both ways
# ----------------------------------------------------------------------------------------------
class Mesh:
    def __init__(self, d):
        self.nodes = np.asarray(d["nodes"], float)              # (n, 2), ours
        self.nv = int(d["n_vertices"])
        self.tri = np.asarray(d["triangles"], np.int64)          # (nt, 6), ours
        self.bedges = np.asarray(d["boundary_edges"], np.int64)  # (nb, 4)
        self.sides = d["sides"]
        n = len(self.nodes)
        # MeshTri2 accepts the "external" high-order format: t has 6 rows, rows 3..5 being the
        # extra nodes in the order of skfem's facet dofs; for ElementTriP2 on a triangle the
        # facets are (0,1), (1,2), (0,2) -- the same edges as our m01, m12, m20.  It relabels
        # the vertices (np.unique of rows 0..2) and numbers the edge nodes nv + facet index.
        self.m = MeshTri2(doflocs=self.nodes.T.copy(), t=self.tri.T.copy())
        uniq = np.unique(self.tri[:, :3])
        if len(uniq) != self.nv or uniq[-1] != self.nv - 1:
            raise RuntimeError("vertices are not exactly the nodes 0..n_vertices-1")
        sk = np.full(n, -1, np.int64)                            # our node -> skfem scalar P2 dof
        sk[uniq] = np.arange(len(uniq))
        edofs = self.m.dofs.element_dofs                         # (6, nt) for ElementTriP2
        for k in range(3, 6):
            sk[self.tri[:, k]] = edofs[k]
        if (sk < 0).any() or len(np.unique(sk)) != n:
            raise RuntimeError("node map is not a bijection")
        if not np.array_equal(edofs[:3], sk[self.tri[:, :3]].T):
            raise RuntimeError("vertex relabelling mismatch")
        self.sk = sk
        self.ours = np.empty(n, np.int64)
        self.ours[sk] = np.arange(n)
        self.map_defect = float(np.abs(self.m.doflocs[:, sk] - self.nodes.T).max())
        if self.map_defect != 0.0:
            raise RuntimeError(f"node coordinates moved in the map: {self.map_defect}")
        # skfem facet index of each boundary edge (and check its edge dof is our midpoint)
        fac = self.m.facets
        key = {(int(a), int(b)): f for f, (a, b) in enumerate(fac.T)}
        self.bfacet = np.array([key[tuple(sorted((int(sk[a]), int(sk[b]))))] for a, b, _, _ in self.bedges])
        if not np.array_equal(self.m.nvertices + self.bfacet, sk[self.bedges[:, 2]]):
            raise RuntimeError("boundary edge midpoints do not match skfem's facet dofs")

    def side_nodes(self, pred):
        """Our node indices on boundary edges whose side satisfies pred(side)."""
        sel = [k for k, s in enumerate(self.sides) if pred(s)]
        e = self.bedges[np.isin(self.bedges[:, 3], sel)]
        return np.unique(e[:, :3])


def p2_images(mesh, X):
    """Isoparametric images of reference points X (2, nq), computed here from our node order."""
    xi, eta = X
    l0, l1, l2 = 1 - xi - eta, xi, eta
    N = np.array([l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), 4 * l0 * l1, 4 * l1 * l2, 4 * l2 * l0])
    P = mesh.nodes[mesh.tri]                                     # (nt, 6, 2)
    return np.einsum("kq,tkc->ctq", N, P)                        # (2, nt, nq)


# ----------------------------------------------------------------------------------------------
# Stokes (Taylor-Hood P2-P1, u = ε x + u', u'·n = 0 on mirrors, test functions alike)
# ----------------------------------------------------------------------------------------------
@BilinearForm
def a_visc(u, v, w):
    return 2.0 * w.mu * ddot(sym_grad(u), sym_grad(v))


@BilinearForm
def b_div(u, q, w):
    return -div(u) * q


@LinearForm
def l_tau(v, w):
    g = v.grad
    return -(w.txx * g[0][0] + w.txy * (g[0][1] + g[1][0]) + w.tyy * g[1][1])


@LinearForm
def l_gas(v, w):
    return -w.dep * dot(w.n, v)


@LinearForm
def l_tension(v, w):
    t = np.array([-w.n[1], w.n[0]])               # ±tangent; the term is quadratic in t
    g = v.grad
    return -w.invgamma * sum(t[i] * g[i][j] * t[j] for i in range(2) for j in range(2))


def stokes(mesh, d, X, W):
    out = {}
    De, beta, invG = d["stokes_params"]
    Pg = d["gas_pressure"]
    n = len(mesh.nodes)
    t0 = time.perf_counter()
    ub = Basis(mesh.m, ElementVector(ElementTriP2()), quadrature=(X, W))
    pb = ub.with_element(ElementTriP1())
    out["points_defect"] = float(np.abs(ub.mapping.F(X) - p2_images(mesh, X)).max())
    nt, nq = len(mesh.tri), X.shape[1]
    tau = np.asarray(d["polymer_stress"], float).reshape(nt, nq, 3)
    # vector dof of (our node, component)
    vdof = np.empty((n, 2), np.int64)
    s = mesh.sk
    isv = s < mesh.m.nvertices
    for c in range(2):
        vdof[isv, c] = ub.nodal_dofs[c, s[isv]]
        vdof[~isv, c] = ub.facet_dofs[c, s[~isv] - mesh.m.nvertices]
    assert np.abs(ub.doflocs[:, vdof[:, 0]] - mesh.nodes.T).max() == 0.0
    pdof = pb.nodal_dofs[0, s[:mesh.nv]]                         # our vertex -> skfem P1 dof

    K = a_visc.assemble(ub, mu=1.0 - beta)
    B = b_div.assemble(ub, pb)
    f_tau = l_tau.assemble(ub, txx=tau[:, :, 0], txy=tau[:, :, 1], tyy=tau[:, :, 2])
    def edge_loads(npts):
        """Bubble-edge loads with an npts-point Gauss-Legendre rule on each quadratic edge."""
        f_gas = np.zeros(ub.N)
        f_ten = np.zeros(ub.N)
        ndot = []
        for k, side in enumerate(mesh.sides):
            if side["kind"] != "bubble":
                continue
            sel = mesh.bedges[:, 3] == k
            fb = FacetBasis(mesh.m, ElementVector(ElementTriP2()), facets=mesh.bfacet[sel],
                            intorder=2 * npts - 1)
            assert fb.X.shape[1] == npts
            f_gas += l_gas.assemble(fb, dep=De * Pg[side["bubble"]])
            f_ten += l_tension.assemble(fb, invgamma=invG)
            # outward normal check: fluid on the left of a->b means n·(t_y, -t_x) > 0
            e = mesh.bedges[sel]
            ch = mesh.nodes[e[:, 1]] - mesh.nodes[e[:, 0]]
            ndot.append((fb.normals[0] * ch[:, 1:2] - fb.normals[1] * ch[:, 0:1]).min())
        return f_gas, f_ten, min(ndot)

    # The export records the rule it used (newer exports); fall back to the known 4 points.
    f_gas, f_ten, nd = edge_loads(int(d.get("edge_quadrature_points", EDGE_POINTS)))
    out["normal_check"] = float(nd)
    assert out["normal_check"] > 0, "facet normals are not the fluid's outward normals"

    # ε load: nodes on a bubble side and on a mirror with offset != 0
    O1 = np.asarray(d["bubble_centres"][0], float)
    F_eps, n_eps = 0.0, 0
    mir_off = [k for k, sd in enumerate(mesh.sides) if sd["kind"] == "mirror" and sd["offset"] != 0.0]
    for k in mir_off:
        on_m = set(mesh.side_nodes(lambda sd, k=k: sd is mesh.sides[k]).tolist())
        for i, ctr in enumerate(d["bubble_centres"]):
            on_b = set(mesh.side_nodes(lambda sd, i=i: sd["kind"] == "bubble" and sd["bubble"] == i).tolist())
            for j in on_m & on_b:
                F_eps += mesh.sides[k]["offset"] * De * Pg[i] * np.linalg.norm(mesh.nodes[j] - np.asarray(ctr))
                n_eps += 1
    out["F_eps"], out["n_eps_nodes"] = F_eps, n_eps

    # transformation T: reduced (u' in rotated node bases, then ε) -> full velocity dofs
    normals = [[] for _ in range(n)]
    for a, b, m, k in mesh.bedges:
        if mesh.sides[k]["kind"] == "mirror":
            for j in (a, b, m):
                if k not in [kk for kk, _ in normals[j]]:
                    normals[j].append((k, np.asarray(mesh.sides[k]["normal"], float)))
    rows, cols, vals = [], [], []
    red = 0
    node_basis = []                                          # per node: list of (col, direction)
    for j in range(n):
        ns = [nn for _, nn in normals[j]]
        if not ns:
            dirs = [np.array([1.0, 0.0]), np.array([0.0, 1.0])]
        elif len(ns) == 1 or all(abs(ns[0][0] * q[1] - ns[0][1] * q[0]) < 1e-12 for q in ns[1:]):
            dirs = [np.array([-ns[0][1], ns[0][0]])]
        else:
            dirs = []                                        # corner of two mirrors: u' = 0
        nb = []
        for dvec in dirs:
            for c in range(2):
                if dvec[c] != 0.0:
                    rows.append(vdof[j, c]); cols.append(red); vals.append(dvec[c])
            nb.append((red, dvec))
            red += 1
        node_basis.append(nb)
    xr = mesh.nodes - O1
    for c in range(2):
        rows += vdof[:, c].tolist(); cols += [red] * n; vals += xr[:, c].tolist()
    nred = red + 1
    T = sp.csr_matrix((vals, (rows, cols)), shape=(ub.N, nred))
    KT = (T.T @ K @ T).tocsr()
    BT = (B @ T).tocsr()
    A = sp.bmat([[KT, BT.T], [BT, None]], format="csr")
    rhs = np.concatenate([T.T @ (f_tau + f_gas + f_ten), np.zeros(pb.N)])
    rhs[red] += F_eps
    out["t_assembly"] = time.perf_counter() - t0
    out["unknowns"] = A.shape[0]
    out["reduced_velocity"] = red

    t1 = time.perf_counter()
    x = pypardiso.spsolve(A, rhs)
    out["t_solve"] = time.perf_counter() - t1
    out["residual"] = float(np.linalg.norm(A @ x - rhs) / np.linalg.norm(rhs))
    U = T @ x[:nred]
    u_py = U[vdof]                                           # (n, 2), our node order
    P_py = x[nred:][pdof] / De
    eps_py = x[red]

    u_r = np.asarray(d["velocity"], float)
    P_r = np.asarray(d["pressure"], float)
    eps_r = float(d["expansion_rate"])
    out["du"] = float(np.abs(u_py - u_r).max() / np.abs(u_r).max())
    out["dP"] = float(np.abs(P_py - P_r).max() / np.abs(P_r).max())
    out["deps"] = abs(eps_py - eps_r) / abs(eps_r)
    out["eps_py"], out["eps_r"] = eps_py, eps_r

    # the same system with other edge rules (same matrix: pypardiso reuses its factorisation)
    out["scan"] = {}
    for npts in EDGE_SCAN:
        g, t_, _ = edge_loads(npts)
        rn = np.concatenate([T.T @ (f_tau + g + t_), np.zeros(pb.N)])
        rn[red] += F_eps
        xn = pypardiso.spsolve(A, rn)
        out["scan"][npts] = (
            float(np.abs((T @ xn[:nred])[vdof] - u_r).max() / np.abs(u_r).max()),
            float(np.abs(xn[nred:][pdof] / De - P_r).max() / np.abs(P_r).max()),
            abs(xn[red] - eps_r) / abs(eps_r),
            float(np.abs(t_ - f_ten).max() / np.abs(f_ten).max()),
        )

    # The Rust solution in this discrete system: reduced coordinates and term-by-term residual
    zr = np.zeros(nred)
    zr[red] = eps_r
    up = u_r - eps_r * xr
    cons = 0.0
    for j in range(n):
        nb = node_basis[j]
        if len(nb) == 2:
            zr[nb[0][0]], zr[nb[1][0]] = up[j]
        elif len(nb) == 1:
            zr[nb[0][0]] = up[j] @ nb[0][1]
            cons = max(cons, abs(up[j] @ np.array([nb[0][1][1], -nb[0][1][0]])))
        else:
            cons = max(cons, np.abs(up[j]).max())
    out["rust_constraint_defect"] = float(cons / np.abs(u_r).max())
    Ur = np.zeros(ub.N)
    Ur[vdof] = u_r
    pr = np.zeros(pb.N)
    pr[pdof] = De * P_r
    terms = {
        "viscous TᵀKu": T.T @ (K @ Ur),
        "pressure TᵀBᵀp̃": T.T @ (B.T @ pr),
        "polymer −Tᵀf_τ": -(T.T @ f_tau),
        "gas −Tᵀf_Pg": -(T.T @ f_gas),
        "tension −Tᵀf_Γ": -(T.T @ f_ten),
    }
    eps_load = np.zeros(nred)
    eps_load[red] = -F_eps
    terms["ε load −F_ε"] = eps_load
    r_mom = sum(terms.values())
    scale = max(np.abs(v).max() for v in terms.values())
    out["terms"] = {k: float(np.abs(v).max()) for k, v in terms.items()}
    out["r_mom"] = float(np.abs(r_mom[:red]).max() / scale)
    out["r_eps"] = float(abs(r_mom[red]) / scale)
    out["r_div"] = float(np.abs(B @ Ur).max() / np.abs(B).max() / np.abs(u_r).max())
    # the same residual for our own solution, for reference
    out["r_mom_py"] = float(np.abs((KT @ x[:nred] + BT.T @ x[nred:] - rhs[:nred])[:red]).max() / scale)
    return out


# ----------------------------------------------------------------------------------------------
# Diffusion: one backward-Euler step, c = Φ π_i on bubble i's edges, gas conserved
# ----------------------------------------------------------------------------------------------
@BilinearForm
def mass(u, v, w):
    return u * v


@BilinearForm
def stiff(u, v, w):
    return dot(u.grad, v.grad)


def diffusion(mesh, d, X, W):
    out = {}
    Nd, dt, Phi = d["diffusion_params"]
    w = np.asarray(d["bubble_weights"], float)
    a = np.asarray(d["bubble_areas"], float)
    wa = w * a
    pi_old = np.asarray(d["pi_old"], float)
    n = len(mesh.nodes)
    nb = len(d["bubble_centres"])
    t0 = time.perf_counter()
    sb = Basis(mesh.m, ElementTriP2(), quadrature=(X, W))
    M = mass.assemble(sb)
    Kd = stiff.assemble(sb)
    S = (M + (dt * Nd) * Kd).tocsr()
    # bubble node sets (our numbering -> skfem dofs) and the free nodes
    bset = [mesh.sk[mesh.side_nodes(lambda sd, i=i: sd["kind"] == "bubble" and sd["bubble"] == i)]
            for i in range(nb)]
    allb = np.concatenate(bset)
    if len(np.unique(allb)) != len(allb):
        raise RuntimeError("a node lies on two bubbles")
    free = np.setdiff1d(np.arange(n), allb)
    nf = len(free)
    # unknowns y = [c_free, π_1..π_nb]; trial map Td (c = Td y) and test map L (rows summed)
    r_t = list(free) + allb.tolist()
    c_t = list(range(nf)) + [nf + i for i in range(nb) for _ in bset[i]]
    Td = sp.csr_matrix((np.r_[np.ones(nf), np.full(len(allb), Phi)], (r_t, c_t)), shape=(n, nf + nb))
    L = sp.csr_matrix((np.ones(len(r_t)), (r_t, c_t)), shape=(n, nf + nb))
    G = sp.diags(np.r_[np.zeros(nf), wa])
    A = (L.T @ S @ Td + G).tocsc()
    c_old = np.zeros(n)
    c_old[mesh.sk] = np.asarray(d["c_old"], float)
    b = L.T @ (M @ c_old) + np.r_[np.zeros(nf), wa * pi_old]
    out["t_assembly"] = time.perf_counter() - t0
    out["unknowns"] = A.shape[0]
    t1 = time.perf_counter()
    y = spla.spsolve(A, b)
    out["t_solve"] = time.perf_counter() - t1
    out["residual"] = float(np.linalg.norm(A @ y - b) / np.linalg.norm(b))
    c_py = (Td @ y)[mesh.sk]
    pi_py = y[nf:]
    c_r = np.asarray(d["c_new"], float)
    pi_r = np.asarray(d["pi_new"], float)
    out["dc"] = float(np.abs(c_py - c_r).max() / np.abs(c_r).max())
    out["dpi"] = float(np.abs(pi_py - pi_r).max() / np.abs(pi_r).max())
    # Henry's law in the Rust solution
    out["rust_henry"] = max(float(np.abs(c_r[mesh.ours[bset[i]]] - Phi * pi_r[i]).max()) for i in range(nb))

    one = np.ones(n)
    total_old = one @ (M @ c_old) + wa @ pi_old

    def defect(c_ours, pi):
        cc = np.zeros(n)
        cc[mesh.sk] = c_ours
        return float((one @ (M @ cc) + wa @ pi - total_old) / total_old)

    out["cons_py"] = defect(c_py, pi_py)
    out["cons_rust"] = defect(c_r, pi_r)
    # residual of the Rust solution in this system
    yr = np.r_[c_r[mesh.ours[free]], pi_r]
    out["r_rust"] = float(np.abs(A @ yr - b).max() / np.abs(b).max())
    return out


# ----------------------------------------------------------------------------------------------
# Driver and report
# ----------------------------------------------------------------------------------------------
def rust_display(x):
    """Rust's `{}` formatting of an f64 (shortest round-trip, no exponent, no trailing .0)."""
    return np.format_float_positional(x, trim="-")


def machine():
    cpu = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} logical CPUs (`nproc` = {subprocess.run(['nproc'], capture_output=True, text=True).stdout.strip()}), {cpu}, {platform.system()} {platform.release()}"


def ms(x):
    return f"{1e3 * x:.1f}"


def fmt(x):
    return f"{x:.1e}"


def report(results, args, export_time, mach):
    L = []
    L.append("# Independent cross-check of the FEM solvers with scikit-fem\n")
    L.append("Generated by `scripts/crosscheck_fem.py`; do not edit by hand. Reproduce with\n")
    L.append("```sh")
    L.append(f"python3 scripts/crosscheck_fem.py --h {','.join(args.h)}")
    L.append("```\n")
    L.append(
        "The script runs `cargo run --release -- fem-export --h ... --out target/fem-export`, which "
        "meshes the 2L:1S hex cell at element size h and solves one Stokes problem and one "
        "diffusion step with the Rust code, exporting the mesh (vertices, edge midpoints — on the "
        "curved bubble edges they lie on the circle — six-node triangles, tagged boundary edges), "
        "the quadrature rule, the data and the Rust solutions. The script then solves both "
        "discrete problems again with scikit-fem's own assembly "
        f"(scikit-fem {version('scikit-fem')}, numpy {version('numpy')}, scipy {version('scipy')}, "
        f"pypardiso {version('pypardiso')}), "
        "written from the mathematical statement below and not from the Rust code, on exactly "
        "the same mesh and quadrature, and compares.\n")
    L.append("## What is solved and how\n")
    L.append(
        "- **Geometry.** The six-node triangles become a `MeshTri2` (isoparametric quadratic "
        "map). Our edge-node order (m01, m12, m20) matches skfem's facet order (0,1), (1,2), "
        "(0,2); the node map is built from `mesh.dofs.element_dofs` and checked to move no "
        "coordinate. skfem's mapped quadrature points `basis.mapping.F(X)` are checked against "
        "the P2 images computed here from our node order, so the polymer stress given per "
        "(element, point) lands on the right point.\n"
        "- **Stokes** (Taylor–Hood P2–P1, unknowns u, p̃ = De·P, ε): u = ε x + u′ (origin at the "
        "centre of bubble 1), u′·n = 0 at every node on a mirror side, u′ = 0 at a node on two "
        "mirrors, test functions of the same form. A sparse matrix T maps the reduced unknowns "
        "(free u′ components in rotated node bases, then ε, whose column holds the nodal "
        "x − O₁) to the nodal velocity; the system is [[TᵀKT, TᵀBᵀ], [BT, 0]] with "
        "K = ∫2(1−β)E(u):E(v), B = −∫q∇·u, and right-hand side "
        "Tᵀ(−∫τ:∇v + Σ_bubble edges ∫[−De·P_g,i n·v − Γ⁻¹ t·∂v/∂s] ds) + F_ε δε, "
        "F_ε = Σ offset·De·P_g,i·|x − c_i| over the nodes on bubble i and a mirror with "
        "offset ≠ 0. Interior integrals use the exported 6-point rule "
        "(`Basis(..., quadrature=(X, W))`); the bubble-edge integrals use skfem `FacetBasis` "
        f"on the quadratic edges with a {EDGE_POINTS}-point Gauss–Legendre rule (see below). Solved with pypardiso (MKL).\n"
        "- **Diffusion** (P2, one backward-Euler step, conservative form): S = M + Δt·N·K, "
        "unknowns c at the nodes not on a bubble edge and π_i, c = Φπ_i on bubble i's edges; "
        "equations (Sc)_j = (Mc_old)_j at the free nodes and, per bubble, "
        "Σ_{j on bubble i}(Sc − Mc_old)_j = −w_i a_i (π_i − π_i,old). Same 6-point rule; "
        "solved with scipy `spsolve`. Gas conservation defect = "
        "(∫c_new + Σw_i a_i π_i,new − ∫c_old − Σw_i a_i π_i,old) / (∫c_old + Σw_i a_i π_i,old), "
        "∫ being 1ᵀM with this M, for both solutions.\n")
    L.append("## Agreement\n")
    L.append("Max |Δ| over all nodes (vertices for P) divided by max |value| of the Rust solution. "
             f"Tolerances: u, P, ε {TOL['u']:.0e}; c, π {TOL['c']:.0e}. (The Stokes tolerance was "
             "asked as 1e-8; it is tightened to 1e-10 because a 3-point instead of a 4-point rule "
             "on the curved edges moves P by only 2e-9 at h = 0.05 — see the edge-rule table — "
             "and 1e-8 would not notice; at h = 0.02 that slip (6e-11) is below even 1e-10, and "
             "only the table at the coarser sizes shows it. The agreement found is ≤ 1e-12, the pressure being the "
             "least well-determined part of the saddle-point system, and its round-off error "
             "grows as h decreases.)\n")
    L.append("| h | Stokes unknowns (Rust / skfem) | Δu | ΔP | Δε | diffusion unknowns (Rust / skfem) | Δc | Δπ | gas defect Rust | gas defect skfem |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for h, d, s, f in results:
        L.append(f"| {h} | {d['stokes_unknowns']} (+ε) / {s['unknowns']} | {fmt(s['du'])} | {fmt(s['dP'])} | "
                 f"{fmt(s['deps'])} | {d['diffusion_unknowns']} / {f['unknowns']} | {fmt(f['dc'])} | "
                 f"{fmt(f['dpi'])} | {fmt(f['cons_rust'])} | {fmt(f['cons_py'])} |")
    L.append("")
    L.append("skfem's Stokes count includes ε (one more than the Rust count, which excludes it). "
             "The diffusion counts are the c values at the free nodes plus the π's.\n")
    L.append("### Quadrature on the curved bubble edges\n")
    L.append("The JSON gives the triangle rule but not the edge rule. On a quadratic edge "
             "x(ξ), the tension term Γ⁻¹∫t·∂v/∂s ds = Γ⁻¹∫x′(ξ)·v′(ξ)/|x′(ξ)| dξ is not a "
             "polynomial (1/|x′| varies along a curved edge), so its value depends on the rule; "
             "the gas-pressure term ∫n·v ds = ∫(x′_y, −x′_x)·v dξ is a cubic and exact from 2 "
             "points. The same system solved with n-point Gauss–Legendre on the edges "
             "(Δu / ΔP / Δε against the Rust solution, and the relative change of the "
             f"tension load vector against the {EDGE_POINTS}-point one):\n")
    scan = EDGE_SCAN
    L.append("| h | " + " | ".join(f"{n} points" for n in scan) + " |")
    L.append("|---|" + "---|" * len(scan))
    for h, d, s, f in results:
        L.append(f"| {h} | " + " | ".join(
            f"{fmt(s['scan'][n][0])} / {fmt(s['scan'][n][1])} / {fmt(s['scan'][n][2])} (load {fmt(s['scan'][n][3])})"
            for n in scan) + " |")
    L.append("")
    ex = scan[-1]
    L.append(f"Only the {EDGE_POINTS}-point rule reproduces the Rust solution to round-off, so that is "
             "the rule used in the agreement table above. "
             f"With {ex} points the edge integrals are exact to round-off, so the {ex}-point "
             "column measures the quadrature error of the Rust edge rule itself: Δu = "
             + ", ".join(f"{fmt(s['scan'][ex][0])} (h = {h})" for h, _, s, _ in results)
             + ". That is a property of the discretisation (it falls fast with h as the edges get "
             "flatter), not a difference between the implementations.\n")
    L.append("How the rule was identified: the scan above was run first, without reading the Rust "
             "assembly; `src/fem/stokes.rs` was then grepped for the edge rule only, which "
             "confirmed `quadrature::interval(4)` (4-point Gauss–Legendre). Otherwise the "
             "scikit-fem side is written from the weak forms above, and `src/fem/crosscheck.rs` "
             "was read only for the list of JSON fields.\n")
    L.append("### Residual of the Rust solution in the scikit-fem system\n")
    L.append("Rust's (u, p̃, ε), reduced with T, put into the scikit-fem equations: max |residual| "
             "of the momentum rows (free u′), of the ε row and of the divergence rows, relative to "
             "the largest single term; plus the same for the diffusion system, and how well the "
             "Rust solution satisfies the constraints (u′·n on mirrors, c − Φπ on bubbles).\n")
    L.append("| h | momentum | ε row | divergence | skfem's own momentum | u′·n on mirrors | diffusion | c − Φπ |")
    L.append("|---|---|---|---|---|---|---|---|")
    for h, d, s, f in results:
        L.append(f"| {h} | {fmt(s['r_mom'])} | {fmt(s['r_eps'])} | {fmt(s['r_div'])} | {fmt(s['r_mom_py'])} | "
                 f"{fmt(s['rust_constraint_defect'])} | {fmt(f['r_rust'])} | {fmt(f['rust_henry'])} |")
    L.append("")
    L.append("Checks of the set-up: max |F(X) − P2 images| = "
             + ", ".join(fmt(s["points_defect"]) for _, _, s, _ in results)
             + f"; F_ε from {results[0][2]['n_eps_nodes']} node(s); relative residuals of the "
             "skfem solves: Stokes " + ", ".join(fmt(s["residual"]) for _, _, s, _ in results)
             + ", diffusion " + ", ".join(fmt(f["residual"]) for _, _, _, f in results) + ".\n")
    L.append("## Timings (wall clock, milliseconds)\n")
    L.append(f"Machine: {mach}. One run each; the VM is noisy, so treat single numbers as ±50 %.\n")
    L.append("Rust: `stokes_first` = assembly + symbolic + numeric factorisation + solve; "
             "`stokes_again` = the same with the symbolic factorisation reused (likewise for "
             "diffusion). skfem: assembly = bases + forms + T + block matrix; solve = "
             "pypardiso (Stokes, analysis + factorisation + solve) or scipy SuperLU (diffusion). "
             "The first (smallest) size also carries one-off warm-up costs on the Python side "
             "(MKL start-up in the first pypardiso call, first use of the skfem code paths).\n")
    def phases(t, key):
        ph = t.get(key)
        if not ph:
            return "–"
        return " / ".join(ms(ph.get(k, float("nan"))) for k in ("assembly", "factor", "solve"))

    for name, ukey, first, again, pkey, res in (
            ("Stokes", "stokes_unknowns", "stokes_first", "stokes_again", "stokes_phases", 2),
            ("Diffusion", "diffusion_unknowns", "diffusion_first", "diffusion_again", "diffusion_phases", 3)):
        L.append(f"**{name}**\n")
        L.append("| h | unknowns (Rust) | Rust first | Rust again | Rust again: assembly / numeric factor / solve "
                 "| skfem assembly | skfem solve | skfem total |")
        L.append("|---|---|---|---|---|---|---|---|")
        for h, d, s, f in results:
            t, r = d["timings"], (s if res == 2 else f)
            L.append(f"| {h} | {d[ukey]} | {ms(t[first])} | {ms(t[again])} | {phases(t, pkey)} | "
                     f"{ms(r['t_assembly'])} | {ms(r['t_solve'])} | {ms(r['t_assembly'] + r['t_solve'])} |")
        L.append("")
    L.append("Meshing (Rust) against building the `MeshTri2` and the node "
             "maps from the exported arrays (skfem): "
             + ", ".join(f"h = {h}: {ms(d['timings']['mesh'])} / {ms(s['t_mesh'])}" for h, d, s, _ in results)
             + ".\n")
    if export_time is not None:
        L.append(f"The `cargo run --release -- fem-export` call took {export_time:.1f} s in all "
                 "(including any rebuild of the binary, meshing, both solves twice and the JSON writing).\n")
    return L


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--h", default="0.1,0.05,0.02", help="element sizes, comma separated")
    ap.add_argument("--no-export", action="store_true", help="reuse target/fem-export/*.json")
    ap.add_argument("--md", default=str(ROOT / "docs" / "crosscheck_fem.md"), help="report file")
    args = ap.parse_args()
    args.h = [s.strip() for s in args.h.split(",") if s.strip()]
    try:
        hs = [float(s) for s in args.h]
    except ValueError:
        ap.error("--h takes numbers")
    outdir = ROOT / "target" / "fem-export"
    export_time = None
    if not args.no_export:
        cmd = ["cargo", "run", "--release", "--", "fem-export", "--h", ",".join(args.h), "--out", str(outdir)]
        print("$", " ".join(cmd), flush=True)
        t0 = time.perf_counter()
        r = subprocess.run(cmd, cwd=ROOT)
        export_time = time.perf_counter() - t0
        if r.returncode != 0:
            print("fem-export failed", file=sys.stderr)
            return 2
    results = []
    for h, hs_ in zip(hs, args.h):
        path = outdir / f"hex_h{rust_display(h)}.json"
        if not path.exists():
            print(f"missing {path}", file=sys.stderr)
            return 2
        d = json.loads(path.read_text())
        X = np.asarray(d["quadrature_points"], float).T.copy()
        W = np.asarray(d["quadrature_weights"], float)
        t0 = time.perf_counter()
        mesh = Mesh(d)
        t_mesh = time.perf_counter() - t0
        s = stokes(mesh, d, X, W)
        f = diffusion(mesh, d, X, W)
        s["t_mesh"] = t_mesh
        results.append((hs_, d, s, f))
        print(f"h = {hs_}: du {fmt(s['du'])}, dP {fmt(s['dP'])}, deps {fmt(s['deps'])}, "
              f"dc {fmt(f['dc'])}, dpi {fmt(f['dpi'])}; Rust residual: momentum {fmt(s['r_mom'])}, "
              f"eps {fmt(s['r_eps'])}, div {fmt(s['r_div'])}; terms {s['terms']}", flush=True)
    lines = report(results, args, export_time, machine())
    fails = []
    for h, d, s, f in results:
        for key, val in (("u", s["du"]), ("P", s["dP"]), ("eps", s["deps"]), ("c", f["dc"]), ("pi", f["dpi"])):
            if not val <= TOL[key]:
                fails.append(f"h = {h}: {key} differs by {val:.2e} > {TOL[key]:.0e}")
    lines.append("## Verdict\n")
    lines.append("**PASS**: all differences are within the tolerances.\n" if not fails else
                 "**FAIL**:\n\n" + "\n".join(f"- {x}" for x in fails) + "\n")
    text = "\n".join(lines)
    print(text)
    Path(args.md).write_text(text)
    print(f"wrote {args.md}", file=sys.stderr)
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
