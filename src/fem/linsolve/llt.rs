//! The SPD solver: supernodal or simplicial Cholesky (LLᵀ) in AMD order (diffusion and
//! mass matrices).

use super::*;

/// Sparse Cholesky (LLᵀ) for symmetric positive definite systems (diffusion): faer's
/// supernodal/simplicial Cholesky in AMD order, reading the lower triangle of the full
/// symmetric matrix. A pivot ≤ 0 gives [`SolveError::NotPositiveDefinite`].
#[derive(Debug)]
pub struct SpdSolver {
    n: usize,
    options: RefineOptions,
    threshold: SupernodalThreshold,
    structure: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    factored: bool,
    symbolic_count: usize,
}

impl SpdSolver {
    /// Analyses the pattern of `a` (the full symmetric matrix; only its structure is used
    /// here) with default [`RefineOptions`].
    pub fn new(a: &SparseColMat<usize, f64>) -> Result<Self, SolveError> {
        Self::from_pattern(a.symbolic(), RefineOptions::default())
    }

    /// As [`SpdSolver::new`], with explicit refinement options.
    pub fn with_options(a: &SparseColMat<usize, f64>, options: RefineOptions) -> Result<Self, SolveError> {
        Self::from_pattern(a.symbolic(), options)
    }

    /// Analyses a structure alone (e.g. [`SparsePattern::symbolic`]), before any values exist.
    pub fn from_pattern(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: RefineOptions,
    ) -> Result<Self, SolveError> {
        Self::build(pattern, options, SupernodalThreshold::AUTO)
    }

    /// As [`SpdSolver::with_options`], choosing between faer's simplicial and supernodal
    /// factorisations with `threshold` (`SupernodalThreshold::AUTO` is faer's own rule).
    pub fn with_threshold(
        a: &SparseColMat<usize, f64>,
        options: RefineOptions,
        threshold: SupernodalThreshold,
    ) -> Result<Self, SolveError> {
        Self::build(a.symbolic(), options, threshold)
    }

    pub(super) fn build(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: RefineOptions,
        threshold: SupernodalThreshold,
    ) -> Result<Self, SolveError> {
        let n = check_square(pattern)?;
        options.validate()?;
        check_both_triangles(pattern)?;
        let symbolic = symbolic_cholesky(pattern, threshold)?;
        Ok(Self {
            n,
            options,
            threshold,
            structure: pattern.to_owned().map_err(|e| faer_err("copying the pattern", e))?,
            l_values: vec![0.0; symbolic.len_val()],
            symbolic,
            factored: false,
            symbolic_count: 1,
        })
    }

    /// Numeric Cholesky factorisation for the values of `a`, reusing the symbolic part when
    /// the structure is unchanged.
    pub fn factor(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), SolveError> {
        let a = a.as_ref();
        self.factored = false;
        check_matrix(a, self.n)?;
        if !same_structure(a.symbolic(), self.structure.as_ref()) {
            check_both_triangles(a.symbolic())?;
            let symbolic = symbolic_cholesky(a.symbolic(), self.threshold)?;
            self.structure = a
                .symbolic()
                .to_owned()
                .map_err(|e| faer_err("copying the pattern", e))?;
            self.l_values = vec![0.0; symbolic.len_val()];
            self.symbolic = symbolic;
            self.symbolic_count += 1;
        }
        let par = par();
        let mut buf = mem(self
            .symbolic
            .factorize_numeric_llt_scratch::<f64>(par, Default::default()))?;
        let symbolic = &self.symbolic;
        let l_values = &mut self.l_values;
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            symbolic
                .factorize_numeric_llt(
                    l_values,
                    a,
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
            Ok(Err(DenseLltError::NonPositivePivot { index })) => {
                return Err(SolveError::NotPositiveDefinite { pivot: index });
            }
            Err(p) => {
                return Err(SolveError::Faer(format!(
                    "Cholesky factorisation panicked: {}",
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

    /// As [`Solve::solve_many`] with the right-hand sides as the columns of an
    /// n × k faer matrix; returns the solutions as columns and one [`SolveInfo`] per column.
    pub fn solve_mat(
        &self,
        a: &SparseColMat<usize, f64>,
        b: MatRef<'_, f64>,
    ) -> Result<(Mat<f64>, Vec<SolveInfo>), SolveError> {
        if !self.factored {
            return Err(SolveError::NotFactored);
        }
        let a = a.as_ref();
        check_solve_matrix(a, &self.structure)?;
        check_rhs(b, self.n)?;
        let par = par();
        let llt = LltRef::new(&self.symbolic, &self.l_values);
        let symbolic = &self.symbolic;
        let apply = |rhs: MatMut<'_, f64>| -> Result<(), SolveError> {
            let mut buf = mem(symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), par))?;
            llt.solve_in_place_with_conj(Conj::No, rhs, par, MemStack::new(&mut buf));
            Ok(())
        };
        refined_solve(a, Product::Symmetric, b, &self.options, &apply)
    }

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.n
    }

    /// How many symbolic analyses were done (1 while the pattern never changed).
    pub fn symbolic_factorizations(&self) -> usize {
        self.symbolic_count
    }

    /// Number of stored entries of the factor L.
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Whether a numeric factorisation is available.
    pub fn is_factored(&self) -> bool {
        self.factored
    }
}
