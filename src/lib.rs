//! # foamgrowth
//!
//! Bubble growth in viscoelastic (Oldroyd-B) polymer foams: the models of
//! Everitt, Harlen & Wilson, *Competition and interaction of polydisperse
//! bubbles in polymer foams*, J. Non-Newtonian Fluid Mech. (2006).
//!
//! The crate is layered (see `ARCHITECTURE.md`):
//!
//! * [`physics`] — what every model shares: parameters and their
//!   nondimensionalisation (Tables 1–2), the gas law with Henry's law (eq 17),
//!   the Oldroyd-B constitutive law (eqs 11–13) and the hexagonal unit-cell
//!   geometry (Fig. 1).
//! * [`ode`] — a stiff integrator (ROS34PW2 Rosenbrock–Wanner) for systems whose
//!   Jacobian is tridiagonal plus low rank, the structure of every 1-D model.
//! * [`radial`] — the radially symmetric models: `spheres`, `circles`, `shell`.
//! * [`model`] — what any run produces (streamed samples, outcome, invariants) and
//!   [`model::Case`], the input of any of the four models.
//! * [`fem`] — the 2-D finite-element core: domains, meshes, bases, Taylor–Hood Stokes
//!   with the expansion unknown, gas diffusion, sparse solves.
//! * [`hex`] — the full 2-D simulation of the bidisperse hexagonal array (paper §3).
//! * [`study`] — refinement studies: observed orders, Richardson extrapolation.
//! * [`verify`] — every known answer as a check (docs/model.md §6–7).
//! * [`paper`] — the paper's figures regenerated and its statements checked.
//! * [`geom`] — plane isometries and the p6mm images of the hex cell, shared by
//!   remeshing, the field maps and the foam frames.
//! * [`io`] — case files (TOML), sweeps, time series (CSV), summaries (JSON), plots.
//! * [`cli`] — the `foamgrowth` command line.
//!
//! The mathematics the code implements, with the corrections to the printed paper, is
//! in `docs/model.md`.

// Index loops in the numerical kernels mirror the formulas (i, j, k as in the
// equations); iterator rewrites would obscure them.
#![allow(clippy::needless_range_loop)]

pub mod cli;
pub mod fem;
pub mod geom;
pub mod hex;
pub mod io;
pub mod model;
pub mod ode;
pub mod paper;
pub mod physics;
pub mod radial;
pub mod study;
pub mod verify;
