//! The paper's statements about its figures, each evaluated on what the code computes.
//!
//! Every statement the paper makes about Figs 2–14 (rises, falls, orderings, "lies
//! between", "very similar") is a [`Claim`]: the paper's words, the precise test that
//! stands for them, and a function that evaluates the test on the [`Results`] of a
//! reproduction and returns the numbers it looked at and a [`Verdict`]. Nothing here
//! knows the answer: the verdict is whatever the numbers say. Where the words are
//! vague ("very similar", "slight") the test states the threshold used.
//!
//! Members are referred to by their order in the case file (the paper's solid,
//! dashed, dotted curves), and printed with their labels.

use super::plan::CaseMember;
use super::results::{Curve, Lookup, Results};
use super::snapshots::SnapshotMeasures;

/// The outcome of a test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The computation agrees with the statement.
    Holds,
    /// It agrees in part (e.g. after a short initial transient, or for some members).
    Partly,
    /// It disagrees.
    Contradicted,
}

impl Verdict {
    /// As written in the report.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Partly => "partly",
            Verdict::Contradicted => "contradicted",
        }
    }

    fn of(ok: bool) -> Self {
        if ok { Verdict::Holds } else { Verdict::Contradicted }
    }

    /// Holds if all, partly if some, contradicted if none.
    fn of_count(ok: usize, of: usize) -> Self {
        if ok == of {
            Verdict::Holds
        } else if ok > 0 {
            Verdict::Partly
        } else {
            Verdict::Contradicted
        }
    }
}

/// What a test found.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The verdict.
    pub verdict: Verdict,
    /// The numbers behind it, as a sentence.
    pub computed: String,
}

fn eval(verdict: Verdict, computed: String) -> Lookup<Evaluation> {
    Ok(Evaluation { verdict, computed })
}

/// One statement of the paper and its test.
#[derive(Debug, Clone, Copy)]
pub struct Claim {
    /// `2.1`: figure number, then the statement's order.
    pub id: &'static str,
    /// The figure (`fig2`).
    pub figure: &'static str,
    /// The paper's words.
    pub quote: &'static str,
    /// What is checked, precisely.
    pub test: &'static str,
    /// Context for the reader (why a verdict is what it is, where the evidence is); may be empty.
    pub note: &'static str,
    /// The evaluation.
    pub evaluate: fn(&Results<'_>) -> Lookup<Evaluation>,
}

/// Four significant digits.
pub fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

/// The labels of the members of case `stem`, in order.
fn labels(r: &Results<'_>, stem: &str) -> Lookup<Vec<String>> {
    Ok(r.case(stem)?.members.iter().map(|m| m.label.clone()).collect())
}

/// Column `col` of every member of `stem`, with its label.
fn curves(r: &Results<'_>, stem: &str, col: &str) -> Lookup<Vec<(String, Curve)>> {
    labels(r, stem)?
        .into_iter()
        .map(|l| r.curve(stem, &l, col).map(|c| (l, c)))
        .collect()
}

/// `a > b > c ...` strictly.
fn decreasing(v: &[f64]) -> bool {
    v.windows(2).all(|w| w[0] > w[1])
}

fn list(items: &[(String, f64)]) -> String {
    items
        .iter()
        .map(|(l, v)| format!("{l}: {}", sig(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Final values of `col` for every member, in order.
fn finals(r: &Results<'_>, stem: &str, col: &str) -> Lookup<Vec<(String, f64)>> {
    Ok(curves(r, stem, col)?.into_iter().map(|(l, c)| (l, c.last())).collect())
}

/// The early relative growth rates ȧ_k/a_k of both bubbles, from the first step of
/// the time series (t = 0 to the first sample).
fn early_rates(r: &Results<'_>, stem: &str, label: &str) -> Lookup<(f64, f64, f64)> {
    let a1 = r.curve(stem, label, "area_1")?;
    let a2 = r.curve(stem, label, "area_2")?;
    let t1 = *a1
        .t
        .get(1)
        .ok_or_else(|| format!("`{stem}/{label}` has fewer than two samples"))?;
    let rate = |c: &Curve| (c.v[1] / c.v[0]).ln() / t1;
    Ok((t1, rate(&a1), rate(&a2)))
}

/// The early ratio behaviour: its value at `t_check`, and its extreme before that.
fn early_direction(c: &Curve, t_check: f64) -> (f64, (f64, f64), (f64, f64)) {
    let w = c.window(0.0, t_check);
    (c.at(t_check), w.max(), w.min())
}

/// The measures of every field snapshot of member `label` of `stem`.
fn snapshots(r: &Results<'_>, stem: &str, label: &str) -> Lookup<Vec<SnapshotMeasures>> {
    let m = r.member(stem, label)?;
    r.run_series(m.run)?;
    let dir = r.run_dir(stem, label)?;
    let s = super::snapshots::measure_run(&dir).map_err(|e| format!("`{stem}/{label}` snapshots: {e}"))?;
    if s.is_empty() {
        return Err(format!("`{stem}/{label}` has no field snapshots"));
    }
    Ok(s)
}

/// The snapshot with the largest stress.
fn peak(s: &[SnapshotMeasures]) -> &SnapshotMeasures {
    s.iter()
        .max_by(|a, b| a.max_value.total_cmp(&b.max_value))
        .unwrap_or(&s[0])
}

/// `test` on column `col` of each viscoelastic member of `stem` (all but the first, the
/// Newtonian one): holds if it passes for all, partly for some.
fn each_viscoelastic(
    r: &Results<'_>,
    stem: &str,
    col: &str,
    test: impl Fn(&Curve) -> (bool, String),
) -> Lookup<Evaluation> {
    let cs = curves(r, stem, col)?;
    let mut ok = 0;
    let mut parts = vec![];
    for (l, c) in cs.iter().skip(1) {
        let (pass, text) = test(c);
        ok += usize::from(pass);
        parts.push(format!("{l}: {text}"));
    }
    eval(Verdict::of_count(ok, cs.len().saturating_sub(1)), parts.join("; "))
}

/// Claims 3.1 and 8.1: the ratio is below 4 at t = 0.1 for every member (holds), and
/// did not first rise above 4 (else partly); its early maximum is reported.
fn early_fall(r: &Results<'_>, stem: &str) -> Lookup<Evaluation> {
    let cs = curves(r, stem, "area_ratio")?;
    let mut falls = 0;
    let mut rises = 0;
    let mut parts = vec![];
    for (l, c) in &cs {
        let (at, max, _) = early_direction(c, 0.1);
        falls += usize::from(at < 4.0);
        rises += usize::from(max.1 > 4.0);
        parts.push(format!(
            "{l}: ratio(0.1) = {}, max over t ≤ 0.1 = 4 + {} at t = {}",
            sig(at),
            sig(max.1 - 4.0),
            sig(max.0)
        ));
    }
    let v = if falls == cs.len() && rises == 0 {
        Verdict::Holds
    } else if falls > 0 {
        Verdict::Partly
    } else {
        Verdict::Contradicted
    };
    eval(v, parts.join("; "))
}

/// Claims 5.5 and 8.5: the window of the stress maximum is between the two `wanted` bubbles.
fn stress_window(r: &Results<'_>, stem: &str, wanted: [&str; 2]) -> Lookup<Evaluation> {
    let mut ok = 0;
    let mut parts = vec![];
    for label in ["beta=0.5", "beta=0.8"] {
        let s = snapshots(r, stem, label)?;
        let p = peak(&s);
        let mut w = p.window;
        w.sort();
        let mut want = wanted;
        want.sort();
        ok += usize::from(w == want);
        parts.push(format!(
            "{label}: largest λ_max − λ_min of the snapshots {} at t = {}, at ({}, {}), between bubbles {} and {}",
            sig(p.max_value),
            sig(p.time),
            sig(p.argmax[0]),
            sig(p.argmax[1]),
            p.window[0],
            p.window[1]
        ));
    }
    eval(Verdict::of_count(ok, 2), parts.join("; "))
}

/// Claims 11.1 and 12.1: the majority bubble (bubble 2) is triangular at the end.
fn triangular(r: &Results<'_>, stem: &str) -> Lookup<Evaluation> {
    let s = snapshots(r, stem, "")?;
    let last = &s[s.len() - 1];
    let history = s
        .iter()
        .map(|m| {
            format!(
                "t = {}: ε₃ = {}, ε₆ = {}",
                sig(m.time),
                sig(m.eps3_bubble2),
                sig(m.eps6_bubble1)
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    eval(
        Verdict::of(last.eps3_bubble2.abs() > 0.05),
        format!("bubble 2 (ε₃, triangular) and bubble 1 (ε₆, hexagonal): {history}"),
    )
}

// ---------------------------------------------------------------------------
// The claims.

/// Every claim, in figure order.
pub const CLAIMS: &[Claim] = &[
    Claim {
        id: "2.1",
        figure: "fig2",
        quote: "in figure 2, which is for the case in which the more frequent bubble, bubble 2, is the larger, we see that at early times the bubble area ratio increases from 4, indicating that the bubble area distribution widens",
        test: "for every Pe, the ratio at t = 0.1 exceeds 4 and its minimum over 0 < t ≤ 0.1 is not below 4",
        note: "",
        evaluate: |r| {
            let mut ok = 0;
            let mut parts = vec![];
            let cs = curves(r, "fig2", "area_ratio")?;
            for (l, c) in &cs {
                let (at, _, min) = early_direction(c, 0.1);
                if at > 4.0 && min.1 >= 4.0 - 1e-12 {
                    ok += 1;
                }
                parts.push(format!(
                    "{l}: ratio(0.1) = {}, min over t ≤ 0.1 = {}",
                    sig(at),
                    sig(min.1)
                ));
            }
            eval(Verdict::of_count(ok, cs.len()), parts.join("; "))
        },
    },
    Claim {
        id: "2.2",
        figure: "fig2",
        quote: "Higher diffusivity causes the big bubbles to grow larger relative to the little ones ... in both figures 2 and 3, the final bubble area ratio is larger if diffusivity is high than if it is small",
        test: "final ratio (t = 10): Pe = 0.9 > Pe = 1.8 > Pe = 9 (N = 10 > 5 > 1)",
        note: "",
        evaluate: |r| {
            let f = finals(r, "fig2", "area_ratio")?;
            let v: Vec<f64> = f.iter().map(|x| x.1).collect();
            eval(Verdict::of(decreasing(&v)), format!("final ratios {}", list(&f)))
        },
    },
    Claim {
        id: "2.3",
        figure: "fig2",
        quote: "the dynamics are affected not by N and De in this case, but only by the ratio between them, which is the Péclet number",
        test: "Newtonian 2L:1S runs (De, N) = (9, 10) and (4.5, 5) (same Pe = 0.9): largest difference of the area ratio against De·t",
        note: "The second run is cases/paper/fig2_peclet.toml, to t = 20 (De·t = 90).",
        evaluate: |r| {
            let a = r.curve("fig2", "N=10", "area_ratio")?;
            let b = r.curve("fig2_peclet", "", "area_ratio")?;
            // De t: a at t, b at 2t.
            let diff =
                a.t.iter()
                    .zip(&a.v)
                    .map(|(&t, &v)| (v - b.at(2.0 * t)).abs())
                    .fold(0.0, f64::max);
            eval(
                Verdict::of(diff < 1e-2),
                format!(
                    "max |Δ ratio| over De·t ∈ [0, 90] = {} (final ratios {} and {}; threshold 0.01, the time-step tolerance)",
                    sig(diff),
                    sig(a.last()),
                    sig(b.last())
                ),
            )
        },
    },
    Claim {
        id: "3.1",
        figure: "fig3",
        quote: "in figure 3, in which the less frequent bubble, bubble 1, is the larger, for early times the bubble area ratio decreases, indicating a narrowing of the area distribution",
        test: "for every Pe, the ratio at t = 0.1 is below 4; reported: its maximum over 0 < t ≤ 0.1 (does it first rise?)",
        note: "At t = 0⁺ the hex cell gives the large, less frequent bubble the larger relative growth rate (see 3.3), so the ratio first rises, very slightly, before it falls (the computed maximum is reported). The t = 0⁺ rates are a converged property of the discretisation (docs/hex.md, `hex::early`).",
        evaluate: |r| early_fall(r, "fig3"),
    },
    Claim {
        id: "3.2",
        figure: "fig3",
        quote: "in both figures 2 and 3, the final bubble area ratio is larger if diffusivity is high than if it is small",
        test: "final ratio (t = 10): Pe = 0.9 > Pe = 1.8 > Pe = 9",
        note: "",
        evaluate: |r| {
            let f = finals(r, "fig3", "area_ratio")?;
            let v: Vec<f64> = f.iter().map(|x| x.1).collect();
            eval(Verdict::of(decreasing(&v)), format!("final ratios {}", list(&f)))
        },
    },
    Claim {
        id: "3.3",
        figure: "fig3",
        quote: "The more frequent bubble feels a smaller area of liquid, allowing it to have a larger initial growth rate (relative to its size) than the less frequent bubble. Thus the area distribution widens if the more frequent bubble is larger, and narrows if it is smaller.",
        test: "relative growth rate ȧ/a over the first step (t = 0 to 10⁻³), N = 10: bubble 2 (the more frequent) faster than bubble 1, in both configurations",
        note: "In 2L:1S the frequent (large) bubble is faster, as stated. In 1L:2S it is not at t = 0⁺. The t = 0⁺ rates of the hex cell lie between those of the circles model with the fluid split by initial area (equal rates: the ratio would not move) and by initial circumference (the large bubble faster) in both configurations (`hex::early`, table in docs/hex.md): the frequency effect the paper describes and the size effect of the circumference split add in 2L:1S and oppose in 1L:2S, where the size effect wins, narrowly. The narrowing of Fig. 3 sets in after the first hundredths of τ.",
        evaluate: |r| {
            let (t1, a1, a2) = early_rates(r, "fig2", "N=10")?;
            let (_, b1, b2) = early_rates(r, "fig3", "N=10")?;
            let ok = [a2 > a1, b2 > b1];
            eval(
                Verdict::of_count(ok.iter().filter(|&&x| x).count(), 2),
                format!(
                    "over t ∈ [0, {}]: 2L:1S ȧ/a = {} (bubble 1, small) and {} (bubble 2, large); 1L:2S ȧ/a = {} (bubble 1, large) and {} (bubble 2, small)",
                    sig(t1),
                    sig(a1),
                    sig(a2),
                    sig(b1),
                    sig(b2)
                ),
            )
        },
    },
    Claim {
        id: "4.1",
        figure: "fig4",
        quote: "The final bubble sizes are very similar for the different cases, indicating that for slow diffusion, the presence of viscoelasticity has little effect on the final bubble size distribution at these volume fractions.",
        test: "final (t = 100) areas and ratio of β = 0, 1/2, 4/5: their spread, relative to the Newtonian value, below 2 % (\"very similar\")",
        note: "",
        evaluate: |r| {
            let mut worst: f64 = 0.0;
            let mut parts = vec![];
            for col in ["area_1", "area_2", "area_ratio"] {
                let f = finals(r, "fig4", col)?;
                let v: Vec<f64> = f.iter().map(|x| x.1).collect();
                let spread =
                    (v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)) / v[0];
                worst = worst.max(spread);
                parts.push(format!("{col}: {} (spread {} %)", list(&f), sig(100.0 * spread)));
            }
            eval(Verdict::of(worst < 0.02), parts.join("; "))
        },
    },
    Claim {
        id: "4.2",
        figure: "fig4",
        quote: "In the initial expansion phase, the bubbles respond to their initial gas pressure, resisted by the solvent viscosity. The initial growth is faster for viscoelastic fluids as the solvent viscosity is lower",
        test: "total gas area at t = 0.05: β = 4/5 > β = 1/2 > β = 0",
        note: "",
        evaluate: |r| {
            let cs = curves(r, "fig4", "gas_area")?;
            let v: Vec<(String, f64)> = cs.iter().map(|(l, c)| (l.clone(), c.at(0.05))).collect();
            let x: Vec<f64> = v.iter().rev().map(|p| p.1).collect();
            eval(
                Verdict::of(decreasing(&x)),
                format!("gas area per cell at t = 0.05: {}", list(&v)),
            )
        },
    },
    Claim {
        id: "4.3",
        figure: "fig4",
        quote: "In the second phase, polymer stresses become important, and the bubble growth rate in a viscoelastic fluid is restricted relative to growth in a Newtonian fluid.",
        test: "for β = 1/2 and 4/5, there is a time after which the viscoelastic gas area falls behind (or further behind) the Newtonian one: the gas-area difference to β = 0 has a maximum before t = 10 and then decreases",
        note: "",
        evaluate: |r| {
            let cs = curves(r, "fig4", "gas_area")?;
            let newt = &cs[0].1;
            let mut ok = 0;
            let mut parts = vec![];
            for (l, c) in &cs[1..] {
                let d = c.zip_with(newt, |a, b| a - b);
                let (tm, dm) = d.window(0.0, 10.0).max();
                let later = d.at(10.0);
                if tm < 10.0 && later < dm {
                    ok += 1;
                }
                parts.push(format!(
                    "{l}: lead over β = 0 peaks at {} (t = {}), {} at t = 10, {} at t = 100",
                    sig(dm),
                    sig(tm),
                    sig(later),
                    sig(d.last())
                ));
            }
            eval(Verdict::of_count(ok, cs.len() - 1), parts.join("; "))
        },
    },
    Claim {
        id: "4.4",
        figure: "fig4",
        quote: "The final expansion phase is governed by the slow diffusion timescale: growth is slow and the polymer stresses relax.",
        test: "for β = 1/2 and 4/5, the largest eigenvalue difference of A at t = 100 is below 10 % of its peak over the run",
        note: "",
        evaluate: |r| {
            each_viscoelastic(r, "fig4", "max_eig_diff", |c| {
                let (tp, peak) = c.max();
                (
                    c.last() < 0.1 * peak,
                    format!("peak {} at t = {}, {} at the end", sig(peak), sig(tp), sig(c.last())),
                )
            })
        },
    },
    Claim {
        id: "4.5",
        figure: "fig4",
        quote: "(Conclusions) At low rates of diffusion the interfaces between the bubbles remained relatively thick and the bubbles themselves remained approximately circular for much of the expansion process.",
        test: "β = 1/2, final state: the shape modes |ε₆| of bubble 1 and |ε₃| of bubble 2, and the thinnest film, at N = 0.1 (Fig. 4) against N = 10 (Fig. 5): rounder bubbles and a thicker thinnest film at N = 0.1",
        note: "The final states are compared: both hold the same gas (P_g → 0), so the same bubble area.",
        evaluate: |r| {
            let slow = snapshots(r, "fig4", "beta=0.5")?;
            let fast = snapshots(r, "fig5", "beta=0.5")?;
            let (a, b) = (&slow[slow.len() - 1], &fast[fast.len() - 1]);
            let thinnest = |m: &SnapshotMeasures| m.film_12.min(m.film_22).min(m.film_11);
            let ok = usize::from(a.eps6_bubble1.abs() < b.eps6_bubble1.abs())
                + usize::from(a.eps3_bubble2.abs() < b.eps3_bubble2.abs())
                + usize::from(thinnest(a) > thinnest(b));
            eval(
                Verdict::of_count(ok, 3),
                format!(
                    "N = 0.1 (t = {}): ε₆ = {}, ε₃ = {}, thinnest film {}; N = 10 (t = {}): ε₆ = {}, ε₃ = {}, thinnest film {}",
                    sig(a.time),
                    sig(a.eps6_bubble1),
                    sig(a.eps3_bubble2),
                    sig(thinnest(a)),
                    sig(b.time),
                    sig(b.eps6_bubble1),
                    sig(b.eps3_bubble2),
                    sig(thinnest(b))
                ),
            )
        },
    },
    Claim {
        id: "4.6",
        figure: "fig4",
        quote: "(Summary of §3) In summary, when diffusivity is low, we find that the presence of viscoelasticity results in a wider distribution of bubble sizes than would be found with an equivalent Newtonian fluid",
        test: "final ratio (t = 100) of Fig. 4: β = 1/2 and β = 4/5 both above β = 0",
        note: "Read together with 4.1: wider, but by about 1 %.",
        evaluate: |r| {
            let f = finals(r, "fig4", "area_ratio")?;
            eval(
                Verdict::of(f[1].1 > f[0].1 && f[2].1 > f[0].1),
                format!("final ratios {}", list(&f)),
            )
        },
    },
    Claim {
        id: "5.1",
        figure: "fig5",
        quote: "The effective viscosity at these very early times is ... the solvent viscosity alone, μ, so for the same value of De the viscoelastic fluid responds faster. In this very early stage, just as for the Newtonian fluid, the majority bubble expands faster: in this case, as the majority bubble is the larger, the bubble area ratio initially increases.",
        test: "at t = 0.02: ratio > 4 for every β, and the ratio is ordered β = 4/5 > 1/2 > 0 (faster response)",
        note: "",
        evaluate: |r| {
            let cs = curves(r, "fig5", "area_ratio")?;
            let v: Vec<(String, f64)> = cs.iter().map(|(l, c)| (l.clone(), c.at(0.02))).collect();
            let up = v.iter().all(|p| p.1 > 4.0);
            let x: Vec<f64> = v.iter().rev().map(|p| p.1).collect();
            let verdict = match (up, decreasing(&x)) {
                (true, true) => Verdict::Holds,
                (false, false) => Verdict::Contradicted,
                _ => Verdict::Partly,
            };
            eval(verdict, format!("ratio at t = 0.02: {}", list(&v)))
        },
    },
    Claim {
        id: "5.2",
        figure: "fig5",
        quote: "In the second phase of the expansion, the polymer stresses become important ... This results in the bubble size distribution narrowing as the expansion continues.",
        test: "for β = 1/2 and 4/5 the ratio has an interior maximum and then falls by more than 1 %",
        note: "",
        evaluate: |r| {
            each_viscoelastic(r, "fig5", "area_ratio", |c| {
                let (tm, m) = c.max();
                let after = c.window(tm, f64::INFINITY).min();
                (
                    tm < c.t[c.t.len() - 1] && after.1 < 0.99 * m,
                    format!(
                        "maximum {} at t = {}, then down to {} at t = {}",
                        sig(m),
                        sig(tm),
                        sig(after.1),
                        sig(after.0)
                    ),
                )
            })
        },
    },
    Claim {
        id: "5.3",
        figure: "fig5",
        quote: "In the final phase of growth, the supply of gas is running down, the expansion slows, and the polymer stresses relax. ... the large bubbles grow faster due to their larger surface, leading to a slight increase in the bubble area ratio.",
        test: "for β = 1/2 and 4/5 the ratio at t = 10 exceeds its minimum after the maximum (an increase of any size; \"slight\": reported)",
        note: "",
        evaluate: |r| {
            each_viscoelastic(r, "fig5", "area_ratio", |c| {
                let (tm, _) = c.max();
                let (tn, n) = c.window(tm, f64::INFINITY).min();
                (
                    c.last() > n,
                    format!(
                        "minimum {} at t = {}, {} at t = 10 (+{} %)",
                        sig(n),
                        sig(tn),
                        sig(c.last()),
                        sig(100.0 * (c.last() / n - 1.0))
                    ),
                )
            })
        },
    },
    Claim {
        id: "5.4",
        figure: "fig5",
        quote: "the final bubble area ratio is smaller for a viscoelastic liquid than a Newtonian in this geometry",
        test: "final ratio (t = 10): β = 1/2 and β = 4/5 both below β = 0",
        note: "",
        evaluate: |r| {
            let f = finals(r, "fig5", "area_ratio")?;
            eval(
                Verdict::of(f[1].1 < f[0].1 && f[2].1 < f[0].1),
                format!("final ratios {}", list(&f)),
            )
        },
    },
    Claim {
        id: "5.5",
        figure: "fig5",
        quote: "The highest stresses are in the thinnest window between different bubbles, which is the window between two large bubbles.",
        test: "β = 1/2 and 4/5: at the snapshot (t = 0.1, 0.25, 0.5, 1, 10) of largest stress, the two interfaces nearest the maximum of λ_max − λ_min are those of two large bubbles (2 and its neighbour 2′)",
        note: "",
        evaluate: |r| stress_window(r, "fig5", ["2", "2′"]),
    },
    Claim {
        id: "7.1",
        figure: "fig7",
        quote: "in the second phase of the expansion, when the polymer stresses build up, the gas pressures in the bubbles in viscoelastic fluids become larger than those in the Newtonian fluid (lower curves: Newtonian; middle: β = 1/2; upper: β = 4/5)",
        test: "P_g of both bubbles at t = 0.5, 1 and 2: β = 4/5 > β = 1/2 > β = 0",
        note: "Which phase a given time belongs to differs between the fluids; the test takes fixed times in the range the paper's Fig. 7 shows. Where an ordering fails it is early, while the Newtonian bubbles are still growing fast (see the numbers).",
        evaluate: |r| {
            let mut ok = 0;
            let mut n = 0;
            let mut parts = vec![];
            for col in ["pg_1", "pg_2"] {
                let cs = curves(r, "fig7", col)?;
                for t in [0.5, 1.0, 2.0] {
                    let v: Vec<f64> = cs.iter().map(|(_, c)| c.at(t)).collect();
                    let rev: Vec<f64> = v.iter().rev().copied().collect();
                    n += 1;
                    if decreasing(&rev) {
                        ok += 1;
                    }
                    parts.push(format!(
                        "{col} at t = {t}: {}",
                        v.iter().map(|x| sig(*x)).collect::<Vec<_>>().join(" < ")
                    ));
                }
            }
            eval(Verdict::of_count(ok, n), parts.join("; "))
        },
    },
    Claim {
        id: "7.2",
        figure: "fig7",
        quote: "As the gas supply runs down, towards the end of the expansion, Henry's law guarantees that the gas pressure in the two bubbles will be the same.",
        test: "|P_g1 − P_g2| at t = 10 below 1 % of the peak P_g difference over the run, for every β",
        note: "",
        evaluate: |r| {
            let p1 = curves(r, "fig7", "pg_1")?;
            let p2 = curves(r, "fig7", "pg_2")?;
            let mut ok = 0;
            let mut parts = vec![];
            for ((l, a), (_, b)) in p1.iter().zip(&p2) {
                let d = a.zip_with(b, |x, y| (x - y).abs());
                let (tp, peak) = d.max();
                if d.last() < 0.01 * peak {
                    ok += 1;
                }
                parts.push(format!(
                    "{l}: |ΔP_g| = {} at t = 10 (peak {} at t = {})",
                    sig(d.last()),
                    sig(peak),
                    sig(tp)
                ));
            }
            eval(Verdict::of_count(ok, p1.len()), parts.join("; "))
        },
    },
    Claim {
        id: "8.1",
        figure: "fig8",
        quote: "Here, as for the Newtonian case of figure 3, initially the bubble distribution narrows as the smaller bubbles, being more frequent, are resisted by less fluid.",
        test: "for every β the ratio at t = 0.1 is below 4; reported: the maximum over 0 < t ≤ 0.1",
        note: "As in Fig. 3 (claim 3.1): see there for the very first instants.",
        evaluate: |r| early_fall(r, "fig8"),
    },
    Claim {
        id: "8.2",
        figure: "fig8",
        quote: "In this early stage, the effective viscosity is μ rather than the zero-shear-rate viscosity μ + Gτ, so the growth (and the reduction in bubble area ratio) is faster for the viscoelastic fluids",
        test: "at t = 0.1: ratio β = 4/5 < β = 1/2 < β = 0, and gas area β = 4/5 > 1/2 > 0",
        note: "",
        evaluate: |r| {
            let ratio: Vec<(String, f64)> = curves(r, "fig8", "area_ratio")?
                .into_iter()
                .map(|(l, c)| (l, c.at(0.1)))
                .collect();
            let gas: Vec<(String, f64)> = curves(r, "fig8", "gas_area")?
                .into_iter()
                .map(|(l, c)| (l, c.at(0.1)))
                .collect();
            let rv: Vec<f64> = ratio.iter().map(|p| p.1).collect();
            let gv: Vec<f64> = gas.iter().rev().map(|p| p.1).collect();
            let ok = usize::from(decreasing(&rv)) + usize::from(decreasing(&gv));
            eval(
                Verdict::of_count(ok, 2),
                format!("at t = 0.1, ratio {}; gas area {}", list(&ratio), list(&gas)),
            )
        },
    },
    Claim {
        id: "8.3",
        figure: "fig8",
        quote: "each small bubble is now trapped between three large bubbles ..., and the effect of these large stresses is to limit the growth of the small bubble, widening the area distribution",
        test: "for β = 1/2 and 4/5 the ratio has an interior minimum and is higher at t = 10",
        note: "",
        evaluate: |r| {
            each_viscoelastic(r, "fig8", "area_ratio", |c| {
                let (tn, n) = c.min();
                (
                    tn < 10.0 && c.last() > n,
                    format!("minimum {} at t = {}, {} at t = 10", sig(n), sig(tn), sig(c.last())),
                )
            })
        },
    },
    Claim {
        id: "8.4",
        figure: "fig8",
        quote: "In figure 8, we see that the initial Newtonian expansion dominates for these parameter values, resulting in an area distribution which is narrower for viscoelastic fluids than for a Newtonian fluid.",
        test: "final ratio (t = 10): β = 1/2 and β = 4/5 both below β = 0",
        note: "",
        evaluate: |r| {
            let f = finals(r, "fig8", "area_ratio")?;
            eval(
                Verdict::of(f[1].1 < f[0].1 && f[2].1 < f[0].1),
                format!("final ratios {}", list(&f)),
            )
        },
    },
    Claim {
        id: "8.5",
        figure: "fig8",
        quote: "Once elastic stresses become important at later times, the highest stresses are again between the large bubbles.",
        test: "β = 1/2 and 4/5: at the snapshot of largest stress, the two interfaces nearest the maximum are those of two large bubbles (1 and its neighbour 1′)",
        note: "In 1L:2S no two large bubbles share a film: the centres of 1 and 1′ are d√3 apart and the small bubbles 2 and 2′ sit between them, at the corner A. Each large bubble's nearest neighbours are six small ones, so the thinnest, most stretched films are those between the large bubble and the small ones (see the Fig. 12 maps, and `data/snapshots.csv` of Figs 11 and 12). The statement can only hold if \"between the large bubbles\" means the films around them.",
        evaluate: |r| stress_window(r, "fig8", ["1", "1′"]),
    },
    Claim {
        id: "10.1",
        figure: "fig10",
        quote: "Now the early-time behaviour of the three systems is the same",
        test: "largest relative difference between the three ratio curves over t ≤ 0.02 below 10⁻³",
        note: "With the same solvent viscosity, De/(1 − β) = 9 for all three, so the t = 0 flow is identical (docs/model.md §7.1: it scales as 1/(1 − β)).",
        evaluate: |r| {
            let cs = curves(r, "fig10", "area_ratio")?;
            let base = &cs[0].1;
            let mut worst: f64 = 0.0;
            for (_, c) in &cs[1..] {
                let d = base.window(0.0, 0.02).zip_with(c, |a, b| ((a - b) / a).abs());
                worst = worst.max(d.max().1);
            }
            let at: Vec<(String, f64)> = cs.iter().map(|(l, c)| (l.clone(), c.at(0.02))).collect();
            eval(
                Verdict::of(worst < 1e-3),
                format!(
                    "max relative difference {}; ratio at t = 0.02: {}",
                    sig(worst),
                    list(&at)
                ),
            )
        },
    },
    Claim {
        id: "10.2",
        figure: "fig10",
        quote: "if the solvent viscosity μ is the same for the three fluids, the rôle of the second phase of the expansion, in which the growth of the small bubble is restricted and the size distribution widens, becomes more apparent ... the effect of viscoelasticity is to widen the bubble size distribution",
        test: "final ratio (t = 30): (β, De) = (4/5, 1.8) > (1/2, 4.5) > (0, 9)",
        note: "",
        evaluate: |r| {
            let f = finals(r, "fig10", "area_ratio")?;
            let v: Vec<f64> = f.iter().rev().map(|x| x.1).collect();
            eval(Verdict::of(decreasing(&v)), format!("final ratios {}", list(&f)))
        },
    },
    Claim {
        id: "10.3",
        figure: "fig10",
        quote: "In both of these configurations, the expansion in the viscous phase is much faster than for low diffusivity, resulting in higher polymer stresses.",
        test: "peak of the largest eigenvalue difference of A, β = 1/2, De = 9: N = 10 (Figs 5 and 8) above N = 0.1 (Fig. 4)",
        note: "",
        evaluate: |r| {
            let slow = r.curve("fig4", "beta=0.5", "max_eig_diff")?.max().1;
            let fast_2l1s = r.curve("fig5", "beta=0.5", "max_eig_diff")?.max().1;
            let fast_1l2s = r.curve("fig8", "beta=0.5", "max_eig_diff")?.max().1;
            eval(
                Verdict::of_count(usize::from(fast_2l1s > slow) + usize::from(fast_1l2s > slow), 2),
                format!(
                    "peak λ_max − λ_min: N = 0.1 (2L:1S) {}; N = 10: 2L:1S {}, 1L:2S {}",
                    sig(slow),
                    sig(fast_2l1s),
                    sig(fast_1l2s)
                ),
            )
        },
    },
    Claim {
        id: "10.4",
        figure: "fig10",
        quote: "The windows between neighbouring large bubbles are thinner, and those between large and small bubbles are thicker, than in the low-diffusion case.",
        test: "2L:1S, β = 1/2, final state (the only configuration with a low-diffusion run, Fig. 4): the film between the large bubbles 2 and 2′ thinner, and the film between bubbles 1 and 2 thicker, at N = 10 (Fig. 5) than at N = 0.1 (Fig. 4)",
        note: "",
        evaluate: |r| {
            let slow = snapshots(r, "fig4", "beta=0.5")?;
            let fast = snapshots(r, "fig5", "beta=0.5")?;
            let (a, b) = (&slow[slow.len() - 1], &fast[fast.len() - 1]);
            let ok = usize::from(b.film_22 < a.film_22) + usize::from(b.film_12 > a.film_12);
            eval(
                Verdict::of_count(ok, 2),
                format!(
                    "film 2–2′: {} at N = 10, {} at N = 0.1; film 1–2: {} at N = 10, {} at N = 0.1",
                    sig(b.film_22),
                    sig(a.film_22),
                    sig(b.film_12),
                    sig(a.film_12)
                ),
            )
        },
    },
    Claim {
        id: "10.5",
        figure: "fig10",
        quote: "(Conclusions) If the small bubble is more frequent than the large, each small bubble becomes \"trapped\" in a triangular region between three large bubbles and its growth is inhibited; on the other hand if the large bubble is the more frequent, the large bubbles inhibit one another's growth and the stresses in the borders between them draw fluid away from the small bubble, enhancing its growth.",
        test: "final area of the small bubble against the Newtonian run: smaller for β = 1/2 and 4/5 in 1L:2S with the same solvent viscosity (Fig. 10), larger for β = 1/2 and 4/5 in 2L:1S (Fig. 5)",
        note: "At the same De (Fig. 8) the small bubble of 1L:2S ends larger in the viscoelastic fluids: the faster early growth of the lower solvent viscosity outweighs the trapping (statement 8.4); the numbers are given for comparison.",
        evaluate: |r| {
            let small_1l2s = finals(r, "fig10", "area_2")?;
            let small_2l1s = finals(r, "fig5", "area_1")?;
            let small_fig8 = finals(r, "fig8", "area_2")?;
            let ok = usize::from(small_1l2s[1].1 < small_1l2s[0].1 && small_1l2s[2].1 < small_1l2s[0].1)
                + usize::from(small_2l1s[1].1 > small_2l1s[0].1 && small_2l1s[2].1 > small_2l1s[0].1);
            eval(
                Verdict::of_count(ok, 2),
                format!(
                    "small bubble at the end, 1L:2S same μ (Fig. 10): {}; 2L:1S (Fig. 5): {}; 1L:2S same De (Fig. 8): {}",
                    list(&small_1l2s),
                    list(&small_2l1s),
                    list(&small_fig8)
                ),
            )
        },
    },
    Claim {
        id: "11.1",
        figure: "fig11",
        quote: "In either configuration the majority bubble is pulled into a triangular shape.",
        test: "2L:1S (the large bubble 2 is the majority): the triangular mode of bubble 2 at the final snapshot, |ε₃| > 0.05",
        note: "ε₃ > 0 points the corners at the bubble-1 neighbours, ε₃ < 0 at the bubble-2 neighbours (src/paper/snapshots.rs).",
        evaluate: |r| triangular(r, "fig11"),
    },
    Claim {
        id: "12.1",
        figure: "fig12",
        quote: "In either configuration the majority bubble is pulled into a triangular shape.",
        test: "1L:2S (the small bubble 2 is the majority): the triangular mode of bubble 2 at the final snapshot, |ε₃| > 0.05",
        note: "",
        evaluate: |r| triangular(r, "fig12"),
    },
    Claim {
        id: "13.1",
        figure: "fig13",
        quote: "Newtonian liquid, β = 0, De = 9 (here the final volume ratio equals the initial volume ratio)",
        test: "β = 0: |(v2/v1)/(v2⁰/v1⁰) − 1| < 10⁻⁶ for every initial ratio",
        note: "",
        evaluate: |r| {
            let case = r.case("fig13")?;
            let mut worst: f64 = 0.0;
            let mut n = 0;
            for m in case.members.iter().filter(|m| m.label.starts_with("beta=0_")) {
                worst = worst.max((r.final_value("fig13", &m.label, "rel_ratio_2")? - 1.0).abs());
                n += 1;
            }
            eval(
                Verdict::of(n > 0 && worst < 1e-6),
                format!("{n} initial ratios, max |q − 1| = {}", sig(worst)),
            )
        },
    },
    Claim {
        id: "13.4",
        figure: "fig13",
        quote: "In a viscoelastic liquid the increasing polymer stretch difference reduces the growth rate from that of a Newtonian fluid of equal solvent viscosity.",
        test: "v2⁰/v1⁰ = 1/2, the model as specified: the volume of bubble 1 at t = 0.5 and t = 2 is smaller for β = 5/6 and 10/11 than for β = 0 (all three have the same solvent viscosity, so the same rate at t = 0⁺)",
        note: "",
        evaluate: |r| {
            let case = r.case("fig13")?;
            let mut parts = vec![];
            let mut sizes: Vec<Vec<f64>> = vec![];
            for beta in [0.0, 5.0 / 6.0, 10.0 / 11.0] {
                let m = case
                    .members
                    .iter()
                    .find(|m| {
                        (m.number("fluid.beta") - beta).abs() < 1e-9
                            && (m.number("bubbles.volumes[1]") - 0.5).abs() < 1e-9
                    })
                    .ok_or_else(|| format!("fig13 has no member with beta = {beta} and volumes[1] = 0.5"))?;
                let c = r.curve("fig13", &m.label, "size_1")?;
                let v = vec![c.at(0.5), c.at(2.0)];
                parts.push(format!(
                    "{}: v1 = {} at t = 0.5, {} at t = 2",
                    m.label,
                    sig(v[0]),
                    sig(v[1])
                ));
                sizes.push(v);
            }
            let ok = (1..3)
                .filter(|&k| sizes[k][0] < sizes[0][0] && sizes[k][1] < sizes[0][1])
                .count();
            eval(Verdict::of_count(ok, 2), parts.join("; "))
        },
    },
    Claim {
        id: "13.2",
        figure: "fig13",
        quote: "We see that viscoelasticity widens the distribution of bubble sizes compared to a Newtonian liquid, with the widening effect more dramatic for more extreme initial bubble volume ratios.",
        test: "the model as specified (eqs 26, 33–35, unbounded fluid): for β = 5/6 and 10/11, q = (v2/v1)/(v2⁰/v1⁰) at t = 400 below 1 for every v2⁰/v1⁰ < 1, and smaller for smaller v2⁰/v1⁰",
        note: "For Γ = ∞ the model of §4 is invariant under scaling of the bubble volumes (the stress integral over the unbounded fluid does not depend on the bubble size), so q = 1 for every fluid: the widening cannot follow from the equations as printed. docs/fig13.md shows it and the study in claim 13.3.",
        evaluate: |r| fig13_widening(r, "fig13"),
    },
    Claim {
        id: "13.3",
        figure: "fig13",
        quote: "(the same statement, for the study) viscoelasticity widens the distribution ..., more dramatic for more extreme initial bubble volume ratios",
        test: "the study with the polymer stress integral truncated at fluid volume X = 10 around each bubble (fig13_truncated.toml): q < 1 for β = 5/6 and 10/11 and every v2⁰/v1⁰ < 1, smaller for smaller v2⁰/v1⁰",
        note: "A finite Lagrangian grid of fixed extent computes this; it is the one reading of the paper's numerics under which its Fig. 13 follows (docs/fig13.md).",
        evaluate: |r| fig13_widening(r, "fig13_truncated"),
    },
    Claim {
        id: "14.1",
        figure: "fig14",
        quote: "In the former partitioning [fluid split in proportion to the initial bubble areas], the problem is self-similar and so the bubble area ratio does not change with time.",
        test: "circles split by area, both configurations: largest relative change of a1/a2 over 0 ≤ t ≤ 4 below 10⁻⁹",
        note: "",
        evaluate: |r| {
            let case = r.case("fig14_circles")?;
            let mut worst: f64 = 0.0;
            for m in case.members.iter().filter(|m| m.label.ends_with("partition=area")) {
                let a = r.curve("fig14_circles", &m.label, "size_1")?;
                let b = r.curve("fig14_circles", &m.label, "size_2")?;
                let q = a.zip_with(&b, |x, y| x / y);
                let q0 = q.first();
                worst = worst.max(q.v.iter().map(|v| (v / q0 - 1.0).abs()).fold(0.0, f64::max));
            }
            eval(
                Verdict::of(worst < 1e-9),
                format!("max relative change of the ratio {}", sig(worst)),
            )
        },
    },
    Claim {
        id: "14.2",
        figure: "fig14",
        quote: "partitioning by bubble area gives the nearer prediction",
        test: "final areas (t = 4) of both bubbles in both configurations (2L:1S at d = √13.5): |hex − circles by area| < |hex − circles by circumference|",
        note: "Bubble by bubble: where the split by circumference comes nearer it is for the small bubble of the 2L:1S configuration, whose final area the split by area overestimates by more than the split by circumference underestimates it (numbers above).",
        evaluate: |r| fig14_compare(r, "fig14_circles", 13.5f64.sqrt(), false),
    },
    Claim {
        id: "14.3",
        figure: "fig14",
        quote: "the true result for the final bubble areas lies between our two approximations",
        test: "final areas (t = 4) of both bubbles in both configurations (2L:1S at d = √13.5): the hex value lies between the two circles values",
        note: "",
        evaluate: |r| fig14_compare(r, "fig14_circles", 13.5f64.sqrt(), true),
    },
    Claim {
        id: "14.4",
        figure: "fig14",
        quote: "(14.2 and 14.3 at the caption's spacing √15 for the 2L:1S configuration)",
        test: "as 14.2 and 14.3 with 2L:1S at d = √15 (the gas fraction is then π/(10√3), not π/(9√3))",
        note: "The caption's √15 does not keep the gas fraction (docs/model.md §3.5); both spacings are run, √13.5 is the one drawn first.",
        evaluate: |r| {
            let a = fig14_compare(r, "fig14_circles_sqrt15", 15f64.sqrt(), false)?;
            let b = fig14_compare(r, "fig14_circles_sqrt15", 15f64.sqrt(), true)?;
            let v = match (a.verdict, b.verdict) {
                (Verdict::Holds, Verdict::Holds) => Verdict::Holds,
                (Verdict::Contradicted, Verdict::Contradicted) => Verdict::Contradicted,
                _ => Verdict::Partly,
            };
            eval(v, format!("nearer: {}; between: {}", a.computed, b.computed))
        },
    },
];

/// Claims 13.2 and 13.3: q < 1 for the viscoelastic fluids, decreasing towards small ratios.
fn fig13_widening(r: &Results<'_>, stem: &str) -> Lookup<Evaluation> {
    let case = r.case(stem)?;
    let mut parts = vec![];
    let mut ok = 0;
    let mut fluids = 0;
    for prefix in ["beta=0.8333", "beta=0.9091"] {
        let mut pts: Vec<(f64, f64)> = vec![];
        for m in case.members.iter().filter(|m| m.label.starts_with(prefix)) {
            let x = m.number("bubbles.volumes[1]");
            pts.push((x, r.final_value(stem, &m.label, "rel_ratio_2")?));
        }
        if pts.is_empty() {
            return Err(format!("`{stem}` has no member `{prefix}...`"));
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        fluids += 1;
        // Equal bubbles (v2⁰/v1⁰ = 1) keep q = 1 by symmetry: the test is on the others.
        let below = pts.iter().filter(|p| p.0 < 1.0 - 1e-9).all(|p| p.1 < 1.0 - 1e-6);
        let monotone = pts.windows(2).all(|w| w[0].1 < w[1].1 + 1e-12);
        if below && monotone {
            ok += 1;
        }
        let (first, last) = (pts[0], pts[pts.len() - 1]);
        parts.push(format!(
            "{prefix}: q = {} at v2⁰/v1⁰ = {}, q = {} at {}",
            sig(first.1),
            sig(first.0),
            sig(last.1),
            sig(last.0)
        ));
    }
    eval(Verdict::of_count(ok, fluids), parts.join("; "))
}

/// Claims 14.2 (`between = false`) and 14.3 (`between = true`).
fn fig14_compare(r: &Results<'_>, circles: &str, spacing: f64, between: bool) -> Lookup<Evaluation> {
    let hex = r.case("fig14_hex")?;
    let circ = r.case(circles)?;
    let spacing_of = |m: &CaseMember| m.number("bubbles.spacing");
    let lattice_of = |m: &CaseMember| m.text("bubbles.lattice");
    let mut ok = 0;
    let mut n = 0;
    let mut parts = vec![];
    for lattice in ["1L2S", "2L1S"] {
        let d = if lattice == "1L2S" { 3.0 } else { spacing };
        let hm = hex
            .members
            .iter()
            .find(|m| lattice_of(m) == lattice && (spacing_of(m) - d).abs() < 1e-9)
            .ok_or_else(|| format!("fig14_hex has no {lattice} member at d = {d}"))?;
        let find = |partition: &str| {
            circ.members
                .iter()
                .find(|m| {
                    m.label.ends_with(&format!("partition={partition}"))
                        && lattice_of(m) == lattice
                        && (spacing_of(m) - d).abs() < 1e-9
                })
                .ok_or_else(|| format!("{circles} has no {lattice} {partition} member"))
        };
        let (ma, mc) = (find("area")?, find("circumference")?);
        for k in ["1", "2"] {
            let h = r.final_value("fig14_hex", &hm.label, &format!("area_{k}"))?;
            let a = r.final_value(circles, &ma.label, &format!("size_{k}"))?;
            let c = r.final_value(circles, &mc.label, &format!("size_{k}"))?;
            n += 1;
            let pass = if between {
                h >= a.min(c) && h <= a.max(c)
            } else {
                (h - a).abs() < (h - c).abs()
            };
            ok += usize::from(pass);
            parts.push(format!(
                "{lattice} bubble {k}: hex {}, by area {}, by circumference {}",
                sig(h),
                sig(a),
                sig(c)
            ));
        }
    }
    eval(Verdict::of_count(ok, n), parts.join("; "))
}

/// The evaluated claims of a reproduction as stored in its `claims.json`, so that
/// another reproduction (another resolution) can be compared with it.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stored {
    /// The resolution overrides the reproduction was made with.
    pub resolution: super::plan::HexResolution,
    /// One entry per evaluated claim.
    pub claims: Vec<StoredClaim>,
}

/// One claim's evaluation in `claims.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StoredClaim {
    /// The claim's id.
    pub id: String,
    /// `holds`, `partly`, `contradicted` or `not evaluated`.
    pub verdict: String,
    /// The numbers, or why it could not be evaluated.
    pub computed: String,
}

/// The file name of [`Stored`] in an output directory.
pub const CLAIMS_FILE: &str = "claims.json";

impl Stored {
    /// From evaluations.
    pub fn new(resolution: super::plan::HexResolution, evaluated: &[(&Claim, Lookup<Evaluation>)]) -> Self {
        let claims = evaluated
            .iter()
            .map(|(c, e)| {
                let (verdict, computed) = match e {
                    Ok(e) => (e.verdict.word().to_string(), e.computed.clone()),
                    Err(why) => ("not evaluated".to_string(), why.clone()),
                };
                StoredClaim {
                    id: c.id.to_string(),
                    verdict,
                    computed,
                }
            })
            .collect();
        Self { resolution, claims }
    }

    /// Write `dir/claims.json`.
    pub fn write(&self, dir: &std::path::Path) -> Result<(), crate::io::output::OutputError> {
        let path = dir.join(CLAIMS_FILE);
        crate::io::output::write_json(&path, self).map_err(crate::io::output::OutputError::at(&path))
    }

    /// Read `dir/claims.json`.
    pub fn read(dir: &std::path::Path) -> Result<Self, String> {
        let path = dir.join(CLAIMS_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The entry of claim `id`.
    pub fn get(&self, id: &str) -> Option<&StoredClaim> {
        self.claims.iter().find(|c| c.id == id)
    }
}

/// Each claim of the figures in `figures` (ids), with its evaluation or why it could not be made.
pub fn evaluate<'a>(results: &Results<'_>, figures: &[&str]) -> Vec<(&'a Claim, Lookup<Evaluation>)> {
    CLAIMS
        .iter()
        .filter(|c| figures.contains(&c.figure))
        .map(|c| (c, (c.evaluate)(results)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::case::CaseFile;
    use crate::model::{ModelError, Observer, RunOutcome, RunStatus};
    use crate::paper::execute::{Silent, execute};
    use crate::paper::plan::Plan;

    #[test]
    fn ids_are_unique_and_figures_exist() {
        let mut ids: Vec<&str> = CLAIMS.iter().map(|c| c.id).collect();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), CLAIMS.len());
        for c in CLAIMS {
            assert!(super::super::plan::figure(c.figure).is_some(), "{}", c.id);
            assert!(
                c.id.starts_with(&c.figure[3..]),
                "{} is not numbered by its figure",
                c.id
            );
        }
    }

    #[test]
    fn four_significant_digits() {
        assert_eq!(sig(3.99201), "3.992");
        assert_eq!(sig(12.3771), "12.38");
        assert_eq!(sig(0.0123456), "0.01235");
        assert_eq!(sig(1.5e-12), "1.500e-12");
        assert_eq!(sig(-2.0), "-2.000");
    }

    /// A stand-in for the hex model: the area ratio is 4 (1 + s (N/10) t/(1 + t)), so it
    /// rises (s > 0) or falls (s < 0) from 4, more for larger N.
    fn fake_ratio(
        s: f64,
    ) -> impl Fn(&CaseFile, &mut dyn Observer, Option<crate::case::Resume>) -> Result<RunOutcome, ModelError> + Sync
    {
        move |case: &CaseFile, o: &mut dyn Observer, _: Option<crate::case::Resume>| {
            let columns = vec!["area_ratio".to_string()];
            o.start(&columns)?;
            let n = case.groups.n;
            let times = case.numerics.sampling.times(case.numerics.t_end);
            let ratio = |t: f64| 4.0 * (1.0 + s * (n / 10.0) * t / (1.0 + t));
            for &t in &times {
                o.sample(t, &[ratio(t)])?;
            }
            let t_final = *times.last().unwrap_or(&0.0);
            Ok(RunOutcome {
                size_label: "area".into(),
                columns,
                t_final,
                final_values: vec![ratio(t_final)],
                invariants: vec![],
                events: vec![],
                solver: Default::default(),
                status: RunStatus::Completed,
            })
        }
    }

    /// Claims 2.1 and 2.2 on a made-up fig. 2: they hold when the ratio rises with N,
    /// and are contradicted when it falls: the verdict comes from the numbers.
    #[test]
    fn a_claim_follows_the_numbers_both_ways() {
        let cases = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/paper");
        let fig2 = crate::paper::plan::figure("fig2").unwrap();
        let plan = Plan::load(&cases, &[fig2]).unwrap();
        for (s, expected) in [(0.1, Verdict::Holds), (-0.1, Verdict::Contradicted)] {
            let out = crate::io::output::tests::temp_dir("claims-fake");
            let runner = fake_ratio(s);
            let executed = execute(&plan, &out, &[], &runner, &Silent).unwrap();
            let results = Results {
                plan: &plan,
                executed: &executed,
            };
            for (claim, e) in evaluate(&results, &["fig2"]).iter().filter(|(c, _)| c.id != "2.3") {
                let e = e.as_ref().unwrap_or_else(|why| panic!("{}: {why}", claim.id));
                assert_eq!(e.verdict, expected, "{} with s = {s}: {}", claim.id, e.computed);
            }
            let _ = std::fs::remove_dir_all(&out);
        }
    }

    /// A run that fails leaves its statements "not evaluated", naming the run, instead
    /// of a verdict on partial data.
    #[test]
    fn failed_runs_leave_their_statements_unevaluated() {
        let cases = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/paper");
        let fig2 = crate::paper::plan::figure("fig2").unwrap();
        let plan = Plan::load(&cases, &[fig2]).unwrap();
        let out = crate::io::output::tests::temp_dir("claims-failed");
        let failing = |case: &CaseFile, o: &mut dyn Observer, _: Option<crate::case::Resume>| {
            let mut outcome = fake_ratio(0.1)(case, o, None)?;
            outcome.status = RunStatus::Failed {
                t: outcome.t_final,
                message: "A is not positive definite".into(),
            };
            Ok(outcome)
        };
        let executed = execute(&plan, &out, &[], &failing, &Silent).unwrap();
        let results = Results {
            plan: &plan,
            executed: &executed,
        };
        for (claim, e) in evaluate(&results, &["fig2"]) {
            let why = e.expect_err(claim.id);
            assert!(
                why.contains("did not complete") && why.contains("positive definite"),
                "{why}"
            );
        }
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn verdicts_count() {
        assert_eq!(Verdict::of_count(3, 3), Verdict::Holds);
        assert_eq!(Verdict::of_count(1, 3), Verdict::Partly);
        assert_eq!(Verdict::of_count(0, 3), Verdict::Contradicted);
    }
}
