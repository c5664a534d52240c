#!/usr/bin/env python3
"""Open a hex run's ParaView frames with an independent reader and list what they hold.

Usage: python3 scripts/check_vtu.py [RUN_DIR]      (default: out/default)

Reads the last frame of RUN_DIR/fields.pvd (the unit cell) and of RUN_DIR/foam.pvd (the
foam patch) with meshio -- and, when it installs, VTK's own XML reader (the `vtk` wheel,
the reader ParaView uses) -- and prints the points, the cells by type and every point,
cell and field array with its minimum and maximum. Exits 1 if a frame cannot be read, if
the readers disagree, or if an expected array is missing.

The script sets up its own environment: on first use it creates the virtual environment
target/venv-vtu (next to the cargo build) with meshio and numpy, tries to add vtk, and
re-runs itself there. Make the run first with `cargo run --release -- run` (the embedded
default case, into out/default), or let scripts/check_vtu.sh do both.
"""

import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / "target" / "venv-vtu"
MARK = "FOAMGROWTH_CHECK_VTU_VENV"

POINT_ARRAYS = ["c", "P", "velocity"]
CELL_ARRAYS = ["eigenvalue_difference_A", "A_xx", "A_xy", "A_yy"]
FIELD_ARRAYS = ["TimeValue", "lattice_scale", "expansion_rate"]
FIELDS_ONLY = ["mirror_lines", "bubble_centres"]
FOAM_ONLY_CELL = ["image", "orientation"]
FOAM_ONLY_FIELD = ["patch_centre", "patch_radius", "patch_images"]


def bootstrap():
    """Re-run this script inside target/venv-vtu, creating it if needed."""
    py = VENV / "bin" / "python"
    if not py.exists():
        print(f"creating {VENV.relative_to(ROOT)} (meshio, numpy; vtk if it installs)", file=sys.stderr)
        venv.create(VENV, with_pip=True)
        pip = [str(py), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
        subprocess.run(pip + ["meshio", "numpy"], check=True)
        if subprocess.run(pip + ["vtk"]).returncode != 0:
            print("vtk did not install: checking with meshio alone", file=sys.stderr)
    env = dict(os.environ, **{MARK: "1"})
    os.execve(str(py), [str(py), __file__, *sys.argv[1:]], env)


def last_frame(pvd):
    """The file of the last DataSet of a .pvd collection (resolved against its folder)."""
    import xml.etree.ElementTree as ET

    sets = ET.parse(pvd).getroot().findall("./Collection/DataSet")
    if not sets:
        raise ValueError(f"{pvd}: no DataSet")
    last = max(sets, key=lambda d: float(d.get("timestep")))
    return pvd.parent / last.get("file"), float(last.get("timestep"))


def summary(name, a):
    import numpy as np

    a = np.asarray(a, dtype=float)
    shape = "x".join(str(s) for s in a.shape)
    if a.size == 0:
        return f"    {name:26s} [{shape}] (empty)"
    return f"    {name:26s} [{shape}]  min {np.nanmin(a): .6e}  max {np.nanmax(a): .6e}"


def read_meshio(path):
    import meshio

    m = meshio.read(path)
    cells = {b.type: len(b.data) for b in m.cells}
    point = {k: v for k, v in m.point_data.items()}
    cell = {k: v[0] if len(v) == 1 else v for k, v in m.cell_data.items()}
    field = {k: v for k, v in m.field_data.items()}
    return len(m.points), cells, point, cell, field


def read_vtk(path):
    """(points, cells, point arrays, cell arrays, field arrays) by VTK's reader, or None."""
    try:
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
    except ImportError:
        return None
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    g = r.GetOutput()
    if g is None or g.GetNumberOfPoints() == 0:
        raise ValueError(f"VTK read no points from {path}")

    def arrays(data):
        return {data.GetArrayName(i): vtk_to_numpy(data.GetAbstractArray(i)) for i in range(data.GetNumberOfArrays())}

    return (
        g.GetNumberOfPoints(),
        g.GetNumberOfCells(),
        arrays(g.GetPointData()),
        arrays(g.GetCellData()),
        arrays(g.GetFieldData()),
    )


def check(label, path, want_point, want_cell, want_field):
    import numpy as np

    print(f"{label}: {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
    n, cells, point, cell, field = read_meshio(path)
    ncell = sum(cells.values())
    print(f"  meshio: {n} points, {ncell} cells ({', '.join(f'{v} {k}' for k, v in cells.items())})")
    print("  point data:")
    for k, v in point.items():
        print(summary(k, v))
    print("  cell data:")
    for k, v in cell.items():
        print(summary(k, v))
    print("  field data:")
    for k, v in field.items():
        print(summary(k, v))
    missing = [f"point `{a}`" for a in want_point if a not in point]
    missing += [f"cell `{a}`" for a in want_cell if a not in cell]
    missing += [f"field `{a}`" for a in want_field if a not in field]
    problems = [f"missing {m}" for m in missing]
    v = read_vtk(path)
    if v is None:
        print("  vtk: not installed, skipped")
    else:
        vn, vcells, vpoint, vcell, vfield = v
        print(f"  vtk:    {vn} points, {vcells} cells, {len(vpoint)} point, {len(vcell)} cell, {len(vfield)} field arrays")
        if (vn, vcells) != (n, ncell):
            problems.append(f"VTK reads {vn} points and {vcells} cells, meshio {n} and {ncell}")
        for kind, mine, theirs in [("point", point, vpoint), ("cell", cell, vcell), ("field", field, vfield)]:
            for k, a in mine.items():
                b = theirs.get(k)
                if b is None:
                    problems.append(f"VTK does not see {kind} array `{k}`")
                elif not np.array_equal(np.asarray(a).ravel(), np.asarray(b).ravel(), equal_nan=True):
                    problems.append(f"{kind} array `{k}` differs between VTK and meshio")
        if not problems:
            print("  vtk and meshio agree on every array, value for value")
    for p in problems:
        print(f"  PROBLEM: {p}")
    return problems


def main():
    if os.environ.get(MARK) != "1":
        try:
            import meshio  # noqa: F401
        except ImportError:
            bootstrap()
    import meshio

    run = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "out" / "default"
    print(f"meshio {meshio.__version__}", end="")
    try:
        from vtkmodules.vtkCommonCore import vtkVersion

        print(f", vtk {vtkVersion.GetVTKVersion()}")
    except ImportError:
        print(", no vtk")
    problems = []
    for label, pvd, point, cell, field in [
        ("cell frame", "fields.pvd", POINT_ARRAYS, CELL_ARRAYS, FIELD_ARRAYS + FIELDS_ONLY),
        ("foam frame", "foam.pvd", POINT_ARRAYS, CELL_ARRAYS + FOAM_ONLY_CELL, FIELD_ARRAYS + FOAM_ONLY_FIELD),
    ]:
        try:
            path, t = last_frame(run / pvd)
            print(f"\n{pvd}: last frame at t = {t:g}")
            problems += check(label, path, point, cell, field)
        except Exception as e:  # a frame that cannot be read at all
            print(f"\n{pvd}: cannot be read: {e}")
            problems.append(str(e))
    if problems:
        print(f"\n{len(problems)} problems", file=sys.stderr)
        sys.exit(1)
    print("\nall expected arrays present")


if __name__ == "__main__":
    main()
