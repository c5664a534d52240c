"""foamgrowth.sweep: in process and on a dask.distributed cluster, against the command line."""

import copy
import os
import signal
import threading
import time
from pathlib import Path

import pytest

import foamgrowth
from conftest import HEX, SPHERES, cli

distributed = pytest.importorskip("distributed")


def without_wall_time(path):
    t = foamgrowth.read_csv(path)
    return t.drop(columns=["wall_time_s"])


def spheres_sweep():
    c = copy.deepcopy(SPHERES)
    c["sweep"] = {"fluid.beta": [0.0, 0.25, 0.5, 0.75], "bubbles.reservoir": [10, 20]}
    return c


def hex_sweep():
    c = copy.deepcopy(HEX)
    c["numerics"]["profile_times"] = []
    c["sweep"] = {"fluid.beta": [0.0, 0.2, 0.4, 0.6], "bubbles.spacing": [3.0, 3.2]}
    return c


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_in_process_sweep_is_the_command_lines(tmp_path):
    case = spheres_sweep()
    (tmp_path / "s.toml").write_text(foamgrowth.case_text(case))
    cli("run", tmp_path / "s.toml", "--out", tmp_path / "cli", "--quiet")
    table = foamgrowth.sweep(case, tmp_path / "py")
    assert len(table) == 8 and (table["status"] == "completed").all()
    assert table.drop(columns=["wall_time_s"]).equals(without_wall_time(tmp_path / "cli" / "sweep.csv"))


def test_dask_sweep_gives_the_command_lines_table(tmp_path, client):
    case = spheres_sweep()
    (tmp_path / "s.toml").write_text(foamgrowth.case_text(case))
    cli("run", tmp_path / "s.toml", "--out", tmp_path / "cli", "--quiet")
    out = tmp_path / "dask"
    table = foamgrowth.sweep(case, out, client=client)
    assert len(table) == 8 and (table["status"] == "completed").all()
    ref = without_wall_time(tmp_path / "cli" / "sweep.csv")
    assert table.drop(columns=["wall_time_s"]).equals(ref)
    # Byte for byte: the command line's sweep over the same member directories reuses all
    # eight and writes the same file as collect did.
    collected = (out / "sweep.csv").read_bytes()
    p = cli("run", tmp_path / "s.toml", "--out", out, "--resume", "--quiet")
    assert "reused 8 of 8" in p.stdout, p.stdout
    assert (out / "sweep.csv").read_bytes() == collected
    # And the command line's collect agrees.
    (out / "sweep.csv").unlink()
    cli("sweep", "collect", out)
    assert (out / "sweep.csv").read_bytes() == collected


def finished(out):
    return sorted(p.parent for p in (Path(out) / "members").glob("*/summary.json"))


def test_killing_a_worker_loses_no_finished_member_and_a_resubmission_completes(tmp_path, client):
    case = hex_sweep()
    out = tmp_path / "hex"
    result = {}

    def go():
        try:
            result["table"] = foamgrowth.sweep(case, out, client=client)
        except Exception as e:  # noqa: BLE001 - recorded for the assertions below
            result["error"] = e

    th = threading.Thread(target=go)
    th.start()
    deadline = time.time() + 300
    while len(finished(out)) < 2 and time.time() < deadline and th.is_alive():
        time.sleep(0.05)
    done = {p: (p / "summary.json").read_bytes() for p in finished(out)}
    assert 2 <= len(done) < 8, f"{len(done)} members finished before the kill"
    pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    os.kill(victim, signal.SIGKILL)
    th.join(timeout=600)
    assert not th.is_alive()
    # Nothing finished before the kill was lost or rewritten.
    for p, summary in done.items():
        assert (p / "summary.json").read_bytes() == summary, p
    # Submitting again completes the sweep (the scheduler may already have rerun the
    # lost tasks; then this reuses everything).
    client.wait_for_workers(2, timeout=120)
    table = foamgrowth.sweep(case, out, client=client)
    assert len(table) == 8 and (table["status"] == "completed").all()
    for p, summary in done.items():
        assert (p / "summary.json").read_bytes() == summary, p
    (tmp_path / "h.toml").write_text(foamgrowth.case_text(case))
    cli("run", tmp_path / "h.toml", "--out", tmp_path / "cli", "--quiet")
    assert table.drop(columns=["wall_time_s"]).equals(without_wall_time(tmp_path / "cli" / "sweep.csv"))


def test_a_plan_of_another_sweep_is_refused(tmp_path, client):
    case = spheres_sweep()
    foamgrowth.sweep(case, tmp_path / "p", client=client)
    other = spheres_sweep()
    other["sweep"]["fluid.beta"] = [0.0, 0.1]
    with pytest.raises(foamgrowth.OutputError, match="another sweep"):
        foamgrowth.sweep(other, tmp_path / "p", client=client)
