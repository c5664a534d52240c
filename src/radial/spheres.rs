//! `spheres`: N spherical bubbles that interact only through competition for
//! gas (paper §4). Each grows against unbounded Oldroyd-B fluid, eq (33), with
//! the stretch of eqs (34)–(35) (or any fluid of docs/rheology.md); diffusion is instantaneous, so one gas
//! pressure holds for all, fixed by the gas balance (26) over a fluid reservoir
//! of volume (4π/3)X. With finite Γ a bubble may shrink away (Ostwald
//! ripening): it is then removed and its gas stays in the system.

use super::cell::{Dimension, RadialCell};
use super::grid::LagrangianGrid;
use super::system::{GasSupply, RadialSystem, integrate};
use super::{ModelError, Numerics, SpheresCase};
use crate::model::{Observer, RunOutcome};
use crate::physics::gas::GasLaw;
use crate::physics::params::{ParamError, require};

/// Validate a case.
pub fn validate(c: &SpheresCase) -> Result<(), ParamError> {
    c.fluid.validate("fluid")?;
    super::validate_polymer(&c.fluid, &c.rheology)?;
    if c.volumes.is_empty() {
        return Err(ParamError::new("bubbles.volumes", "[]", "at least one bubble"));
    }
    for (i, &v) in c.volumes.iter().enumerate() {
        require(
            &format!("bubbles.volumes[{i}]"),
            v,
            v > 0.0 && v.is_finite(),
            "a finite volume > 0",
        )?;
    }
    require(
        "bubbles.reservoir",
        c.reservoir,
        c.reservoir >= 0.0 && c.reservoir.is_finite(),
        "a finite fluid volume >= 0",
    )?;
    if let Some(x) = c.elastic_extent {
        require(
            "bubbles.elastic_extent",
            x,
            x > 0.0 && x.is_finite(),
            "a finite fluid volume > 0, or absent for unbounded fluid",
        )?;
    }
    Ok(())
}

/// Total gas, bubbles at P_g = 1 plus solution at c = Φ.
pub fn total_gas(c: &SpheresCase) -> f64 {
    let gas = GasLaw::new(c.fluid.pa_over_pg0, c.fluid.phi);
    gas.equilibrium_total(1.0, c.volumes.iter().sum(), c.reservoir)
}

/// Build the semi-discrete system.
pub(crate) fn system(c: &SpheresCase, numerics: &Numerics) -> RadialSystem {
    let gas = GasLaw::new(c.fluid.pa_over_pg0, c.fluid.phi);
    let total = total_gas(c);
    // The largest relative expansion any bubble can reach: all the gas out of
    // solution at P_g = 0, in the smallest bubble.
    let s_max = gas
        .final_size(total, c.reservoir)
        .max(c.volumes.iter().cloned().fold(0.0, f64::max));
    let s_min = c.volumes.iter().cloned().fold(f64::INFINITY, f64::min);
    let expansion = s_max / s_min;
    // Each grid is the same in the scaled coordinate x/s₀: with Γ = ∞ the
    // model is invariant under x → λx, s → λs, and so is its discretisation.
    let cells = c
        .volumes
        .iter()
        .map(|&v0| {
            let (extent, unbounded) = match c.elastic_extent {
                Some(x) => (x, false),
                None => (numerics.far_field * expansion * v0, true),
            };
            RadialCell {
                dimension: Dimension::Sphere,
                initial_size: v0,
                fluid: None,
                grid: LagrangianGrid::new(numerics.cells, v0 * numerics.cluster, extent, unbounded),
            }
        })
        .collect();
    RadialSystem::new(
        c.fluid,
        &c.rheology,
        cells,
        vec![1.0; c.volumes.len()],
        GasSupply::Instant {
            total,
            reservoir: c.reservoir,
        },
    )
}

/// Run a case.
pub fn run(c: &SpheresCase, numerics: &Numerics, observer: &mut dyn Observer) -> Result<RunOutcome, ModelError> {
    validate(c)?;
    integrate(system(c, numerics), numerics, observer)
}
