"""Quasi-static acceleration levers of the main job on
one beam: DEM four-point bending to failure (`bpm bend`) at several density
(mass) scaling factors and roller speeds; E (eq. 6), moment-zone E, peak
load and travel at the peak against the unaccelerated run (mass scale 1,
Table 1's 10 mm/s). Not a test: the table goes to bench/results_bending.md.

  PYTHONPATH=tools /usr/bin/python3 bench/mainjob_levers.py --out /tmp/levers \\
      --runs 1:0.01 25:0.01 100:0.01 400:0.01 100:0.02 100:0.04 [--np 1]

Each run is MASS_SCALE:VLOAD[:DT_FACTOR] (DT_FACTOR: the real-mass time step as
a multiple of the stable estimate bondlaw.stable_timestep, default 1); the first
is the reference. An existing run directory (OUT/ms{S}_v{V}[_dt{F}]/result.json)
is re-analysed, not rerun.
"""
from __future__ import annotations

import argparse
import json
import platform
import subprocess
import time
from pathlib import Path

from liggghts_bpm import bending, generator, inputs, strength
from liggghts_bpm.model import Beam, Rollers
from liggghts_bpm.io import read_data
from liggghts_bpm.params import TABLE3

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--params", default=str(ROOT / "inputs" / "sample_65.5.json"))
    ap.add_argument("--scale", type=float, nargs=3, default=(0.3, 0.45, 0.45))
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--runs", nargs="+", default=["1:0.01", "25:0.01", "100:0.01", "400:0.01",
                                                  "100:0.02", "100:0.04"])
    ap.add_argument("--travel-factor", type=float, default=1.6)
    ap.add_argument("--travel", type=float, default=None,
                    help="roller travel (m); default travel-factor x the static peak's")
    ap.add_argument("--np", type=int, default=1)
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    data, summary = out / "beam.data", out / "beam.json"
    if not data.exists():
        params = generator.load_params(a.params)
        params.setdefault("generator", {})["flat_faces"] = True
        generator.write_outputs(generator.generate(params, seed=a.seed, scale=tuple(a.scale)),
                                data, summary)
    dat = read_data(data)
    span, center, load_offset, g = inputs.resolve_setup(dat, summary=str(summary))
    b = TABLE3
    sla = strength.bending_strength(Beam.from_data(dat), b, Rollers(span, center, load_offset, g.roller_radius))
    travel = a.travel or a.travel_factor * sla["d_at_peak"]
    rows = []
    for spec in a.runs:
        ms, v, *f = (float(x) for x in spec.split(":"))
        dtf = f[0] if f else 1.0
        d = out / (f"ms{ms:g}_v{v:g}" + (f"_dt{dtf:g}" if dtf != 1.0 else ""))
        dt_real = dtf * bending.stable_timestep(dat, b.E_b, b.D_b)[0] if dtf != 1.0 else None
        if not (d / "result.json").exists():
            t0 = time.perf_counter()
            bending.bend(bending.BendingOptions(data=str(data), out=str(d), summary=str(summary),
                                               vload=v, deflection=travel, mass_scale=ms,
                                               dt=dt_real, np=a.np, quiet=True))
            info = json.loads((d / "run.json").read_text())
            info["wall_seconds_total"] = time.perf_counter() - t0
            (d / "run.json").write_text(json.dumps(info, indent=2))
        res = bending.analyse_dir(d)          # re-analysed with the current code
        info = json.loads((d / "run.json").read_text())
        rows.append((ms, v, dtf, res, info))
    ref = rows[0][3]
    print(f"beam: {dat['positions'].shape[0]} particles, {len(dat['bonds'])} bonds; static path "
          f"peak {sla['F_max'] * 1e3:.3f} mN at {sla['d_at_peak'] * 1e6:.3f} um; DEM travel "
          f"{travel * 1e6:.2f} um; np {a.np}; {platform.node()} "
          f"{subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
    print("| mass scale | roller speed (mm/s) | dt / stable estimate | dt (s) | steps | E eq. 6 (GPa) | vs ref | "
          "E zone (GPa) | vs ref | peak (mN) | vs ref | travel at peak (um) | vs ref | "
          "kinetic/work | force balance | quasi-static | failed | DEM wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")

    def rel(x, y):
        return f"{100 * (x / y - 1):+.2f} %"
    for ms, v, dtf, r, info in rows:
        print(f"| {ms:g} | {v * 1e3:g} | {dtf:g} | {r['dt']:.3e} | {info.get('nsteps', info['vars']['nsteps']):.0f} | "
              f"{r['E_beam'] / 1e9:.3f} | {rel(r['E_beam'], ref['E_beam'])} | "
              f"{r['E_zone'] / 1e9:.3f} | {rel(r['E_zone'], ref['E_zone'])} | "
              f"{r['F_max'] * 1e3:.3f} | {rel(r['F_max'], ref['F_max'])} | "
              f"{r['d_at_peak'] * 1e6:.3f} | "
              f"{rel(r['d_at_peak'], ref['d_at_peak'])} | "
              f"{r['kinetic_fraction']:.1e} | {r['force_balance']:.1e} | "
              f"{'yes' if r['quasi_static'] else 'NO'} | {'yes' if r['failed'] else 'NO'} | "
              f"{info.get('wall_seconds', float('nan')):.0f} |")


if __name__ == "__main__":
    main()
