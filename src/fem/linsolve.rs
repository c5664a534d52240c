//! Sparse direct solvers (in progress).
