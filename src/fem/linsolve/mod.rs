//! Sparse direct solvers on faer 0.24, with symbolic factorisations reused across steps.
//!
//! Three solvers, one per kind of system the 2-D core produces (the measurements behind the
//! choice are in ARCHITECTURE.md, "Measured facts the code relies on"):
//!
//! | solver | system | faer path |
//! |---|---|---|
//! | [`SymmetricIndefiniteSolver`] | symmetric saddle points (Taylor–Hood Stokes in stress form, `[K Bᵀ; B 0]`) | supernodal LDLᵀ, AMD ordering, static regularisation + iterative refinement |
//! | [`SpdSolver`] | symmetric positive definite (diffusion, mass matrices) | supernodal LLᵀ (Cholesky), AMD ordering |
//! | [`LuSolver`] | general non-symmetric (advection–diffusion, coupled stress terms) | sparse LU with partial pivoting, COLAMD ordering |
//!
//! Each solver is a module of its own (`ldlt`, `llt`, `lu`); this one holds what they share:
//! the errors, the refinement rule, the input checks and the [`Solve`] trait.
//!
//! # Why LDLᵀ with static regularisation and refinement for saddle points
//!
//! faer's sparse LU is hard-wired to COLAMD, which is a poor ordering for finite-element
//! matrices: on the 161k-unknown Taylor–Hood test it took 3.4–9.1 s and 3.9 GB, against
//! 0.46–0.69 s and about 0.25 GB for the supernodal LDLᵀ with AMD (ARCHITECTURE.md). LDLᵀ
//! without pivoting, however, needs every pivot to exist: the zero pressure block of
//! `[K Bᵀ; B 0]` makes pivots vanish in some elimination orders. Subtracting a tiny
//! `δ·D` on the pressure block (D ≥ 0 diagonal) makes the matrix *quasi-definite*
//! (K positive definite, −δD negative definite), and a quasi-definite matrix has an LDLᵀ
//! factorisation for *every* symmetric permutation, so the fill-reducing AMD order can be
//! used freely. The factor is then that of `A_reg = A − diag(0, δD)`, not of `A`; a few steps
//! of iterative refinement against the unregularised `A` (x ← x + A_reg⁻¹(b − A x)) remove
//! the O(δ) error: the contraction factor per step is about δ‖S⁻¹D‖ with S the Schur
//! complement, so 1–3 steps reach the rounding floor (3 steps to 1.2e-15 when the solver was
//! chosen). A larger δ (1e-6, 1e-8) converged poorly; faer's *dynamic* regularisation
//! (replacing bad pivots on the fly) needed 10 steps and stalled at 1e-13, so it is not used.
//!
//! **Scale of the regularisation.** The default [`RegularizationScale::SchurDiagonal`] takes,
//! for every unknown with sign −1, `D_pp = Σ_u A_pu² / |A_uu|` over the unknowns u with sign
//! +1: the diagonal of the Schur complement `B diag(K)⁻¹ Bᵀ`. For Taylor–Hood (and any
//! inf-sup stable pair) this scales like the lumped pressure mass matrix (∝ h² in 2-D, with
//! K ∝ 1 and B ∝ h), so δ is a *relative* perturbation of the Schur complement, independent
//! of the mesh size and of the units; it costs one pass over the matrix per factorisation.
//! A pressure unknown with no coupling gets the largest `D_pp` of the others (or 1). The
//! default δ is 1e-10. [`RegularizationScale::PerUnknown`] accepts a given diagonal (e.g. the
//! lumped pressure mass matrix) and [`RegularizationScale::Uniform`] a constant.
//!
//! # What the solvers read
//!
//! The symmetric solvers take the **full** symmetric matrix (both triangles, as assembly
//! produces it). The factorisations read only the lower triangle and the diagonal
//! (faer's `Side::Lower`; the LDLᵀ copies the lower triangle into its own matrix, adding
//! the diagonal entries the regularisation needs). The iterative refinement multiplies by
//! the full matrix, so a matrix that is not actually symmetric shows up as a residual that
//! does not converge ([`SolveError::NotConverged`]) instead of a silently wrong answer. A
//! matrix with only one triangle stored is rejected when the pattern is analysed.
//!
//! # Reuse and failure handling
//!
//! Each solver computes the symbolic factorisation (ordering, elimination tree, supernodes)
//! in `new` and keeps it; `factor` only redoes the numeric part as long as the matrix has
//! the same structure (checked in O(nnz)); a different structure (after a remesh) triggers
//! a new symbolic analysis, counted by `symbolic_factorizations()`. All solves are followed
//! by up to [`RefineOptions::max_steps`] steps of refinement (usually zero for LLᵀ and LU)
//! and report the achieved relative residual ‖b − Ax‖₂/‖b‖₂ in [`SolveInfo`].
//!
//! Nothing here panics on bad input: lengths, shapes and finiteness are checked first, and
//! every faer factorisation runs under `catch_unwind`, because faer's sparse LU has been
//! reported to panic on an exactly zero pivot (faer-rs #232); such a panic becomes
//! [`SolveError::Singular`] (its message is still printed by the default panic hook). In
//! faer 0.24.4 we could not trigger that panic: on zero rows/columns both LU variants
//! (simplicial and supernodal) return `Ok` with infinite or NaN factors, or report
//! `SymbolicSingular`. So [`LuSolver::factor`] also does a probe solve and reports factors
//! that overflow as [`SolveError::Singular`]. The Cholesky factors are checked for non-finite
//! entries, and every solution is checked too: a non-finite result is an error, never NaNs
//! handed back. faer runs with its global parallelism
//! (`faer::get_global_parallelism()`); inside a rayon sweep set it to `Par::Seq` (faer and
//! rayon share the global pool; on 2 cores sequential faer inside a parallel sweep was never
//! slower).
//!
//! A solve with several right-hand sides refines its columns together, on one thread. (Two
//! groups on two threads cannot change a bit, since each column's refinement is independent
//! and faer's triangular solves treat the columns one by one, but side by side on the idle
//! 2-core machine the split was 7 % slower on the default run, 3.27 s against 3.06 s, median
//! of six alternating rounds: removed, docs/benchmarks.md.) The
//! LDLᵀ keeps its factor with 32-bit indices (the factorisation and the triangular solves
//! read less memory; the operations, hence the numbers, are those of 64-bit indices).

use super::sparse::{mul_acc, mul_acc_transpose, same_structure};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltError;
use faer::linalg::cholesky::llt::factor::LltError as DenseLltError;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::linalg::lu::{LuRef, LuSymbolicParams, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::linalg::{LuError, SupernodalThreshold};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, Mat, MatMut, MatRef, Par, Side};
use std::panic::{AssertUnwindSafe, catch_unwind};

pub use super::sparse::{Assembler, SparsePattern};

/// Everything that can go wrong in building patterns, factorising or solving.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The matrix is (numerically) singular: a zero pivot, or a factor whose solve
    /// overflows. `solver` names the factorisation (`"LU"`, `"LDLᵀ"`).
    #[error("matrix is singular ({solver}): {detail}")]
    Singular {
        /// The factorisation that failed.
        solver: &'static str,
        /// What was observed.
        detail: String,
    },
    /// The Cholesky factorisation met a pivot ≤ 0: the matrix is not positive definite
    /// (it may be indefinite or singular).
    #[error("matrix is not positive definite: non-positive pivot at elimination step {pivot} (fill-reducing order)")]
    NotPositiveDefinite {
        /// Elimination step (in the permuted order) of the failing pivot.
        pivot: usize,
    },
    /// A vector, matrix or list has the wrong size.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// What has the wrong size.
        what: &'static str,
        /// The size required.
        expected: usize,
        /// The size given.
        got: usize,
    },
    /// A square matrix was required.
    #[error("matrix must be square, got {nrows} × {ncols}")]
    NotSquare {
        /// Rows given.
        nrows: usize,
        /// Columns given.
        ncols: usize,
    },
    /// An index pair lies outside the matrix.
    #[error("index pair #{position} ({row}, {col}) lies outside a {nrows} × {ncols} matrix")]
    IndexOutOfBounds {
        /// Position of the pair in the input list.
        position: usize,
        /// Its row.
        row: usize,
        /// Its column.
        col: usize,
        /// Rows of the matrix.
        nrows: usize,
        /// Columns of the matrix.
        ncols: usize,
    },
    /// NaN or ±∞ in an input or a result (`what` says where).
    #[error("non-finite value (NaN or infinity) in the {what}")]
    NonFinite {
        /// `"matrix"`, `"right-hand side"`, `"factor"` or `"solution"`.
        what: &'static str,
    },
    /// The sparsity pattern is not the expected one.
    #[error("sparsity pattern mismatch: {0}")]
    PatternMismatch(String),
    /// An argument is invalid (signs, options, a one-triangle matrix, …).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// `solve` was called before a successful `factor`.
    #[error("no numeric factorisation available: call factor() first (or the last factor() failed)")]
    NotFactored,
    /// Iterative refinement ended above [`RefineOptions::accept`].
    #[error(
        "iterative refinement did not converge: relative residual {residual:e} after {steps} steps (right-hand side {column})"
    )]
    NotConverged {
        /// Right-hand side (column) that failed.
        column: usize,
        /// Best relative residual reached.
        residual: f64,
        /// Refinement steps taken.
        steps: usize,
    },
    /// An error reported by faer (allocation, index overflow, internal panic).
    #[error("faer: {0}")]
    Faer(String),
}

/// Stopping rules for iterative refinement, x ← x + F⁻¹(b − A x) with F the factorisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineOptions {
    /// Target relative residual ‖b − A x‖₂ / ‖b‖₂; refinement stops below it.
    pub tol: f64,
    /// Maximum number of refinement steps (0 = plain solve, residual still reported).
    pub max_steps: usize,
    /// Largest acceptable final relative residual; above it the solve is an error
    /// ([`SolveError::NotConverged`]). Use `f64::INFINITY` to always accept.
    pub accept: f64,
}

impl Default for RefineOptions {
    /// `tol` 1e-13, `max_steps` 5, `accept` 1e-8.
    fn default() -> Self {
        Self {
            tol: 1e-13,
            max_steps: 5,
            accept: 1e-8,
        }
    }
}

impl RefineOptions {
    fn validate(&self) -> Result<(), SolveError> {
        if self.tol.is_nan() || self.accept.is_nan() || self.tol < 0.0 || self.accept < 0.0 {
            return Err(SolveError::InvalidArgument(format!(
                "refinement tolerances must be ≥ 0, got tol = {}, accept = {}",
                self.tol, self.accept
            )));
        }
        Ok(())
    }
}

/// What the static regularisation `δ·D` on the sign −1 block is scaled by.
#[derive(Debug, Clone, PartialEq)]
pub enum RegularizationScale {
    /// `D_pp = Σ_u A_pu² / |A_uu|` over the sign +1 unknowns u: the diagonal of the Schur
    /// complement `B diag(K)⁻¹ Bᵀ`, which scales like the lumped pressure mass matrix
    /// (see the module docs). The default.
    SchurDiagonal,
    /// The same `D_pp` for every sign −1 unknown.
    Uniform(f64),
    /// One `D_pp` per unknown (length n, entries ≥ 0; only the sign −1 entries are used),
    /// e.g. the lumped pressure mass matrix.
    PerUnknown(Vec<f64>),
}

/// Options of [`SymmetricIndefiniteSolver`].
#[derive(Debug, Clone, PartialEq)]
pub struct LdltOptions {
    /// Relative size δ of the static regularisation `A_reg = A − δ·diag(0, D)`; default 1e-10.
    pub delta: f64,
    /// The diagonal D (see [`RegularizationScale`]).
    pub scale: RegularizationScale,
    /// Refinement against the unregularised matrix: default tol 1e-13, up to 10 steps,
    /// accept 1e-8.
    pub refine: RefineOptions,
}

impl Default for LdltOptions {
    fn default() -> Self {
        Self {
            delta: 1e-10,
            scale: RegularizationScale::SchurDiagonal,
            refine: RefineOptions {
                max_steps: 10,
                ..RefineOptions::default()
            },
        }
    }
}

/// Result of one right-hand side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveInfo {
    /// Achieved relative residual ‖b − A x‖₂ / ‖b‖₂ against the matrix passed to `solve`
    /// (absolute ‖A x‖₂ when b = 0).
    pub residual: f64,
    /// Refinement steps applied after the first solve.
    pub refinement_steps: usize,
    /// Whether the residual reached [`RefineOptions::tol`].
    pub converged: bool,
}

// ---------------------------------------------------------------------------------------
// shared helpers

const NONE: usize = usize::MAX;

fn faer_err(context: &str, e: impl std::fmt::Debug) -> SolveError {
    SolveError::Faer(format!("{context}: {e:?}"))
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

fn check_square(s: SymbolicSparseColMatRef<'_, usize>) -> Result<usize, SolveError> {
    if s.nrows() != s.ncols() {
        return Err(SolveError::NotSquare {
            nrows: s.nrows(),
            ncols: s.ncols(),
        });
    }
    Ok(s.nrows())
}

/// Rejects a pattern with entries in one strict triangle only (the symmetric solvers need
/// the full matrix for the refinement, see the module docs).
fn check_both_triangles(s: SymbolicSparseColMatRef<'_, usize>) -> Result<(), SolveError> {
    let (mut lower, mut upper) = (0usize, 0usize);
    for j in 0..s.ncols() {
        for &i in s.row_idx_of_col_raw(j) {
            if i > j {
                lower += 1;
            } else if i < j {
                upper += 1;
            }
        }
    }
    if (lower == 0) != (upper == 0) {
        let which = if lower == 0 { "upper" } else { "lower" };
        return Err(SolveError::InvalidArgument(format!(
            "only the {which} triangle is stored; the symmetric solvers take the full symmetric matrix"
        )));
    }
    Ok(())
}

fn check_matrix(a: SparseColMatRef<'_, usize, f64>, n: usize) -> Result<(), SolveError> {
    if a.nrows() != a.ncols() {
        return Err(SolveError::NotSquare {
            nrows: a.nrows(),
            ncols: a.ncols(),
        });
    }
    if a.nrows() != n {
        return Err(SolveError::DimensionMismatch {
            what: "matrix order",
            expected: n,
            got: a.nrows(),
        });
    }
    for j in 0..n {
        if !a.val_of_col(j).iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite { what: "matrix" });
        }
    }
    Ok(())
}

fn check_rhs(b: MatRef<'_, f64>, n: usize) -> Result<(), SolveError> {
    if b.nrows() != n {
        return Err(SolveError::DimensionMismatch {
            what: "right-hand side length",
            expected: n,
            got: b.nrows(),
        });
    }
    for j in 0..b.ncols() {
        for i in 0..n {
            if !b[(i, j)].is_finite() {
                return Err(SolveError::NonFinite {
                    what: "right-hand side",
                });
            }
        }
    }
    Ok(())
}

fn norm2(v: &[f64]) -> f64 {
    // scaled to avoid overflow for huge entries
    let scale = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    scale * v.iter().map(|x| (x / scale) * (x / scale)).sum::<f64>().sqrt()
}

/// How a solver multiplies by its matrix in the residual of refinement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Product {
    /// `A x` from the columns (any matrix).
    Columns,
    /// `Aᵀ x` by a dot product per column: `A x` for the symmetric solvers, and faster.
    /// Their factors read only the lower triangle, so the residual, built from the upper
    /// one, still exposes a matrix that is not symmetric.
    Symmetric,
}

/// r = b − A x; returns ‖r‖₂.
fn residual(a: SparseColMatRef<'_, usize, f64>, product: Product, x: &[f64], b: &[f64], r: &mut [f64]) -> f64 {
    r.copy_from_slice(b);
    match product {
        Product::Columns => mul_acc(a, x, r, -1.0),
        Product::Symmetric => mul_acc_transpose(a, x, r, -1.0),
    }
    norm2(r)
}

/// The factor applications of [`refined_solve`]: `apply` overwrites its argument with
/// F⁻¹·rhs (all columns).
type Apply<'a> = dyn Fn(MatMut<'_, f64>) -> Result<(), SolveError> + 'a;

/// Solve with a factorisation (`apply`), then refine every column against `a` until
/// [`RefineOptions`] says stop.
///
/// Every column's refinement is independent of the others' (its own residual, steps and
/// stopping), and the factor's triangular solves treat the columns of a block one by one
/// with the same operations, so a block of k columns gives the same numbers to the bit as k
/// solves of one column.
fn refined_solve(
    a: SparseColMatRef<'_, usize, f64>,
    product: Product,
    b: MatRef<'_, f64>,
    opts: &RefineOptions,
    apply: &Apply<'_>,
) -> Result<(Mat<f64>, Vec<SolveInfo>), SolveError> {
    let k = b.ncols();
    let (x, res, steps) = refine_columns(a, product, b, opts, apply)?;
    let mut infos = Vec::with_capacity(k);
    for c in 0..k {
        if res[c].is_nan() || res[c] > opts.accept {
            return Err(SolveError::NotConverged {
                column: c,
                residual: res[c],
                steps: steps[c],
            });
        }
        infos.push(SolveInfo {
            residual: res[c],
            refinement_steps: steps[c],
            converged: res[c] <= opts.tol,
        });
    }
    Ok((x, infos))
}

/// The solutions of [`refine_columns`] as columns, and each column's relative residual
/// and refinement steps.
type Refined = (Mat<f64>, Vec<f64>, Vec<usize>);

/// The columns of [`refined_solve`] on this thread.
fn refine_columns(
    a: SparseColMatRef<'_, usize, f64>,
    product: Product,
    b: MatRef<'_, f64>,
    opts: &RefineOptions,
    apply: &Apply<'_>,
) -> Result<Refined, SolveError> {
    let n = a.nrows();
    let k = b.ncols();
    let bm = Mat::from_fn(n, k, |i, j| b[(i, j)]);
    let mut x = bm.clone();
    apply(x.as_mut())?;
    for c in 0..k {
        if !x.col_as_slice(c).iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite { what: "solution" });
        }
    }
    let bnorm: Vec<f64> = (0..k).map(|c| norm2(bm.col_as_slice(c))).collect();
    let rel = |c: usize, rn: f64| if bnorm[c] > 0.0 { rn / bnorm[c] } else { rn };
    let mut r = Mat::<f64>::zeros(n, k);
    let mut res = vec![0.0; k];
    for c in 0..k {
        let rn = residual(a, product, x.col_as_slice(c), bm.col_as_slice(c), r.col_as_slice_mut(c));
        res[c] = rel(c, rn);
    }
    let mut steps = vec![0usize; k];
    let mut active: Vec<usize> = (0..k).filter(|&c| res[c] > opts.tol).collect();
    let mut attempts = 0;
    let mut xt = vec![0.0; n];
    let mut rt = vec![0.0; n];
    while !active.is_empty() && attempts < opts.max_steps {
        attempts += 1;
        let mut d = Mat::from_fn(n, active.len(), |i, q| r[(i, active[q])]);
        apply(d.as_mut())?;
        let mut still = Vec::with_capacity(active.len());
        for (q, &c) in active.iter().enumerate() {
            let dc = d.col_as_slice(q);
            if !dc.iter().all(|v| v.is_finite()) {
                continue; // a broken correction: keep the current x, stop refining it
            }
            for ((t, &xi), &di) in xt.iter_mut().zip(x.col_as_slice(c)).zip(dc) {
                *t = xi + di;
            }
            let new_res = rel(c, residual(a, product, &xt, bm.col_as_slice(c), &mut rt));
            if new_res < res[c] {
                let ratio = new_res / res[c];
                x.col_as_slice_mut(c).copy_from_slice(&xt);
                r.col_as_slice_mut(c).copy_from_slice(&rt);
                res[c] = new_res;
                steps[c] += 1;
                // continue only while it converges at a useful rate
                if new_res > opts.tol && ratio < 0.5 {
                    still.push(c);
                }
            }
        }
        active = still;
    }
    Ok((x, res, steps))
}

fn rhs_matrix(b: &[&[f64]], n: usize) -> Result<Mat<f64>, SolveError> {
    if let Some(bad) = b.iter().find(|c| c.len() != n) {
        return Err(SolveError::DimensionMismatch {
            what: "right-hand side length",
            expected: n,
            got: bad.len(),
        });
    }
    Ok(Mat::from_fn(n, b.len(), |i, j| b[j][i]))
}

fn split_solutions(x: &Mat<f64>, infos: &[SolveInfo]) -> (Vec<Vec<f64>>, SolveInfo) {
    let sols = (0..x.ncols()).map(|c| x.col_as_slice(c).to_vec()).collect();
    let worst = infos.iter().fold(
        SolveInfo {
            residual: 0.0,
            refinement_steps: 0,
            converged: true,
        },
        |w, i| SolveInfo {
            residual: w.residual.max(i.residual),
            refinement_steps: w.refinement_steps.max(i.refinement_steps),
            converged: w.converged && i.converged,
        },
    );
    (sols, worst)
}

fn single_rhs(b: &[f64]) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(b, b.len(), 1)
}

fn par() -> Par {
    faer::get_global_parallelism()
}

fn symbolic_params(threshold: SupernodalThreshold) -> CholeskySymbolicParams<'static> {
    CholeskySymbolicParams {
        supernodal_flop_ratio_threshold: threshold,
        ..Default::default()
    }
}

fn symbolic_cholesky<I: faer::Index>(
    pattern: SymbolicSparseColMatRef<'_, I>,
    threshold: SupernodalThreshold,
) -> Result<SymbolicCholesky<I>, SolveError> {
    match catch_unwind(AssertUnwindSafe(|| {
        factorize_symbolic_cholesky(pattern, Side::Lower, SymmetricOrdering::Amd, symbolic_params(threshold))
    })) {
        Ok(Ok(s)) => Ok(s),
        Ok(Err(e)) => Err(faer_err("symbolic Cholesky", e)),
        Err(p) => Err(SolveError::Faer(format!(
            "symbolic Cholesky panicked: {}",
            panic_message(&*p)
        ))),
    }
}

fn mem(req: faer::dyn_stack::StackReq) -> Result<MemBuffer, SolveError> {
    MemBuffer::try_new(req).map_err(|e| faer_err("allocating workspace", e))
}

mod ldlt;
mod llt;
mod lu;

pub use ldlt::SymmetricIndefiniteSolver;
pub use llt::SpdSolver;
pub use lu::LuSolver;

/// The matrix handed to `solve` must have the analysed size and number of entries (its
/// values should be those of the factored matrix; they are what the refinement uses).
fn check_solve_matrix(
    a: SparseColMatRef<'_, usize, f64>,
    structure: &SymbolicSparseColMat<usize>,
) -> Result<(), SolveError> {
    if a.nrows() != structure.nrows() || a.ncols() != structure.ncols() {
        return Err(SolveError::DimensionMismatch {
            what: "matrix order",
            expected: structure.nrows(),
            got: a.nrows(),
        });
    }
    let nnz = a.symbolic().compute_nnz();
    if nnz != structure.compute_nnz() {
        return Err(SolveError::PatternMismatch(format!(
            "solve() got a matrix with {nnz} entries, the factorisation is for {}",
            structure.compute_nnz()
        )));
    }
    for j in 0..a.ncols() {
        if !a.val_of_col(j).iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite { what: "matrix" });
        }
    }
    Ok(())
}

/// What every factored solver offers: solve with one or several right-hand sides,
/// refining against the given matrix. Each solver implements the matrix form
/// (`solve_mat`); the slice forms are written once here.
pub trait Solve {
    /// Number of unknowns.
    fn unknowns(&self) -> usize;

    /// Solutions as the columns of a matrix, one [`SolveInfo`] per column.
    fn solve_columns(
        &self,
        a: &SparseColMat<usize, f64>,
        b: MatRef<'_, f64>,
    ) -> Result<(Mat<f64>, Vec<SolveInfo>), SolveError>;

    /// Solves `A x = b` (A the matrix given to the last factorisation), refining if the
    /// residual is above the tolerance.
    fn solve(&self, a: &SparseColMat<usize, f64>, b: &[f64]) -> Result<(Vec<f64>, SolveInfo), SolveError> {
        let (x, infos) = self.solve_columns(a, single_rhs(b))?;
        Ok((x.col_as_slice(0).to_vec(), infos[0]))
    }

    /// Solves for several right-hand sides at once (one solve sweep per refinement step for
    /// all of them). Returns one solution per right-hand side and the worst of their
    /// [`SolveInfo`]s (largest residual, most steps, converged only if all did).
    fn solve_many(&self, a: &SparseColMat<usize, f64>, b: &[&[f64]]) -> Result<(Vec<Vec<f64>>, SolveInfo), SolveError> {
        let bm = rhs_matrix(b, self.unknowns())?;
        let (x, infos) = self.solve_columns(a, bm.as_ref())?;
        Ok(split_solutions(&x, &infos))
    }
}

macro_rules! impl_solve {
    ($($t:ty),*) => {$(
        impl Solve for $t {
            fn unknowns(&self) -> usize {
                self.n()
            }
            fn solve_columns(
                &self,
                a: &SparseColMat<usize, f64>,
                b: MatRef<'_, f64>,
            ) -> Result<(Mat<f64>, Vec<SolveInfo>), SolveError> {
                self.solve_mat(a, b)
            }
        }
    )*};
}

impl_solve!(SymmetricIndefiniteSolver, SpdSolver, LuSolver);

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [-1, 1).
    fn lcg(seed: u64, n: usize) -> Vec<f64> {
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            })
            .collect()
    }

    fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
        let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
        norm2(&d) / norm2(b)
    }

    fn rel_residual(a: &SparseColMat<usize, f64>, x: &[f64], b: &[f64]) -> f64 {
        let mut r = vec![0.0; b.len()];
        residual(a.as_ref(), Product::Columns, x, b, &mut r) / norm2(b)
    }

    /// 5-point Laplacian on an m × m grid of interior nodes (Dirichlet), scaled like FE (O(1)).
    fn laplacian(m: usize, shift: f64) -> (Vec<(usize, usize)>, Vec<f64>) {
        let id = |i: usize, j: usize| i + m * j;
        let (mut pairs, mut vals) = (Vec::new(), Vec::new());
        for j in 0..m {
            for i in 0..m {
                pairs.push((id(i, j), id(i, j)));
                vals.push(4.0 + shift);
                let mut nb = |k: usize| {
                    pairs.push((id(i, j), k));
                    vals.push(-1.0);
                };
                if i > 0 {
                    nb(id(i - 1, j));
                }
                if i + 1 < m {
                    nb(id(i + 1, j));
                }
                if j > 0 {
                    nb(id(i, j - 1));
                }
                if j + 1 < m {
                    nb(id(i, j + 1));
                }
            }
        }
        (pairs, vals)
    }

    /// A MAC-grid Stokes system [K Bᵀ; B 0] on m × m cells (h = 1/m), FE-scaled: K is the
    /// 5-point Laplacian (scaled by `k_scale`) on the interior u- and v-faces, B the cell
    /// divergence times h (scaled by `b_scale`), the last cell's pressure pinned (removed).
    /// Returns (number of velocity unknowns, pattern pairs, values); pressure last.
    fn mac_stokes(m: usize, k_scale: f64, b_scale: f64) -> (usize, Vec<(usize, usize)>, Vec<f64>) {
        let h = 1.0 / m as f64;
        let nux = (m - 1) * m; // u at x = i h, i = 1..m-1, cell row j
        let nu = 2 * nux;
        let uid = |i: usize, j: usize| (i - 1) + (m - 1) * j; // i in 1..m, j in 0..m
        let vid = |i: usize, j: usize| nux + i + m * (j - 1); // i in 0..m, j in 1..m
        let (mut pairs, mut vals) = (Vec::new(), Vec::new());
        let mut push = |r: usize, c: usize, v: f64| {
            pairs.push((r, c));
            vals.push(v);
        };
        // K: u-faces on an (m-1) × m grid, v-faces on an m × (m-1) grid
        for j in 0..m {
            for i in 1..m {
                let r = uid(i, j);
                push(r, r, 4.0 * k_scale);
                if i > 1 {
                    push(r, uid(i - 1, j), -k_scale);
                }
                if i + 1 < m {
                    push(r, uid(i + 1, j), -k_scale);
                }
                if j > 0 {
                    push(r, uid(i, j - 1), -k_scale);
                }
                if j + 1 < m {
                    push(r, uid(i, j + 1), -k_scale);
                }
            }
        }
        for j in 1..m {
            for i in 0..m {
                let r = vid(i, j);
                push(r, r, 4.0 * k_scale);
                if i > 0 {
                    push(r, vid(i - 1, j), -k_scale);
                }
                if i + 1 < m {
                    push(r, vid(i + 1, j), -k_scale);
                }
                if j > 1 {
                    push(r, vid(i, j - 1), -k_scale);
                }
                if j + 1 < m {
                    push(r, vid(i, j + 1), -k_scale);
                }
            }
        }
        // B and Bᵀ: -(div u) h on each cell except the last (pinned)
        let mut p = nu;
        for j in 0..m {
            for i in 0..m {
                if i == m - 1 && j == m - 1 {
                    continue;
                }
                let mut faces = Vec::new();
                if i > 0 {
                    faces.push((uid(i, j), 1.0)); // west face: -(-u)
                }
                if i + 1 < m {
                    faces.push((uid(i + 1, j), -1.0));
                }
                if j > 0 {
                    faces.push((vid(i, j), 1.0));
                }
                if j + 1 < m {
                    faces.push((vid(i, j + 1), -1.0));
                }
                for (f, s) in faces {
                    push(p, f, s * h * b_scale);
                    push(f, p, s * h * b_scale);
                }
                p += 1;
            }
        }
        (nu, pairs, vals)
    }

    fn signs(nu: usize, n: usize) -> Vec<i8> {
        (0..n).map(|i| if i < nu { 1 } else { -1 }).collect()
    }

    fn lu_solution(a: &SparseColMat<usize, f64>, b: &[f64]) -> Vec<f64> {
        let mut lu = LuSolver::new(a).unwrap();
        lu.factor(a).unwrap();
        let (x, info) = lu.solve(a, b).unwrap();
        assert!(info.residual < 1e-12, "LU residual {:e}", info.residual);
        x
    }

    #[test]
    fn cholesky_laplacian_2500_matches_lu() {
        let m = 50;
        let n = m * m;
        let (pairs, vals) = laplacian(m, 0.0);
        let pat = SparsePattern::new(n, n, &pairs).unwrap();
        let a = pat.matrix(&vals).unwrap();
        let b = lcg(1, n);
        let mut chol = SpdSolver::new(&a).unwrap();
        chol.factor(&a).unwrap();
        let (x, info) = chol.solve(&a, &b).unwrap();
        assert!(
            info.residual < 1e-12 && info.converged,
            "Cholesky residual {:e}",
            info.residual
        );
        assert!(rel_residual(&a, &x, &b) < 1e-12);
        let x_lu = lu_solution(&a, &b);
        let d = rel_diff(&x, &x_lu);
        assert!(d < 1e-12, "Cholesky vs LU {d:e}");
        // several right-hand sides at once give the same columns
        let b2 = lcg(2, n);
        let (xs, worst) = chol.solve_many(&a, &[&b, &b2]).unwrap();
        assert_eq!(xs.len(), 2);
        assert!(worst.residual < 1e-12);
        assert!(rel_diff(&xs[0], &x) < 1e-14);
        assert!(rel_residual(&a, &xs[1], &b2) < 1e-12);
    }

    /// A Stokes-like right-hand side: random forcing on the velocities, no divergence data.
    fn stokes_rhs(seed: u64, nu: usize, n: usize) -> Vec<f64> {
        let mut b = lcg(seed, n);
        b[nu..].iter_mut().for_each(|v| *v = 0.0);
        b
    }

    #[test]
    fn ldlt_saddle_point_matches_lu_and_refines() {
        let (nu, pairs, vals) = mac_stokes(20, 1.0, 1.0);
        let n = pairs.iter().map(|p| p.0).max().unwrap() + 1;
        assert_eq!(n, 2 * 19 * 20 + 399);
        let pat = SparsePattern::new(n, n, &pairs).unwrap();
        let a = pat.matrix(&vals).unwrap();
        let b = stokes_rhs(3, nu, n);
        let x_lu = lu_solution(&a, &b);
        for threshold in [
            SupernodalThreshold::AUTO,
            SupernodalThreshold::FORCE_SUPERNODAL,
            SupernodalThreshold::FORCE_SIMPLICIAL,
        ] {
            let mut s = SymmetricIndefiniteSolver::build(a.symbolic(), signs(nu, n), LdltOptions::default(), threshold)
                .unwrap();
            s.factor(&a).unwrap();
            assert!(s.max_regularization() > 0.0 && s.max_regularization() < 1e-11);
            let (x, info) = s.solve(&a, &b).unwrap();
            assert!(
                info.residual < 1e-13 && info.converged,
                "{threshold:?}: residual {:e}",
                info.residual
            );
            assert!(
                info.refinement_steps >= 1,
                "the regularised factor alone should not be exact"
            );
            assert!(rel_residual(&a, &x, &b) < 1e-12);
            let d = rel_diff(&x, &x_lu);
            assert!(d < 1e-10, "{threshold:?}: LDLᵀ vs LU {d:e}");
            // a fully random right-hand side (incompatible divergence data, |x| ≈ 3e5 |b|):
            // the rounding floor of the residual is then about 1e-13
            let br = lcg(33, n);
            let (xr, ir) = s.solve(&a, &br).unwrap();
            assert!(
                ir.residual < 1e-12,
                "{threshold:?}: random rhs residual {:e}",
                ir.residual
            );
            assert!(rel_diff(&xr, &lu_solution(&a, &br)) < 1e-10);
        }
        // no refinement: the O(δ) error of the regularised factor is visible
        let opts = LdltOptions {
            refine: RefineOptions {
                max_steps: 0,
                tol: 1e-13,
                accept: 1.0,
            },
            ..Default::default()
        };
        let mut s0 = SymmetricIndefiniteSolver::with_options(&a, signs(nu, n), opts).unwrap();
        s0.factor(&a).unwrap();
        let (_, info0) = s0.solve(&a, &b).unwrap();
        assert_eq!(info0.refinement_steps, 0);
        assert!(
            info0.residual > 1e-10 && info0.residual < 1e-3,
            "unrefined residual {:e}",
            info0.residual
        );
        // without regularisation the zero pressure block gives a zero pivot as soon as AMD
        // eliminates a pressure before its velocities; either way no panic, no wrong answer
        let opts = LdltOptions {
            delta: 0.0,
            ..Default::default()
        };
        let mut s1 = SymmetricIndefiniteSolver::with_options(&a, signs(nu, n), opts).unwrap();
        match s1.factor(&a) {
            Err(SolveError::Singular { solver: "LDLᵀ", .. }) => {}
            Ok(()) => match s1.solve(&a, &b) {
                Ok((x, _)) => assert!(rel_diff(&x, &x_lu) < 1e-8),
                Err(e) => assert!(matches!(
                    e,
                    SolveError::NonFinite { .. } | SolveError::NotConverged { .. }
                )),
            },
            Err(e) => panic!("unexpected {e}"),
        }
    }

    #[test]
    fn ldlt_solve_many_and_scales() {
        let (nu, pairs, vals) = mac_stokes(12, 2.0, 0.5);
        let n = pairs.iter().map(|p| p.0).max().unwrap() + 1;
        let a = SparsePattern::new(n, n, &pairs).unwrap().matrix(&vals).unwrap();
        let bs: Vec<Vec<f64>> = (0..3).map(|k| stokes_rhs(10 + k, nu, n)).collect();
        let refs: Vec<&[f64]> = bs.iter().map(|b| b.as_slice()).collect();
        for scale in [
            RegularizationScale::SchurDiagonal,
            RegularizationScale::Uniform(1e-2),
            RegularizationScale::PerUnknown(vec![1e-2; n]),
        ] {
            let opts = LdltOptions {
                scale: scale.clone(),
                ..Default::default()
            };
            let mut s = SymmetricIndefiniteSolver::with_options(&a, signs(nu, n), opts).unwrap();
            s.factor(&a).unwrap();
            let (xs, worst) = s.solve_many(&a, &refs).unwrap();
            assert!(
                worst.residual < 1e-12 && worst.converged,
                "{scale:?}: {:e}",
                worst.residual
            );
            for (x, b) in xs.iter().zip(&bs) {
                assert!(rel_residual(&a, x, b) < 1e-12);
                assert!(rel_diff(x, &lu_solution(&a, b)) < 1e-10);
            }
            // a zero right-hand side gives exactly zero
            let (x0, i0) = s.solve(&a, &vec![0.0; n]).unwrap();
            assert!(x0.iter().all(|&v| v == 0.0) && i0.residual == 0.0);
        }
    }

    #[test]
    fn symbolic_reuse_with_new_values() {
        // LDLᵀ: same pattern, different values, one symbolic analysis
        let (nu, pairs, vals1) = mac_stokes(16, 1.0, 1.0);
        let (_, pairs2, vals2) = mac_stokes(16, 3.0, 0.7);
        assert_eq!(pairs, pairs2);
        let n = pairs.iter().map(|p| p.0).max().unwrap() + 1;
        let pat = SparsePattern::new(n, n, &pairs).unwrap();
        let a1 = pat.matrix(&vals1).unwrap();
        let b = stokes_rhs(4, nu, n);
        let mut a2 = pat.matrix(&vals1).unwrap();
        pat.fill(&vals2, &mut a2).unwrap(); // refill in place
        let mut s = SymmetricIndefiniteSolver::new(&a1, signs(nu, n)).unwrap();
        let mut results = Vec::new();
        for a in [&a1, &a2, &a1] {
            s.factor(a).unwrap();
            let (x, info) = s.solve(a, &b).unwrap();
            assert!(info.residual < 1e-12);
            assert!(rel_diff(&x, &lu_solution(a, &b)) < 1e-10);
            results.push(x);
        }
        assert_eq!(s.symbolic_factorizations(), 1);
        assert!(rel_diff(&results[0], &results[1]) > 1e-3, "the two systems differ");
        assert!(rel_diff(&results[0], &results[2]) < 1e-13);
        // a different pattern is re-analysed automatically
        let (nu3, pairs3, vals3) = mac_stokes(10, 1.0, 1.0);
        let n3 = pairs3.iter().map(|p| p.0).max().unwrap() + 1;
        let a3 = SparsePattern::new(n3, n3, &pairs3).unwrap().matrix(&vals3).unwrap();
        assert!(matches!(s.factor(&a3), Err(SolveError::DimensionMismatch { .. })));
        let mut s3 = SymmetricIndefiniteSolver::new(&a3, signs(nu3, n3)).unwrap();
        s3.factor(&a3).unwrap();
        assert_eq!(s3.symbolic_factorizations(), 1);

        // SPD and LU: Laplacian with two different shifts on one pattern, then a new pattern
        let m = 30;
        let n = m * m;
        let (pairs, v1) = laplacian(m, 0.0);
        let (_, v2) = laplacian(m, 0.5);
        let pat = SparsePattern::new(n, n, &pairs).unwrap();
        let (l1, l2) = (pat.matrix(&v1).unwrap(), pat.matrix(&v2).unwrap());
        let b = lcg(5, n);
        let mut chol = SpdSolver::new(&l1).unwrap();
        let mut lu = LuSolver::new(&l1).unwrap();
        for a in [&l1, &l2] {
            chol.factor(a).unwrap();
            lu.factor(a).unwrap();
            let (xc, ic) = chol.solve(a, &b).unwrap();
            let (xl, il) = lu.solve(a, &b).unwrap();
            assert!(ic.residual < 1e-12 && il.residual < 1e-12);
            assert!(rel_residual(a, &xc, &b) < 1e-12 && rel_residual(a, &xl, &b) < 1e-12);
            assert!(rel_diff(&xc, &xl) < 1e-12);
        }
        assert_eq!((chol.symbolic_factorizations(), lu.symbolic_factorizations()), (1, 1));
        // same order, different pattern (drop the couplings of node 0): re-analysed
        let keep: Vec<usize> = (0..pairs.len())
            .filter(|&k| pairs[k].0 == pairs[k].1 || (pairs[k].0 != 0 && pairs[k].1 != 0))
            .collect();
        let pairs_b: Vec<(usize, usize)> = keep.iter().map(|&k| pairs[k]).collect();
        let vals_b: Vec<f64> = keep.iter().map(|&k| v1[k]).collect();
        let lb = SparsePattern::new(n, n, &pairs_b).unwrap().matrix(&vals_b).unwrap();
        chol.factor(&lb).unwrap();
        lu.factor(&lb).unwrap();
        let mut ldl = SymmetricIndefiniteSolver::new(&l1, vec![1; n]).unwrap();
        ldl.factor(&l1).unwrap();
        ldl.factor(&lb).unwrap();
        assert_eq!(ldl.symbolic_factorizations(), 2);
        let (xd, _) = ldl.solve(&lb, &b).unwrap();
        assert!(rel_residual(&lb, &xd, &b) < 1e-12);
        assert_eq!((chol.symbolic_factorizations(), lu.symbolic_factorizations()), (2, 2));
        let (xc, _) = chol.solve(&lb, &b).unwrap();
        let (xl, _) = lu.solve(&lb, &b).unwrap();
        assert!(rel_residual(&lb, &xc, &b) < 1e-12 && rel_diff(&xc, &xl) < 1e-12);
        // the matrix passed to solve must be the factored one (at least its size)
        assert!(matches!(chol.solve(&l1, &b), Err(SolveError::PatternMismatch(_))));
    }

    #[test]
    fn duplicate_pairs_are_summed() {
        // [[4, -1], [-1, 3]] assembled from pieces, with duplicates scattered around
        let pairs = [(0, 0), (1, 0), (0, 0), (1, 1), (0, 1), (1, 1), (0, 0)];
        let vals = [1.0, -0.5, 2.0, 3.0, -1.0, 0.0, 1.0];
        let pat = SparsePattern::new(2, 2, &pairs).unwrap();
        assert_eq!((pat.len(), pat.nnz()), (7, 4));
        let a = pat.matrix(&vals).unwrap();
        assert_eq!(a.val(), &[4.0, -0.5, -1.0, 3.0]); // column-major, sorted rows
        // solve the symmetric version [[4, -1], [-1, 3]]: x = A⁻¹ [3, 2] = [1, 1]
        let vals = [1.0, -1.0, 2.0, 3.0, -1.0, 0.0, 1.0];
        let a = pat.matrix(&vals).unwrap();
        let b = [3.0, 2.0];
        let mut c = SpdSolver::new(&a).unwrap();
        c.factor(&a).unwrap();
        let (x, _) = c.solve(&a, &b).unwrap();
        assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 1.0).abs() < 1e-15);

        // the assembler: same loop every step, pattern recorded once, duplicates summed
        let mut asm = Assembler::new(3, 3);
        let mut mats = Vec::new();
        for step in 0..3 {
            asm.clear_values();
            let k = 1.0 + step as f64;
            for e in 0..2 {
                // two 2×2 "elements" [k -k; -k k] on nodes (e, e+1)
                asm.push_block(&[e, e + 1], &[e, e + 1], &[k, -k, -k, k]).unwrap();
            }
            asm.push(0, 0, 1.0); // Dirichlet-like penalty makes it SPD
            mats.push(asm.matrix().unwrap());
            assert!(asm.is_frozen());
        }
        assert_eq!(asm.pairs().len(), 9);
        assert_eq!(mats[0].val(), &[2.0, -1.0, -1.0, 2.0, -1.0, -1.0, 1.0]);
        assert_eq!(mats[2].val(), &[4.0, -3.0, -3.0, 6.0, -3.0, -3.0, 3.0]);
        let mut m = mats[0].clone();
        asm.fill(&mut m).unwrap();
        assert_eq!(m.val(), mats[2].val());
    }

    #[test]
    fn assembler_detects_a_changed_pattern() {
        let mut asm = Assembler::new(2, 2);
        asm.push(0, 0, 1.0);
        asm.push(1, 1, 1.0);
        asm.matrix().unwrap();
        // different pair
        asm.clear_values();
        asm.push(0, 0, 1.0);
        asm.push(1, 0, 1.0);
        assert!(matches!(asm.matrix(), Err(SolveError::PatternMismatch(_))));
        // fewer pairs
        asm.clear_values();
        asm.push(0, 0, 1.0);
        assert!(matches!(asm.matrix(), Err(SolveError::PatternMismatch(_))));
        // more pairs
        asm.clear_values();
        for _ in 0..3 {
            asm.push(0, 0, 1.0);
        }
        assert!(matches!(asm.matrix(), Err(SolveError::PatternMismatch(_))));
        // same again: fine; reset allows a new pattern
        asm.clear_values();
        asm.push(0, 0, 2.0);
        asm.push(1, 1, 3.0);
        assert_eq!(asm.matrix().unwrap().val(), &[2.0, 3.0]);
        asm.reset();
        asm.push(1, 0, 5.0);
        assert_eq!(asm.matrix().unwrap().val(), &[5.0]);
        // an index outside the matrix is an error, not a panic
        let mut bad = Assembler::new(2, 2);
        bad.push(2, 0, 1.0);
        assert!(matches!(
            bad.matrix(),
            Err(SolveError::IndexOutOfBounds {
                position: 0,
                row: 2,
                ..
            })
        ));
        assert!(matches!(
            bad.push_block(&[0, 1], &[0], &[1.0]),
            Err(SolveError::DimensionMismatch { .. })
        ));
    }

    #[test]
    fn wrong_sizes_are_errors_not_panics() {
        let (pairs, vals) = laplacian(5, 0.0);
        let pat = SparsePattern::new(25, 25, &pairs).unwrap();
        let a = pat.matrix(&vals).unwrap();
        let short = vec![1.0; 24];
        let good = vec![1.0; 25];
        let mismatch = |r: Result<(Vec<f64>, SolveInfo), SolveError>| {
            matches!(
                r,
                Err(SolveError::DimensionMismatch {
                    expected: 25,
                    got: 24,
                    ..
                })
            )
        };
        let mut c = SpdSolver::new(&a).unwrap();
        c.factor(&a).unwrap();
        assert!(mismatch(c.solve(&a, &short)));
        assert!(matches!(
            c.solve_many(&a, &[&good, &short]),
            Err(SolveError::DimensionMismatch { got: 24, .. })
        ));
        let mut l = LuSolver::new(&a).unwrap();
        l.factor(&a).unwrap();
        assert!(mismatch(l.solve(&a, &short)));
        let mut s = SymmetricIndefiniteSolver::new(&a, vec![1; 25]).unwrap();
        s.factor(&a).unwrap();
        assert!(mismatch(s.solve(&a, &short)));
        assert!(s.solve(&a, &good).is_ok());
        // signs
        assert!(matches!(
            SymmetricIndefiniteSolver::new(&a, vec![1; 24]),
            Err(SolveError::DimensionMismatch {
                expected: 25,
                got: 24,
                ..
            })
        ));
        assert!(matches!(
            SymmetricIndefiniteSolver::new(&a, vec![0; 25]),
            Err(SolveError::InvalidArgument(_))
        ));
        // values, pairs, shapes
        assert!(matches!(
            pat.matrix(&vals[1..]),
            Err(SolveError::DimensionMismatch { .. })
        ));
        assert!(matches!(
            SparsePattern::new(25, 25, &[(0, 25)]),
            Err(SolveError::IndexOutOfBounds { col: 25, .. })
        ));
        let rect = SparsePattern::new(2, 3, &[(0, 0), (1, 2)])
            .unwrap()
            .matrix(&[1.0, 1.0])
            .unwrap();
        assert!(matches!(
            LuSolver::new(&rect),
            Err(SolveError::NotSquare { nrows: 2, ncols: 3 })
        ));
        assert!(matches!(SpdSolver::new(&rect), Err(SolveError::NotSquare { .. })));
        // a matrix of another order given to factor
        let (p2, v2) = laplacian(4, 0.0);
        let a16 = SparsePattern::new(16, 16, &p2).unwrap().matrix(&v2).unwrap();
        assert!(matches!(
            c.factor(&a16),
            Err(SolveError::DimensionMismatch {
                expected: 25,
                got: 16,
                ..
            })
        ));
        assert!(matches!(c.solve(&a, &good), Err(SolveError::NotFactored)));
        assert!(matches!(l.factor(&a16), Err(SolveError::DimensionMismatch { .. })));
        // only one triangle stored
        let upper: Vec<usize> = (0..pairs.len()).filter(|&k| pairs[k].0 <= pairs[k].1).collect();
        let up = SparsePattern::new(25, 25, &upper.iter().map(|&k| pairs[k]).collect::<Vec<_>>())
            .unwrap()
            .matrix(&upper.iter().map(|&k| vals[k]).collect::<Vec<_>>())
            .unwrap();
        assert!(matches!(SpdSolver::new(&up), Err(SolveError::InvalidArgument(_))));
        assert!(matches!(
            SymmetricIndefiniteSolver::new(&up, vec![1; 25]),
            Err(SolveError::InvalidArgument(_))
        ));
    }

    #[test]
    fn singular_matrices_give_errors() {
        let m = 6;
        let n = m * m;
        let (pairs, mut vals) = laplacian(m, 0.0);
        // zero row AND column 7 (explicit zeros kept in the pattern)
        for (k, &(i, j)) in pairs.iter().enumerate() {
            if i == 7 || j == 7 {
                vals[k] = 0.0;
            }
        }
        let a = SparsePattern::new(n, n, &pairs).unwrap().matrix(&vals).unwrap();
        let mut lu = LuSolver::new(&a).unwrap();
        assert!(
            matches!(lu.factor(&a), Err(SolveError::Singular { solver: "LU", .. })),
            "{:?}",
            lu.factor(&a)
        );
        assert!(matches!(lu.solve(&a, &vec![1.0; n]), Err(SolveError::NotFactored)));
        let mut c = SpdSolver::new(&a).unwrap();
        assert!(matches!(c.factor(&a), Err(SolveError::NotPositiveDefinite { .. })));
        let mut s = SymmetricIndefiniteSolver::new(&a, vec![1; n]).unwrap();
        assert!(matches!(s.factor(&a), Err(SolveError::Singular { solver: "LDLᵀ", .. })));
        // zero row only (non-symmetric), for LU
        let (pairs, mut vals) = laplacian(m, 0.0);
        for (k, &(i, _)) in pairs.iter().enumerate() {
            if i == 20 {
                vals[k] = 0.0;
            }
        }
        let a = SparsePattern::new(n, n, &pairs).unwrap().matrix(&vals).unwrap();
        // faer 0.24.4 returns Ok with inf/NaN factors here on both LU paths: the probe solve
        // must turn that into Singular
        for threshold in [
            SupernodalThreshold::FORCE_SUPERNODAL,
            SupernodalThreshold::FORCE_SIMPLICIAL,
        ] {
            let mut lu = LuSolver::build(a.symbolic(), RefineOptions::default(), threshold).unwrap();
            assert!(
                matches!(lu.factor(&a), Err(SolveError::Singular { .. })),
                "{threshold:?}"
            );
            assert!(!lu.is_factored());
        }
        // a structurally empty row and column
        let keep: Vec<(usize, usize)> = pairs.iter().copied().filter(|&(i, j)| i != 3 && j != 3).collect();
        let vals = vec![-1.0; keep.len()];
        let vals: Vec<f64> = keep
            .iter()
            .zip(vals)
            .map(|(&(i, j), v)| if i == j { 4.0 } else { v })
            .collect();
        let a = SparsePattern::new(n, n, &keep).unwrap().matrix(&vals).unwrap();
        match LuSolver::new(&a) {
            Err(e) => assert!(matches!(e, SolveError::Singular { .. } | SolveError::Faer(_)), "{e}"),
            Ok(mut lu) => assert!(lu.factor(&a).is_err()),
        }
        let mut c = SpdSolver::new(&a).unwrap();
        assert!(matches!(c.factor(&a), Err(SolveError::NotPositiveDefinite { .. })));
        // a pivot so small that the solve overflows: detected, never a NaN/inf result
        let tiny = SparsePattern::new(2, 2, &[(0, 0), (1, 1)])
            .unwrap()
            .matrix(&[1e-310, 1.0])
            .unwrap();
        let mut lu = LuSolver::new(&tiny).unwrap();
        assert!(matches!(lu.factor(&tiny), Err(SolveError::Singular { .. })));
        let mut c = SpdSolver::new(&tiny).unwrap();
        c.factor(&tiny).unwrap();
        assert!(matches!(
            c.solve(&tiny, &[1.0, 1.0]),
            Err(SolveError::NonFinite { what: "solution" })
        ));
    }

    #[test]
    fn indefinite_matrix_rejected_by_spd_solver() {
        let m = 10;
        let (pairs, vals) = laplacian(m, -2.7); // eigenvalues 1.3 + 2(1 - cos) + 2(1 - cos): some < 0
        let a = SparsePattern::new(m * m, m * m, &pairs).unwrap().matrix(&vals).unwrap();
        let mut c = SpdSolver::new(&a).unwrap();
        assert!(matches!(c.factor(&a), Err(SolveError::NotPositiveDefinite { .. })));
        assert!(!c.is_factored());
        // ... which LDLᵀ (all signs +1, no regularisation needed) and LU do solve
        let b = lcg(6, m * m);
        let mut s = SymmetricIndefiniteSolver::new(&a, vec![1; m * m]).unwrap();
        s.factor(&a).unwrap();
        let (x, info) = s.solve(&a, &b).unwrap();
        assert!(info.residual < 1e-12);
        assert!(rel_diff(&x, &lu_solution(&a, &b)) < 1e-10);
        // a saddle-point matrix is not SPD either
        let (_, pairs, vals) = mac_stokes(6, 1.0, 1.0);
        let n = pairs.iter().map(|p| p.0).max().unwrap() + 1;
        let a = SparsePattern::new(n, n, &pairs).unwrap().matrix(&vals).unwrap();
        let mut c = SpdSolver::new(&a).unwrap();
        assert!(matches!(c.factor(&a), Err(SolveError::NotPositiveDefinite { .. })));
    }

    #[test]
    fn non_finite_input_is_rejected() {
        let (pairs, mut vals) = laplacian(4, 0.0);
        let pat = SparsePattern::new(16, 16, &pairs).unwrap();
        let a = pat.matrix(&vals).unwrap();
        let mut c = SpdSolver::new(&a).unwrap();
        let mut l = LuSolver::new(&a).unwrap();
        let mut s = SymmetricIndefiniteSolver::new(&a, vec![1; 16]).unwrap();
        let mut b = vec![1.0; 16];
        b[3] = f64::NAN;
        c.factor(&a).unwrap();
        l.factor(&a).unwrap();
        s.factor(&a).unwrap();
        assert!(matches!(
            c.solve(&a, &b),
            Err(SolveError::NonFinite {
                what: "right-hand side"
            })
        ));
        assert!(matches!(l.solve(&a, &b), Err(SolveError::NonFinite { .. })));
        assert!(matches!(s.solve(&a, &b), Err(SolveError::NonFinite { .. })));
        vals[5] = f64::INFINITY;
        let bad = pat.matrix(&vals).unwrap();
        assert!(matches!(c.factor(&bad), Err(SolveError::NonFinite { what: "matrix" })));
        assert!(matches!(l.factor(&bad), Err(SolveError::NonFinite { what: "matrix" })));
        assert!(matches!(s.factor(&bad), Err(SolveError::NonFinite { what: "matrix" })));
    }

    #[test]
    fn lu_solves_a_nonsymmetric_system() {
        // upwinded convection–diffusion on a 40 × 40 grid
        let m = 40;
        let n = m * m;
        let (pairs, mut vals) = laplacian(m, 0.0);
        for (k, &(i, j)) in pairs.iter().enumerate() {
            if j + 1 == i {
                vals[k] -= 0.8; // inflow from the west
            } else if i == j {
                vals[k] += 0.8;
            }
        }
        let a = SparsePattern::new(n, n, &pairs).unwrap().matrix(&vals).unwrap();
        let b = lcg(7, n);
        let mut lu = LuSolver::new(&a).unwrap();
        lu.factor(&a).unwrap();
        let (x, info) = lu.solve(&a, &b).unwrap();
        assert!(info.residual < 1e-12 && rel_residual(&a, &x, &b) < 1e-12);
        // LDLᵀ refines against the full (non-symmetric) matrix and reports the failure
        let mut s = SymmetricIndefiniteSolver::new(&a, vec![1; n]).unwrap();
        s.factor(&a).unwrap();
        assert!(matches!(s.solve(&a, &b), Err(SolveError::NotConverged { .. })));
    }
}
