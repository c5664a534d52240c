//! Micro-benchmark of the exact Oldroyd-B update of A (eq 13 for a constant velocity
//! gradient) at the 4,600 material points of the default hex run: the closed form
//! `advance_sym2` against the bordered 4 × 4 matrix exponential `advance::<2>` (its test
//! oracle), at three step sizes. The velocity gradients are pseudo-random with rates from
//! 0.1 to 10 and a small trace, like those of the hex cell. Results in docs/benchmarks.md.

use foamgrowth::geom::sym2::Sym2;
use foamgrowth::physics::oldroyd_b::{advance, advance_sym2};

fn main() {
    divan::main();
}

/// Material points of the default run (h = 0.08: about 770 elements × 6 points).
const POINTS: usize = 4600;

/// Steps: early, typical and the longest the default run takes (dt_max = 0.1), and longer.
const STEPS: [f64; 3] = [0.005, 0.05, 0.5];

/// `(A, L)` at each point, deterministic.
fn points() -> Vec<(Sym2, [[f64; 2]; 2])> {
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..POINTS)
        .map(|_| {
            let rate = 10f64.powf(2.0 * next() - 1.0);
            let mut u = || rate * (2.0 * next() - 1.0);
            let (p, q, r, tr) = (u(), u(), u(), 0.01 * u());
            let a = [1.0 + 4.0 * next(), 2.0 * next() - 1.0, 1.0 + 4.0 * next()];
            let a = [a[0] + a[1].abs(), a[1], a[2] + a[1].abs()]; // diagonally dominant: SPD
            (a, [[tr + p, q], [r, tr - p]])
        })
        .collect()
}

#[divan::bench(args = STEPS)]
fn closed_form(bencher: divan::Bencher, dt: f64) {
    let pts = points();
    bencher.bench_local(|| {
        pts.iter()
            .map(|(a, l)| advance_sym2(divan::black_box(a), l, dt)[0])
            .sum::<f64>()
    });
}

#[divan::bench(args = STEPS, sample_count = 20)]
fn bordered_exponential(bencher: divan::Bencher, dt: f64) {
    let pts = points();
    bencher.bench_local(|| {
        pts.iter()
            .map(|(a, l)| advance::<2>(&[[a[0], a[1]], [a[1], a[2]]], divan::black_box(l), dt)[0][0])
            .sum::<f64>()
    });
}
