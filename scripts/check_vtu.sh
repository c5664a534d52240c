#!/usr/bin/env bash
# Make the default run if there is none (out/default, about 10 s), then open its last
# cell and foam frames with meshio (and VTK's reader when it installs) in
# target/venv-vtu: scripts/check_vtu.py, which sets that environment up itself.
set -euo pipefail
cd "$(dirname "$0")/.."
run=${1:-out/default}
if [ ! -f "$run/foam.pvd" ]; then
  cargo run --release --quiet -- run --out "$run" --quiet
fi
exec python3 scripts/check_vtu.py "$run"
