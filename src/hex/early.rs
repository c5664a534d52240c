//! The flow at t = 0⁺ (A = I, P_g = 1 in both bubbles): the initial relative growth
//! rates ȧ_i/a_i of the hex cell, to compare with the `circles` model's
//! `ȧ/a = De (1 + a₀/X)/(1 − β)` for the fluid split by area or by circumference
//! (docs/model.md §7.1, §8), and with the exact 1/(1 − β) scaling of the whole t = 0 flow.

use crate::fem::domain::Domain;
use crate::fem::measures;
use crate::fem::mesher::{MeshError, MeshOptions, mesh_domain};
use crate::fem::stokes::{Forcing, StokesError, StokesInput, StokesParams, StokesSystem};
use crate::physics::geometry::HexCell;
use crate::physics::params::Dimensionless;

/// Errors of the t = 0 solve.
#[derive(Debug, thiserror::Error)]
pub enum EarlyError {
    /// Meshing failed.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The solve failed.
    #[error(transparent)]
    Stokes(#[from] StokesError),
}

/// Initial relative growth rates `ȧ_i/a_i` and the expansion rate ε of the hex cell
/// at element size `h`.
pub fn initial_rates(cell: &HexCell, fluid: &Dimensionless, h: f64) -> Result<([f64; 2], f64), EarlyError> {
    let mesh = mesh_domain(&Domain::hex_cell(cell), &MeshOptions::with_h(h), None)?;
    let params = StokesParams {
        de: fluid.de,
        beta: fluid.beta,
        inv_capillary: fluid.inv_capillary(),
    };
    let input = StokesInput {
        gas_pressure: &[1.0, 1.0],
        polymer_stress: None,
        forcing: Forcing::default(),
    };
    let sol = StokesSystem::new(&mesh).solve(&mesh, &params, &input)?;
    let rate = |b: usize| {
        measures::bubble_area_rate(&mesh, b, &sol.velocity, sol.expansion_rate) / measures::bubble_area(&mesh, b)
    };
    Ok(([rate(0), rate(1)], sol.expansion_rate))
}

/// The `circles` prediction `De (1 + a₀/X)/(1 − β)` for fluid areas `x`.
pub fn circles_rates(cell: &HexCell, fluid: &Dimensionless, x: [f64; 2]) -> [f64; 2] {
    let a = cell.bubble_areas();
    let inv = fluid.inv_capillary();
    let r = [cell.r1, cell.r2];
    std::array::from_fn(|i| (fluid.de - inv / r[i]) * (1.0 + a[i] / x[i]) / (1.0 - fluid.beta))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::geometry::Configuration;

    #[test]
    fn initial_rates_converge_and_lie_between_the_two_partitions_of_circles() {
        for conf in [Configuration::TwoLargeOneSmall, Configuration::OneLargeTwoSmall] {
            let cell = HexCell::paper(conf, 3.0);
            let fluid = Dimensionless {
                de: 9.0,
                beta: 0.0,
                ..Dimensionless::default()
            };
            let (coarse, _) = initial_rates(&cell, &fluid, 0.1).unwrap();
            let (fine, eps) = initial_rates(&cell, &fluid, 0.05).unwrap();
            let by_area = circles_rates(&cell, &fluid, cell.partition_by_area());
            let by_circ = circles_rates(&cell, &fluid, cell.partition_by_circumference());
            for i in 0..2 {
                assert!(
                    (fine[i] - coarse[i]).abs() < 1e-4 * fine[i],
                    "{conf:?}: {coarse:?} vs {fine:?}"
                );
                let (lo, hi) = (by_area[i].min(by_circ[i]), by_area[i].max(by_circ[i]));
                assert!(
                    fine[i] > lo && fine[i] < hi,
                    "{conf:?} bubble {}: {} not in [{lo}, {hi}]",
                    i + 1,
                    fine[i]
                );
            }
            assert!(eps > 0.0);
            // With β = 0.8 the whole flow is five times faster.
            let visco = Dimensionless { beta: 0.8, ..fluid };
            let (r8, e8) = initial_rates(&cell, &visco, 0.1).unwrap();
            assert!((r8[0] * 0.2 - coarse[0]).abs() < 1e-10 * coarse[0] && e8 > 4.99 * eps / 1.0001);
        }
    }
}
