//! Physical units for the outputs of a case given with `[physical]` inputs.
//!
//! The models compute in the dimensionless variables of §2.1 (lengths in R0, times
//! in τ, pressures in p_g0 − p_a, concentrations in p_g0/(RT); `docs/outputs.md`).
//! When the case gave its fluid as physical parameters, the scales of that
//! conversion are known, and each dimensionless column that has a physical
//! counterpart gets one more column in SI units, its header naming the unit in
//! brackets:
//!
//! | column | SI column | factor |
//! |---|---|---|
//! | `t` | `t [s]` | τ |
//! | `size_k` (spheres, spherical shell) | `volume_k [m^3]` | (4π/3) R0³ |
//! | `size_k` (circles, circular shell) | `area_k [m^2]` | R0² |
//! | `radius_k` | `radius_k [m]` | R0 |
//! | `pg_k` | `pg_k [Pa]` | p_g0 − p_a (gauge: p_g − p_a) |
//! | `c_surface` | `c_surface [mol/m^3]` | p_g0/(RT) |
//! | `dissolved_gas` | `dissolved_gas [mol]` (sphere) or `[mol/m]` (circle, per unit depth) | p_g0/(RT) × the volume or area unit |
//! | hex `area_k`, `gas_area`, `fluid_area` | `… [m^2]` | R0² |
//! | hex `expansion_rate` | `expansion_rate [1/s]` | 1/τ |
//! | hex `dt` | `dt [s]` | τ |
//!
//! Every SI value is the dimensionless one times its factor, so the two agree to
//! round-off. Ratios, defects, eigenvalues of A, the lattice scale and the element
//! count are dimensionless and have no SI column.
//!
//! [`SiColumns`] is an [`Observer`] decorator: it appends the SI columns to the
//! header and to every row before passing them on, so the CSV writer, the collected
//! series (and so the plots) and any other observer see them. It also gives every
//! frame the length scale: a 2-D field snapshot passing through it gains the
//! field-data value `length_scale_m` (R0 in metres), and the observers behind it are
//! told the same value by [`Observer::run_constants`], which the writer of radial
//! profiles attaches to its frames. Points stay in units of R0. For a case without
//! `[physical]` it passes everything through unchanged.

use crate::case::Case;
use crate::io::case::{CaseFile, PhysicalInput};
use crate::io::vtu::UnstructuredGrid;
use crate::model::{CheckpointSpec, Observer, Profile, RunOutcome};
use crate::radial::Dimension;
use std::f64::consts::PI;

/// The name of the field-data value that carries R0 in metres.
pub const LENGTH_SCALE: &str = "length_scale_m";

/// How sizes are measured: volume (spheres) or area (circles, hex).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Geometry {
    Sphere,
    Circle,
    Hex,
}

fn geometry(case: &Case) -> Geometry {
    match case {
        Case::Spheres(_) => Geometry::Sphere,
        Case::Circles(_) => Geometry::Circle,
        Case::Shell(s) => match s.dimension {
            Dimension::Sphere => Geometry::Sphere,
            Dimension::Circle => Geometry::Circle,
        },
        Case::Hex(_) => Geometry::Hex,
    }
}

/// One SI column: its name, the dimensionless column it comes from (0 is `t`, `i + 1`
/// the i-th column after `t`) and the factor.
#[derive(Debug, Clone, PartialEq)]
pub struct SiColumn {
    /// Header, with the unit in brackets (`radius_1 [m]`).
    pub name: String,
    /// Source: 0 for `t`, `i + 1` for the i-th model column.
    pub source: usize,
    /// SI value = dimensionless value × factor.
    pub factor: f64,
}

/// `name` split into its stem and bubble number: `pg_2` → (`pg`, `2`).
fn numbered(name: &str) -> Option<(&str, &str)> {
    let (stem, k) = name.rsplit_once('_')?;
    (!k.is_empty() && k.bytes().all(|b| b.is_ascii_digit())).then_some((stem, k))
}

/// The SI counterpart of the dimensionless column `name`, if it has one.
fn si_of(name: &str, g: Geometry, p: &PhysicalInput) -> Option<(String, f64)> {
    let s = &p.scales;
    let (r0, tau) = (s.length, s.time);
    let concentration = p.input.pg0 / (p.input.gas_constant * p.input.temperature);
    let volume = match g {
        Geometry::Sphere => 4.0 * PI / 3.0 * r0.powi(3),
        Geometry::Circle | Geometry::Hex => r0 * r0,
    };
    let plain = |n: &str, f: f64| Some((n.to_string(), f));
    match (name, numbered(name), g) {
        ("t", _, _) => plain("t [s]", tau),
        (_, Some(("size", k)), Geometry::Sphere) => Some((format!("volume_{k} [m^3]"), volume)),
        (_, Some(("size", k)), Geometry::Circle) => Some((format!("area_{k} [m^2]"), volume)),
        (_, Some(("radius", k)), _) => Some((format!("radius_{k} [m]"), r0)),
        (_, Some(("pg", k)), _) => Some((format!("pg_{k} [Pa]"), s.pressure)),
        (_, Some(("area", k)), Geometry::Hex) => Some((format!("area_{k} [m^2]"), r0 * r0)),
        ("c_surface", _, _) => plain("c_surface [mol/m^3]", concentration),
        ("dissolved_gas", _, Geometry::Sphere) => plain("dissolved_gas [mol]", concentration * volume),
        ("dissolved_gas", _, _) => plain("dissolved_gas [mol/m]", concentration * volume),
        ("gas_area" | "fluid_area", _, Geometry::Hex) => Some((format!("{name} [m^2]"), r0 * r0)),
        ("expansion_rate", _, Geometry::Hex) => plain("expansion_rate [1/s]", 1.0 / tau),
        ("dt", _, Geometry::Hex) => plain("dt [s]", tau),
        _ => None,
    }
}

/// The SI columns of a run of `case` whose model columns (after `t`) are `columns`;
/// empty without `[physical]`.
pub fn si_columns(case: &CaseFile, columns: &[String]) -> Vec<SiColumn> {
    let Some(p) = &case.physical else {
        return vec![];
    };
    let g = geometry(&case.case);
    std::iter::once("t")
        .chain(columns.iter().map(String::as_str))
        .enumerate()
        .filter_map(|(source, name)| si_of(name, g, p).map(|(name, factor)| SiColumn { name, source, factor }))
        .collect()
}

/// The SI values of one row (`t`, then the model columns).
pub fn si_values(si: &[SiColumn], t: f64, values: &[f64]) -> Vec<f64> {
    si.iter()
        .map(|c| {
            let v = if c.source == 0 {
                t
            } else {
                values.get(c.source - 1).copied().unwrap_or(f64::NAN)
            };
            v * c.factor
        })
        .collect()
}

/// The final state of `outcome` in SI units, by SI column name (`None` without `[physical]`).
pub fn si_final(case: &CaseFile, outcome: &RunOutcome) -> Option<Vec<(String, f64)>> {
    case.physical?;
    let si = si_columns(case, &outcome.columns);
    let v = si_values(&si, outcome.t_final, &outcome.final_values);
    Some(si.into_iter().map(|c| c.name).zip(v).collect())
}

/// An [`Observer`] that appends the SI columns of `case` to every row (module docs).
pub struct SiColumns<O> {
    inner: O,
    case: CaseFile,
    si: Vec<SiColumn>,
}

impl<O: Observer> SiColumns<O> {
    /// Decorate `inner` for a run of `case`.
    pub fn new(case: &CaseFile, inner: O) -> Self {
        Self {
            inner,
            case: case.clone(),
            si: vec![],
        }
    }

    /// The decorated observer.
    pub fn into_inner(self) -> O {
        self.inner
    }
}

impl<O: Observer> Observer for SiColumns<O> {
    fn run_constants(&mut self, constants: &[(String, f64)]) -> std::io::Result<()> {
        self.inner.run_constants(constants)
    }

    fn start(&mut self, columns: &[String]) -> std::io::Result<()> {
        if let Some(p) = &self.case.physical {
            self.inner
                .run_constants(&[(LENGTH_SCALE.to_string(), p.scales.length)])?;
        }
        self.si = si_columns(&self.case, columns);
        if self.si.is_empty() {
            return self.inner.start(columns);
        }
        let mut all = columns.to_vec();
        all.extend(self.si.iter().map(|c| c.name.clone()));
        self.inner.start(&all)
    }

    fn sample(&mut self, t: f64, values: &[f64]) -> std::io::Result<()> {
        if self.si.is_empty() {
            return self.inner.sample(t, values);
        }
        let mut row = values.to_vec();
        row.extend(si_values(&self.si, t, values));
        self.inner.sample(t, &row)
    }

    fn profiles(&mut self, t: f64, profiles: &[Profile]) -> std::io::Result<()> {
        self.inner.profiles(t, profiles)
    }

    fn fields(&mut self, index: usize, t: f64, grid: &UnstructuredGrid) -> std::io::Result<()> {
        match &self.case.physical {
            Some(p) => {
                let mut g = grid.clone();
                g.field_data.push((LENGTH_SCALE.into(), vec![p.scales.length]));
                self.inner.fields(index, t, &g)
            }
            None => self.inner.fields(index, t, grid),
        }
    }

    fn checkpoint(&self) -> Option<CheckpointSpec> {
        self.inner.checkpoint()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Collect;

    const SHELL: &str = include_str!("../../cases/examples/physical_shell.toml");

    #[test]
    fn columns_and_factors_follow_the_scales() {
        let case = crate::io::parse_case(SHELL).unwrap();
        let p = case.physical.unwrap();
        let cols: Vec<String> = ["size_1", "pg_1", "radius_1", "c_surface", "dissolved_gas", "gas_defect"]
            .map(String::from)
            .to_vec();
        let si = si_columns(&case, &cols);
        let names: Vec<&str> = si.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "t [s]",
                "volume_1 [m^3]",
                "pg_1 [Pa]",
                "radius_1 [m]",
                "c_surface [mol/m^3]",
                "dissolved_gas [mol]"
            ]
        );
        // A sphere of radius R0 = 1 µm holds (4π/3)·1e-18 m³ per unit of size.
        assert!((si[1].factor - 4.0 * PI / 3.0 * 1e-18).abs() < 1e-30);
        assert_eq!(si[2].factor, 9e5);
        // c = p_g0/(RT) per unit: 1e6/(8.3·370) mol/m³.
        assert!((si[4].factor - 1e6 / (8.3 * 370.0)).abs() < 1e-9);
        assert_eq!(si[0].factor, p.scales.time);
        // Without [physical]: nothing.
        let plain = crate::io::parse_case(crate::io::case::SPHERES_EXAMPLE).unwrap();
        assert!(si_columns(&plain, &cols).is_empty());
    }

    #[test]
    fn the_decorator_appends_si_values_and_tags_frames() {
        let text = SHELL.replace("tau = 1.0", "tau = 2.5");
        let case = crate::io::parse_case(&text).unwrap();
        let mut o = SiColumns::new(&case, Collect::default());
        o.start(&["size_1".into(), "pg_1".into(), "scale".into()]).unwrap();
        o.sample(2.0, &[3.0, 0.5, 7.0]).unwrap();
        let grid = UnstructuredGrid::default();
        let c = o.into_inner();
        assert_eq!(
            c.columns,
            ["size_1", "pg_1", "scale", "t [s]", "volume_1 [m^3]", "pg_1 [Pa]"]
        );
        assert_eq!(c.rows[0][..3], [3.0, 0.5, 7.0]);
        assert_eq!(c.rows[0][3], 5.0);
        assert_eq!(c.rows[0][5], 0.5 * 9e5);
        // 2-D frames get R0 as field data.
        struct Frames(Vec<UnstructuredGrid>);
        impl Observer for Frames {
            fn start(&mut self, _: &[String]) -> std::io::Result<()> {
                Ok(())
            }
            fn sample(&mut self, _: f64, _: &[f64]) -> std::io::Result<()> {
                Ok(())
            }
            fn fields(&mut self, _: usize, _: f64, g: &UnstructuredGrid) -> std::io::Result<()> {
                self.0.push(g.clone());
                Ok(())
            }
        }
        let mut f = SiColumns::new(&case, Frames(vec![]));
        f.fields(0, 1.0, &grid).unwrap();
        assert_eq!(
            f.into_inner().0[0].field_data,
            vec![(LENGTH_SCALE.to_string(), vec![1e-6])]
        );
    }
}
