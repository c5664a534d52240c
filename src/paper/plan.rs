//! Which runs the paper's figures need, each once.
//!
//! [`FIGURES`] lists the figures of the paper this project regenerates, each with
//! its caption and the case files under `cases/paper/` behind it (docs/model.md §8). A case
//! file is one run or a sweep of several ([`crate::io::sweep`]). [`Plan::load`]
//! reads every case file, expands the sweeps and merges runs that are the same
//! computation: two members with equal model input and numerics (compared as the
//! JSON of `summary.json`, numbers exactly) are run once. Fig. 7 plots other columns
//! of the runs of Fig. 5, and the N = 10 curves of Figs 2 and 3 are the β = 0 curves
//! of Figs 5 and 8, so 27 hex members are 21 runs.
//!
//! The case files are those of `cases/paper/` built into the binary
//! ([`EMBEDDED_CASES`], [`Plan::load_embedded`]), so the reproduction runs from any
//! directory, or those of another directory ([`Plan::load`], `foamgrowth paper --cases`).
//!
//! Each run gets a directory `runs/<name>` under the output directory, named after
//! the first figure and member that use it (`fig5-beta=0.5`), with the files of
//! `foamgrowth run` (`timeseries.csv`, `summary.json`, hex field snapshots and a
//! checkpoint).

use crate::io::case::CaseFile;
use crate::io::output::{self, MemberInfo};
use crate::io::sweep::Member;
use crate::io::{Input, load_input, parse_input};
use std::path::{Path, PathBuf};

// `EMBEDDED_CASES`: every `cases/paper/*.toml` at build time (written by build.rs).
include!(concat!(env!("OUT_DIR"), "/paper_cases.rs"));

/// How a figure is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureKind {
    /// Columns of the time series of every member against t (one panel in linear
    /// t as the paper draws it, one in log t for the early stage).
    TimeSeries {
        /// The plotted columns.
        columns: &'static [&'static str],
        /// The vertical axis label.
        y_label: &'static str,
        /// Line styles (solid, dashed, dotted) tell the columns apart rather than the
        /// members (Fig. 7: solid small bubble, dashed large); colours then tell the members.
        dash_by_column: bool,
    },
    /// Field maps of the snapshots of a single hex run (Figs 11–12).
    FieldMaps,
    /// A final value of every sweep member against a swept parameter (Fig. 13).
    FinalValues,
    /// Bubble areas of the hex runs and of the circles approximation (Fig. 14).
    Comparison,
}

/// One figure of the paper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figure {
    /// `fig2` ... `fig14`: the name of its output directory.
    pub id: &'static str,
    /// The figure number in the paper.
    pub number: u32,
    /// The paper's caption, verbatim (TeX as printed).
    pub caption: &'static str,
    /// Case files (stems under `cases/paper/`), the first being the figure proper.
    pub cases: &'static [&'static str],
    /// How it is drawn.
    pub kind: FigureKind,
}

const RATIO: FigureKind = FigureKind::TimeSeries {
    columns: &["area_ratio"],
    y_label: "area ratio (large / small)",
    dash_by_column: false,
};

/// The figures, in the paper's order. Figs 1, 6 and 9 are diagrams.
pub const FIGURES: &[Figure] = &[
    Figure {
        id: "fig2",
        number: 2,
        caption: "Evolution of bubble area ratio for bubbles in a ratio of one small to two large bubbles for a Newtonian fluid with β = 0, Γ = ∞ and Φ = 0.32. The solid line is for fast diffusion Pe = 0.9, the dashed line a moderate value Pe = 1.8 and the dotted line, Pe = 9. The initial bubble area ratio is a_b2⁽⁰⁾/a_b1⁽⁰⁾ = 4.",
        cases: &["fig2", "fig2_peclet"],
        kind: RATIO,
    },
    Figure {
        id: "fig3",
        number: 3,
        caption: "Evolution of bubble area ratio for bubbles in a ratio of one large to two small bubbles for a Newtonian fluid with β = 0, Γ = ∞ and Φ = 0.32. The solid line is for fast diffusion Pe = 0.9, the dashed line a moderate value Pe = 1.8 and the dotted line, Pe = 9. The initial bubble area ratio is a_b1⁽⁰⁾/a_b2⁽⁰⁾ = 4.",
        cases: &["fig3"],
        kind: RATIO,
    },
    Figure {
        id: "fig4",
        number: 4,
        caption: "Growth of the bubbles when diffusion is slow, N = 0.1. Here there are two large bubbles for each small bubble, De = 9, Φ = 0.32 and the capillary number is high, Γ → ∞. The solid line is for a Newtonian fluid β = 0, the dashed line for β = 1/2 and the dotted line, β = 4/5.",
        cases: &["fig4"],
        kind: FigureKind::TimeSeries {
            columns: &["area_1", "area_2"],
            y_label: "bubble area / R0²",
            dash_by_column: false,
        },
    },
    Figure {
        id: "fig5",
        number: 5,
        caption: "Evolution of bubble area ratio for bubbles in a ratio of one small to two large bubbles when diffusivity is high, N = 10. In all curves De = 9, Φ = 0.32; the solid line is β = 0, the dashed line β = 1/2 and the dotted line β = 4/5. The initial bubble area ratio is a_b2⁽⁰⁾/a_b1⁽⁰⁾ = 4.",
        cases: &["fig5"],
        kind: RATIO,
    },
    Figure {
        id: "fig7",
        number: 7,
        caption: "Comparison of the dimensionless bubble gas pressures P_g for bubbles in the ratio of two large to one small bubble between Newtonian liquids and viscoelastic liquids, as described in figure 5 (De = 9, Φ = 0.32, N = 10, Γ → ∞). Solid lines: small bubble; dashed lines: large bubble. Lower curves: Newtonian liquid; middle curves: viscoelastic liquid, β = 1/2; and upper curves: viscoelastic liquid, β = 4/5.",
        cases: &["fig7"],
        kind: FigureKind::TimeSeries {
            columns: &["pg_1", "pg_2"],
            y_label: "P_g",
            dash_by_column: true,
        },
    },
    Figure {
        id: "fig8",
        number: 8,
        caption: "Evolution of bubble area ratio for bubbles in a ratio of one large to two small bubbles when diffusivity is high, N = 10. In all curves De = 9, Φ = 0.32; the solid line is β = 0, the dashed line β = 1/2 and the dotted line β = 4/5. The initial bubble area ratio is a_b1⁽⁰⁾/a_b2⁽⁰⁾ = 4.",
        cases: &["fig8"],
        kind: RATIO,
    },
    Figure {
        id: "fig10",
        number: 10,
        caption: "Evolution of bubble area ratio for bubbles in a ratio of one large to two small bubbles when diffusivity is high, N = 10. The solvent viscosity μ = 10⁵ N s m⁻² is the same for all curves, as is the initial pressure difference p_g0 − p_a = 9 × 10⁵ N m⁻². The solid line is β = 0, De = 9; the dashed line is β = 1/2, De = 4.5; and the dotted line is β = 4/5, De = 1.8. The initial bubble area ratio is a_b1⁽⁰⁾/a_b2⁽⁰⁾ = 4.",
        cases: &["fig10"],
        kind: RATIO,
    },
    Figure {
        id: "fig11",
        number: 11,
        caption: "Snapshots of the developing foam for a configuration of two large to one small bubble. Here De = 4.5, β = 0.5, Φ = 0.32, N = 1 and we are in the high-capillary number limit Γ → ∞. The grey scale indicates the magnitude of the difference in the eigenvalues of A, and contours are in intervals of 2.",
        cases: &["fig11"],
        kind: FigureKind::FieldMaps,
    },
    Figure {
        id: "fig12",
        number: 12,
        caption: "Snapshots of the developing foam for a configuration of one large to two small bubbles. Here De = 4.5, β = 0.5, Φ = 0.32, N = 1 and we are in the high-capillary number limit Γ → ∞. The grey scale indicates the magnitude of the difference in the eigenvalues of A, and contours are in intervals of 2.",
        cases: &["fig12"],
        kind: FigureKind::FieldMaps,
    },
    Figure {
        id: "fig13",
        number: 13,
        caption: "The effect of viscoelasticity on the final bubble volume ratio as a function of initial volume ratio in the limit of large capillary number. The function shown is the final bubble volume ratio divided by the initial bubble volume ratio. The solvent viscosity μ and relaxation time τ are the same for the three curves, and Φ = 0.32 throughout. Solid line: Newtonian liquid, β = 0, De = 9 (here the final volume ratio equals the initial volume ratio); dashed line: viscoelastic liquid with β = 5/6, De = 1.5; dotted line: viscoelastic liquid with β = 10/11, De = 0.82.",
        cases: &["fig13", "fig13_truncated"],
        kind: FigureKind::FinalValues,
    },
    Figure {
        id: "fig14",
        number: 14,
        caption: "Comparison, for a Newtonian fluid β = 0, of the full two-dimensional simulation at high diffusivity (Pe = 0.018) with approximations assuming perfectly circular bubbles and partitioning fluid so that: thick dashed line - fluid area partitioned proportional to the initial bubble area; thin dashed line - fluid area partitioned proportional to the initial bubble circumference. In the 2D simulations, the thick solid curves are for two small bubbles to one large bubble, and the thin solid curves for two large bubbles to one small bubble. The upper curves are the area of the large bubble, the lower the area of the small bubble. Φ = 0.32. Initially the large bubble has area π and the small bubble, π/4.",
        cases: &["fig14_hex", "fig14_circles", "fig14_circles_sqrt15"],
        kind: FigureKind::Comparison,
    },
];

/// The figure with this id (`fig5`) or number (`5`).
pub fn figure(name: &str) -> Option<&'static Figure> {
    let name = name.trim();
    FIGURES
        .iter()
        .find(|f| f.id == name || name.parse::<u32>().is_ok_and(|n| n == f.number))
}

/// A run the plan makes once, whichever figures use it.
#[derive(Debug, Clone)]
pub struct PlannedRun {
    /// Directory name under `runs/`: the first `<case stem>-<member label>` that uses it.
    pub name: String,
    /// The member (its index and label within the first case file that uses it).
    pub member: Member,
    /// Every `<case stem>/<member label>` that uses this run.
    pub users: Vec<String>,
    /// The comparison key: the JSON of the model input and numerics.
    key: String,
}

impl PlannedRun {
    /// A rough cost (simulated time × model weight), to start the longest runs first.
    pub fn cost(&self) -> f64 {
        let weight = match self.member.case.case {
            crate::case::Case::Hex(_) => 1000.0,
            _ => 1.0,
        };
        weight * self.member.case.numerics.t_end
    }

    /// True for a run of the hex model.
    pub fn is_hex(&self) -> bool {
        matches!(self.member.case.case, crate::case::Case::Hex(_))
    }
}

/// One member of a case file, as a figure sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseMember {
    /// The sweep label (`beta=0.5`), empty for a single case.
    pub label: String,
    /// The swept parameters and their values.
    pub params: Vec<(String, toml::Value)>,
    /// Index into [`Plan::runs`].
    pub run: usize,
}

impl CaseMember {
    /// The swept value of `path` as a number (NaN if not swept or not a number).
    pub fn number(&self, path: &str) -> f64 {
        self.params
            .iter()
            .find(|(p, _)| p == path)
            .and_then(|(_, v)| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .unwrap_or(f64::NAN)
    }

    /// The swept value of `path` as text (empty if not swept or not a string).
    pub fn text(&self, path: &str) -> String {
        self.params
            .iter()
            .find(|(p, _)| p == path)
            .and_then(|(_, v)| v.as_str().map(str::to_string))
            .unwrap_or_default()
    }
}

/// One case file of a figure, expanded.
#[derive(Debug, Clone)]
pub struct CaseRuns {
    /// The file stem (`fig5`).
    pub stem: String,
    /// The case file.
    pub path: PathBuf,
    /// The file's `title`.
    pub title: Option<String>,
    /// Its members in sweep order (one for a single case).
    pub members: Vec<CaseMember>,
}

/// A figure with its case files loaded.
#[derive(Debug, Clone)]
pub struct PlannedFigure {
    /// The figure.
    pub figure: &'static Figure,
    /// Its case files, in [`Figure::cases`] order.
    pub cases: Vec<CaseRuns>,
}

/// Every figure asked for, and the distinct runs behind them.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The figures, in paper order.
    pub figures: Vec<PlannedFigure>,
    /// The distinct runs.
    pub runs: Vec<PlannedRun>,
}

/// A case file that could not be read or is invalid.
#[derive(Debug, thiserror::Error)]
#[error("`{}`: {message}", path.display())]
pub struct PlanError {
    /// The case file.
    pub path: PathBuf,
    /// What is wrong.
    pub message: String,
}

impl Plan {
    /// Load the case files of `figures` from `cases_dir` (`<stem>.toml` each).
    pub fn load(cases_dir: &Path, figures: &[&'static Figure]) -> Result<Plan, PlanError> {
        if !cases_dir.is_dir() {
            return Err(PlanError {
                path: cases_dir.to_path_buf(),
                message: "not a directory of case files".into(),
            });
        }
        Self::load_with(figures, |stem| {
            let path = cases_dir.join(format!("{stem}.toml"));
            let input = load_input(&path).map_err(|e| e.to_string());
            (path, input)
        })
    }

    /// Load the case files of `figures` from those built into the binary
    /// ([`EMBEDDED_CASES`]); they are named `cases/paper/<stem>.toml` in errors and plans.
    pub fn load_embedded(figures: &[&'static Figure]) -> Result<Plan, PlanError> {
        Self::load_with(figures, |stem| {
            let path = Path::new("cases/paper").join(format!("{stem}.toml"));
            let input = match EMBEDDED_CASES.iter().find(|(s, _)| *s == stem) {
                Some((_, text)) => parse_input(text).map_err(|e| e.to_string()),
                None => Err("not among the case files built into this binary".into()),
            };
            (path, input)
        })
    }

    /// Load the case files of `figures`, `read(stem)` giving each file's path and input.
    fn load_with(
        figures: &[&'static Figure],
        read: impl Fn(&str) -> (PathBuf, Result<Input, String>),
    ) -> Result<Plan, PlanError> {
        let mut plan = Plan {
            figures: vec![],
            runs: vec![],
        };
        for &figure in figures {
            let mut cases = vec![];
            for stem in figure.cases {
                let (path, input) = read(stem);
                let input = input.map_err(|message| PlanError {
                    path: path.clone(),
                    message,
                })?;
                let (title, members): (Option<String>, Vec<Member>) = match input {
                    Input::Single(case) => {
                        let info = MemberInfo {
                            index: 0,
                            label: String::new(),
                            params: vec![],
                        };
                        (case.title.clone(), vec![Member { info, case: *case }])
                    }
                    Input::Sweep(s) => (s.title.clone(), s.members),
                };
                let members = members
                    .into_iter()
                    .map(|m| {
                        let user = if m.info.label.is_empty() {
                            stem.to_string()
                        } else {
                            format!("{stem}/{}", m.info.label)
                        };
                        let label = m.info.label.clone();
                        let params = m.info.params.clone();
                        let run = plan.add_run(stem, m, user);
                        CaseMember { label, params, run }
                    })
                    .collect();
                cases.push(CaseRuns {
                    stem: stem.to_string(),
                    path,
                    title,
                    members,
                });
            }
            plan.figures.push(PlannedFigure { figure, cases });
        }
        Ok(plan)
    }

    /// Set the element size and the time-step tolerance of every hex run (a resolution
    /// study of the whole reproduction: `foamgrowth paper --hex-h 0.16 --hex-rtol 3e-3`).
    /// Runs that were equal stay equal, so the plan keeps its shape and names.
    pub fn override_hex(&mut self, resolution: &HexResolution) {
        for run in &mut self.runs {
            if let crate::case::Case::Hex(h) = &mut run.member.case.case {
                if let Some(v) = resolution.h {
                    h.mesh.h = v;
                }
                if let Some(v) = resolution.rtol {
                    run.member.case.numerics.rtol = v;
                }
            }
            run.key = run_key(&run.member.case);
        }
    }

    /// Add `member` of case `stem`, or record `user` on the equal run already planned.
    fn add_run(&mut self, stem: &str, member: Member, user: String) -> usize {
        let key = run_key(&member.case);
        if let Some(i) = self.runs.iter().position(|r| r.key == key) {
            self.runs[i].users.push(user);
            return i;
        }
        let name = if member.info.label.is_empty() {
            stem.to_string()
        } else {
            format!("{stem}-{}", member.info.label)
        };
        let name = crate::io::sweep::dir_safe(&name);
        self.runs.push(PlannedRun {
            name,
            member,
            users: vec![user],
            key,
        });
        self.runs.len() - 1
    }

    /// The directory of run `i` under the output directory `out`.
    pub fn run_dir(&self, out: &Path, i: usize) -> PathBuf {
        out.join(RUNS_DIR).join(&self.runs[i].name)
    }
}

/// Resolution overrides of the hex runs (`None`: as in the case files).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HexResolution {
    /// Element size `numerics.h`.
    pub h: Option<f64>,
    /// Step tolerance `numerics.rtol`.
    pub rtol: Option<f64>,
}

impl HexResolution {
    /// Check the values (positive, finite); the error names the option.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [("--hex-h", self.h), ("--hex-rtol", self.rtol)] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(format!("{name} = {v}: must be a positive number"));
            }
        }
        if let Some(h) = self.h
            && h > 0.5
        {
            return Err(format!(
                "--hex-h = {h}: must be at most 0.5 (the small bubble has radius 0.5)"
            ));
        }
        if let Some(r) = self.rtol
            && r >= 0.1
        {
            return Err(format!("--hex-rtol = {r}: must be below 0.1"));
        }
        Ok(())
    }

    /// `h = 0.16, rtol = 0.003`, or `as in the case files`.
    pub fn describe(&self) -> String {
        let mut parts = vec![];
        if let Some(h) = self.h {
            parts.push(format!("h = {h}"));
        }
        if let Some(r) = self.rtol {
            parts.push(format!("rtol = {r}"));
        }
        if parts.is_empty() {
            "as in the case files".into()
        } else {
            parts.join(", ")
        }
    }
}

/// Sub-directory of the output directory holding one directory per run.
pub const RUNS_DIR: &str = "runs";

/// The JSON of what decides a run's result: the model input and the numerics, as
/// `summary.json` records them (so equal keys mean `load_finished` would accept either).
fn run_key(case: &CaseFile) -> String {
    let case_json = output::to_json_pretty(&case.case).unwrap_or_default();
    let numerics_json = output::to_json_pretty(&case.numerics).unwrap_or_default();
    format!("{case_json}\n{numerics_json}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cases_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/paper")
    }

    #[test]
    fn every_figure_loads_and_equal_runs_are_merged() {
        let all: Vec<&Figure> = FIGURES.iter().collect();
        let plan = Plan::load(&cases_dir(), &all).expect("the paper's case files load");
        assert_eq!(plan.figures.len(), FIGURES.len());
        let members: usize = plan
            .figures
            .iter()
            .flat_map(|f| &f.cases)
            .map(|c| c.members.len())
            .sum();
        assert!(plan.runs.len() < members, "no run was merged");
        // Fig. 7 is the runs of Fig. 5, member by member.
        let runs_of = |id: &str| -> Vec<usize> {
            let f = plan.figures.iter().find(|f| f.figure.id == id).unwrap();
            f.cases[0].members.iter().map(|m| m.run).collect()
        };
        assert_eq!(runs_of("fig5"), runs_of("fig7"));
        // Fig. 2 N = 10 is Fig. 5 beta = 0; the other members are distinct runs.
        assert_eq!(runs_of("fig2")[0], runs_of("fig5")[0]);
        assert_ne!(runs_of("fig2")[1], runs_of("fig5")[1]);
        // Names are unique.
        let mut names: Vec<&str> = plan.runs.iter().map(|r| r.name.as_str()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), plan.runs.len());
    }

    #[test]
    fn resolution_overrides_reach_every_hex_run_and_keep_the_sharing() {
        let all: Vec<&Figure> = FIGURES.iter().collect();
        let mut plan = Plan::load(&cases_dir(), &all).unwrap();
        let n = plan.runs.len();
        plan.override_hex(&HexResolution {
            h: Some(0.16),
            rtol: Some(3e-3),
        });
        assert_eq!(plan.runs.len(), n);
        for r in &plan.runs {
            match &r.member.case.case {
                crate::case::Case::Hex(h) => {
                    assert_eq!(h.mesh.h, 0.16);
                    assert_eq!(r.member.case.numerics.rtol, 3e-3);
                }
                _ => assert_ne!(r.member.case.numerics.rtol, 3e-3),
            }
        }
        assert!(
            HexResolution {
                h: Some(-1.0),
                rtol: None
            }
            .validate()
            .unwrap_err()
            .contains("--hex-h")
        );
        assert!(
            HexResolution {
                h: None,
                rtol: Some(f64::NAN)
            }
            .validate()
            .unwrap_err()
            .contains("--hex-rtol")
        );
    }

    #[test]
    fn figures_are_found_by_id_or_number() {
        assert_eq!(figure("fig5").map(|f| f.number), Some(5));
        assert_eq!(figure("14").map(|f| f.id), Some("fig14"));
        assert!(figure("6").is_none(), "Fig. 6 is a diagram");
    }

    #[test]
    fn a_missing_case_file_names_the_file() {
        let err = Plan::load(Path::new("/nonexistent"), &[&FIGURES[0]]).unwrap_err();
        assert!(err.to_string().contains("`/nonexistent`: not a directory"), "{err}");
        let empty = crate::io::output::tests::temp_dir("plan-empty");
        let err = Plan::load(&empty, &[&FIGURES[0]]).unwrap_err();
        assert!(err.to_string().contains("fig2.toml"), "{err}");
    }

    #[test]
    fn the_embedded_cases_are_the_case_files() {
        let mut on_disk: Vec<(String, String)> = std::fs::read_dir(cases_dir())
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| {
                let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
                (stem, std::fs::read_to_string(&p).unwrap())
            })
            .collect();
        on_disk.sort();
        let embedded: Vec<(String, String)> = EMBEDDED_CASES
            .iter()
            .map(|(s, t)| (s.to_string(), t.to_string()))
            .collect();
        assert_eq!(embedded, on_disk);
        // Every figure's files are there, and the plan is the same as from the directory.
        let all: Vec<&Figure> = FIGURES.iter().collect();
        let (a, b) = (
            Plan::load_embedded(&all).unwrap(),
            Plan::load(&cases_dir(), &all).unwrap(),
        );
        let keys = |p: &Plan| {
            p.runs
                .iter()
                .map(|r| (r.name.clone(), r.key.clone()))
                .collect::<Vec<_>>()
        };
        assert_eq!(keys(&a), keys(&b));
        assert_eq!(a.figures[0].cases[0].path, Path::new("cases/paper/fig2.toml"));
    }
}
