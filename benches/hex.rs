//! The speed target for the hex model: the Fig. 5 run with β = 1/2 (2L:1S,
//! De = 9, N = 10, to t = 10, the end of growth) at the resolution shown in docs/hex.md
//! (h = 0.08, step tolerance 1e-3) in under 60 s on the 2-core machine. This is the
//! embedded default case. Where the time goes is printed by `foamgrowth run` in the
//! `cost` event of summary.json; see docs/benchmarks.md.

use foamgrowth::model::Collect;

fn main() {
    divan::main();
}

#[divan::bench(sample_count = 2, sample_size = 1)]
fn fig5_beta_half_to_the_end_of_growth(bencher: divan::Bencher) {
    let case = foamgrowth::io::parse_case(foamgrowth::io::DEFAULT_CASE).unwrap();
    bencher.bench(|| {
        let mut obs = Collect::default();
        let out = case.case.run(&case.numerics, &mut obs).unwrap();
        assert!(matches!(out.status, foamgrowth::model::RunStatus::Completed));
        out
    });
}
