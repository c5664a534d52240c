#!/usr/bin/env bash
# The Python package's tests (python/tests, pytest) in a fresh virtual environment:
# target/py-venv is made anew, the pinned test dependencies (python/requirements-test.txt)
# are installed, then the package itself with `pip install .` (maturin builds the binding
# crate python/ into the same target directory as `cargo build --release`, so the
# foamgrowth library compiled by the Rust tests is reused). The tests compare with the
# command line target/release/foamgrowth (built here if missing). Called by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
export CARGO_TERM_COLOR=never
venv="$CARGO_TARGET_DIR/py-venv"
t0=$(date +%s)
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check -r python/requirements-test.txt
t1=$(date +%s)
echo "python_tests: venv and test dependencies: $((t1 - t0)) s"
# --no-build-isolation: build with the pinned maturin of the venv (on PATH for pip).
PATH="$venv/bin:$PATH" "$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation .
cargo build --release --quiet --bin foamgrowth
t2=$(date +%s)
echo "python_tests: pip install . (the binding crate): $((t2 - t1)) s"
FOAMGROWTH_BIN="$CARGO_TARGET_DIR/release/foamgrowth" "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests "$@"
t3=$(date +%s)
echo "python_tests: pytest: $((t3 - t2)) s; total $((t3 - t0)) s"
