"""foamgrowth.sweep on dask-jobqueue's SLURMCluster, with `sbatch` and `scancel` stood in
for by two shell scripts that run the job script on this machine: the job scripts, their
submission and cancellation are dask-jobqueue's own, only the queue is missing. (The real
Slurm run is scripts/slurm_demo.sh, recorded in docs/results/slurm_demo.md.)"""

import os
import stat
import sys

import pytest

import foamgrowth
from conftest import cli
from test_sweep import spheres_sweep, without_wall_time

pytest.importorskip("distributed")
dask_jobqueue = pytest.importorskip("dask_jobqueue")

SBATCH = """#!/bin/sh
# sbatch SCRIPT: keep a copy of the script (dask-jobqueue removes it once submitted), run
# it in a session of its own, print the job id as Slurm does.
set -e
cp "$1" "{jobs}/job$$.sh"
setsid sh "{jobs}/job$$.sh" >"{jobs}/job$$.log" 2>&1 </dev/null &
echo "Submitted batch job $!"
"""
SCANCEL = """#!/bin/sh
for id in "$@"; do kill -TERM -- "-$id" 2>/dev/null || true; done
"""


def tool(path, text):
    path.write_text(text)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)


def test_a_slurmcluster_sweep_gives_the_command_lines_table(tmp_path, monkeypatch):
    from dask_jobqueue import SLURMCluster
    from distributed import Client

    bin_dir, jobs = tmp_path / "bin", tmp_path / "jobs"
    bin_dir.mkdir()
    jobs.mkdir()
    tool(bin_dir / "sbatch", SBATCH.format(jobs=jobs))
    tool(bin_dir / "scancel", SCANCEL)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")

    case = spheres_sweep()
    (tmp_path / "s.toml").write_text(foamgrowth.case_text(case))
    cli("run", tmp_path / "s.toml", "--out", tmp_path / "cli", "--quiet")

    cluster = SLURMCluster(
        queue="demo",
        cores=1,
        processes=1,
        memory="1GB",
        walltime="00:05:00",
        interface="lo",
        nanny=False,  # starts in half the time; the demo on real Slurm keeps the nanny
        python=sys.executable,
        scheduler_options={"dashboard_address": None},
    )
    try:
        cluster.scale(jobs=2)
        with Client(cluster) as client:
            client.wait_for_workers(2, timeout=60)
            table = foamgrowth.sweep(case, tmp_path / "dask", client=client)
    finally:
        cluster.close()
    assert len(table) == 8 and (table["status"] == "completed").all()
    assert table.drop(columns=["wall_time_s"]).equals(without_wall_time(tmp_path / "cli" / "sweep.csv"))
    # The workers were the two jobs submitted with sbatch, each one single-threaded worker.
    scripts = sorted(jobs.glob("job*.sh"))
    assert len(scripts) == 2
    text = scripts[0].read_text()
    assert "#SBATCH -p demo" in text and "#SBATCH --cpus-per-task=1" in text, text
    assert "--nthreads 1" in text, text
