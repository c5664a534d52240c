//! `shell`: the classical cell model (refs \[5\], \[6\]): one bubble, spherical or
//! circular, in a finite shell of polymer fluid (Oldroyd-B, or any fluid of
//! docs/rheology.md), with the gas diffusing
//! through the shell (eq 14 with finite N). Henry's law (17) holds at the
//! bubble surface, no gas crosses the outer radius, and the bubble's gas obeys
//! eq (15). The momentum balance is that of `spheres`/`circles` with a finite
//! fluid size X (traction-free outer edge).

use super::cell::RadialCell;
use super::grid::LagrangianGrid;
use super::system::{GasSupply, RadialSystem, integrate};
use super::{ModelError, Numerics, ShellCase};
use crate::model::{Observer, RunOutcome};
use crate::physics::params::{ParamError, require};

/// Validate a case.
pub fn validate(c: &ShellCase) -> Result<(), ParamError> {
    c.fluid.validate("fluid")?;
    super::validate_polymer(&c.fluid, &c.rheology)?;
    require(
        "fluid.N",
        c.fluid.n,
        c.fluid.n.is_finite(),
        "a finite diffusivity for the shell model (use spheres/circles for N = inf)",
    )?;
    require(
        "bubbles.radius",
        c.radius,
        c.radius > 0.0 && c.radius.is_finite(),
        "a finite radius > 0",
    )?;
    require(
        "bubbles.fluid_size",
        c.fluid_size,
        c.fluid_size > 0.0 && c.fluid_size.is_finite(),
        "a finite fluid size > 0",
    )?;
    Ok(())
}

/// Build the semi-discrete system.
pub(crate) fn system(c: &ShellCase, numerics: &Numerics) -> RadialSystem {
    let s0 = c.dimension.size(c.radius);
    let cell = RadialCell {
        dimension: c.dimension,
        initial_size: s0,
        fluid: Some(c.fluid_size),
        grid: LagrangianGrid::new(numerics.cells, s0 * numerics.cluster, c.fluid_size, false),
    };
    RadialSystem::new(c.fluid, &c.rheology, vec![cell], vec![1.0], GasSupply::Diffusive)
}

/// Run a case.
pub fn run(c: &ShellCase, numerics: &Numerics, observer: &mut dyn Observer) -> Result<RunOutcome, ModelError> {
    validate(c)?;
    integrate(system(c, numerics), numerics, observer)
}
