"""Shared cases and helpers of the Python tests: one short case of each model, and the
foamgrowth command line to compare with (FOAMGROWTH_BIN, default target/release/foamgrowth)."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

SPHERES = {
    "model": "spheres",
    "fluid": {"De": 1.5},
    "bubbles": {"radii": [1.0, 0.6], "reservoir": 20},
    "numerics": {"t_end": 10},
}
CIRCLES = {
    "model": "circles",
    "fluid": {"De": 9.0, "beta": 0.0, "Phi": 0.32},
    "bubbles": {"lattice": "1L2S", "spacing": 3.0, "partition": "area"},
    "numerics": {"cells": 32, "t_end": 2.0},
}
SHELL = {
    "model": "shell",
    "fluid": {"De": 4.5, "beta": 0.5, "N": 1.0},
    "bubbles": {"geometry": "sphere", "radius": 1.0, "fluid_size": 10.0},
    "numerics": {"cells": 32, "t_end": 5.0},
}
HEX = {
    "model": "hex",
    "fluid": {"De": 9.0, "beta": 0.5, "N": 10.0, "Phi": 0.32},
    "bubbles": {"lattice": "2L1S", "spacing": 3.0},
    "numerics": {"h": 0.16, "t_end": 0.3, "sampling": {"kind": "linear", "n": 6}, "profile_times": [0.1]},
}
MODELS = {"spheres": SPHERES, "circles": CIRCLES, "shell": SHELL, "hex": HEX}


def foamgrowth_bin() -> str:
    b = os.environ.get("FOAMGROWTH_BIN", str(ROOT / "target" / "release" / "foamgrowth"))
    if not Path(b).is_file():
        pytest.fail(f"the foamgrowth binary `{b}` does not exist: build it (cargo build --release) or set FOAMGROWTH_BIN")
    return b


def cli(*args, cwd=None, check=True):
    """Run the command line; returns the CompletedProcess."""
    p = subprocess.run([foamgrowth_bin(), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"foamgrowth {' '.join(map(str, args))} exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    return p
