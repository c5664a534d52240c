//! # foamgrowth
//!
//! Bubble growth in viscoelastic (Oldroyd-B) polymer foams: the models of
//! Everitt, Harlen & Wilson, *Competition and interaction of polydisperse
//! bubbles in polymer foams*, J. Non-Newtonian Fluid Mech. (2006).
//!
//! The crate is layered, bottom to top (`ARCHITECTURE.md`, "Layers"; `tests/layers.rs`
//! enforces it: a module uses only the layers below its own):
//!
//! 1. Kernels that know no model:
//!    * [`geom`] — plane isometries, the p6mm images of the hex cell, symmetric 2 × 2
//!      tensors.
//!    * [`physics`] — what every model shares: parameters and their
//!      nondimensionalisation (Tables 1–2), the gas law with Henry's law (eq 17), the
//!      constitutive laws (Oldroyd-B, eqs 11–13, and the nonlinear ones) and the
//!      hexagonal unit-cell geometry (Fig. 1).
//!    * [`ode`] — a stiff integrator (ROS34PW2 Rosenbrock–Wanner) for systems whose
//!      Jacobian is tridiagonal plus low rank, the structure of every 1-D model.
//!    * [`fem`] — the 2-D finite-element core: domains, meshes, bases, Taylor–Hood
//!      Stokes with the expansion unknown, gas diffusion, sparse solves.
//! 2. [`model`] — the contracts of every run: the observer of streamed samples and
//!    frames, the outcome (invariants, events, statistics), the numerics.
//! 3. The models: [`radial`] (`spheres`, `circles`, `shell`) and [`hex`] (the full 2-D
//!    simulation of the bidisperse hexagonal array, paper §3).
//! 4. [`case`] — the input of any model and the dispatch to it.
//! 5. [`io`] — case files (TOML), sweeps, time series (CSV), summaries (JSON), VTU
//!    frames, plots; and [`study`] — refinement studies: observed orders, Richardson
//!    extrapolation.
//! 6. [`verify`] — every known answer as a check (docs/model.md §6–7), and [`paper`] —
//!    the paper's figures regenerated and its statements checked.
//! 7. [`cli`] — the `foamgrowth` command line.
//!
//! The mathematics the code implements, with the corrections to the printed paper, is
//! in `docs/model.md`.

// Index loops in the numerical kernels mirror the formulas (i, j, k as in the
// equations); iterator rewrites would obscure them.
#![allow(clippy::needless_range_loop)]

pub mod case;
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
