"""Where a full-scale static modulus and static strength spend their time: cProfile of the main job's two static
calls (static.four_point_bending with Hertz rollers, strength.bending_strength) on one full-scale Table 4 beam
(Python generator, flat faces), one core. Prints the stages and the functions with the most own time.

    /usr/bin/python3 bench/profile_fullscale_static.py [--sample inputs/sample_65.5.json] [--seed 1] [--top 25]
"""
from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from liggghts_bpm import bending, inputs, mainjob  # noqa: E402
from liggghts_bpm.model import Beam, Loading, Rollers, SolveOptions  # noqa: E402
from liggghts_bpm import static as static_solver  # noqa: E402
from liggghts_bpm.io import read_data  # noqa: E402
from liggghts_bpm.params import TABLE1, TABLE3  # noqa: E402


def profiled(label, fn, top):
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    result = fn()
    prof.disable()
    seconds = time.perf_counter() - t0
    buf = io.StringIO()
    stats = pstats.Stats(prof, stream=buf).sort_stats("tottime")
    stats.print_stats(top)
    lines = [l for l in buf.getvalue().splitlines() if l.strip()]
    start = next(k for k, l in enumerate(lines) if l.lstrip().startswith("ncalls"))
    print(f"\n## {label}: {seconds:.1f} s (under cProfile)\n")
    print("\n".join(lines[start:start + top + 1]))
    return result, seconds


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", default=str(ROOT / "inputs" / "sample_65.5.json"))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--out", default=str(ROOT / "out" / "profile_static"))
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    _, data, summary = mainjob.make_beam(a.sample, a.seed, (1.0, 1.0, 1.0), out)
    print(f"beam: {a.sample}, seed {a.seed}, full scale, generated in {time.perf_counter() - t0:.1f} s")
    dat = read_data(data)
    geo = inputs.resolve_setup(dat, summary=str(summary))
    span, center, load_offset, g = geo
    bond, R = TABLE3, g.roller_radius or TABLE1.roller_radius
    print(f"{len(dat['radii'])} particles, {len(dat['bonds'])} bonds, span {span * 1e3:.3f} mm")
    nominal = bending.nominal_section(dat, bending.BendingOptions(data=str(data), summary=str(summary)))
    beam, rollers = Beam.from_data(dat), Rollers(span, center, load_offset, R)
    sla, t_strength = profiled("static strength (strength.bending_strength)", lambda: mainjob.static_strength(
        beam, rollers, bond), a.top)
    hertz, t_modulus = profiled("static modulus (static.four_point_bending, Hertz rollers)", lambda: (
        static_solver.four_point_bending(beam, bond, rollers, Loading(travel=sla["d_at_peak"]),
                                         SolveOptions(nominal=nominal), supports="hertz")), a.top)
    print(f"\nE (eq. 6) {hertz['E_load'] / 1e9:.4f} GPa in {t_modulus:.1f} s; strength "
          f"{sla['strength'] / 1e6:.2f} MPa in {t_strength:.1f} s ({len(sla['breaks'])} breaks)")


if __name__ == "__main__":
    main()
