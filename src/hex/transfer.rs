//! Moving the fields of the symmetry cell from an old mesh to a new one on a remesh.
//!
//! The transfer is written once, for the symmetry cell's [`Mesh`](crate::fem::mesh::Mesh)
//! and the torus of a periodic foam alike, in [`crate::fem::transfer`] (the mathematics is
//! in its module documentation): per-bubble gas `G_i = w_i a_i π_i` kept exactly, the
//! concentration by P2 interpolation with Henry's law on the bubbles and one global
//! correction that keeps `∫c` to round-off, and the configuration tensor by the quadratic in
//! `log A` of each old element (SPD, peaks kept) or by convex maximum-entropy weights. This
//! module re-exports it under the names the hex run loop uses.

pub use crate::fem::transfer::{
    BAND_WIDENING, ConcentrationTransfer, Fields, LME_LOCALITY, LOCATE_TOL, Location, Locator, PEAK_OVERSHOOT,
    QuadratureCloud, TENSOR_RULE_DEGREE, TensorScheme, TensorTransfer, TransferReport, bubble_gas, bubble_of_node,
    nodal_peak, quadrature_lagrange_weights, transfer_concentration, transfer_concentration_with, transfer_fields,
    transfer_fields_with, transfer_gas, transfer_tensor, transfer_tensor_with,
};
