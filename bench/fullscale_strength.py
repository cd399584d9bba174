"""Static-path flexural strength (sequentially linear analysis on the DEM's frictionless Hertz rollers, Table 3
bonds, uncalibrated) of the five Table 4 samples at full scale, seeds 1-3 (the paper's study at full scale, static path): the
peak load, the travel at the peak, eq. (7), how many bonds had broken at the peak and where the first cracks
opened. The beams are the ones `tools/bpm fourpoint --scale 1 --seed K` bends by DEM (generator, flat faces).
Writes OUT/rows.json (after every beam, so an interrupted run keeps what it did) and prints the table of
bench/results_fullscale_static.md.

  PYTHONPATH=tools /usr/bin/python3 bench/fullscale_strength.py [--out out/fullscale_strength] [--seeds 1 2 3]
"""
import argparse
import json
import time
from pathlib import Path

import numpy as np

from liggghts_bpm import generator, inputs, strength, study
from liggghts_bpm.model import Beam, Rollers
from liggghts_bpm.io import read_data
from liggghts_bpm.params import TABLE1, TABLE3, sample_path


def strength_row(sample, seed, work, scale=(1.0, 1.0, 1.0)):
    t0 = time.time()
    params = generator.load_params(sample_path(sample))
    params.setdefault("generator", {})["flat_faces"] = True
    beam = generator.generate(params, seed=seed, scale=scale)
    data, summary = work / "beam.data", work / "beam.json"
    generator.write_outputs(beam, data, summary)
    dat = read_data(data)
    span, center, load_offset, g = inputs.resolve_setup(dat, summary=str(summary))
    t1 = time.time()
    sla = strength.bending_strength(Beam.from_data(dat), TABLE3,
                                    Rollers(span, center, load_offset, g.roller_radius or TABLE1.roller_radius))
    if "F_max" not in sla:
        raise RuntimeError(f"{sample} seed {seed}: no critical state found ({sla.get('stop')})")
    first = sla.get("first_cracks", {})
    return dict(sample=sample, seed=seed, particles=int(beam["summary"]["particles"]),
                copper_vol_percent=100 * float(params["copper_vol_fraction"]),
                F_max=float(sla["F_max"]), d_at_peak=float(sla["d_at_peak"]), strength=float(sla["strength"]),
                broken_at_peak=int(sla["broken_at_peak"]),
                first_cracks_moment_zone=first.get("moment_zone"), first_cracks_lower_third=first.get("lower_third"),
                seconds_generate=t1 - t0, seconds_strength=time.time() - t1)


def run(out, seeds, scale=(1.0, 1.0, 1.0)):
    rows_path = out / "rows.json"
    rows = json.loads(rows_path.read_text()) if rows_path.exists() else []
    done = {(r["sample"], r["seed"]) for r in rows}
    for seed in seeds:
        for s in study.SAMPLES:
            if (s, seed) in done:
                continue
            r = strength_row(s, seed, out, scale)
            rows.append(r)
            print(f"{s} seed {seed}: {r['particles']} particles, peak {r['F_max'] * 1e3:.2f} mN at "
                  f"{r['d_at_peak'] * 1e6:.2f} um, strength {r['strength'] / 1e6:.2f} MPa "
                  f"({r['seconds_generate'] + r['seconds_strength']:.0f} s)", flush=True)
            rows_path.write_text(json.dumps(rows, indent=1))
    return rows


def table(rows):
    L = ["| vol% Cu | seeds | peak load (mN) | travel at peak (µm) | strength eq. 7 (MPa) | broken at peak | "
         "first 10 cracks: in the moment zone / in the lower third |", "|---|---|---|---|---|---|---|"]
    for s in study.SAMPLES:
        rs = [r for r in rows if r["sample"] == s]
        if not rs:
            continue

        def ms(key, f=1.0):
            v = np.array([r[key] for r in rs], float) * f
            return f"{v.mean():.2f} ± {v.std(ddof=1):.2f}" if len(v) > 1 else f"{v[0]:.2f}"
        zone = [r["first_cracks_moment_zone"] for r in rs if r["first_cracks_moment_zone"] is not None]
        low = [r["first_cracks_lower_third"] for r in rs if r["first_cracks_lower_third"] is not None]
        L.append(f"| {rs[0]['copper_vol_percent']:.1f} | {len(rs)} | {ms('F_max', 1e3)} | {ms('d_at_peak', 1e6)} | "
                 f"{ms('strength', 1e-6)} | {ms('broken_at_peak')} | "
                 + (f"{np.mean(zone) * 100:.0f} % / {np.mean(low) * 100:.0f} % |" if zone else "– |"))
    return "\n".join(L)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/fullscale_strength")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--scale", type=float, nargs=3, default=[1.0, 1.0, 1.0],
                   help="beam scale of Table 1 (a smaller one only to try the script)")
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    print(table(run(out, a.seeds, tuple(a.scale))))


if __name__ == "__main__":
    main()
