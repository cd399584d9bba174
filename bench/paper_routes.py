#!/usr/bin/python3
"""The two routes to a paper beam (examples/paper/README.md) side by side:
`in.sample_65.5` generating its beam in the deck, and the same deck bending a
`tools/bpm generate --flat-faces` beam (`-var source python`), seed by seed.

Seed k: the deck's five insertion seeds (seedA, seed1..seed4, primes > 10000)
are those of examples/cluster/run_task.sh (k = 1: in.generate_beam's defaults,
k > 1: the next primes after default + (k - 1) x 1000003); the generator gets
--seed k. The two generators draw from different random streams, so a pair is
two independent packings of the same recipe: a pair's difference holds the
packing scatter of both (a few % per beam at scale 0.4), the means the bias.

For every beam: DEM E (eq. 6 at the load rows) and moment-zone E
(`tools/bpm analyse`, nominal section) and the static solver's on the same data
file (liggghts_bpm.static, Hertz rollers, nominal section), the particles'
extents against the nominal section, the largest wall overlap.

    PYTHONPATH=tools /usr/bin/python3 bench/paper_routes.py --out out/paper_routes \\
        [--seeds 1 2 3 4 5 6] [--scale 0.4] [--np 2] [--analyse-only]

Not a test (a DEM run takes about 2 min on 2 ranks); results in bench/paper_routes.md.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from liggghts_bpm import bending, static
from liggghts_bpm.model import Beam, Loading, Rollers, SolveOptions
from liggghts_bpm.params import TABLE3
from liggghts_bpm.io import read_data
from liggghts_bpm.launcher import MPIRUN

ROOT = Path(__file__).resolve().parents[1]
DECK = ROOT / "examples" / "paper" / "in.sample_65.5"
DEFAULT_SEEDS = (49979687, 67867967, 86028121, 104395301, 122949823)   # in.generate_beam
NAMES = ("seedA", "seed1", "seed2", "seed3", "seed4")
TABLE1 = (4.27e-3, 2.56e-4, 2.35e-4)
SPAN0 = 3.6e-3
EB, NUB, DB = 6e9, 0.3, 20e-6


def is_prime(n):
    return n > 1 and all(n % d for d in range(2, int(n ** 0.5) + 1))


def next_prime(n):
    while not is_prime(n):
        n += 1
    return n


def deck_seeds(k):
    """The insertion seeds of seed k (examples/cluster/run_task.sh)."""
    if k == 1:
        return dict(zip(NAMES, DEFAULT_SEEDS))
    return {name: next_prime(s + (k - 1) * 1000003) for name, s in zip(NAMES, DEFAULT_SEEDS)}


def run(cmd, log):
    t0 = time.perf_counter()
    with open(log, "w") as fh:
        p = subprocess.run(cmd, cwd=ROOT, stdout=fh, stderr=subprocess.STDOUT)
    if p.returncode:
        sys.exit(f"failed ({p.returncode}): {' '.join(map(str, cmd))}; see {log}")
    return time.perf_counter() - t0


def paper(exe, np_, out_dir, scale, variables):
    cmd = [*MPIRUN, "-np", str(np_), str(exe), "-in", str(DECK), "-log", "none", "-echo", "none",
           "-var", "root", str(ROOT), "-var", "scale", str(scale), "-var", "dir", str(out_dir)]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    return cmd


def beam_record(data, scale):
    """Static E (Hertz rollers, nominal section), extents / nominal, wall overlap."""
    d = read_data(data)
    x, r, bonds = d["positions"], d["radii"], d["bonds"]
    b, h = TABLE1[1] * scale, TABLE1[2] * scale
    s = static.four_point_bending(Beam(x, r, bonds), TABLE3.replace(E_b=EB, nu_b=NUB, D_b=DB), Rollers(SPAN0 * scale),
                                  Loading(steps=40), SolveOptions(nominal=(b, h)), supports="hertz")
    pen = max(np.max(np.r_[r - x[:, a], x[:, a] + r - size]) for a, size in ((1, b), (2, h)))
    return dict(static_E=s["E_load"], static_zone=s["E_zone"], particles=len(r), bonds=len(bonds),
                b_ratio=float(np.ptp(np.r_[x[:, 1] - r, x[:, 1] + r]) / b),
                h_ratio=float(np.ptp(np.r_[x[:, 2] - r, x[:, 2] + r]) / h),
                wall_overlap=float(max(pen, 0.0)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "paper_routes")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6])
    ap.add_argument("--scale", type=float, default=0.4)
    ap.add_argument("--np", type=int, default=2)
    ap.add_argument("--exe", type=Path, default=ROOT / "build" / "liggghts-bpm")
    ap.add_argument("--analyse-only", action="store_true", help="only tabulate finished runs")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k in a.seeds:
        deck_dir, py_dir = a.out / f"deck_seed{k}", a.out / f"python_seed{k}"
        py_data = a.out / f"python_seed{k}.data"
        if not a.analyse_only:
            run(paper(a.exe, a.np, deck_dir, a.scale, deck_seeds(k)), a.out / f"deck_seed{k}.log")
            run([sys.executable, str(ROOT / "tools" / "bpm"), "generate", "--params",
                 str(ROOT / "inputs" / "sample_65.5.json"), "--scale", str(a.scale), "--flat-faces",
                 "--seed", str(k), "--out", str(py_data)], a.out / f"python_seed{k}.gen.log")
            run(paper(a.exe, a.np, py_dir, a.scale, dict(source="python", data=py_data)),
                a.out / f"python_seed{k}.log")
        for route, run_dir, data in (("deck", deck_dir, deck_dir / "beam.data"),
                                     ("python", py_dir, py_data)):
            res = bending.analyse_dir(run_dir)
            rows.append(dict(seed=k, route=route, E=res["E_beam"], zone=res["E_zone"],
                             qs=res["quasi_static"], **beam_record(data, a.scale)))
    print("| seed | route | particles | extents b, h / nominal | wall overlap (um) | E eq. 6 (GPa) "
          "| E zone (GPa) | quasi-static | static E eq. 6 / zone (GPa) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['seed']} | {r['route']} | {r['particles']} | {r['b_ratio']:.4f}, {r['h_ratio']:.4f} "
              f"| {r['wall_overlap'] * 1e6:.2f} | {r['E'] / 1e9:.3f} | {r['zone'] / 1e9:.3f} "
              f"| {'yes' if r['qs'] else 'NO'} | {r['static_E'] / 1e9:.3f} / {r['static_zone'] / 1e9:.3f} |")
    print()
    print("| seed | deck/python - 1: E eq. 6 | E zone | static E eq. 6 | static zone |")
    print("| --- | --- | --- | --- | --- |")
    ratios = []
    for k in a.seeds:
        d, p = (next(r for r in rows if r["seed"] == k and r["route"] == route)
                for route in ("deck", "python"))
        q = [d[key] / p[key] - 1 for key in ("E", "zone", "static_E", "static_zone")]
        ratios.append(q)
        print(f"| {k} | " + " | ".join(f"{v * 100:+.1f} %" for v in q) + " |")
    means = {route: {key: np.mean([r[key] for r in rows if r["route"] == route])
                     for key in ("E", "zone", "static_E", "static_zone")} for route in ("deck", "python")}
    print("| mean | " + " | ".join(f"{(means['deck'][key] / means['python'][key] - 1) * 100:+.1f} %"
                                   for key in ("E", "zone", "static_E", "static_zone"))
          + " (of the means) |")


if __name__ == "__main__":
    main()
