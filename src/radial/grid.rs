//! Lagrangian grids.
