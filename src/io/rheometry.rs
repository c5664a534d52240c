//! `foamgrowth rheometry`: the material functions of a case's fluid
//! ([`crate::physics::rheometry`]) as CSV files and plots.
//!
//! Files, in the output directory:
//!
//! * `steady.csv`: `rate` (1/τ_ref), `eta_shear`, `N1`, `N2`, `eta_uniaxial`, `eta_planar`
//!   (viscosities in η₀, stresses in η₀/τ_ref); an empty cell where there is no steady
//!   state (Oldroyd-B above the coil–stretch transition). With a `[physical]` fluid also
//!   `rate [1/s]`, `eta_shear [Pa s]`, `N1 [Pa]`, `N2 [Pa]`, `eta_uniaxial [Pa s]`,
//!   `eta_planar [Pa s]`.
//! * `startup_shear.csv`, `startup_uniaxial.csv`, `startup_planar.csv`: `t` (τ_ref) and one
//!   column of the transient viscosity per start-up rate, `eta+ rate=…` (and `t [s]`).
//! * `steady.png`/`.svg` (viscosities and N1 against rate) and `startup.png`/`.svg`.

use crate::io::case::FluidInput;
use crate::io::output::format_f64;
use crate::io::plot::{self, Dash, Panel, PlotError, Series};
use crate::physics::rheometry::{Flow, Response, log_space, startup, steady};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What to compute.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Steady rates, 1/τ_ref.
    pub rates: Vec<f64>,
    /// Start-up rates, 1/τ_ref.
    pub startup_rates: Vec<f64>,
    /// Sample times of the start-up, τ_ref.
    pub times: Vec<f64>,
}

impl Settings {
    /// Defaults from the spectrum: `points` steady rates from `0.01/λ_max` to `100/λ_min`,
    /// start-up at `λ_max γ̇ = 0.1, 1, 10` sampled at 200 log-spaced times from `0.001 λ_min`
    /// to `10 λ_max`. `None` without modes (a Newtonian fluid has nothing to show).
    pub fn defaults(fluid: &FluidInput, points: usize) -> Option<Self> {
        let r = &fluid.rheology;
        if r.modes.is_empty() {
            return None;
        }
        let (lo, hi) = (r.shortest(), r.longest());
        Some(Self {
            rates: log_space(0.01 / hi, 100.0 / lo, points.max(2)),
            startup_rates: vec![0.1 / hi, 1.0 / hi, 10.0 / hi],
            times: log_space(1e-3 * lo, 10.0 * hi, 200),
        })
    }
}

fn cell(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite()).map(format_f64).unwrap_or_default()
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("writing `{}`: {e}", path.display()))
}

/// Compute and write every file into `dir` (created); the paths written.
pub fn write_rheometry(dir: &Path, title: &str, fluid: &FluidInput, s: &Settings) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("creating `{}`: {e}", dir.display()))?;
    let r = &fluid.rheology;
    let si = fluid.reference;
    let rows: Vec<[Option<Response>; 3]> = s
        .rates
        .par_iter()
        .map(|&rate| Flow::ALL.map(|flow| steady(r, flow, rate)))
        .collect();
    let mut files = vec![];
    let mut csv = String::from("rate,eta_shear,N1,N2,eta_uniaxial,eta_planar");
    if si.is_some() {
        csv.push_str(",rate [1/s],eta_shear [Pa s],N1 [Pa],N2 [Pa],eta_uniaxial [Pa s],eta_planar [Pa s]");
    }
    csv.push('\n');
    for (rate, row) in s.rates.iter().zip(&rows) {
        let [sh, un, pl] = row;
        let vals = [
            Some(*rate),
            sh.map(|x| x.viscosity),
            sh.map(|x| x.n1),
            sh.map(|x| x.n2),
            un.map(|x| x.viscosity),
            pl.map(|x| x.viscosity),
        ];
        let mut line: Vec<String> = vals.iter().map(|v| cell(*v)).collect();
        if let Some(sc) = si {
            let units = [
                1.0 / sc.time,
                sc.viscosity,
                sc.stress(),
                sc.stress(),
                sc.viscosity,
                sc.viscosity,
            ];
            line.extend(vals.iter().zip(units).map(|(v, u)| cell(v.map(|x| x * u))));
        }
        let _ = writeln!(csv, "{}", line.join(","));
    }
    let path = dir.join("steady.csv");
    write(&path, &csv)?;
    files.push(path);
    // Start-up transients.
    let mut startup_panels = vec![];
    for flow in Flow::ALL {
        let curves: Vec<Vec<Response>> = s
            .startup_rates
            .par_iter()
            .map(|&rate| startup(r, flow, rate, &s.times))
            .collect();
        let mut csv = String::from("t");
        if si.is_some() {
            csv.push_str(",t [s]");
        }
        for rate in &s.startup_rates {
            let _ = write!(csv, ",eta+ rate={}", format_f64(*rate));
        }
        csv.push('\n');
        for (i, t) in s.times.iter().enumerate() {
            csv.push_str(&format_f64(*t));
            if let Some(sc) = si {
                let _ = write!(csv, ",{}", format_f64(t * sc.time));
            }
            for c in &curves {
                let _ = write!(csv, ",{}", cell(Some(c[i].viscosity)));
            }
            csv.push('\n');
        }
        let path = dir.join(format!("startup_{}.csv", flow.name()));
        write(&path, &csv)?;
        files.push(path);
        startup_panels.push(Panel {
            title: format!("{title}: start-up of {} flow", flow.name()),
            x_label: "t / tau_ref".into(),
            y_label: format!("{} viscosity / eta0", flow.name()),
            logx: true,
            logy: true,
            series: s
                .startup_rates
                .iter()
                .zip(&curves)
                .map(|(rate, c)| Series {
                    label: format!("rate {}", format_f64(*rate)),
                    points: s
                        .times
                        .iter()
                        .zip(c)
                        .filter(|(_, v)| v.viscosity.is_finite() && v.viscosity > 0.0)
                        .map(|(t, v)| (*t, v.viscosity))
                        .collect(),
                    ..Series::default()
                })
                .collect(),
            ..Panel::default()
        });
    }
    let series = |k: usize, label: &str, dash: Dash, f: &dyn Fn(&Response) -> f64| Series {
        label: label.into(),
        points: s
            .rates
            .iter()
            .zip(&rows)
            .filter_map(|(rate, row)| row[k].map(|v| (*rate, f(&v))))
            .filter(|(_, y)| y.is_finite() && *y > 0.0)
            .collect(),
        dash,
        ..Series::default()
    };
    let steady_panels = vec![
        Panel {
            title: format!("{title}: steady viscosities ({})", r.model),
            x_label: "rate * tau_ref".into(),
            y_label: "viscosity / eta0".into(),
            logx: true,
            logy: true,
            series: vec![
                series(0, "shear eta", Dash::Solid, &|v| v.viscosity),
                series(1, "uniaxial eta_E / 3", Dash::Dashed, &|v| v.viscosity / 3.0),
                series(2, "planar eta_P / 4", Dash::Dotted, &|v| v.viscosity / 4.0),
            ],
            ..Panel::default()
        },
        Panel {
            title: format!("{title}: steady shear normal stresses"),
            x_label: "rate * tau_ref".into(),
            y_label: "stress * tau_ref / eta0".into(),
            logx: true,
            logy: true,
            series: vec![
                series(0, "N1", Dash::Solid, &|v| v.n1),
                series(0, "-N2", Dash::Dashed, &|v| -v.n2),
            ],
            ..Panel::default()
        },
    ];
    let plot_err = |e: PlotError| e.to_string();
    files.extend(plot::write_plots(dir, "steady", &steady_panels).map_err(plot_err)?);
    files.extend(plot::write_plots(dir, "startup", &startup_panels).map_err(plot_err)?);
    Ok(files)
}
