#!/usr/bin/env bash
# A sweep through a real Slurm cluster of one node, on this machine: installs munge,
# slurmctld and slurmd from Debian's packages (root), configures a one-node cluster
# (this host, all its cores), plans a sweep (foamgrowth sweep plan), submits the job array
# with sbatch, waits, collects (foamgrowth sweep collect), and compares the collected
# sweep.csv with the one-process sweep of the same case (foamgrowth run CASE): every
# column but the wall times must be equal. Then the same sweep from Python on Dask, with
# the Dask workers started as Slurm jobs by dask-jobqueue's SLURMCluster
# (scripts/slurm_dask_demo.py, in a venv of its own: python/requirements-slurm.txt and
# `pip install '.[jobqueue]'`), compared with the one-process sweep in the same way.
# Not part of CI (it needs root and starts daemons). Run with the default case, it writes
# its output into docs/results/slurm_demo.md.
#
#   scripts/slurm_demo.sh [CASE.toml]     # default: a 12-member sweep of short hex runs
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
work=$root/target/slurm-demo
bin=$root/target/release/foamgrowth
[ "$(id -u)" = 0 ] || { echo "slurm_demo: needs root (apt-get, daemons)" >&2; exit 2; }

if [ -z "${SLURM_DEMO_INNER:-}" ]; then
  # Run the demo below with its output copied into a log, then (default case only) write
  # the record docs/results/slurm_demo.md from that log.
  mkdir -p target
  log=$root/target/slurm-demo.log
  start=$(date +%s)
  load=$(cut -d' ' -f1 /proc/loadavg)
  status=0
  SLURM_DEMO_INNER=1 bash "$root/scripts/slurm_demo.sh" "$@" 2>&1 | tee "$log" || status=${PIPESTATUS[0]}
  elapsed=$(( $(date +%s) - start ))
  echo "slurm_demo: exit $status after $elapsed s"
  if [ $# -eq 0 ]; then
    rev=$(git describe --always --dirty 2>/dev/null || echo unknown)
    {
      echo "# scripts/slurm_demo.sh, run for real"
      echo
      echo "Written by \`scripts/slurm_demo.sh\` on $(date -u '+%Y-%m-%d %H:%M UTC'), git revision $rev, on this"
      echo "$(nproc)-core machine ($(. /etc/os-release && echo "$PRETTY_NAME"), $(slurmctld -V 2>/dev/null || echo 'slurm ?') from Debian's packages; one node,"
      echo "this host). The script installs munge, slurmctld and slurmd, writes a one-node slurm.conf"
      echo "(no cgroups: proctrack/linuxproc, task/none) and starts the daemons; runs the 12-member"
      echo "hex sweep once in one process (\`foamgrowth run\`), once as a Slurm job array (\`sweep plan\`,"
      echo "\`sbatch --wait\`, \`sweep collect\`) and once from Python on Dask with two workers started as"
      echo "Slurm jobs by dask-jobqueue's \`SLURMCluster\` (\`scripts/slurm_dask_demo.py\`), and compares"
      echo "each collected \`sweep.csv\` with the one-process sweep's in every column but \`wall_time_s\`;"
      echo "then it cancels one of the two worker jobs (\`scancel\`) in the middle of a second Dask sweep."
      echo "Exit status $status after $elapsed s in all, at a load average of $load when it started"
      echo "(the machine is shared). A check of the mechanism, not a benchmark."
      echo
      echo '```text'
      cat "$log"
      echo '```'
    } > docs/results/slurm_demo.md
    echo "slurm_demo: wrote docs/results/slurm_demo.md"
  fi
  exit "$status"
fi

echo "== build"
cargo build --release --quiet --bin foamgrowth

echo "== install munge, slurmctld, slurmd (Debian)"
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq munge slurmctld slurmd slurm-client >/dev/null
fi
slurmctld -V

echo "== configure a one-node cluster"
host=$(hostname -s)
cpus=$(nproc)
mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512 ))
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=foamgrowth-demo
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=demo Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
# No cgroups in a container: the plugins above avoid them.
[ -s /etc/munge/munge.key ] || { mungekey --create 2>/dev/null || /usr/sbin/create-munge-key -f; }
chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged
pkill_own() { [ -f "$1" ] && kill "$(cat "$1")" 2>/dev/null || true; }
pkill_own /run/slurmctld.pid; pkill_own /run/slurmd.pid; sleep 1
slurmctld
slurmd
for _ in $(seq 60); do sinfo -h -o '%T' 2>/dev/null | grep -qE 'idle|mixed' && break; sleep 1; done
sinfo

echo "== the sweep"
rm -rf "$work"; mkdir -p "$work"
case_file=${1:-}
if [ -z "$case_file" ]; then
  case_file=$work/study.toml
  cat > "$case_file" <<'TOML'
title = "Slurm demo: hex, De and beta"
model = "hex"
[fluid]
De = 9.0
beta = 0.5
N = 10.0
Phi = 0.32
[bubbles]
lattice = "2L1S"
spacing = 3.0
[numerics]
h = 0.16
t_end = 1.0
sampling = { kind = "linear", n = 10 }
profile_times = []
[sweep]
"fluid.beta" = [0.0, 0.25, 0.5, 0.75]
"fluid.De" = [3.0, 9.0, 27.0]
TOML
fi
cat "$case_file"

echo "== local: foamgrowth run (one process)"
time "$bin" run "$case_file" --out "$work/local" --quiet

echo "== slurm: foamgrowth sweep plan"
"$bin" sweep plan "$case_file" --out "$work/plan" --time 10:00
cat "$work/plan/plan.sbatch"
echo "== slurm: sbatch --wait"
start=$(date +%s)
sbatch --wait "$work/plan/plan.sbatch" || echo "sbatch --wait exited $? (a task failed; collect will say which)"
echo "array finished in $(( $(date +%s) - start )) s"
ls "$work/plan/plan.logs" | head
echo "first task log:"; cat "$work/plan/plan.logs/$(ls "$work/plan/plan.logs" | head -1)"

echo "== slurm: foamgrowth sweep collect"
"$bin" sweep collect "$work/plan"

echo "== compare sweep.csv (all columns but wall_time_s)"
python3 - "$work/local/sweep.csv" "$work/plan/sweep.csv" <<'PY'
import csv, sys
def rows(p):
    r = list(csv.reader(open(p, newline="")))
    w = r[0].index("wall_time_s")
    return [row[:w] + row[w + 1:] for row in r]
a, b = rows(sys.argv[1]), rows(sys.argv[2])
print(f"local: {len(a) - 1} members, slurm: {len(b) - 1} members, {len(a[0])} columns compared")
if a != b:
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            print("differs at row", i, x, y)
    sys.exit(1)
print("identical: every member's numbers are the same")
PY

echo "== resubmitting the array reruns nothing"
sbatch --wait "$work/plan/plan.sbatch" >/dev/null
grep -h "nothing to do" "$work"/plan/plan.logs/*.out | wc -l | xargs echo "tasks that found their member finished:"
"$bin" sweep collect "$work/plan" | head -1

echo "== python: a venv with the package and dask-jobqueue (python/requirements-slurm.txt, pip install '.[jobqueue]')"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
venv=$CARGO_TARGET_DIR/slurm-venv
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check -r python/requirements-slurm.txt
# --no-build-isolation: build with the pinned maturin of the venv (on PATH for pip).
PATH="$venv/bin:$PATH" "$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation '.[jobqueue]'
"$venv/bin/python" -c 'import dask, distributed, dask_jobqueue, foamgrowth; print("foamgrowth", foamgrowth.__version__, "dask", dask.__version__, "distributed", distributed.__version__, "dask-jobqueue", dask_jobqueue.__version__)'

echo "== dask on slurm: foamgrowth.sweep(case, DIR, client=Client(SLURMCluster(...)))"
"$venv/bin/python" scripts/slurm_dask_demo.py "$case_file" "$work/dask" "$work/local/sweep.csv"
echo "the Dask workers' Slurm jobs:"
ls "$work/dask-logs"
