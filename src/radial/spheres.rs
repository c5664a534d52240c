//! `spheres` model (stub, in progress).
use super::{SpheresCase, ModelError, Numerics};
use crate::model::{Observer, RunOutcome};
use crate::physics::params::ParamError;

/// Validate a case.
pub fn validate(_c: &SpheresCase) -> Result<(), ParamError> {
    Ok(())
}

/// Run a case.
pub fn run(_c: &SpheresCase, _n: &Numerics, _o: &mut dyn Observer) -> Result<RunOutcome, ModelError> {
    todo!()
}
