//! `shell` model (stub, in progress).
use super::{ShellCase, ModelError, Numerics};
use crate::model::{Observer, RunOutcome};
use crate::physics::params::ParamError;

/// Validate a case.
pub fn validate(_c: &ShellCase) -> Result<(), ParamError> {
    Ok(())
}

/// Run a case.
pub fn run(_c: &ShellCase, _n: &Numerics, _o: &mut dyn Observer) -> Result<RunOutcome, ModelError> {
    todo!()
}
