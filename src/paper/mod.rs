//! Reproduction of the paper: every figure from the case files under `cases/paper/`,
//! and the report that holds each statement of the paper against what the code computes.

pub mod fieldmap;
pub mod plan;
pub mod execute;
