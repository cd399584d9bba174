"""The diagnosis on a real Dask distributed cluster: a `dask scheduler` and two `dask worker` processes started
here (no mocks). Through them a small diagnosis gives the local run's diagnosis.json (numbers to 1e-12); a
worker killed with SIGKILL mid-run costs only its tasks; the diagnosing process killed mid-run and started again
reuses what was finished; two diagnoses at once on one cache folder (one on the
Dask workers, one on local processes: four writers) both give it too, and the cache holds only whole entries."""
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import kill_session

ROOT = Path(__file__).resolve().parents[1]
TOOLS = ROOT / "tools"
PY = sys.executable if "python3" in Path(sys.executable).name else "/usr/bin/python3"
EXPERIMENT = ROOT / "tests" / "data" / "gap" / "twin_01" / "EXP.csv"      # a bridges twin
CAMPAIGN = {"seeds": [1, 2], "scale": [0.3, 0.4, 0.4]}                    # small: ~100 static solves
EFFECTS = ("bridges",)

# one diagnosis in its own process: out, cache folder, then processes and an optional scheduler
DIAGNOSE = """
import json, sys
from liggghts_bpm.gap import effects, pipeline, simulate
out, cache, campaign, processes = sys.argv[1:5]
scheduler = sys.argv[5] if len(sys.argv) > 5 else None
infos = {k: effects.INFO[k] for k in %r}
d = pipeline.diagnose_files(%r, campaign, out, pipeline.DiagnoseOptions(
    simulate=simulate.simulate, infos=infos, cache_dir=cache, processes=int(processes), scheduler=scheduler,
    bonds=False, curves=False))
print(d["verdict"])
""" % (EFFECTS, str(EXPERIMENT))
NOT_RESULTS = {"timing", "figures", "experiment", "campaign"}   # wall times and the files' own paths


def env():
    return dict(os.environ, PYTHONPATH=str(TOOLS), OMP_NUM_THREADS="1")


def start(cmd, log):
    return subprocess.Popen(cmd, env=env(), stdout=open(log, "w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def kill(proc):
    """SIGKILL the process and everything it started (a worker's nanny and its worker process)."""
    kill_session(proc.pid)
    proc.wait()


def restart_workers(scheduler_file):
    """Fresh worker processes (Client.restart): nothing left in their memory from an earlier diagnosis."""
    code = "from distributed import Client; c = Client(scheduler_file=%r, timeout=20); c.restart(); c.close()" \
        % str(scheduler_file)
    subprocess.run([PY, "-c", code], env=env(), check=True, capture_output=True, timeout=120)


def workers_seen(scheduler_file):
    code = ("from distributed import Client; c = Client(scheduler_file=%r, timeout=20); "
            "print(len(c.scheduler_info()['workers'])); c.close()" % str(scheduler_file))
    out = subprocess.run([PY, "-c", code], env=env(), capture_output=True, text=True, timeout=60)
    return int(out.stdout.split()[-1]) if out.returncode == 0 and out.stdout.split() else 0


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    d = tmp_path_factory.mktemp("dask")
    sched_file = d / "scheduler.json"
    procs = [start(["dask", "scheduler", "--scheduler-file", str(sched_file), "--port", "0", "--no-dashboard"],
                   d / "scheduler.log")]
    t0 = time.time()
    while not sched_file.exists() and time.time() - t0 < 60:
        time.sleep(0.2)
    assert sched_file.exists(), (d / "scheduler.log").read_text()
    for name in ("w1", "w2"):
        procs.append(start(["dask", "worker", "--scheduler-file", str(sched_file), "--nworkers", "1",
                            "--nthreads", "1", "--no-dashboard", "--name", name], d / f"{name}.log"))
    while workers_seen(sched_file) < 2 and time.time() - t0 < 90:
        time.sleep(0.5)
    assert workers_seen(sched_file) == 2
    (d / "CAMPAIGN.json").write_text(json.dumps(CAMPAIGN))
    yield dict(dir=d, scheduler=str(sched_file), campaign=str(d / "CAMPAIGN.json"), procs=procs)
    for p in procs:
        if p.poll() is None:
            kill(p)


def diagnose(cluster, name, cache, processes=1, scheduler=None, wait=True):
    out = cluster["dir"] / name
    if scheduler:
        restart_workers(scheduler)
    cmd = [PY, "-c", DIAGNOSE, str(out), str(cluster["dir"] / cache), cluster["campaign"], str(processes)]
    if scheduler:
        cmd.append(scheduler)
    proc = subprocess.Popen(cmd, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if not wait:
        return proc, out
    finish(proc)
    return out


def finish(proc):
    stdout, stderr = proc.communicate(timeout=1800)
    assert proc.returncode == 0, stderr[-3000:]
    return stdout


def differences(a, b, path=""):
    """Where two diagnosis.json trees differ: structure, strings, or numbers beyond 1e-12 relative."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{path}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in a if k not in NOT_RESULTS for d in differences(a[k], b[k], f"{path}/{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} vs {len(b)} items"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{path}[{i}]")]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        same = a == b or (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-12 * max(abs(a), abs(b))
        return [] if same else [f"{path}: {a!r} vs {b!r}"]
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


def wait_for_entries(proc, cache, n=20):
    """Until the running diagnosis `proc` has written n cache entries (or ended, or 15 minutes passed)."""
    t0 = time.time()
    while len(list(cache.glob("solve_*.pkl"))) < n and proc.poll() is None and time.time() - t0 < 900:
        time.sleep(0.2)


def load(out):
    return json.loads((out / "diagnosis.json").read_text())


@pytest.fixture(scope="module")
def local(cluster):
    return load(diagnose(cluster, "local", "cache_local", processes=2))


def test_the_diagnosis_through_dask_equals_the_local_one(cluster, local):
    d = load(diagnose(cluster, "dask", "cache_dask", scheduler=cluster["scheduler"]))
    assert d["verdict"] == local["verdict"] and "bridges" in [local["verdict"]] + local["candidates"]
    assert differences(local, d) == []


def test_two_diagnoses_at_once_on_one_cache(cluster, local):
    a, out_a = diagnose(cluster, "twice_dask", "cache_shared", scheduler=cluster["scheduler"], wait=False)
    b, out_b = diagnose(cluster, "twice_local", "cache_shared", processes=2, wait=False)
    finish(a)
    finish(b)
    assert differences(local, load(out_a)) == [] and differences(local, load(out_b)) == []
    cache = cluster["dir"] / "cache_shared"
    entries = list(cache.glob("*.pkl"))
    assert entries and not [p for p in cache.iterdir() if p.name.endswith(".tmp")]   # only whole entries left


def test_a_client_killed_mid_run_and_started_again_reuses_what_was_finished(cluster, local):
    """The diagnosing process itself killed with SIGKILL mid-run (the scheduler and workers stay), then the same
    diagnosis started again on the same cache folder: the uninterrupted run's diagnosis.json, every entry
    written before the kill read again and not rewritten, and the rest solved."""
    proc, out = diagnose(cluster, "client_killed", "cache_client", scheduler=cluster["scheduler"], wait=False)
    cache = cluster["dir"] / "cache_client"
    wait_for_entries(proc, cache)
    assert proc.poll() is None, "the diagnosis ended before its client could be killed"
    proc.kill()
    proc.wait()
    restart_workers(cluster["scheduler"])          # tasks the dead client left running end here
    before = {p.name: p.stat().st_mtime_ns for p in cache.glob("solve_*.pkl")}
    again = diagnose(cluster, "client_killed", "cache_client", scheduler=cluster["scheduler"])
    assert differences(local, load(again)) == []
    after = {p.name: p.stat().st_mtime_ns for p in cache.glob("solve_*.pkl")}
    assert len(before) >= 20 and all(after[name] == t for name, t in before.items())
    assert len(after) > len(before)
    assert not [p for p in cache.iterdir() if p.name.endswith(".tmp")]


def test_a_worker_killed_mid_run_costs_only_its_tasks(cluster, local):
    proc, out = diagnose(cluster, "killed", "cache_killed", scheduler=cluster["scheduler"], wait=False)
    cache = cluster["dir"] / "cache_killed"
    wait_for_entries(proc, cache)
    assert proc.poll() is None, "the diagnosis ended before a worker could be killed"
    kill(cluster["procs"][1])                       # worker w1 and its nanny
    finish(proc)
    assert differences(local, load(out)) == []
    assert workers_seen(cluster["scheduler"]) == 1
