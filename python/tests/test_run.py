"""foamgrowth.run: the four models against the command line, bad input, interruption."""

import copy
import json
import os
import signal
import sys

import meshio
import numpy as np
import pandas as pd
import pytest

import foamgrowth
from conftest import HEX, MODELS, SPHERES, cli


@pytest.mark.parametrize("name", sorted(MODELS))
def test_each_model_from_a_dict_equals_the_command_line(name, tmp_path):
    case = MODELS[name]
    (tmp_path / "case.toml").write_text(foamgrowth.case_text(case))
    cli("run", tmp_path / "case.toml", "--out", tmp_path / "cli", "--quiet")
    seen = []
    r = foamgrowth.run(case, tmp_path / "py", progress=lambda t, v: seen.append((t, dict(v))))
    assert r.status == "completed", r.message
    ref = foamgrowth.read_csv(tmp_path / "cli" / "timeseries.csv")
    ts = r.timeseries
    assert isinstance(ts, pd.DataFrame)
    assert list(ts.columns) == list(ref.columns)
    assert len(ts) == len(ref) > 3
    np.testing.assert_allclose(ts.to_numpy(), ref.to_numpy(), rtol=1e-12, atol=0, equal_nan=True)
    # The summary: the same input and final state as the command line's.
    ref_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert r.summary["input"] == ref_summary["input"]
    np.testing.assert_allclose(
        r.summary["outcome"]["final_values"], ref_summary["outcome"]["final_values"], rtol=1e-12
    )
    assert r.summary["status"] == "completed" and r.summary["model"] == name
    # Progress: every sample, in time order, with the series' columns.
    assert [t for t, _ in seen] == list(ts["t"])
    assert set(seen[-1][1]) == set(ts.columns) - {"t"}
    # Field frames, readable by meshio.
    assert r.fields is not None and r.fields.is_file()
    assert r.frames
    m = meshio.read(r.frames[-1])
    assert len(m.points) > 0
    if name == "hex":
        assert m.cells[0].data.shape[1] == 6  # quadratic triangles
        assert any("velocity" in k for k in m.point_data), list(m.point_data)
        assert np.isfinite(m.points).all()


def test_a_toml_string_and_a_file_path_give_the_same_run(tmp_path):
    text = foamgrowth.case_text(SPHERES)
    (tmp_path / "c.toml").write_text(text)
    a = foamgrowth.run(text, tmp_path / "a")
    b = foamgrowth.run(str(tmp_path / "c.toml"), tmp_path / "b")
    c = foamgrowth.run(tmp_path / "c.toml", tmp_path / "c")
    pd.testing.assert_frame_equal(a.timeseries, b.timeseries)
    pd.testing.assert_frame_equal(a.timeseries, c.timeseries)
    # A path with `=` in it (as member directories have) is still a path.
    d = tmp_path / "0_beta=0.5"
    d.mkdir()
    (d / "case.toml").write_text(text)
    e = foamgrowth.run(str(d / "case.toml"), tmp_path / "e")
    pd.testing.assert_frame_equal(a.timeseries, e.timeseries)


def bad(case_change):
    case = copy.deepcopy(SPHERES)
    case_change(case)
    return case


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda c: c["fluid"].update(beta=1.5), ["fluid.beta", "1.5"]),
        (lambda c: c["fluid"].update(Dee=2.0), ["Dee"]),
        (lambda c: c["bubbles"].update(radii=["big", "small"]), ["radii"]),
        (lambda c: c["numerics"].update(t_end=-1.0), ["numerics.t_end", "-1"]),
        (lambda c: c["numerics"].update(t_end=float("nan")), ["numerics.t_end", "NaN"]),
        (lambda c: c.update(model="cubes"), ["cubes"]),
        (lambda c: c["fluid"].update(De={1, 2}), ["fluid.De", "set"]),
    ],
)
def test_bad_input_raises_a_value_error_naming_the_field(change, words, tmp_path):
    with pytest.raises(foamgrowth.CaseError) as e:
        foamgrowth.run(bad(change), tmp_path / "out")
    assert isinstance(e.value, ValueError)
    for w in words:
        assert w in str(e.value), str(e.value)
    assert not (tmp_path / "out" / "timeseries.csv").exists()


@pytest.mark.parametrize(
    "change",
    [
        lambda c: c["fluid"].update(beta=1.5),
        lambda c: c["fluid"].update(Dee=2.0),
        lambda c: c["numerics"].update(t_end=-1.0),
        lambda c: c["bubbles"].update(radii=[1.0, -0.6]),
        lambda c: c.update(model="cubes"),
    ],
)
def test_bad_input_is_refused_with_the_command_lines_message(change, tmp_path):
    # The same validation: the dict's error is the one `foamgrowth check` gives for the
    # same case as a file, word for word.
    case = bad(change)
    (tmp_path / "case.toml").write_text(foamgrowth.case_text(case))
    p = cli("check", tmp_path / "case.toml", check=False)
    assert p.returncode == 2, p.stdout
    with pytest.raises(foamgrowth.CaseError) as e:
        foamgrowth.run(case, tmp_path / "out")
    message = str(e.value)
    assert message and message in p.stderr, (message, p.stderr)


def test_bad_toml_text_and_missing_file(tmp_path):
    with pytest.raises(foamgrowth.CaseError, match="line"):
        foamgrowth.run("model = \n[fluid", tmp_path / "o")
    with pytest.raises(FileNotFoundError):
        foamgrowth.run(str(tmp_path / "nowhere.toml"))
    with pytest.raises(TypeError):
        foamgrowth.run(42)
    sweep = dict(SPHERES, sweep={"fluid.beta": [0.0, 0.5]})
    with pytest.raises(foamgrowth.CaseError, match="sweep"):
        foamgrowth.run(sweep, tmp_path / "s")


def test_an_occupied_directory_is_refused_and_kept(tmp_path):
    r = foamgrowth.run(SPHERES, tmp_path / "o")
    before = (tmp_path / "o" / "summary.json").read_bytes()
    with pytest.raises(foamgrowth.OutputError, match="--resume"):
        foamgrowth.run(SPHERES, tmp_path / "o")
    assert (tmp_path / "o" / "summary.json").read_bytes() == before
    again = foamgrowth.run(SPHERES, tmp_path / "o", resume=True)
    assert again.origin == "reused"
    pd.testing.assert_frame_equal(again.timeseries, r.timeseries)


class Stop(Exception):
    pass


def test_a_callback_that_raises_stops_the_run_and_keeps_the_series(tmp_path):
    full = foamgrowth.run(SPHERES, tmp_path / "full")
    n = []

    def cb(t, values):
        n.append(t)
        if len(n) == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        foamgrowth.run(SPHERES, tmp_path / "cut", progress=cb)
    kept = foamgrowth.read_csv(tmp_path / "cut" / "timeseries.csv")
    summary = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert 5 <= len(kept) < len(full.timeseries)
    # What was kept is the start of the full run, and the state where it stopped.
    k = len(kept) - 1
    np.testing.assert_array_equal(kept.to_numpy()[:k], full.timeseries.to_numpy()[:k])
    t = full.timeseries["t"]
    assert t[k - 1] < kept["t"].iloc[k] <= t[k]
    # Any exception stops it the same way, and the process can run again afterwards.
    with pytest.raises(Stop):
        foamgrowth.run(SPHERES, tmp_path / "stop", progress=lambda t, v: (_ for _ in ()).throw(Stop()))
    assert foamgrowth.run(SPHERES, tmp_path / "after").status == "completed"


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_sigint_interrupts_a_hex_run_which_then_resumes_to_the_same_result(tmp_path):
    case = copy.deepcopy(HEX)
    full = foamgrowth.run(case, tmp_path / "full")
    n = []

    def cb(t, values):
        n.append(t)
        if len(n) == 3:
            os.kill(os.getpid(), signal.SIGINT)  # as Ctrl-C does

    with pytest.raises(KeyboardInterrupt):
        foamgrowth.run(case, tmp_path / "cut", progress=cb)
    d = tmp_path / "cut"
    assert json.loads((d / "summary.json").read_text())["status"] == "interrupted"
    kept = foamgrowth.read_csv(d / "timeseries.csv")
    assert 3 <= len(kept) < len(full.timeseries)
    assert (d / "checkpoint.json").is_file()
    resumed = foamgrowth.run(case, d, resume=True)
    assert resumed.status == "completed" and resumed.origin == "resumed"
    np.testing.assert_array_equal(resumed.timeseries.to_numpy(), full.timeseries.to_numpy())


def test_without_pandas_the_series_is_numpy_arrays(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    r = foamgrowth.run(SPHERES, tmp_path / "o")
    assert isinstance(r.timeseries, dict)
    t = r.timeseries["t"]
    assert isinstance(t, np.ndarray) and t[0] == 0.0 and t[-1] == 10.0
    assert r.timeseries["size_1"].shape == t.shape
