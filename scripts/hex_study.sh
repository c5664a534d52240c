#!/usr/bin/env bash
# Resolution study of every hex run of the paper (docs/hex.md, "Resolution study"): the
# shipped reproduction (docs/results/paper) and four more of the hex figures, with h halved
# and doubled and with rtol divided and multiplied by 3; then the table of
# docs/results/hex_study.md (scripts/hex_study.py). Finished runs are reused, so an
# interrupted study continues where it stopped. About 25 minutes on the 2-core machine,
# most of it the h = 0.04 level.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
fg=target/release/foamgrowth
hex_figures=2,3,4,5,7,8,10,11,12,14
r=docs/results
$fg paper --out $r/paper --quiet
$fg paper --out $r/paper_h0.16 --figures $hex_figures --hex-h 0.16 --quiet
$fg paper --out $r/paper_rtol3e-3 --figures $hex_figures --hex-rtol 3e-3 --quiet
$fg paper --out $r/paper_rtol3e-4 --figures $hex_figures --hex-rtol 3e-4 --quiet
$fg paper --out $r/paper_h0.04 --figures $hex_figures --hex-h 0.04 --quiet
python3 scripts/hex_study.py $r/paper $r/paper_h0.16 $r/paper_h0.04 $r/paper_rtol3e-3 $r/paper_rtol3e-4 \
  > $r/hex_study.md
# The reproduction's report, with each statement's numbers at the four other resolutions.
$fg paper --out $r/paper --compare $r/paper_h0.16 --compare $r/paper_h0.04 \
  --compare $r/paper_rtol3e-3 --compare $r/paper_rtol3e-4 --report docs/reproduction.md --quiet
