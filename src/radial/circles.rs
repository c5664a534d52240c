//! `circles` model (stub, in progress).
use super::{CirclesCase, ModelError, Numerics};
use crate::model::{Observer, RunOutcome};
use crate::physics::params::ParamError;

/// Validate a case.
pub fn validate(_c: &CirclesCase) -> Result<(), ParamError> {
    Ok(())
}

/// Run a case.
pub fn run(_c: &CirclesCase, _n: &Numerics, _o: &mut dyn Observer) -> Result<RunOutcome, ModelError> {
    todo!()
}
