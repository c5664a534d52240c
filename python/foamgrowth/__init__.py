"""foamgrowth from Python: bubble growth in viscoelastic polymer foams.

A case is given as a TOML file path, a TOML string or a dict with the schema of the case
files (docs/cases.md); it is read and validated by the same code as ``foamgrowth run``,
and an invalid one raises :class:`CaseError` (a ``ValueError``) naming the field, the
value and what is allowed.

* :func:`run` runs one case into a directory (the files ``foamgrowth run`` writes) and
  returns a :class:`Result`: the time series (a pandas DataFrame, or a dict of numpy
  arrays without pandas), the summary (a dict) and the field frames (``.vtu`` files,
  readable by meshio).
* :func:`sweep` runs the members of a case with ``[sweep]``: in this process, or as
  independent tasks on a ``dask.distributed`` cluster, each into its member directory
  (resumable), collected into the same ``sweep.csv`` as ``foamgrowth run``.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Union

from . import _foamgrowth as _core
from ._foamgrowth import CaseError, OutputError, __version__

__all__ = ["CaseError", "OutputError", "Result", "case_text", "run", "sweep", "read_csv", "__version__"]

CaseLike = Union[str, os.PathLike, dict]


def case_text(case: CaseLike) -> str:
    """The TOML text of a case given as a path, a TOML string or a dict."""
    if isinstance(case, dict):
        return _core.toml_from_dict(case)
    if isinstance(case, os.PathLike):
        return Path(case).read_text(encoding="utf-8")
    if isinstance(case, str):
        # One line naming a file is a path (member directories have `=` in their names);
        # anything else with `=` is TOML text.
        if "\n" not in case and Path(case).is_file():
            return Path(case).read_text(encoding="utf-8")
        if "=" not in case:
            raise FileNotFoundError(f"case file `{case}` does not exist (a TOML string needs at least one `key = value`)")
        return case
    raise TypeError(f"a case is a path, a TOML string or a dict, not a {type(case).__name__}")


def read_csv(path: Union[str, os.PathLike]):
    """A CSV file written by foamgrowth as a pandas DataFrame, or as a dict of numpy
    arrays (column name -> array; empty cells are NaN) when pandas is not installed."""
    try:
        import pandas as pd
    except ImportError:
        pd = None
    if pd is not None:
        # pandas 3 parses floats exactly by default (and deprecates the option).
        exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
        return pd.read_csv(path, **exact)
    import csv

    import numpy as np

    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(header):
        col = [r[j] for r in body]
        try:
            out[name] = np.array([float(x) if x != "" else np.nan for x in col])
        except ValueError:
            out[name] = np.array(col, dtype=object)
    return out


@dataclass
class Result:
    """A run's files, read back."""

    dir: Path
    status: str
    message: str
    origin: str
    wall_time_s: float
    summary: dict = field(repr=False)
    timeseries: Any = field(repr=False)

    @property
    def fields(self) -> Optional[Path]:
        """The collection of field frames (``fields.pvd`` for hex, ``profiles.pvd`` for
        the 1-D models), or None."""
        for name in ("fields.pvd", "profiles.pvd"):
            if (self.dir / name).is_file():
                return self.dir / name
        return None

    @property
    def frames(self) -> list:
        """The ``.vtu`` field frames, in time order (open one with ``meshio.read``)."""
        for sub in ("fields", "profiles"):
            d = self.dir / sub
            if d.is_dir():
                return sorted(d.glob("*.vtu"))
        return []


def _load(info: dict) -> Result:
    d = Path(info["dir"])
    summary = json.loads((d / "summary.json").read_text(encoding="utf-8"))
    return Result(
        dir=d,
        status=info["status"],
        message=info["message"],
        origin=info["origin"],
        wall_time_s=info["wall_time_s"],
        summary=summary,
        timeseries=read_csv(d / "timeseries.csv"),
    )


def run(
    case: CaseLike,
    out: Union[str, os.PathLike, None] = None,
    *,
    progress: Optional[Callable[[float, dict], Any]] = None,
    resume: bool = False,
    force: bool = False,
    checkpoint_every: float = 5.0,
) -> Result:
    """Run one case (no ``[sweep]``) into ``out`` (default: a new temporary directory).

    ``progress(t, values)`` is called with each sample (``values``: column -> number).
    ``resume`` continues what ``out`` holds (``foamgrowth run --resume``), ``force``
    replaces it; without either a directory holding results is refused (OutputError).

    If ``progress`` raises, or the user presses Ctrl-C (KeyboardInterrupt), the run stops
    at its next step, keeps the time series written so far (and, for hex, its checkpoint:
    ``run(..., resume=True)`` continues it), and the exception is raised.
    """
    text = case_text(case)
    if out is None:
        out = tempfile.mkdtemp(prefix="foamgrowth-")
    info = _core.run(text, os.fspath(out), resume, force, progress, checkpoint_every)
    return _load(info)


def _run_member(plan_dir: str, k: int) -> tuple:
    """One member of a plan, run into its directory (a task of :func:`sweep`)."""
    return (k,) + tuple(_core.run_member(plan_dir, k))


def sweep(
    case: CaseLike,
    out: Union[str, os.PathLike],
    *,
    client=None,
    resume: bool = True,
    force: bool = False,
):
    """Run every member of a case with ``[sweep]`` into ``out`` and return ``sweep.csv``
    (a DataFrame, see :func:`read_csv`).

    Without ``client`` the members run in this process, in parallel, exactly as
    ``foamgrowth run CASE --out DIR`` (``resume`` is its ``--resume``).

    With a ``dask.distributed`` ``client``, ``out`` becomes a plan directory
    (``foamgrowth sweep plan``; it must be on a file system every worker sees), each
    member is an independent task running that member into its directory
    (``foamgrowth run DIR --member K``: a finished member is reused, an interrupted one
    continued), and the finished members are collected into ``sweep.csv``
    (``foamgrowth sweep collect``). Calling it again on the same ``out`` (after a worker
    was lost, say) runs only what is missing. Members that did not finish are listed in
    the raised OutputError (their rows are in ``sweep.csv`` as ``error``).
    """
    text = case_text(case)
    out = os.fspath(out)
    if client is None:
        _core.run_sweep(text, out, resume and not force, force)
        return read_csv(Path(out) / "sweep.csv")
    plan_json = Path(out) / "plan.json"
    if plan_json.is_file() and not force:
        n, planned = _core.open_plan(out)
        if planned != text:
            raise OutputError(
                f"`{out}` holds the plan of another sweep file: use another directory, or force=True to replace it"
            )
    else:
        n = _core.plan_sweep(text, out, force)
    futures = client.map(_run_member, [out] * n, range(n), pure=False)
    # A task lost with its worker is run again by the scheduler; what a task reports is
    # only a summary: the members' files are the record, read back by collect.
    client.gather(futures, errors="skip")
    missing = _core.collect(out)
    table = read_csv(Path(out) / "sweep.csv")
    if missing:
        lines = "\n".join(f"  member {i} ({label}): {why}" for i, label, why in missing[:10])
        raise OutputError(f"{len(missing)} of {n} members have no finished run:\n{lines}")
    return table
