//! `foamgrowth rheometry`: the case's fluid in the homogeneous flows of rheometry.

use super::{Failure, INVALID};
use crate::io::case::{FluidInput, load_fluid};
use crate::io::rheometry::{Settings, write_rheometry};
use crate::physics::rheometry::log_space;
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `foamgrowth rheometry`.
#[derive(Debug, Args)]
pub struct RheometryArgs {
    /// The case file (TOML): only its `[fluid]` or `[physical]` table is used.
    pub case: PathBuf,
    /// Output directory [default: out/STEM-rheometry].
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Lowest steady rate, in 1/tau_ref [default: 0.01 over the longest relaxation time].
    #[arg(long)]
    pub rate_min: Option<f64>,
    /// Highest steady rate, in 1/tau_ref [default: 100 over the shortest relaxation time].
    #[arg(long)]
    pub rate_max: Option<f64>,
    /// Number of steady rates (log-spaced), 2 to 10000.
    #[arg(long, default_value_t = 41)]
    pub points: usize,
    /// Start-up rates, in 1/tau_ref, comma separated [default: 0.1, 1, 10 over the longest time].
    #[arg(long, value_delimiter = ',')]
    pub startup: Vec<f64>,
}

fn invalid(field: &str, value: impl std::fmt::Display, allowed: &str) -> Failure {
    Failure {
        message: format!("invalid `{field}` = {value}: {allowed}"),
        code: INVALID,
    }
}

/// Run the command.
pub fn rheometry(args: &RheometryArgs) -> Result<ExitCode, Failure> {
    let fluid: FluidInput =
        load_fluid(&args.case).map_err(|e| super::input_failure(&args.case.display().to_string(), &e))?;
    if !(2..=10_000).contains(&args.points) {
        return Err(invalid("--points", args.points, "2 to 10000"));
    }
    let Some(mut settings) = Settings::defaults(&fluid, args.points) else {
        return Err(invalid(
            "fluid",
            "no polymer modes",
            "a fluid with polymer (beta > 0, G > 0 or modes): a Newtonian fluid has constant viscosity",
        ));
    };
    let positive = |field: &str, v: f64| {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(invalid(field, v, "a finite rate > 0 (1/tau_ref)"))
        }
    };
    let lo = positive("--rate-min", args.rate_min.unwrap_or(settings.rates[0]))?;
    let hi = positive(
        "--rate-max",
        args.rate_max.unwrap_or(*settings.rates.last().unwrap_or(&1.0)),
    )?;
    if hi <= lo {
        return Err(invalid("--rate-max", hi, "a rate above --rate-min"));
    }
    settings.rates = log_space(lo, hi, args.points);
    if !args.startup.is_empty() {
        for &r in &args.startup {
            positive("--startup", r)?;
        }
        settings.startup_rates = args.startup.clone();
    }
    let stem = args
        .case
        .file_stem()
        .map_or("case".into(), |s| s.to_string_lossy().into_owned());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(format!("{stem}-rheometry")));
    out_raw!("{fluid}");
    let files = write_rheometry(&out, &stem, &fluid, &settings).map_err(Failure::new)?;
    for f in files {
        out!("wrote {}", f.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Arguments of `foamgrowth fit-spectrum`.
#[derive(Debug, Args)]
pub struct FitSpectrumArgs {
    /// CSV of oscillatory data with a header row and three columns: omega (rad/s), G' (Pa), G'' (Pa).
    pub data: PathBuf,
    /// Relaxation times per decade of the data's frequency window (the number of modes), 1 to 5.
    #[arg(long, default_value_t = 1)]
    pub per_decade: usize,
    /// Output directory of the plot and the fitted CSV [default: out/STEM-spectrum].
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

fn read_oscillatory(path: &Path) -> Result<Vec<crate::physics::spectrum::Oscillatory>, Failure> {
    let bad = |m: String| Failure {
        message: format!("`{}`: {m}", path.display()),
        code: INVALID,
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| bad(e.to_string()))?;
    let mut data = vec![];
    for (i, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        if rec.len() < 3 {
            return Err(bad(format!(
                "row {}: {} columns, expected omega, G', G''",
                i + 1,
                rec.len()
            )));
        }
        let num = |k: usize| {
            rec[k]
                .parse::<f64>()
                .map_err(|_| bad(format!("row {}: `{}` is not a number", i + 1, &rec[k])))
        };
        data.push(crate::physics::spectrum::Oscillatory {
            omega: num(0)?,
            storage: num(1)?,
            loss: num(2)?,
        });
    }
    Ok(data)
}

/// Fit a discrete spectrum to G', G'' and print it as `[physical] modes`.
pub fn fit_spectrum(args: &FitSpectrumArgs) -> Result<ExitCode, Failure> {
    use crate::io::output::format_f64;
    use crate::io::plot::{Dash, Panel, Series, write_plots};
    use crate::physics::spectrum::{fit, moduli};
    if !(1..=5).contains(&args.per_decade) {
        return Err(invalid(
            "--per-decade",
            args.per_decade,
            "1 to 5 relaxation times per decade",
        ));
    }
    let data = read_oscillatory(&args.data)?;
    let f = fit(&data, args.per_decade).map_err(|e| Failure {
        message: format!("`{}`: {e}", args.data.display()),
        code: INVALID,
    })?;
    out!(
        "{} modes, rms relative error of G', G'' = {}",
        f.modes.len(),
        format_f64(f.rms_relative_error)
    );
    out!("[physical]");
    out!("modes = [");
    for (g, t) in &f.modes {
        out!("  {{ G = {}, tau = {} }},", format_f64(*g), format_f64(*t));
    }
    out!("]");
    let stem = args
        .data
        .file_stem()
        .map_or("data".into(), |s| s.to_string_lossy().into_owned());
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(format!("{stem}-spectrum")));
    std::fs::create_dir_all(&dir).map_err(|e| Failure::new(format!("creating `{}`: {e}", dir.display())))?;
    let mut csv = String::from("omega,G',G'',G' fit,G'' fit\n");
    for d in &data {
        let (s, l) = moduli(&f.modes, d.omega);
        csv.push_str(&format!(
            "{},{},{},{},{}\n",
            format_f64(d.omega),
            format_f64(d.storage),
            format_f64(d.loss),
            format_f64(s),
            format_f64(l)
        ));
    }
    let path = dir.join("fit.csv");
    std::fs::write(&path, csv).map_err(|e| Failure::new(format!("writing `{}`: {e}", path.display())))?;
    let line = |label: &str, dash: Dash, colour: usize, pick: &dyn Fn(f64, (f64, f64)) -> f64| Series {
        label: label.into(),
        points: data
            .iter()
            .map(|d| (d.omega, pick(d.omega, moduli(&f.modes, d.omega))))
            .collect(),
        dash,
        colour: Some(colour),
        ..Series::default()
    };
    let storage: Vec<f64> = data.iter().map(|d| d.storage).collect();
    let loss: Vec<f64> = data.iter().map(|d| d.loss).collect();
    let measured = |label: &str, colour: usize, v: &[f64]| Series {
        label: label.into(),
        points: data.iter().zip(v).map(|(d, v)| (d.omega, *v)).collect(),
        dash: Dash::Dotted,
        colour: Some(colour),
        width: 4,
    };
    let panel = Panel {
        title: format!(
            "{stem}: {} modes, rms relative error {}",
            f.modes.len(),
            format_f64(f.rms_relative_error)
        ),
        x_label: "omega [rad/s]".into(),
        y_label: "modulus [Pa]".into(),
        logx: true,
        logy: true,
        series: vec![
            measured("G' data", 0, &storage),
            measured("G'' data", 1, &loss),
            line("G' fit", Dash::Solid, 0, &|_, m| m.0),
            line("G'' fit", Dash::Solid, 1, &|_, m| m.1),
        ],
        ..Panel::default()
    };
    let files = write_plots(&dir, "fit", &[panel]).map_err(Failure::new)?;
    out!("wrote {}", path.display());
    for p in files {
        out!("wrote {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
