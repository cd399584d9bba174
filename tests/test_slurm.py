"""The cluster examples under a real single-node SLURM (Debian's slurm-wlm and munge, installed by
tools/setup.sh): munged, slurmctld and slurmd started here with a slurm.conf of their own, then

- examples/cluster/submit.sh at a small scale (two compositions, one seed, scale 0.3, one rank per task
  through srun --mpi=pmix): the array tasks run, collect.sbatch starts only after both have ended (the
  afterany dependency), and the collected table and the Fig. 4-like plot are written;
- examples/cluster/diagnose.sbatch on a tiny campaign (a bridges twin, the bridges effect only, two seeds,
  a reduced beam): a Dask scheduler and two workers started under SLURM (srun), the diagnosis run through
  them.

Skipped, saying why, only where SLURM cannot run here (packages missing, not root)."""
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable if "python3" in Path(sys.executable).name else "/usr/bin/python3"
TWIN = ROOT / "tests" / "data" / "gap" / "twin_01"          # a bridges twin
NEEDED = ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "srun")


def free_port():
    with socket.socket() as s:
        s.bind(("", 0))
        return s.getsockname()[1]


def munge_running():
    try:
        return subprocess.run("munge -n | unmunge", shell=True, capture_output=True, timeout=20).returncode == 0
    except subprocess.TimeoutExpired:
        return False


def start_munge():
    """Start munged unless one runs; True when this test started it (and so stops it)."""
    if munge_running():
        return False
    Path("/run/munge").mkdir(parents=True, exist_ok=True)
    shutil.chown("/run/munge", "munge", "munge")
    subprocess.run(["runuser", "-u", "munge", "--", shutil.which("munged")], check=True, timeout=30)
    t0 = time.time()
    while not munge_running() and time.time() - t0 < 30:
        time.sleep(0.5)
    assert munge_running(), "munged did not start"
    return True


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    missing = [c for c in NEEDED if shutil.which(c) is None and not Path("/usr/sbin", c).exists()]
    if missing:
        pytest.skip(f"SLURM not installed ({', '.join(missing)} missing): bash tools/setup.sh installs slurm-wlm "
                    f"and munge")
    if os.geteuid() != 0:
        pytest.skip("the single-node SLURM test starts slurmctld and slurmd as root (SlurmUser=root)")
    started_munge = start_munge()
    d = tmp_path_factory.mktemp("slurm")
    for sub in ("state", "spool", "log"):
        (d / sub).mkdir()
    node = subprocess.run(["/usr/sbin/slurmd", "-C"], capture_output=True, text=True, check=True).stdout
    node = node.splitlines()[0]
    host = re.search(r"NodeName=(\S+)", node).group(1)
    conf = d / "slurm.conf"
    node_line = re.sub(r"RealMemory=\d+", "RealMemory=8000", node)
    conf.write_text(f"""ClusterName=bpmtest
SlurmctldHost={host}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/log/slurmctld.log
SlurmdLogFile={d}/log/slurmd.log
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
{node_line} State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
""")
    env = dict(os.environ, SLURM_CONF=str(conf))
    subprocess.run(["/usr/sbin/slurmctld", "-i", "-f", str(conf)], env=env, check=True, timeout=60)
    subprocess.run(["/usr/sbin/slurmd", "-f", str(conf)], env=env, check=True, timeout=60)
    t0 = time.time()
    while time.time() - t0 < 60:
        out = subprocess.run(["sinfo", "-h", "-o", "%T"], env=env, capture_output=True, text=True)
        if out.stdout.strip() == "idle":
            break
        time.sleep(0.5)
    assert out.stdout.strip() == "idle", (d / "log" / "slurmctld.log").read_text()[-3000:]
    version = subprocess.run(["sbatch", "--version"], env=env, capture_output=True, text=True).stdout.strip()
    print(f"single-node SLURM up: {version}, node {host}")
    yield dict(env=env, dir=d)
    subprocess.run(["scancel", "--user", "root"], env=env, capture_output=True)
    pid_files = [d / "slurmd.pid", d / "slurmctld.pid"] + ([Path("/run/munge/munged.pid")] if started_munge else [])
    for pid_file in pid_files:
        try:
            os.kill(int(pid_file.read_text()), 15)
        except (OSError, ValueError):
            pass


def wait_for_queue(env, timeout=1800):
    t0 = time.time()
    while time.time() - t0 < timeout:
        out = subprocess.run(["squeue", "-h"], env=env, capture_output=True, text=True).stdout
        if not out.strip():
            return time.time() - t0
        time.sleep(2)
    raise AssertionError(f"jobs still queued after {timeout} s:\n{out}")


def stamps(path, pattern):
    return [float(v) for v in re.findall(pattern, Path(path).read_text())]


def test_submit_runs_the_array_then_collects(slurm, tmp_path, driver):
    out = tmp_path / "study"
    env = dict(slurm["env"], BPM_SAMPLES="62 65.5", BPM_SEEDS="1", BPM_SCALE="0.3", BPM_OUT=str(out),
               BPM_EXE=str(driver), BPM_MPIRUN="srun --mpi=pmix", BPM_PYTHON=PY,
               BPM_VARS="-var runto failure")
    submitted = time.time()
    sub = subprocess.run(["bash", "examples/cluster/submit.sh", "--ntasks=1"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert sub.returncode == 0, sub.stderr
    m = re.search(r"array job (\d+) \(2 tasks\), analysis job (\d+) after it", sub.stdout)
    assert m, sub.stdout
    array, collect = m.groups()
    dependency = subprocess.run(["scontrol", "show", "job", collect], env=env, capture_output=True,
                                text=True).stdout
    assert f"Dependency=afterany:{array}" in dependency
    seconds = wait_for_queue(env)
    logs = ROOT / "out" / "cluster" / "logs"
    ends = []
    for task, sample in enumerate(("62", "65.5")):
        run = out / f"sample_{sample}" / "seed1"
        assert (run / "result.json").exists() and (run / "analyse.json").exists(), task
        assert json.loads((run / "analyse.json").read_text())["E_beam"] > 0
        # this run's lines only: a fresh slurmctld numbers its jobs from 1 again, so in a working tree the
        # log files of earlier test runs carry the same names
        ends += [t for t in stamps(logs / f"bpm-study_{array}_{task}.out", r"ended at (\d+\.\d+)")
                 if t >= submitted]
    assert len(ends) == 2
    start = [t for t in stamps(next(logs.glob(f"*_{collect}.out")), r"collect\.sbatch: started at (\d+\.\d+)")
             if t >= submitted]
    assert start and start[0] > max(ends)                       # after both tasks: the dependency held
    summary = json.loads((out / "study" / "summary.json").read_text())
    assert summary and list((out / "study").glob("*.png"))
    print(f"array job {array} and collect job {collect}: {seconds:.0f} s in the queue; collect started "
          f"{start[0] - max(ends):.1f} s after the last task ended")


def test_the_diagnosis_on_dask_workers_under_slurm(slurm, tmp_path):
    campaign = tmp_path / "CAMPAIGN.json"
    campaign.write_text(json.dumps({"seeds": [1, 2], "scale": [0.3, 0.4, 0.4]}))
    out = tmp_path / "diagnosis"
    env = dict(slurm["env"], BPM_EXPERIMENT=str(TWIN / "EXP.csv"), BPM_CAMPAIGN=str(campaign),
               BPM_GAP_OUT=str(out), BPM_PYTHON=PY, BPM_ROOT=str(ROOT))
    sub = subprocess.run(["sbatch", "--parsable", "--ntasks=2", "--export=ALL",
                          "examples/cluster/diagnose.sbatch", "--effects", "bridges"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert sub.returncode == 0, sub.stderr
    job = sub.stdout.strip().split(";")[0]
    seconds = wait_for_queue(env)
    log = (ROOT / "out" / "cluster" / "logs" / f"bpm-diagnose_{job}.out").read_text()
    assert "diagnose.sbatch: 2 Dask workers" in log, log[-3000:]
    d = json.loads((out / "diagnosis.json").read_text())
    assert "bridges" in [d["verdict"]] + d["candidates"] and (out / "report.md").exists()
    assert "simulations on the Dask scheduler" in log
    workers = (out / "dask" / "scheduler.log").read_text().count("Register worker")
    assert workers >= 2
    print(f"diagnose job {job}: verdict {d['verdict']}, {seconds:.0f} s in the queue, {workers} workers")
