#!/usr/bin/env bash
# Regenerate everything under docs/results/ (the outputs behind docs/*.md).
# Takes about 45 minutes on the 2-core machine (25 of them the hex resolution study).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
fg=target/release/foamgrowth
for c in fig13 fig13_truncated fig14_circles fig14_circles_sqrt15; do
  $fg run cases/paper/$c.toml --out docs/results/$c --quiet
done
for c in fig13_extent fig13_capillary; do
  $fg run cases/studies/$c.toml --out docs/results/$c --quiet
done
$fg run --out docs/results/default --quiet
cp docs/results/default/plot.png docs/images/default.png
$fg run cases/examples/two_spheres.toml --out docs/results/two_spheres --quiet
cp docs/results/two_spheres/profiles.png docs/images/default_profiles.png
# Every figure of the paper, the resolution study of its hex runs (docs/results/hex_study.md)
# and docs/reproduction.md with each statement's numbers at the study's other resolutions.
scripts/hex_study.sh
for k in h rtol; do
  $fg run cases/studies/fig5_beta05_refine_$k.toml --out docs/results/fig5_refine_$k --quiet
done
python3 scripts/hex_refinement.py > docs/results/fig5_refine.md
python3 scripts/hex_summary.py > docs/results/hex_runs.md
$fg fem-convergence --h 0.2,0.1,0.05,0.025,0.0125 --out docs/results/fem_convergence.md > /dev/null
$fg converge cases/studies/fig13_refine.toml --out docs/results/fig13_refine.md > /dev/null
$fg converge cases/studies/fig13_truncated_refine.toml --out docs/results/fig13_truncated_refine.md > /dev/null
$fg converge cases/studies/shell_boundary_layer.toml --quantity size_1 --cells 8,16,32,64,128,256 --out docs/results/shell_boundary_layer.md > /dev/null
$fg verify --out docs/results/verification.md > /dev/null
