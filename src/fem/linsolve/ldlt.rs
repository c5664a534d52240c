//! The symmetric indefinite solver: supernodal LDLᵀ in AMD order with static
//! regularisation of the sign −1 block and iterative refinement against the unregularised
//! matrix (the saddle points of Taylor–Hood Stokes; the reasons are in the [parent
//! module](super)).

use super::*;

/// Sparse LDLᵀ for symmetric indefinite (saddle-point) systems such as Taylor–Hood Stokes:
/// factors `A_reg = A − δ·diag(D on the sign −1 unknowns, 0 elsewhere)` with faer's
/// supernodal LDLᵀ in AMD order and refines against `A` (see the module docs).
///
/// ```
/// # use foamgrowth::fem::sparse::SparsePattern;
/// # use foamgrowth::fem::linsolve::{Solve, SymmetricIndefiniteSolver};
/// // [2 1; 1 0] x = [3; 1]: a 1+1 saddle point, x = (1, 1)
/// let pat = SparsePattern::new(2, 2, &[(0, 0), (0, 1), (1, 0)]).unwrap();
/// let a = pat.matrix(&[2.0, 1.0, 1.0]).unwrap();
/// let mut s = SymmetricIndefiniteSolver::new(&a, vec![1, -1]).unwrap();
/// s.factor(&a).unwrap();
/// let (x, info) = s.solve(&a, &[3.0, 1.0]).unwrap();
/// assert!((x[0] - 1.0).abs() < 1e-14 && (x[1] - 1.0).abs() < 1e-14 && info.residual < 1e-14);
/// ```
#[derive(Debug)]
pub struct SymmetricIndefiniteSolver {
    n: usize,
    signs: Vec<i8>,
    options: LdltOptions,
    threshold: SupernodalThreshold,
    analysis: LdltAnalysis,
    reg_values: Vec<f64>,
    l_values: Vec<f64>,
    factored: bool,
    symbolic_count: usize,
    max_shift: f64,
}

/// Everything that depends only on the pattern of A.
#[derive(Debug)]
struct LdltAnalysis {
    /// The structure of A the analysis belongs to (copy).
    structure: SymbolicSparseColMat<usize>,
    /// Lower triangle of A plus the full diagonal (sorted, no duplicates), with 32-bit
    /// indices, as the factor: the factorisation and the triangular solves read a quarter
    /// less memory than with 64-bit ones (the same operations, the same numbers).
    reg_structure: SymbolicSparseColMat<u32>,
    /// For the k-th stored entry of A, counting column by column: its slot in the values
    /// of `reg_structure`, or NONE for an entry above the diagonal.
    reg_map: Vec<usize>,
    /// Slot of (i, i) in the values of `reg_structure`.
    diag_slot: Vec<usize>,
    symbolic: SymbolicCholesky<u32>,
}

impl LdltAnalysis {
    pub(super) fn new(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        threshold: SupernodalThreshold,
    ) -> Result<Self, SolveError> {
        let n = check_square(pattern)?;
        check_both_triangles(pattern)?;
        let mut reg_map = Vec::with_capacity(pattern.compute_nnz());
        let mut diag_slot = vec![NONE; n];
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0usize);
        let mut tmp: Vec<(usize, usize)> = Vec::new();
        for j in 0..n {
            tmp.clear();
            let base = reg_map.len();
            for (k, &i) in pattern.row_idx_of_col_raw(j).iter().enumerate() {
                reg_map.push(NONE);
                if i >= j {
                    tmp.push((i, base + k));
                }
            }
            tmp.push((j, NONE)); // make sure the diagonal exists
            tmp.sort_unstable();
            let mut last = NONE;
            for &(i, q) in &tmp {
                if i != last {
                    row_idx.push(i);
                    last = i;
                    if i == j {
                        diag_slot[j] = row_idx.len() - 1;
                    }
                }
                if q != NONE {
                    reg_map[q] = row_idx.len() - 1;
                }
            }
            col_ptr.push(row_idx.len());
        }
        let narrow = |v: Vec<usize>| -> Result<Vec<u32>, SolveError> {
            v.into_iter()
                .map(|i| {
                    u32::try_from(i).map_err(|_| {
                        SolveError::InvalidArgument(format!(
                            "{n} unknowns with {} entries: too many for the LDLᵀ's 32-bit indices",
                            pattern.compute_nnz()
                        ))
                    })
                })
                .collect()
        };
        // Half the 32-bit range, so that faer's own index arithmetic on the factor stays in it.
        if row_idx.len() > (u32::MAX / 2) as usize {
            return Err(SolveError::InvalidArgument(format!(
                "{} entries are too many for the LDLᵀ's 32-bit indices",
                row_idx.len()
            )));
        }
        let reg_structure = SymbolicSparseColMat::new_checked(n, n, narrow(col_ptr)?, None, narrow(row_idx)?);
        let symbolic = symbolic_cholesky(reg_structure.as_ref(), threshold)?;
        Ok(Self {
            structure: pattern.to_owned().map_err(|e| faer_err("copying the pattern", e))?,
            reg_structure,
            reg_map,
            diag_slot,
            symbolic,
        })
    }
}

impl SymmetricIndefiniteSolver {
    /// Analyses the pattern of `a` (the full symmetric matrix; only its structure is used
    /// here) with default [`LdltOptions`]. `signs[i]` is +1 for a primal unknown (velocity)
    /// and −1 for a constraint unknown (pressure); only the −1 block is regularised.
    pub fn new(a: &SparseColMat<usize, f64>, signs: Vec<i8>) -> Result<Self, SolveError> {
        Self::from_pattern(a.symbolic(), signs, LdltOptions::default())
    }

    /// As [`SymmetricIndefiniteSolver::new`], with explicit options.
    pub fn with_options(
        a: &SparseColMat<usize, f64>,
        signs: Vec<i8>,
        options: LdltOptions,
    ) -> Result<Self, SolveError> {
        Self::from_pattern(a.symbolic(), signs, options)
    }

    /// Analyses a structure alone (e.g. [`SparsePattern::symbolic`]), before any values exist.
    pub fn from_pattern(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        signs: Vec<i8>,
        options: LdltOptions,
    ) -> Result<Self, SolveError> {
        Self::build(pattern, signs, options, SupernodalThreshold::AUTO)
    }

    /// As [`SymmetricIndefiniteSolver::with_options`], choosing between faer's simplicial
    /// and supernodal factorisations with `threshold` (`SupernodalThreshold::AUTO` is
    /// faer's own flop-count rule, which the other constructors use).
    pub fn with_threshold(
        a: &SparseColMat<usize, f64>,
        signs: Vec<i8>,
        options: LdltOptions,
        threshold: SupernodalThreshold,
    ) -> Result<Self, SolveError> {
        Self::build(a.symbolic(), signs, options, threshold)
    }

    pub(super) fn build(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        signs: Vec<i8>,
        options: LdltOptions,
        threshold: SupernodalThreshold,
    ) -> Result<Self, SolveError> {
        let n = check_square(pattern)?;
        if signs.len() != n {
            return Err(SolveError::DimensionMismatch {
                what: "signs (one per unknown)",
                expected: n,
                got: signs.len(),
            });
        }
        if let Some(p) = signs.iter().position(|&s| s != 1 && s != -1) {
            return Err(SolveError::InvalidArgument(format!(
                "signs must be +1 or −1, signs[{p}] = {}",
                signs[p]
            )));
        }
        if !(options.delta >= 0.0 && options.delta.is_finite()) {
            return Err(SolveError::InvalidArgument(format!(
                "delta must be finite and ≥ 0, got {}",
                options.delta
            )));
        }
        match &options.scale {
            RegularizationScale::SchurDiagonal => {}
            RegularizationScale::Uniform(s) => {
                if !(*s >= 0.0 && s.is_finite()) {
                    return Err(SolveError::InvalidArgument(format!(
                        "uniform scale must be finite and ≥ 0, got {s}"
                    )));
                }
            }
            RegularizationScale::PerUnknown(d) => {
                if d.len() != n {
                    return Err(SolveError::DimensionMismatch {
                        what: "regularisation scale (one per unknown)",
                        expected: n,
                        got: d.len(),
                    });
                }
                if !d.iter().all(|v| *v >= 0.0 && v.is_finite()) {
                    return Err(SolveError::InvalidArgument(
                        "regularisation scales must be finite and ≥ 0".into(),
                    ));
                }
            }
        }
        options.refine.validate()?;
        let analysis = LdltAnalysis::new(pattern, threshold)?;
        Ok(Self {
            n,
            signs,
            options,
            threshold,
            reg_values: vec![0.0; analysis.reg_structure.row_idx().len()],
            l_values: vec![0.0; analysis.symbolic.len_val()],
            analysis,
            factored: false,
            symbolic_count: 1,
            max_shift: 0.0,
        })
    }

    /// Numeric LDLᵀ of `A_reg` for the values of `a` (the full symmetric matrix). The
    /// symbolic part is reused when `a` has the structure analysed last; otherwise the new
    /// structure is analysed first.
    pub fn factor(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), SolveError> {
        let a = a.as_ref();
        self.factored = false;
        check_matrix(a, self.n)?;
        if !same_structure(a.symbolic(), self.analysis.structure.as_ref()) {
            let analysis = LdltAnalysis::new(a.symbolic(), self.threshold)?;
            self.reg_values = vec![0.0; analysis.reg_structure.row_idx().len()];
            self.l_values = vec![0.0; analysis.symbolic.len_val()];
            self.analysis = analysis;
            self.symbolic_count += 1;
        }
        // A_reg's lower triangle (duplicates of unsorted input summed)
        self.reg_values.fill(0.0);
        let mut q = 0;
        for j in 0..self.n {
            for &v in a.val_of_col(j) {
                let s = self.analysis.reg_map[q];
                if s != NONE {
                    self.reg_values[s] += v;
                }
                q += 1;
            }
        }
        let shifts = self.shifts(a);
        self.max_shift = 0.0;
        for (i, &d) in shifts.iter().enumerate() {
            if d > 0.0 {
                self.reg_values[self.analysis.diag_slot[i]] -= d;
                self.max_shift = self.max_shift.max(d);
            }
        }
        let par = par();
        let symbolic = &self.analysis.symbolic;
        let mut buf = mem(symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()))?;
        let a_reg = SparseColMatRef::new(self.analysis.reg_structure.as_ref(), &self.reg_values);
        let l_values = &mut self.l_values;
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            symbolic
                .factorize_numeric_ldlt(
                    l_values,
                    a_reg,
                    Side::Lower,
                    Default::default(),
                    par,
                    MemStack::new(&mut buf),
                    Default::default(),
                )
                .map(|_| ())
        }));
        match outcome {
            Ok(Ok(())) => {}
            Ok(Err(LdltError::ZeroPivot { index })) => {
                return Err(SolveError::Singular {
                    solver: "LDLᵀ",
                    detail: format!("zero pivot at elimination step {index} (fill-reducing order)"),
                });
            }
            Err(p) => {
                return Err(SolveError::Faer(format!(
                    "LDLᵀ factorisation panicked: {}",
                    panic_message(&*p)
                )));
            }
        }
        if !self.l_values.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite { what: "factor" });
        }
        self.factored = true;
        Ok(())
    }

    /// δ·D_ii for every unknown (0 on the +1 block).
    fn shifts(&self, a: SparseColMatRef<'_, usize, f64>) -> Vec<f64> {
        let n = self.n;
        let delta = self.options.delta;
        let mut d = vec![0.0; n];
        match &self.options.scale {
            RegularizationScale::Uniform(s) => {
                for i in 0..n {
                    if self.signs[i] < 0 {
                        d[i] = delta * s;
                    }
                }
            }
            RegularizationScale::PerUnknown(s) => {
                for i in 0..n {
                    if self.signs[i] < 0 {
                        d[i] = delta * s[i];
                    }
                }
            }
            RegularizationScale::SchurDiagonal => {
                // diagonal of A (already summed into reg_values)
                let diag: Vec<f64> = self.analysis.diag_slot.iter().map(|&s| self.reg_values[s]).collect();
                let mut max_d = 0.0f64;
                for j in 0..n {
                    if self.signs[j] > 0 {
                        continue;
                    }
                    let mut sum = 0.0;
                    for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
                        if self.signs[i] > 0 && diag[i] != 0.0 {
                            sum += v * v / diag[i].abs();
                        }
                    }
                    d[j] = sum;
                    max_d = max_d.max(sum);
                }
                let fallback = if max_d > 0.0 { max_d } else { 1.0 };
                for j in 0..n {
                    if self.signs[j] < 0 {
                        if d[j] == 0.0 {
                            d[j] = fallback;
                        }
                        d[j] *= delta;
                    }
                }
            }
        }
        d
    }

    /// As [`Solve::solve_many`] with the right-hand sides as the columns of an
    /// n × k faer matrix; returns the solutions as columns and one [`SolveInfo`] per column.
    pub fn solve_mat(
        &self,
        a: &SparseColMat<usize, f64>,
        b: MatRef<'_, f64>,
    ) -> Result<(Mat<f64>, Vec<SolveInfo>), SolveError> {
        self.solve_mat_with(a, b, &self.options.refine)
    }

    /// [`SymmetricIndefiniteSolver::solve_mat`] with other stopping rules for the
    /// refinement. `a` may differ from the matrix factorised last (same structure): the
    /// factor then preconditions a stationary iteration against `a`, which converges while
    /// `‖I − F⁻¹a‖ < 1` (a matrix of a slightly moved mesh) and is reported as
    /// [`SolveError::NotConverged`] when it does not reach `refine.accept`.
    pub fn solve_mat_with(
        &self,
        a: &SparseColMat<usize, f64>,
        b: MatRef<'_, f64>,
        refine: &RefineOptions,
    ) -> Result<(Mat<f64>, Vec<SolveInfo>), SolveError> {
        refine.validate()?;
        if !self.factored {
            return Err(SolveError::NotFactored);
        }
        let a = a.as_ref();
        check_solve_matrix(a, &self.analysis.structure)?;
        check_rhs(b, self.n)?;
        let par = par();
        let symbolic = &self.analysis.symbolic;
        let ldlt = LdltRef::new(symbolic, &self.l_values);
        let apply = |rhs: MatMut<'_, f64>| -> Result<(), SolveError> {
            let mut buf = mem(symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), par))?;
            ldlt.solve_in_place_with_conj(Conj::No, rhs, par, MemStack::new(&mut buf));
            Ok(())
        };
        refined_solve(a, Product::Symmetric, b, refine, &apply)
    }

    /// `x ← F⁻¹ x` with the last factorisation F, no refinement (the preconditioner of a
    /// caller's own iteration).
    pub fn apply_factor(&self, x: &mut [f64]) -> Result<(), SolveError> {
        if !self.factored {
            return Err(SolveError::NotFactored);
        }
        if x.len() != self.n {
            return Err(SolveError::DimensionMismatch {
                what: "right-hand side length",
                expected: self.n,
                got: x.len(),
            });
        }
        let par = par();
        let symbolic = &self.analysis.symbolic;
        let ldlt = LdltRef::new(symbolic, &self.l_values);
        let mut buf = mem(symbolic.solve_in_place_scratch::<f64>(1, par))?;
        let n = self.n;
        ldlt.solve_in_place_with_conj(
            Conj::No,
            faer::MatMut::from_column_major_slice_mut(x, n, 1),
            par,
            MemStack::new(&mut buf),
        );
        if x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(SolveError::NonFinite { what: "solution" })
        }
    }

    /// [`Solve::solve_many`] with other stopping rules (see
    /// [`SymmetricIndefiniteSolver::solve_mat_with`]).
    pub fn solve_many_with(
        &self,
        a: &SparseColMat<usize, f64>,
        b: &[&[f64]],
        refine: &RefineOptions,
    ) -> Result<(Vec<Vec<f64>>, SolveInfo), SolveError> {
        let bm = rhs_matrix(b, self.n)?;
        let (x, infos) = self.solve_mat_with(a, bm.as_ref(), refine)?;
        Ok(split_solutions(&x, &infos))
    }

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The options in use.
    pub fn options(&self) -> &LdltOptions {
        &self.options
    }

    /// How many symbolic analyses were done (1 while the pattern never changed).
    pub fn symbolic_factorizations(&self) -> usize {
        self.symbolic_count
    }

    /// Number of stored entries of the factor L (a memory measure).
    pub fn factor_nnz(&self) -> usize {
        self.analysis.symbolic.len_val()
    }

    /// Largest diagonal shift δ·D_ii applied in the last factorisation.
    pub fn max_regularization(&self) -> f64 {
        self.max_shift
    }

    /// Whether a numeric factorisation is available.
    pub fn is_factored(&self) -> bool {
        self.factored
    }
}
