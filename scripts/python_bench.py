"""Benchmark (not a test): the Python path's overhead against the command line on a ~1 s
case, and a 16-member hex sweep on a 2-worker dask LocalCluster against one process
running the members one after another. Prints the ratios recorded in docs/benchmarks.md.

    target/py-venv/bin/python scripts/python_bench.py   # after scripts/python_tests.sh
"""

import copy
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import foamgrowth

ROOT = Path(__file__).resolve().parents[1]
BIN = os.environ.get("FOAMGROWTH_BIN", str(ROOT / "target" / "release" / "foamgrowth"))


def main():
    work = Path(tempfile.mkdtemp(prefix="foamgrowth-bench-"))

    one = {
        "model": "hex",
        "fluid": {"De": 9.0, "beta": 0.5, "N": 10.0, "Phi": 0.32},
        "bubbles": {"lattice": "2L1S", "spacing": 3.0},
        "numerics": {"h": 0.16, "t_end": 1.0, "sampling": {"kind": "linear", "n": 10}, "profile_times": []},
    }
    (work / "one.toml").write_text(foamgrowth.case_text(one))


    def timed(f, n=5):
        ts = []
        for i in range(n):
            t = time.perf_counter()
            f(i)
            ts.append(time.perf_counter() - t)
        return statistics.median(ts), ts


    print(f"load at start {os.getloadavg()[0]:.2f}")
    cli_t, cli_all = timed(lambda i: subprocess.run([BIN, "run", work / "one.toml", "--out", work / f"cli{i}", "--quiet"], check=True, capture_output=True))
    py_t, py_all = timed(lambda i: foamgrowth.run(one, work / f"py{i}"))
    py_cb_t, _ = timed(lambda i: foamgrowth.run(one, work / f"pycb{i}", progress=lambda t, v: None))
    print(f"one run (hex, h 0.16, t_end 1): CLI {cli_t:.3f} s, Python {py_t:.3f} s (ratio {py_t / cli_t:.3f}), "
          f"Python with a progress callback {py_cb_t:.3f} s (ratio {py_cb_t / cli_t:.3f}); medians of 5")

    hexsweep = {
        "model": "hex",
        "fluid": {"De": 9.0, "beta": 0.5, "N": 10.0, "Phi": 0.32},
        "bubbles": {"lattice": "2L1S", "spacing": 3.0},
        "numerics": {"h": 0.16, "t_end": 1.0, "sampling": {"kind": "linear", "n": 10}, "profile_times": []},
        "sweep": {"fluid.beta": [0.0, 0.2, 0.4, 0.6], "fluid.De": [3.0, 6.0, 9.0, 27.0]},
    }
    (work / "hex.toml").write_text(foamgrowth.case_text(hexsweep))
    t = time.perf_counter()
    subprocess.run([BIN, "--threads", "1", "run", work / "hex.toml", "--out", work / "serial", "--quiet"], check=True)
    serial = time.perf_counter() - t

    from distributed import Client, LocalCluster  # noqa: E402

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)
    client = Client(cluster)
    client.submit(sum, [1]).result()  # workers up before timing
    t = time.perf_counter()
    table = foamgrowth.sweep(hexsweep, work / "dask", client=client)
    dask_t = time.perf_counter() - t
    client.close()
    cluster.close()
    assert (table["status"] == "completed").all() and len(table) == 16
    print(f"16-member hex sweep (h 0.16, t_end 1): one process, one thread {serial:.2f} s; "
          f"dask LocalCluster 2 workers x 1 thread {dask_t:.2f} s; speed-up {serial / dask_t:.2f}")
    print(f"machine: {os.cpu_count()} cores, load before {os.getloadavg()[0]:.2f}; python {sys.version.split()[0]}")


if __name__ == "__main__":
    main()
