"""The loading plan at full scale (liggghts_bpm.loading): full-scale beams of the archived study (bench/fullscale_dem/,
Table 1's beam, bent to failure at a constant 10 mm/s) bent again by `tools/bpm fourpoint --scale 1 --np 2` with its
loading plan (--speedup, default params.PLAN_SPEEDUP, until PLAN_SWITCH x the static path's first-break travel,
then 10 mm/s), and compared:
E (eq. 6 and moment zone), the load at the first bond break, the peak load and the strength, each against the
archived run of the same beam (same sample and seed: the generator is deterministic), with the quasi-static checks
and the DEM's wall time.

    PYTHONPATH=tools /usr/bin/python3 bench/loading_plan.py --runs /work/plan_runs [--run 62_s1 65.5_s2 69_s3]

--run makes the runs (tools/bpm fourpoint into RUNS/<name>; each about 8 minutes here, of which the static
strength ~3); without it the finished runs under RUNS are compared. Writes bench/results_loading_plan.md.
"""
import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from liggghts_bpm import bending, params

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
ARCHIVE = BENCH / "fullscale_dem"
FIELDS = (("E_eq6", "E (eq. 6)", 1e-9, "GPa"), ("E_zone", "E (zone)", 1e-9, "GPa"),
          ("F_first", "first-break load", 1e3, "mN"), ("F_max", "peak load", 1e3, "mN"),
          ("strength", "strength", 1e-6, "MPa"))


def first_break_loads(curve):
    """(load at the last curve point before the first bond break, load at the first point after it): the upper
    rollers' load (curve.txt of in.loading). The break lies between the two points. The first is the intact
    beam's load at most one curve interval before the break. The second can catch the break's own transient: the
    upper rollers' load spikes for a few hundred steps while the supports' reaction does not."""
    a = np.loadtxt(curve)
    k = int(np.argmax(a[:, 9] > 0))
    if not a[k, 9] > 0:
        return None, None
    return float(a[k - 1, 2]), float(a[k, 2])


def record(run, reanalyse=False):
    """A run's figures: its result.json; reanalyse: the DEM part analysed again with today's bending.analyse
    (a planned run's fit on the supports' reaction, ending where the slow-down starts)."""
    r = json.loads((run / "result.json").read_text())
    if reanalyse:
        dem = bending.analyse_dir(run / "dem")
        r.update(E_eq6=dem["E_beam"], E_zone=dem["E_zone"], F_max=dem["F_max"], strength=dem["strength"],
                 quasi_static=dem["quasi_static"], kinetic_fraction=dem["kinetic_fraction"],
                 force_balance=dem["force_balance"])
    r["F_first"], r["F_first_after"] = first_break_loads(run / "dem" / "curve.txt")
    return r


def make_run(name, runs, speedup, switch, safety):
    cu, seed = name.split("_s")
    out = runs / name
    cmd = [sys.executable, str(ROOT / "tools" / "bpm"), "fourpoint", "--scale", "1", "--np", "2",
           "--speedup", str(speedup), "--plan-switch", str(switch), "--timestep-safety", str(safety),
           "--travel-factor", "1.15", "--seed", seed, "--params", str(ROOT / "inputs" / f"sample_{cu}.json"),
           "--out", str(out)]
    t0 = time.time()
    with open(runs / f"{name}.log", "w") as log:
        subprocess.run(cmd, check=True, stdout=log, stderr=subprocess.STDOUT)
    return time.time() - t0


def dem_stage_seconds(result):
    """The DEM stage of a `fourpoint` run with its set-up (the static reference solve), as the archived runs
    counted it."""
    return result["seconds"]["dem"] + result["seconds"].get("dem_setup", 0.0)


def liggghts_seconds(run):
    """The wall time of the LIGGGHTS process alone (run.json): the DEM stage less its set-up (the static reference
    solve) and analysis."""
    return float(json.loads((run / "dem" / "run.json").read_text())["wall_seconds"])


def steps_of(run):
    """The DEM's steps to the end of the run (the last curve point)."""
    return int(np.loadtxt(run / "dem" / "curve.txt")[-1, 0])


def compare(runs, names):
    rows, lines = [], []
    for name in names:
        new_dir, old_dir = runs / name, ARCHIVE / name
        if not (new_dir / "result.json").exists():
            continue
        new, old = record(new_dir, reanalyse=True), record(old_dir)
        row = dict(name=name, particles=new["particles"], seconds_new=dem_stage_seconds(new),
                   seconds_old=dem_stage_seconds(old), liggghts=(liggghts_seconds(old_dir), liggghts_seconds(new_dir)),
                   quasi_static=new["quasi_static"],
                   kinetic=new["kinetic_fraction"], balance=new["force_balance"], plan=new.get("loading_plan"),
                   steps=(steps_of(old_dir), steps_of(new_dir)),
                   first_after=(old["F_first_after"], new["F_first_after"]))
        for key, *_ in FIELDS:
            row[key] = (old[key], new[key], new[key] / old[key] - 1 if old[key] and new[key] else None)
        rows.append(row)
    head = "| beam | particles | " + " | ".join(f"{label} archived → planned" for _, label, *_ in FIELDS) + \
        " | quasi-static (kinetic, balance) | steps archived → planned | DEM stage s archived → planned " \
        "| LIGGGHTS run s archived → planned |"
    lines += [head, "|" + "---|" * (len(FIELDS) + 6)]
    for r in rows:
        cells = []
        for key, _, f, unit in FIELDS:
            o, n, d = r[key]
            cells.append(f"{o * f:.4g} → {n * f:.4g} {unit} ({100 * d:+.2f} %)" if d is not None else "–")
        lines.append(f"| {r['name']} | {r['particles']} | " + " | ".join(cells)
                     + f" | {'yes' if r['quasi_static'] else 'NO'} ({r['kinetic']:.1e}, {r['balance']:.1e}) | "
                       f"{r['steps'][0]:,} → {r['steps'][1]:,} | {r['seconds_old']:.0f} → {r['seconds_new']:.0f} | "
                       f"{r['liggghts'][0]:.0f} → {r['liggghts'][1]:.0f} |")
    lines.append("")
    lines.append("First-break load: the last curve point before the first break (above); the first point after it, "
                 "which can catch the break's transient: "
                 + "; ".join(f"{r['name']} {r['first_after'][0] * 1e3:.2f} → {r['first_after'][1] * 1e3:.2f} mN "
                             f"({100 * (r['first_after'][1] / r['first_after'][0] - 1):+.2f} %)" for r in rows))
    worst = max((abs(r[key][2]) for r in rows for key, *_ in FIELDS if r[key][2] is not None), default=None)
    return rows, lines, worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=Path, required=True)
    ap.add_argument("--run", nargs="*", default=None, help="beams to run first (e.g. 62_s1 65.5_s2 69_s3)")
    ap.add_argument("--names", nargs="*", default=["62_s1", "65.5_s2", "69_s3"])
    ap.add_argument("--md", type=Path, default=None, help="write the table here")
    ap.add_argument("--speedup", type=float, default=params.PLAN_SPEEDUP, help="the plan's speed-up")
    ap.add_argument("--plan-switch", type=float, default=params.PLAN_SWITCH,
                    help="the plan's switch to 10 mm/s, x the static path's first-break travel")
    ap.add_argument("--timestep-safety", type=float, default=params.TIMESTEP_SAFETY,
                    help="the DEM time step, dt x omega_max of the real masses")
    a = ap.parse_args(argv)
    a.runs.mkdir(parents=True, exist_ok=True)
    for name in a.run or []:
        print(f"{name}: {make_run(name, a.runs, a.speedup, a.plan_switch, a.timestep_safety):.0f} s", flush=True)
    rows, lines, worst = compare(a.runs, a.names)
    print("\n".join(lines))
    print(f"largest |planned/archived - 1|: {100 * worst:.2f} %" if worst is not None else "no runs")
    if a.md:
        a.md.write_text("\n".join(lines) + "\n")
    return 0 if worst is not None and worst <= 0.02 and all(r["quasi_static"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
