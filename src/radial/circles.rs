//! `circles`: N circular bubbles, each in an annulus of fluid area X_i, with
//! instantaneous diffusion: the 2-D analogue of `spheres`, and the circular
//! approximation of the hexagonal array in Fig. 14. The growth law is eq (23)
//! corrected (docs/model.md §3.1): `(1−β)(ȧ/a) X/(X+a) = De P_g − 1/(ΓR) + (β/2)∫(A_rr − A_θθ)/(a+x) dx`.
//! The gas balance weights each bubble by its share of the periodic domain.

use super::cell::{Dimension, RadialCell};
use super::grid::LagrangianGrid;
use super::system::{GasSupply, RadialSystem, integrate};
use super::{CirclesCase, ModelError, Numerics};
use crate::model::{Observer, RunOutcome};
use crate::physics::gas::GasLaw;
use crate::physics::params::{ParamError, require};

/// Validate a case.
pub fn validate(c: &CirclesCase) -> Result<(), ParamError> {
    c.fluid.validate("fluid")?;
    super::validate_polymer(&c.fluid, &c.rheology)?;
    let n = c.areas.len();
    if n == 0 {
        return Err(ParamError::new("bubbles.areas", "[]", "at least one bubble"));
    }
    if c.fluid_areas.len() != n {
        return Err(ParamError::new(
            "bubbles.fluid_areas",
            format!("{:?}", c.fluid_areas),
            format!("one fluid area per bubble ({n})"),
        ));
    }
    if c.weights.len() != n {
        return Err(ParamError::new(
            "bubbles.weights",
            format!("{:?}", c.weights),
            format!("one weight per bubble ({n})"),
        ));
    }
    for i in 0..n {
        require(
            &format!("bubbles.areas[{i}]"),
            c.areas[i],
            c.areas[i] > 0.0 && c.areas[i].is_finite(),
            "a finite area > 0",
        )?;
        let x = c.fluid_areas[i];
        require(
            &format!("bubbles.fluid_areas[{i}]"),
            x,
            x > 0.0 && x.is_finite(),
            "a finite area > 0",
        )?;
        let w = c.weights[i];
        require(
            &format!("bubbles.weights[{i}]"),
            w,
            w > 0.0 && w.is_finite(),
            "a finite weight > 0",
        )?;
    }
    Ok(())
}

/// Fluid area of the gas balance, `Σ w_i X_i`.
pub fn reservoir(c: &CirclesCase) -> f64 {
    c.fluid_areas.iter().zip(&c.weights).map(|(x, w)| x * w).sum()
}

/// Total gas per domain.
pub fn total_gas(c: &CirclesCase) -> f64 {
    let gas = GasLaw::new(c.fluid.pa_over_pg0, c.fluid.phi);
    let bubbles: f64 = c.areas.iter().zip(&c.weights).map(|(a, w)| a * w).sum();
    gas.equilibrium_total(1.0, bubbles, reservoir(c))
}

/// Run a case.
pub fn run(c: &CirclesCase, numerics: &Numerics, observer: &mut dyn Observer) -> Result<RunOutcome, ModelError> {
    validate(c)?;
    let cells = c
        .areas
        .iter()
        .zip(&c.fluid_areas)
        .map(|(&a0, &x)| RadialCell {
            dimension: Dimension::Circle,
            initial_size: a0,
            fluid: Some(x),
            grid: LagrangianGrid::new(numerics.cells, a0 * numerics.cluster, x, false),
        })
        .collect();
    let supply = GasSupply::Instant {
        total: total_gas(c),
        reservoir: reservoir(c),
    };
    integrate(
        RadialSystem::new(c.fluid, &c.rheology, cells, c.weights.clone(), supply),
        numerics,
        observer,
    )
}
