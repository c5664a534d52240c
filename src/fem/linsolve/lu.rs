//! The general solver: sparse LU with partial pivoting in COLAMD order (non-symmetric
//! systems), with a probe solve that reports overflowing factors as singular.

use super::*;

/// Sparse LU with partial pivoting for non-symmetric systems (faer, COLAMD column order,
/// which faer does not let us change; fine at 20–80k scalar unknowns, about 60–80 ms at 18k).
///
/// An exactly singular matrix gives [`SolveError::Singular`]. This covers a faer panic
/// (faer-rs #232, caught with `catch_unwind`), faer's `SymbolicSingular`, and (what faer
/// 0.24.4 actually does on a zero row) factors with inf/NaN entries, which the probe solve
/// after each factorisation detects.
#[derive(Debug)]
pub struct LuSolver {
    n: usize,
    options: RefineOptions,
    threshold: SupernodalThreshold,
    structure: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    factored: bool,
    symbolic_count: usize,
}

fn symbolic_lu(
    pattern: SymbolicSparseColMatRef<'_, usize>,
    threshold: SupernodalThreshold,
) -> Result<SymbolicLu<usize>, SolveError> {
    let params = LuSymbolicParams {
        supernodal_flop_ratio_threshold: threshold,
        ..Default::default()
    };
    match catch_unwind(AssertUnwindSafe(|| factorize_symbolic_lu(pattern, params))) {
        Ok(Ok(s)) => Ok(s),
        Ok(Err(e)) => Err(faer_err("symbolic LU", e)),
        Err(p) => Err(SolveError::Singular {
            solver: "LU",
            detail: format!("symbolic LU panicked: {}", panic_message(&*p)),
        }),
    }
}

impl LuSolver {
    /// Analyses the pattern of `a` (COLAMD ordering, symbolic structure; only the structure
    /// is used here) with default [`RefineOptions`].
    pub fn new(a: &SparseColMat<usize, f64>) -> Result<Self, SolveError> {
        Self::from_pattern(a.symbolic(), RefineOptions::default())
    }

    /// As [`LuSolver::new`], with explicit refinement options.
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

    pub(super) fn build(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: RefineOptions,
        threshold: SupernodalThreshold,
    ) -> Result<Self, SolveError> {
        let n = check_square(pattern)?;
        options.validate()?;
        Ok(Self {
            n,
            options,
            threshold,
            structure: pattern.to_owned().map_err(|e| faer_err("copying the pattern", e))?,
            symbolic: symbolic_lu(pattern, threshold)?,
            numeric: NumericLu::new(),
            factored: false,
            symbolic_count: 1,
        })
    }

    /// Numeric LU factorisation for the values of `a`, reusing the symbolic part when the
    /// structure is unchanged.
    pub fn factor(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), SolveError> {
        let a = a.as_ref();
        self.factored = false;
        check_matrix(a, self.n)?;
        if !same_structure(a.symbolic(), self.structure.as_ref()) {
            self.symbolic = symbolic_lu(a.symbolic(), self.threshold)?;
            self.structure = a
                .symbolic()
                .to_owned()
                .map_err(|e| faer_err("copying the pattern", e))?;
            self.symbolic_count += 1;
        }
        let par = par();
        let mut buf = mem(self
            .symbolic
            .factorize_numeric_lu_scratch::<f64>(par, Default::default()))?;
        let symbolic = &self.symbolic;
        let numeric = &mut self.numeric;
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            symbolic
                .factorize_numeric_lu(numeric, a, par, MemStack::new(&mut buf), Default::default())
                .map(|_| ())
        }));
        let err = match outcome {
            Ok(Ok(())) => None,
            Ok(Err(LuError::SymbolicSingular { index })) => Some(SolveError::Singular {
                solver: "LU",
                detail: format!("structurally singular at elimination step {index}"),
            }),
            Ok(Err(LuError::Generic(e))) => Some(faer_err("LU factorisation", e)),
            Err(p) => Some(SolveError::Singular {
                solver: "LU",
                detail: format!("faer panicked (zero pivot, faer-rs #232): {}", panic_message(&*p)),
            }),
        };
        if let Some(e) = err {
            self.numeric = NumericLu::new(); // possibly left half-written by the panic
            return Err(e);
        }
        // probe: the factors of a (nearly) singular matrix overflow in the solve
        let mut probe = Mat::<f64>::from_fn(self.n, 1, |_, _| 1.0);
        self.apply(probe.as_mut())?;
        if !probe.col_as_slice(0).iter().all(|v| v.is_finite()) {
            self.numeric = NumericLu::new();
            return Err(SolveError::Singular {
                solver: "LU",
                detail: "the factors overflow (pivot ≈ 0)".into(),
            });
        }
        self.factored = true;
        Ok(())
    }

    fn apply(&self, rhs: MatMut<'_, f64>) -> Result<(), SolveError> {
        let par = par();
        let mut buf = mem(self.symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), par))?;
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        lu.solve_in_place_with_conj(Conj::No, rhs, par, MemStack::new(&mut buf));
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
        let apply = |rhs: MatMut<'_, f64>| self.apply(rhs);
        refined_solve(a, Product::Columns, b, &self.options, &apply)
    }

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.n
    }

    /// How many symbolic analyses were done (1 while the pattern never changed).
    pub fn symbolic_factorizations(&self) -> usize {
        self.symbolic_count
    }

    /// Whether a numeric factorisation is available.
    pub fn is_factored(&self) -> bool {
        self.factored
    }
}
