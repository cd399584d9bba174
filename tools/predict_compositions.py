#!/usr/bin/env python3
"""Fast-path prediction of the flexural modulus at the paper's compositions:
generate each sample of inputs/ (tools/generate_beam.py, flat faces), solve the
quasi-static four-point bending of its bonded network (tools/static_beam.py
with the DEM's supports: frictionless Hertz rollers; --supports rows for one
rigid particle row per roller, which is far too stiff on random beams),
optionally calibrate E_b to a target modulus at the calibration sample (E is
proportional to E_b for rigid rows, nearly so with Hertz rollers: the
calibration is iterated), and plot E versus copper content.

    tools/predict_compositions.py --out out/compositions [--scale S] \
        [--calibrate-to E_target] [--experiment exp.csv]

exp.csv: lines 'vol_percent,E_Pa[,error_Pa]'.
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import generate_beam  # noqa: E402
import static_beam  # noqa: E402
from bending_pictures import modulus_vs_copper  # noqa: E402

SAMPLES = ["sample_62.json", "sample_64.json", "sample_65.5.json", "sample_67.json",
           "sample_69.json"]
CALIBRATION = "sample_65.5.json"


def beam(sample, scale, seed, flat=True):
    params = generate_beam.load_params(HERE.parent / "inputs" / sample)
    if flat:
        params.setdefault("generator", {})["flat_faces"] = True
    t0 = time.time()
    g = generate_beam.generate(params, seed, scale)
    g["seconds"] = time.time() - t0
    return g


def solve(g, E_b, nu_b, D_b, span, supports):
    return static_beam.four_point_bending(g["positions"], g["radii"], g["bonds"], E_b, nu_b,
                                          D_b, span, supports=supports)


def predict(sample, scale, seed, E_b, nu_b, D_b, span, supports="hertz", g=None):
    g = g or beam(sample, scale, seed)
    res = solve(g, E_b, nu_b, D_b, span, supports)
    return dict(sample=sample, copper_vol_percent=100 * g["summary"]["copper_vol_fraction"],
                particles=len(g["radii"]), bonds=len(g["bonds"]), E_load=res["E_load"],
                E_mid=res["E_mid"], E_zone=res["E_zone"], seconds_generate=g["seconds"],
                seconds_solve=res["seconds"], supports=supports)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/compositions")
    p.add_argument("--scale", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--bond", nargs=3, type=float, default=(6e9, 0.3, 20e-6),
                   metavar=("E_b", "nu_b", "D_b"))
    p.add_argument("--calibrate-to", type=float, default=None,
                   help="target modulus (Pa) at 65.5 vol%%: E_b is scaled to hit it")
    p.add_argument("--supports", choices=("hertz", "rows"), default="hertz")
    p.add_argument("--experiment", default=None)
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    E_b, nu_b, D_b = a.bond
    span = 3.6e-3 * a.scale
    beams = {s: beam(s, a.scale, a.seed) for s in SAMPLES}
    if a.calibrate_to:
        # secant on E(E_b) at the calibration sample (exactly linear with rigid
        # rows; the Hertz rollers' compliance does not scale with E_b)
        g = beams[CALIBRATION]
        E_sim = solve(g, E_b, nu_b, D_b, span, a.supports)["E_load"]
        for _ in range(6):
            if abs(E_sim / a.calibrate_to - 1) < 1e-3:
                break
            E_b *= a.calibrate_to / E_sim
            E_sim = solve(g, E_b, nu_b, D_b, span, a.supports)["E_load"]
    rows = [predict(s, a.scale, a.seed, E_b, nu_b, D_b, span, a.supports, beams[s])
            for s in SAMPLES]
    summary = dict(E_b=E_b, nu_b=nu_b, D_b=D_b, scale=a.scale, seed=a.seed, span=span,
                   calibrated_to=a.calibrate_to, samples=rows)
    (out / "compositions.json").write_text(json.dumps(summary, indent=2))
    exp = None
    if a.experiment:
        exp = np.loadtxt(a.experiment, delimiter=",", ndmin=2)
    modulus_vs_copper(out / "modulus_vs_copper.png",
                      [(r["copper_vol_percent"], r["E_load"]) for r in rows], exp,
                      label=f"static solver ({a.supports} supports), musen/elastic bonds "
                            f"(E_b {E_b / 1e9:.2f} GPa)")
    print(f"E_b = {E_b / 1e9:.3f} GPa{' (calibrated)' if a.calibrate_to else ''}, "
          f"scale {a.scale}")
    print(" vol% Cu  particles   bonds   E eq.6 (GPa)  E midspan  E moment zone   gen s  solve s")
    for r in rows:
        print(f"  {r['copper_vol_percent']:6.2f}  {r['particles']:9d} {r['bonds']:7d}"
              f"   {r['E_load'] / 1e9:11.3f}  {r['E_mid'] / 1e9:9.3f}  {r['E_zone'] / 1e9:13.3f}"
              f"  {r['seconds_generate']:6.1f}  {r['seconds_solve']:7.1f}")
    print(f"plot: {out / 'modulus_vs_copper.png'}")
    return summary


if __name__ == "__main__":
    main()
