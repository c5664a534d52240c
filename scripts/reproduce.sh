#!/usr/bin/env bash
# Regenerate everything under docs/results/ (the outputs behind docs/*.md).
# Takes about a minute on the 2-core machine.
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
cp docs/results/default/profiles.png docs/images/default_profiles.png
$fg converge cases/studies/fig13_refine.toml --out docs/results/fig13_refine.md > /dev/null
$fg converge cases/studies/fig13_truncated_refine.toml --out docs/results/fig13_truncated_refine.md > /dev/null
$fg converge cases/studies/shell_boundary_layer.toml --quantity size_1 --cells 8,16,32,64,128,256 --out docs/results/shell_boundary_layer.md > /dev/null
$fg verify --out docs/results/verification.md > /dev/null
