"""The Dask half of scripts/slurm_demo.sh: the same sweep run from Python with
``foamgrowth.sweep(case, DIR, client=Client(SLURMCluster(...)))`` (dask-jobqueue), the
Dask workers started as Slurm jobs on the demo's one-node cluster, then compared with the
one-process sweep's ``sweep.csv`` (every column but ``wall_time_s``).

    python scripts/slurm_dask_demo.py CASE.toml OUT_DIR LOCAL_SWEEP_CSV

Run by scripts/slurm_demo.sh in its virtual environment (python/requirements-slurm.txt
and ``pip install '.[jobqueue]'``), after slurmctld and slurmd are up. Exits 1 if the
tables differ, a member did not finish, or a second call reran a finished member.
"""

import csv
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from dask_jobqueue import SLURMCluster
from distributed import Client

import foamgrowth

JOBS = 2  # one Dask worker per Slurm job, one job per core of the demo's node


def rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        r = list(csv.reader(f))
    w = r[0].index("wall_time_s")
    return [row[:w] + row[w + 1 :] for row in r]


def squeue():
    return subprocess.run(["squeue", "-o", "%.6i %.16j %.8T %.10M %R"], capture_output=True, text=True).stdout


def main():
    case, out, local = sys.argv[1], Path(sys.argv[2]), sys.argv[3]
    out.parent.mkdir(parents=True, exist_ok=True)
    logs = out.parent / "dask-logs"
    cluster = SLURMCluster(
        queue="demo",
        job_name="foamgrowth-dask",
        cores=1,  # one thread per worker: a member is sequential (threads_per_worker=1)
        processes=1,
        memory="2GB",
        walltime="00:20:00",
        # Scheduler and workers on this host's loopback: the cluster is this one node.
        interface="lo",
        log_directory=str(logs),
        python=sys.executable,
        scheduler_options={"dashboard_address": None},
    )
    print("the job script of each Dask worker (SLURMCluster.job_script()):")
    print(cluster.job_script())
    cluster.scale(jobs=JOBS)
    client = Client(cluster)
    t0 = time.time()
    client.wait_for_workers(JOBS, timeout=300)
    print(f"{JOBS} workers up in {time.time() - t0:.1f} s; squeue:")
    print(squeue(), end="")
    jobs = client.run(lambda: os.environ.get("SLURM_JOB_ID", "not in a Slurm job"))
    for address, job in sorted(jobs.items()):
        print(f"worker {address}: SLURM_JOB_ID={job}")

    t0 = time.time()
    table = foamgrowth.sweep(case, out, client=client)
    print(f"foamgrowth.sweep(case, {out.name}/, client=...): {len(table)} members, "
          f"{int((table['status'] == 'completed').sum())} completed, in {time.time() - t0:.1f} s")

    a, b = rows(local), rows(out / "sweep.csv")
    print(f"local: {len(a) - 1} members, dask on slurm: {len(b) - 1} members, {len(a[0])} columns compared")
    status = 0
    if a != b:
        for i, (x, y) in enumerate(zip(a, b)):
            if x != y:
                print("differs at row", i, x, y)
        status = 1
    else:
        print("identical: every member's numbers are the same")

    # Calling it again on the same directory runs nothing: every member is finished.
    summaries = sorted((out / "members").glob("*/summary.json"))
    before = {p: p.stat().st_mtime_ns for p in summaries}
    foamgrowth.sweep(case, out, client=client)
    untouched = sum(p.stat().st_mtime_ns == t for p, t in before.items())
    print(f"a second foamgrowth.sweep on the same directory: {untouched} of {len(before)} members' summary.json untouched")
    if untouched != len(before) or len(before) != len(a) - 1:
        status = 1

    # A worker's job cancelled in the middle of a sweep: its running member is run again on
    # a worker that remains, adapt() submits a job in its place, and the table is the same.
    status |= cancel_a_worker_mid_sweep(case, out.parent / "dask-cancel", local, client, cluster)

    client.close()
    cluster.close()
    return status


def cancel_a_worker_mid_sweep(case, out, local, client, cluster):
    cluster.adapt(minimum_jobs=JOBS, maximum_jobs=JOBS)
    done = {}

    def run():
        try:
            done["table"] = foamgrowth.sweep(case, out, client=client)
        except Exception as e:  # reported below
            done["error"] = e

    t0 = time.time()
    th = threading.Thread(target=run)
    th.start()
    while th.is_alive() and len(list(out.glob("members/*/summary.json"))) < 3:
        time.sleep(0.05)
    finished = len(list(out.glob("members/*/summary.json")))
    jobs = sorted(set(client.run(lambda: os.environ.get("SLURM_JOB_ID", "")).values()))
    victim = jobs[0]
    subprocess.run(["scancel", victim], check=True)
    print(f"scancel {victim} (one of the worker jobs {', '.join(jobs)}) after {finished} members had finished, "
          f"{time.time() - t0:.1f} s into a second sweep ({out.name}/)")
    th.join()
    if "error" in done:
        print("the sweep failed:", done["error"])
        return 1
    table = done["table"]
    after = sorted(set(client.run(lambda: os.environ.get("SLURM_JOB_ID", "")).values()))
    print(f"the sweep completed in {time.time() - t0:.1f} s: {int((table['status'] == 'completed').sum())} of "
          f"{len(table)} members completed; worker jobs now: {', '.join(after)}")
    print(squeue(), end="")
    a, b = rows(local), rows(out / "sweep.csv")
    if a != b or victim in after:
        print("differs from the local sweep" if a != b else f"job {victim} still has a worker")
        return 1
    print("identical to the local sweep in every column but wall_time_s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
