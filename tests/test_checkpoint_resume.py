"""Runs that survive being killed: `bpm fourpoint --checkpoint-every` writes
restart files during the DEM loading, and `--resume DIR` continues a run
killed with kill -9 (every process of it, as a batch system's preemption
does) from the newest complete one. The resumed run's curve, broken bonds
and result equal the uninterrupted run's; the checkpoint arithmetic and the
curve pieced together from the run's segments are checked on their own."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import kill_session
from liggghts_bpm import checkpoint
from liggghts_bpm.io import read_data
from liggghts_bpm.params import DEM_RANK_SECONDS_PER_PARTICLE_STEP

ROOT = Path(__file__).resolve().parents[1]
SCALE = (0.15, 0.4, 0.4)          # ~380 particles (tests/test_mainjob.py's beam), fails at ~33,500 steps
EVERY = "3000steps"


# ------------------------------------------------------------ the arithmetic
def test_interval_requests():
    assert checkpoint.parse_interval("5min") == checkpoint.CheckpointInterval(300.0, "seconds")
    assert checkpoint.parse_interval("2h").value == 7200.0
    assert checkpoint.parse_interval("90s").value == 90.0
    assert checkpoint.parse_interval("10").value == 600.0          # a bare number: minutes
    assert checkpoint.parse_interval("20000steps") == checkpoint.CheckpointInterval(20000, "steps")
    for off in ("off", "0", "none"):
        assert checkpoint.parse_interval(off).off
    for bad in ("5 parsecs", "-3min", "1.5steps", "min"):
        with pytest.raises(ValueError, match="checkpoint interval"):
            checkpoint.parse_interval(bad)


def test_interval_steps_are_whole_curve_intervals_of_the_measured_cost():
    every = 125
    assert checkpoint.interval_steps(checkpoint.parse_interval("1000steps"), 500, 1, every) == 1000
    assert checkpoint.interval_steps(checkpoint.parse_interval("1001steps"), 500, 1, every) == 1125
    assert checkpoint.interval_steps(checkpoint.parse_interval("3steps"), 500, 1, every) == every
    # wall time: steps = seconds x ranks / (cost x particles), rounded up to a multiple of every
    n = checkpoint.interval_steps(checkpoint.parse_interval("5min"), 15000, 2, every)
    exact = 300 * 2 / (DEM_RANK_SECONDS_PER_PARTICLE_STEP * 15000)
    assert n % every == 0 and exact <= n < exact + every
    # twice the ranks: twice the steps in the same wall time
    assert checkpoint.interval_steps(checkpoint.parse_interval("5min"), 15000, 4, 1) == \
        pytest.approx(2 * checkpoint.interval_steps(checkpoint.parse_interval("5min"), 15000, 2, 1), abs=1)


def write_curve(path, steps, value):
    lines = ["# step F"] + [f"{s} {value + s}" for s in steps]
    Path(path).write_text("\n".join(lines) + "\n")


def test_curve_segments_fold_into_one_curve(tmp_path):
    # first run to step 70 (killed), continued from 40 to 90 (killed), then from 80 to 120
    write_curve(tmp_path / "curve.txt", range(0, 80, 10), 0.0)
    write_curve(tmp_path / "curve.resume.40.txt", range(50, 100, 10), 1000.0)
    write_curve(tmp_path / "curve.resume.80.txt", range(90, 130, 10), 2000.0)
    assert checkpoint.merge_curves(tmp_path) == 13
    _, rows = checkpoint.read_rows(tmp_path / "curve.txt")
    assert rows[:, 0].tolist() == list(range(0, 130, 10))
    source = (rows[:, 1] - rows[:, 0]).tolist()
    assert source == [0.0] * 5 + [1000.0] * 4 + [2000.0] * 4
    assert not list(tmp_path.glob("curve.resume.*"))


def test_a_checkpoint_counts_once_its_thermo_line_is_in_the_log(tmp_path):
    for s in (3000, 6000, 9000):
        (tmp_path / f"checkpoint.{s}").write_bytes(b"x")
    thermo = "\n".join(f"{s} 0 1e-6 0.01 0.01 100 0 1e-12" for s in range(0, 6001, 1000))
    (tmp_path / "log.liggghts").write_text("Step CPULeft ...\n" + thermo + "\nrun 125 pre no post no\n")
    # 9000's file was being written when the run died: its thermo line never came
    assert checkpoint.complete_checkpoints(tmp_path) == [3000, 6000]


# ------------------------------------------------------------ kill and resume
def fourpoint_command(out, np_, driver, *extra):
    return [sys.executable, str(ROOT / "tools" / "bpm"), "fourpoint", "--out", str(out), "--scale",
            *map(str, SCALE), "--np", str(np_), "--dumps", "10", "--quiet", "--executable", str(driver),
            *extra]


def kill_at(curve, step, command, env=None, timeout=900):
    """Start `command` in its own session, kill -9 all of it once the curve file has reached `step`;
    returns the step reached (None: the run ended first)."""
    proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=env)
    t0, reached = time.time(), None
    while proc.poll() is None and time.time() - t0 < timeout:
        try:
            rows = [l for l in Path(curve).read_text().splitlines() if l.strip() and not l.startswith("#")]
            if rows and int(rows[-1].split()[0]) >= step:
                reached = int(rows[-1].split()[0])
                kill_session(proc.pid)
                break
        except (OSError, ValueError, IndexError):
            pass
        time.sleep(0.005)
    proc.wait()
    return reached


def broken_bonds(dem):
    """The bonds of the beam that are not intact in the last bond dump (atom ids, sorted)."""
    dat = read_data(dem / "beam.data")
    ids = dat.get("ids")
    bonds = {tuple(sorted((int(ids[i]) if ids is not None else i + 1,
                           int(ids[j]) if ids is not None else j + 1))) for i, j in dat["bonds"]}
    last = max(dem.glob("dump.bonds.*"), key=lambda p: int(p.name.split(".")[-1]))
    text = last.read_text().splitlines()
    start = next(k for k, l in enumerate(text) if l.startswith("ITEM: ENTRIES")) + 1
    intact = {tuple(sorted((int(float(r.split()[0])), int(float(r.split()[1])))))
              for r in text[start:] if r.strip() and float(r.split()[10]) == 0}
    return sorted(bonds - intact)


@pytest.fixture(scope="module", params=[1, 2], ids=["np1", "np2"])
def runs(request, tmp_path_factory, driver):
    np_ = request.param
    d = tmp_path_factory.mktemp(f"resume_np{np_}")
    whole, killed = d / "whole", d / "killed"
    subprocess.run(fourpoint_command(whole, np_, driver, "--checkpoint-every", EVERY), check=True,
                   capture_output=True)
    end = int(np.loadtxt(whole / "dem" / "curve.txt")[-1, 0])
    reached = kill_at(killed / "dem" / "curve.txt", end // 2,
                      fourpoint_command(killed, np_, driver, "--checkpoint-every", EVERY))
    assert reached is not None, "the run ended before it could be killed"
    before = dict(result=(killed / "result.json").exists(),
                  checkpoints=checkpoint.complete_checkpoints(killed / "dem"), reached=reached, end=end)
    res = subprocess.run([sys.executable, str(ROOT / "tools" / "bpm"), "fourpoint", "--resume", str(killed)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    return whole, killed, before, res.stderr


def test_the_run_was_killed_midway(runs):
    whole, killed, before, _ = runs
    assert not before["result"]
    assert before["checkpoints"] and before["checkpoints"][-1] <= before["reached"]
    assert 0.3 * before["end"] < before["reached"] < 0.8 * before["end"]


def test_resumed_from_its_last_checkpoint(runs):
    whole, killed, before, stderr = runs
    info = json.loads((killed / "dem" / "run.json").read_text())
    assert [c["step"] for c in info["continued"]] == [before["checkpoints"][-1]]
    assert f"continuing {killed / 'dem'} from checkpoint step {before['checkpoints'][-1]}" in stderr
    assert not list((killed / "dem").glob("checkpoint.*"))      # the finished run's are removed


def test_resumed_curve_equals_the_uninterrupted_one(runs):
    whole, killed, _, _ = runs
    a = np.loadtxt(whole / "dem" / "curve.txt")
    b = np.loadtxt(killed / "dem" / "curve.txt")
    assert a.shape == b.shape and (a[:, 0] == b[:, 0]).all()
    scale = np.maximum(np.abs(a).max(axis=0), 1e-300)
    err = (np.abs(a - b) / scale).max()
    print(f"resumed vs uninterrupted curve: max relative difference {err:.1e}")
    # without the forces of the checkpoint's step (fix restart/forces) it is ~5e-11 here
    assert err <= 1e-12


def test_resumed_run_breaks_the_same_bonds(runs):
    whole, killed, _, _ = runs
    a, b = broken_bonds(whole / "dem"), broken_bonds(killed / "dem")
    assert a and a == b
    ra = json.loads((whole / "result.json").read_text())
    rb = json.loads((killed / "result.json").read_text())
    assert (ra["broken_bonds"], ra["lost_bonds"]) == (rb["broken_bonds"], rb["lost_bonds"]) == (len(a), 0)
    for k in ("E_eq6", "E_zone", "F_max", "d_at_peak", "strength", "d_end"):
        assert rb[k] == pytest.approx(ra[k], rel=1e-10), k
    assert rb["failed"] and rb["stopped_after_failure"] == ra["stopped_after_failure"]


def test_resume_without_a_checkpoint_says_so(tmp_path, driver):
    out = tmp_path / "none"
    subprocess.run(fourpoint_command(out, 1, driver, "--checkpoint-every", "off"), check=True,
                   capture_output=True)
    res = subprocess.run([sys.executable, str(ROOT / "tools" / "bpm"), "bend", "--resume", str(out / "dem")],
                         capture_output=True, text=True)
    assert res.returncode != 0 and "wrote no checkpoints" in res.stderr


# ------------------------------------------------------------ the cluster task requeued
TASK_ENV = dict(SLURM_ARRAY_TASK_ID="0", BPM_SEEDS="1", BPM_SAMPLES="65.5", BPM_SCALE="0.3",
                BPM_CHECKPOINT="5000", BPM_VARS="-var runto failure", BPM_PYTHON=sys.executable)


def task(out, driver):
    env = dict(os.environ, BPM_OUT=str(out), BPM_EXE=str(driver),
               BPM_MPIRUN="mpirun --allow-run-as-root --oversubscribe -np 1", **TASK_ENV)
    return ["bash", str(ROOT / "examples" / "cluster" / "run_task.sh")], env


def test_a_requeued_cluster_task_continues_from_its_checkpoint(tmp_path, driver):
    """examples/cluster/run_task.sh (the paper deck, in-deck beam) killed at ~50 % of its loading and
    started again, as SLURM requeues a preempted task: it continues from its checkpoint and its curve
    equals the uninterrupted task's."""
    cmd, env = task(tmp_path / "whole", driver)
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    run = Path("sample_65.5") / "seed1"
    a = np.loadtxt(tmp_path / "whole" / run / "curve.txt")
    cmd, env = task(tmp_path / "killed", driver)
    reached = kill_at(tmp_path / "killed" / run / "curve.txt", a[-1, 0] // 2, cmd, env=env)
    assert reached is not None and not (tmp_path / "killed" / run / "result.json").exists()
    again = subprocess.run(cmd, env=env, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "continued from its checkpoint" in again.stdout
    b = np.loadtxt(tmp_path / "killed" / run / "curve.txt")
    assert a.shape == b.shape
    err = (np.abs(a - b) / np.maximum(np.abs(a).max(axis=0), 1e-300)).max()
    print(f"requeued task vs uninterrupted: curve max relative difference {err:.1e}")
    assert err <= 1e-12
    assert not list((tmp_path / "killed" / run).glob("checkpoint.*"))
