//! Sparse matrix patterns built once per mesh and refilled with new values every step.
//!
//! Finite-element assembly pushes the same sequence of `(row, col)` pairs every time step
//! as long as the mesh does not change; only the values differ. Sorting the pairs into a
//! compressed-sparse-column (CSC) structure is the expensive part (measured: 380–580 ms
//! for 4.6 M entries, against 53–125 ms for a refill), so it is done once:
//!
//! * [`SparsePattern`] keeps faer's symbolic CSC structure (built with
//!   `SymbolicSparseColMat::try_new_from_indices`, duplicates merged) and, for every input
//!   pair, the position ("slot") of its entry in the CSC value array. The slot map plays the
//!   role of faer's `Argsort` (whose contents are private), and additionally lets
//!   [`SparsePattern::fill`] refill an existing matrix in place without reallocating.
//!   Duplicate pairs are summed, in the order the pairs were given (deterministic).
//! * [`Assembler`] is a triplet builder for the usual element loop: the first pass records
//!   the pairs, later passes (after [`Assembler::clear_values`]) record only the values and
//!   check that the pairs come in the same sequence, so the same loop can be used every
//!   step and a silently changed pattern becomes an error instead of a wrong matrix.
//!
//! The Stokes and diffusion operators go one step further: they keep the matrix itself and
//! add each element's entries straight into its value array through
//! [`SparsePattern::slots`], so a time step builds no pair list at all.
//!
//! The matrices are `SparseColMat<usize, f64>`, the type the solvers in
//! [`super::linsolve`] take.

use super::linsolve::SolveError;
use faer::sparse::{Pair, SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};

/// The CSC structure of an `nrows × ncols` sparse matrix, built once from a list of
/// `(row, col)` index pairs (duplicates allowed: their values are summed).
///
/// Build it once per mesh, then turn value lists (one value per pair, same order as the
/// pairs) into matrices with [`SparsePattern::matrix`] or refill an existing matrix with
/// [`SparsePattern::fill`].
#[derive(Debug, Clone)]
pub struct SparsePattern {
    symbolic: SymbolicSparseColMat<usize>,
    /// For every input pair, the index of its entry in the CSC value array.
    slots: Vec<usize>,
}

impl SparsePattern {
    /// Builds the pattern of an `nrows × ncols` matrix from index pairs.
    ///
    /// Errors with [`SolveError::IndexOutOfBounds`] if a pair lies outside the matrix, or
    /// [`SolveError::Faer`] if faer cannot build the structure (allocation, index overflow).
    pub fn new(nrows: usize, ncols: usize, pairs: &[(usize, usize)]) -> Result<Self, SolveError> {
        for (position, &(row, col)) in pairs.iter().enumerate() {
            if row >= nrows || col >= ncols {
                return Err(SolveError::IndexOutOfBounds {
                    position,
                    row,
                    col,
                    nrows,
                    ncols,
                });
            }
        }
        let idx: Vec<Pair<usize, usize>> = pairs.iter().map(|&(i, j)| Pair::new(i, j)).collect();
        let (symbolic, _argsort) = SymbolicSparseColMat::try_new_from_indices(nrows, ncols, &idx)
            .map_err(|e| SolveError::Faer(format!("building the CSC structure: {e:?}")))?;
        let col_ptr = symbolic.col_ptr();
        let row_idx = symbolic.row_idx();
        let mut slots = Vec::with_capacity(pairs.len());
        for &(i, j) in pairs {
            let start = col_ptr[j];
            let end = col_ptr[j + 1];
            let offset = row_idx[start..end]
                .binary_search(&i)
                .map_err(|_| SolveError::Faer(format!("entry ({i}, {j}) missing from the structure faer built")))?;
            slots.push(start + offset);
        }
        Ok(Self { symbolic, slots })
    }

    /// Number of rows of the matrix.
    pub fn nrows(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Number of columns of the matrix.
    pub fn ncols(&self) -> usize {
        self.symbolic.ncols()
    }

    /// Number of index pairs the pattern was built from (the length `values` must have).
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether the pattern was built from an empty list of pairs.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Number of distinct stored entries (after merging duplicate pairs).
    pub fn nnz(&self) -> usize {
        self.symbolic.row_idx().len()
    }

    /// For every input pair, in the order given, the index of its entry in the CSC value
    /// array: an assembly loop that pushes the same pairs every step can add its values
    /// straight into a matrix's `val_mut()` through this map (`val[slots[p]] += v_p`),
    /// with no triplet list and no sorting.
    pub fn slots(&self) -> &[usize] {
        &self.slots
    }

    /// The symbolic CSC structure (sorted row indices, no duplicates), e.g. to set up a
    /// solver before the first values are known.
    pub fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.symbolic.as_ref()
    }

    /// Builds the matrix whose entries are the `values` (one per pair, in the order of the
    /// pairs given to [`SparsePattern::new`]); values of duplicate pairs are summed.
    ///
    /// Errors with [`SolveError::DimensionMismatch`] if `values.len() != self.len()`.
    pub fn matrix(&self, values: &[f64]) -> Result<SparseColMat<usize, f64>, SolveError> {
        self.check_len(values)?;
        let mut val = vec![0.0; self.nnz()];
        self.scatter(values, &mut val);
        Ok(SparseColMat::new(self.symbolic.clone(), val))
    }

    /// Overwrites the values of `out`, a matrix with this pattern (for example one made by
    /// [`SparsePattern::matrix`]), with `values`, without reallocating.
    ///
    /// Errors with [`SolveError::DimensionMismatch`] for a wrong number of values, and
    /// [`SolveError::PatternMismatch`] if `out` has a different structure.
    pub fn fill(&self, values: &[f64], out: &mut SparseColMat<usize, f64>) -> Result<(), SolveError> {
        self.check_len(values)?;
        if !same_structure(out.symbolic(), self.symbolic()) {
            return Err(SolveError::PatternMismatch(
                "the matrix to refill does not have this pattern's structure".into(),
            ));
        }
        if out.symbolic().col_nnz().is_some() || out.val().len() != self.nnz() {
            return Err(SolveError::PatternMismatch(
                "the matrix to refill is not in compact CSC form".into(),
            ));
        }
        let val = out.val_mut();
        val.fill(0.0);
        self.scatter(values, val);
        Ok(())
    }

    fn check_len(&self, values: &[f64]) -> Result<(), SolveError> {
        if values.len() != self.slots.len() {
            return Err(SolveError::DimensionMismatch {
                what: "values (one per index pair)",
                expected: self.slots.len(),
                got: values.len(),
            });
        }
        Ok(())
    }

    fn scatter(&self, values: &[f64], val: &mut [f64]) {
        for (&slot, &v) in self.slots.iter().zip(values) {
            val[slot] += v;
        }
    }
}

/// A triplet builder for assembly loops that run every time step on a fixed mesh.
///
/// The first pass (from [`Assembler::new`], or after [`Assembler::reset`]) records the pairs
/// and values; the first call to [`Assembler::matrix`] (or [`Assembler::pattern`]) freezes
/// the pairs into a [`SparsePattern`]. After [`Assembler::clear_values`], later passes record
/// only the values and check that the pairs arrive in the same sequence; a different pair or
/// a different count makes [`Assembler::matrix`] return [`SolveError::PatternMismatch`].
///
/// ```
/// # use foamgrowth::fem::sparse::Assembler;
/// let mut asm = Assembler::new(2, 2);
/// for step in 0..3 {
///     asm.clear_values();
///     let k = 1.0 + step as f64;
///     asm.push(0, 0, 2.0 * k);
///     asm.push(0, 1, -k);
///     asm.push(1, 0, -k);
///     asm.push(1, 1, 2.0 * k);
///     asm.push(1, 1, 1.0); // duplicates are summed
///     let a = asm.matrix().unwrap();
///     assert_eq!(a.val().len(), 4);
/// }
/// ```
#[derive(Debug, Clone)]
pub struct Assembler {
    nrows: usize,
    ncols: usize,
    pairs: Vec<(usize, usize)>,
    values: Vec<f64>,
    pattern: Option<SparsePattern>,
    /// First replay push whose pair differed from the recorded one: (position, pair).
    mismatch: Option<(usize, (usize, usize))>,
}

impl Assembler {
    /// An empty assembler for an `nrows × ncols` matrix, in recording mode.
    pub fn new(nrows: usize, ncols: usize) -> Self {
        Self {
            nrows,
            ncols,
            pairs: Vec::new(),
            values: Vec::new(),
            pattern: None,
            mismatch: None,
        }
    }

    /// Number of rows of the matrix being assembled.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns of the matrix being assembled.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Adds `v` at `(i, j)`. In replay mode the pair must equal the one recorded at this
    /// position; a difference is reported by [`Assembler::matrix`] (this never panics).
    #[inline]
    pub fn push(&mut self, i: usize, j: usize, v: f64) {
        if self.pattern.is_some() {
            let k = self.values.len();
            if self.mismatch.is_none() && self.pairs.get(k) != Some(&(i, j)) {
                self.mismatch = Some((k, (i, j)));
            }
        } else {
            self.pairs.push((i, j));
        }
        self.values.push(v);
    }

    /// Adds a dense block, e.g. an element matrix: `block[r * cols.len() + c]` goes to
    /// `(rows[r], cols[c])` (row-major). Errors if `block` has the wrong length.
    pub fn push_block(&mut self, rows: &[usize], cols: &[usize], block: &[f64]) -> Result<(), SolveError> {
        if block.len() != rows.len() * cols.len() {
            return Err(SolveError::DimensionMismatch {
                what: "dense block (rows × cols, row-major)",
                expected: rows.len() * cols.len(),
                got: block.len(),
            });
        }
        for (r, &i) in rows.iter().enumerate() {
            for (c, &j) in cols.iter().enumerate() {
                self.push(i, j, block[r * cols.len() + c]);
            }
        }
        Ok(())
    }

    /// Starts a new pass with the same pattern: forgets the values, keeps the pairs.
    /// (Before the pattern is frozen this simply restarts the recording.)
    pub fn clear_values(&mut self) {
        self.values.clear();
        self.mismatch = None;
        if self.pattern.is_none() {
            self.pairs.clear();
        }
    }

    /// Forgets the pattern and the values (for example after a remesh): the next pass
    /// records a new pattern.
    pub fn reset(&mut self) {
        self.pairs.clear();
        self.values.clear();
        self.pattern = None;
        self.mismatch = None;
    }

    /// The pairs recorded in the first pass (or so far, while still recording).
    pub fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    /// The values pushed in the current pass, in push order.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Whether the pattern has been frozen (replay mode).
    pub fn is_frozen(&self) -> bool {
        self.pattern.is_some()
    }

    /// Freezes the recorded pairs into a [`SparsePattern`] if not done yet, and returns it.
    pub fn pattern(&mut self) -> Result<&SparsePattern, SolveError> {
        if self.pattern.is_none() {
            self.pattern = Some(SparsePattern::new(self.nrows, self.ncols, &self.pairs)?);
        }
        self.pattern
            .as_ref()
            .ok_or_else(|| SolveError::Faer("pattern unexpectedly missing".into()))
    }

    /// The matrix of the current pass (freezing the pattern on the first call).
    ///
    /// Errors with [`SolveError::PatternMismatch`] if this pass pushed a different sequence
    /// of pairs than the first one (different pair or different count).
    pub fn matrix(&mut self) -> Result<SparseColMat<usize, f64>, SolveError> {
        self.check_replay()?;
        let values = std::mem::take(&mut self.values);
        let result = self.pattern().and_then(|p| p.matrix(&values));
        self.values = values;
        result
    }

    /// Writes the values of the current pass into `out` (a matrix with this pattern) in place.
    pub fn fill(&mut self, out: &mut SparseColMat<usize, f64>) -> Result<(), SolveError> {
        self.check_replay()?;
        let values = std::mem::take(&mut self.values);
        let result = self.pattern().and_then(|p| p.fill(&values, out));
        self.values = values;
        result
    }

    fn check_replay(&self) -> Result<(), SolveError> {
        if let Some((position, pair)) = self.mismatch {
            let recorded = self.pairs.get(position);
            return Err(SolveError::PatternMismatch(match recorded {
                Some(r) => format!("push #{position} was {pair:?}, the recorded pattern has {r:?}"),
                None => format!(
                    "push #{position} {pair:?} is beyond the {} recorded pairs",
                    self.pairs.len()
                ),
            }));
        }
        if self.pattern.is_some() && self.values.len() != self.pairs.len() {
            return Err(SolveError::PatternMismatch(format!(
                "this pass pushed {} entries, the recorded pattern has {}",
                self.values.len(),
                self.pairs.len()
            )));
        }
        Ok(())
    }
}

/// Whether two symbolic CSC matrices have the same shape and the same row indices in every
/// column (compact or not; O(nnz)).
pub fn same_structure(a: SymbolicSparseColMatRef<'_, usize>, b: SymbolicSparseColMatRef<'_, usize>) -> bool {
    a.nrows() == b.nrows()
        && a.ncols() == b.ncols()
        && (0..a.ncols()).all(|j| a.row_idx_of_col_raw(j) == b.row_idx_of_col_raw(j))
}

/// `y = A x` for a sparse CSC matrix. Errors on wrong vector lengths.
pub fn spmv(a: SparseColMatRef<'_, usize, f64>, x: &[f64]) -> Result<Vec<f64>, SolveError> {
    if x.len() != a.ncols() {
        return Err(SolveError::DimensionMismatch {
            what: "vector x in A·x",
            expected: a.ncols(),
            got: x.len(),
        });
    }
    let mut y = vec![0.0; a.nrows()];
    mul_acc(a, x, &mut y, 1.0);
    Ok(y)
}

/// `y += alpha · Aᵀ x` (lengths must already be checked): a dot product per column of
/// the CSC storage, i.e. reads scattered and writes in order, about twice as fast as
/// [`mul_acc`]'s scattered writes. For a symmetric matrix it is `A x`.
pub(crate) fn mul_acc_transpose(a: SparseColMatRef<'_, usize, f64>, x: &[f64], y: &mut [f64], alpha: f64) {
    for (j, yj) in y.iter_mut().enumerate() {
        let s: f64 = a
            .row_idx_of_col_raw(j)
            .iter()
            .zip(a.val_of_col(j))
            .map(|(&i, &v)| v * x[i])
            .sum();
        *yj += alpha * s;
    }
}

/// `y += alpha · A x` (lengths must already be checked).
pub(crate) fn mul_acc(a: SparseColMatRef<'_, usize, f64>, x: &[f64], y: &mut [f64], alpha: f64) {
    for (j, &xj) in x.iter().enumerate() {
        if xj == 0.0 {
            continue;
        }
        let s = alpha * xj;
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            y[i] += v * s;
        }
    }
}
/// A pattern kept across assemblies while their sequence of index pairs is unchanged
/// (the mesh connectivity is the same): only values are refilled, and the caller keeps
/// its symbolic factorisation.
#[derive(Debug, Default)]
pub struct PatternCache {
    pattern: Option<SparsePattern>,
    pairs: Vec<(usize, usize)>,
}

impl PatternCache {
    /// The `n × n` matrix with `values` at `pairs` (duplicates summed), and whether the
    /// pattern had to be rebuilt, in which case a factorisation of the old one is stale.
    pub fn matrix(
        &mut self,
        n: usize,
        pairs: Vec<(usize, usize)>,
        values: &[f64],
    ) -> Result<(SparseColMat<usize, f64>, bool), SolveError> {
        let rebuilt = self.pattern.as_ref().is_none_or(|p| p.nrows() != n) || self.pairs != pairs;
        if rebuilt {
            self.pattern = Some(SparsePattern::new(n, n, &pairs)?);
            self.pairs = pairs;
        }
        let matrix = self.pattern.as_ref().expect("pattern just built").matrix(values)?;
        Ok((matrix, rebuilt))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::Triplet;

    #[test]
    fn the_transposed_product_is_the_product_with_the_transpose() {
        // A non-symmetric 5 × 5 pattern with a repeated index pair and an empty column.
        let triplets: Vec<Triplet<usize, usize, f64>> = [
            (0, 0, 2.0),
            (1, 0, -1.0),
            (4, 0, 0.5),
            (0, 2, 3.0),
            (3, 2, -2.0),
            (3, 2, 1.25),
            (2, 3, 4.0),
            (4, 4, -1.5),
            (1, 4, 0.75),
        ]
        .into_iter()
        .map(|(i, j, v)| Triplet::new(i, j, v))
        .collect();
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(5, 5, &triplets).unwrap();
        let at = a.as_ref().transpose().to_col_major().unwrap();
        let x = [0.3, -1.1, 2.0, 0.0, 0.7];
        let (mut y1, mut y2) = (vec![1.0; 5], vec![1.0; 5]);
        mul_acc_transpose(a.as_ref(), &x, &mut y1, -0.5);
        mul_acc(at.as_ref(), &x, &mut y2, -0.5);
        for (p, q) in y1.iter().zip(&y2) {
            assert!((p - q).abs() <= 1e-15 * (1.0 + q.abs()), "{y1:?} vs {y2:?}");
        }
        // And the plain product differs, so the test tells the two apart.
        let mut y3 = vec![1.0; 5];
        mul_acc(a.as_ref(), &x, &mut y3, -0.5);
        assert!(y3.iter().zip(&y1).any(|(p, q)| (p - q).abs() > 0.1));
    }
}
