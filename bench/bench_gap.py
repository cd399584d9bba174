#!/usr/bin/python3
"""Timing of the gap diagnosis: one `gap diagnose` (five compositions x three seeds, every effect's
grid), `gap benchmark --quick` and, with --full, the full benchmark.

    /usr/bin/python3 bench/bench_gap.py [--full] [--out bench/out/gap]

Each stage starts from an EMPTY simulation cache (fresh process, fresh cache folder), so the times include
generating every beam. Prints a Markdown block for bench/results_gap.md with the machine, the load of the other
processes while measuring (os.getloadavg before and after) and the times. Not a test: nothing is asserted.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
PY = "/usr/bin/python3"
CLI = [PY, "-m", "liggghts_bpm.gap.cli", "gap"]


def machine():
    cpu = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        mem = open("/proc/meminfo").readline().split(":", 1)[1].strip()
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} CPUs, {mem}, Linux {platform.release()}"


def timed(label, args, env):
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    load1 = os.getloadavg()[0]
    if proc.returncode != 0:
        print(proc.stdout[-3000:], proc.stderr[-3000:], file=sys.stderr)
        raise SystemExit(f"{label} failed with exit code {proc.returncode}")
    return dict(label=label, seconds=dt, load_before=load0, load_after=load1, command=" ".join(args[2:]))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--full", action="store_true", help="also time the full benchmark (up to two hours)")
    p.add_argument("--out", default=str(BENCH / "out" / "gap"))
    p.add_argument("--twin-effect", default="contacts")
    p.add_argument("--twin-magnitude", type=float, default=None, help="default: the effect's larger twin magnitude")
    a = p.parse_args(argv)
    out = Path(a.out)
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    sys.path.insert(0, str(ROOT / "tools"))
    from liggghts_bpm.gap import effects
    mag = a.twin_magnitude if a.twin_magnitude is not None else max(effects.INFO[a.twin_effect].twin_magnitudes)
    rows = []
    rows.append(timed("twin", CLI + ["twin", "--effect", a.twin_effect, "--magnitude", str(mag), "--seed", "7",
                                     "--out", str(out / "twin" / "EXP.csv"), "--quiet"], env))
    rows.append(timed("diagnose (5 compositions x 3 seeds, empty cache)",
                      CLI + ["diagnose", "--experiment", str(out / "twin" / "EXP.csv"), "--out",
                             str(out / "diagnose"), "--cache-dir", str(out / "cache_diagnose"), "--quiet"], env))
    rows.append(timed("diagnose again (disk cache warm)",
                      CLI + ["diagnose", "--experiment", str(out / "twin" / "EXP.csv"), "--out",
                             str(out / "diagnose2"), "--cache-dir", str(out / "cache_diagnose"), "--quiet"], env))
    rows.append(timed("benchmark --quick (empty cache)",
                      CLI + ["benchmark", "--quick", "--out", str(out / "quick"), "--quiet"], env))
    if a.full:
        rows.append(timed("benchmark (full, empty cache)", CLI + ["benchmark", "--out", str(out / "full"),
                                                                   "--quiet"], env))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    L = [f"Date: {_dt.datetime.utcnow():%Y-%m-%d %H:%M} UTC  ", f"Machine: {machine()}  ", f"Commit: {commit}  ",
         f"Command: `/usr/bin/python3 bench/bench_gap.py{' --full' if a.full else ''}`", "",
         "| stage | wall time | load avg before / after |", "|---|---|---|"]
    for r in rows:
        L.append(f"| {r['label']} | {r['seconds']:.0f} s ({r['seconds'] / 60:.1f} min) | "
                 f"{r['load_before']:.2f} / {r['load_after']:.2f} |")
    text = "\n".join(L) + "\n"
    (out / "results.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
