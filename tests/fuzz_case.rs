//! Property-based fuzzing of the case parser and validator: random and mutated case
//! files never panic, and every case that parses (that `check` accepts) either runs
//! its first step or was refused by its size estimate before it allocated.

use foamgrowth::io::{Input, parse_input};
use foamgrowth::model::Collect;
use proptest::prelude::*;

/// The seeds the mutations start from: every model, a sweep, physical input.
const SEEDS: &[&str] = &[
    "model = \"spheres\"\n[fluid]\nDe = 1.5\nbeta = 0.5\nGamma = 20\n[bubbles]\nradii = [1.0, 0.6]\nreservoir = 20\n[numerics]\nt_end = 1\n",
    "model = \"circles\"\n[fluid]\nDe = 9\n[bubbles]\nlattice = \"1L2S\"\nspacing = 3\npartition = \"area\"\n[numerics]\nt_end = 1\n",
    "model = \"shell\"\n[fluid]\nN = 2\nbeta = 0.5\n[bubbles]\nradius = 1\nfluid_size = 10\n[numerics]\nt_end = 1\ncells = 16\n",
    "model = \"hex\"\n[fluid]\nDe = 9\nbeta = 0.5\nN = 10\n[bubbles]\nlattice = \"2L1S\"\n[numerics]\nh = 0.2\nt_end = 0.01\n",
    "model = \"spheres\"\n[physical]\nG = 1e5\ntau = 2\n[bubbles]\nvolumes = [1, 0.5]\nreservoir = 5\n[sweep]\n\"fluid.beta\" = [0.0, 0.5]\n",
    "model = \"shell\"\n[fluid]\nN = 2\nmodel = \"fene_p\"\nL2 = 10\nmodes = [{ beta = 0.3, ratio = 1 }, { beta = 0.2, ratio = 0.1 }]\n[bubbles]\ngeometry = \"circle\"\nradius = 1\nfluid_size = 10\n[numerics]\nt_end = 1\ncells = 16\n",
    "model = \"circles\"\n[fluid]\nDe = 9\nmodel = \"giesekus\"\nalpha = 0.3\nbeta = 0.5\n[bubbles]\nlattice = \"1L2S\"\nspacing = 3\n[numerics]\nt_end = 1\n",
];

/// Replacement values a mutation may put in place of a number.
const VALUES: &[&str] = &[
    "0",
    "-1",
    "1e-300",
    "1e300",
    "nan",
    "inf",
    "-inf",
    "\"inf\"",
    "1e-6",
    "3",
    "0.5",
    "1000000",
    "\"x\"",
    "[]",
    "[1, 2, 3]",
    "{}",
    "true",
    "99999999999999999999",
];

/// A mutated seed: some numbers replaced, some lines dropped or duplicated, some bytes garbled.
fn mutated() -> impl Strategy<Value = String> {
    (
        0..SEEDS.len(),
        proptest::collection::vec((any::<usize>(), 0..VALUES.len()), 0..4),
        proptest::collection::vec(any::<usize>(), 0..2),
        proptest::collection::vec((any::<usize>(), any::<u8>()), 0..2),
    )
        .prop_map(|(seed, swaps, drops, bytes)| {
            let mut lines: Vec<String> = SEEDS[seed].lines().map(String::from).collect();
            for (at, v) in swaps {
                let i = at % lines.len();
                if let Some((key, _)) = lines[i].split_once(" = ") {
                    lines[i] = format!("{key} = {}", VALUES[v]);
                }
            }
            for d in drops {
                let i = d % lines.len();
                if d % 2 == 0 {
                    lines.remove(i);
                } else {
                    let l = lines[i].clone();
                    lines.insert(i, l);
                }
                if lines.is_empty() {
                    break;
                }
            }
            let mut bytes_of: Vec<u8> = lines.join("\n").into_bytes();
            for (at, b) in bytes {
                if !bytes_of.is_empty() {
                    let i = at % bytes_of.len();
                    bytes_of[i] = b;
                }
            }
            String::from_utf8_lossy(&bytes_of).into_owned()
        })
}

/// Run an accepted case for at most one step: it must not panic, and it runs (a step, or
/// a diagnostic), since the size estimate already refused what could not.
fn first_step(case: &foamgrowth::io::CaseFile) {
    let mut numerics = case.numerics.clone();
    numerics.max_steps = 1;
    let out = case.case.run(&numerics, &mut Collect::default());
    // Refusals are errors naming a field; a run returns an outcome. Neither panics.
    if let Err(e) = out {
        assert!(!e.to_string().is_empty());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_text_never_panics(text in "\\PC{0,200}") {
        let _ = parse_input(&text);
    }

    #[test]
    fn mutated_cases_parse_or_refuse_and_accepted_ones_run(text in mutated()) {
        match parse_input(&text) {
            Err(e) => prop_assert!(!e.to_string().is_empty()),
            Ok(Input::Single(c)) => first_step(&c),
            Ok(Input::Sweep(s)) => {
                if let Some(m) = s.members.first() {
                    first_step(&m.case);
                }
            }
        }
    }
}
