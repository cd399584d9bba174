"""Static-path E (eq. 6 and the moment zone; Hertz rollers, flat faces, Table 3 bonds, uncalibrated) of the five
Table 4 samples at full scale and at the study's 0.35 x 0.5 x 0.5, seeds 1-3 (static path
only): the size effect of the reduced beams. Writes OUT/rows.json and prints the table of
bench/results_fullscale_static.md.

  PYTHONPATH=tools /usr/bin/python3 bench/fullscale_static.py [--out out/fullscale_static] [--seeds 1 2 3]
"""
import argparse
import json
import time
from pathlib import Path

import numpy as np

from liggghts_bpm import study
from liggghts_bpm.params import TABLE3

SCALES = {"full": (1.0, 1.0, 1.0), "study": (0.35, 0.5, 0.5)}


def run(out, seeds):
    rows = []
    for seed in seeds:
        for name, sc in SCALES.items():
            for s in study.SAMPLES:
                t0 = time.time()
                r = study.predict(s, sc, seed, TABLE3, None, "hertz")
                r = {k: v for k, v in r.items() if isinstance(v, (int, float, str))}
                r.update(sample=s, seed=seed, scale=name, seconds=time.time() - t0)
                rows.append(r)
                print(f"{s} seed {seed} {name}: {r['particles']} particles, E {r['E_load'] / 1e9:.4f} GPa "
                      f"({r['seconds']:.0f} s)", flush=True)
                (out / "rows.json").write_text(json.dumps(rows, indent=1))
    return rows


def table(rows):
    def vals(sc, s, key="E_load"):
        return np.array([r[key] for r in rows if r["scale"] == sc and r["sample"] == s]) / 1e9
    ref = {sc: vals(sc, "sample_65.5.json").mean() for sc in SCALES}
    L = ["| vol% Cu | particles (full) | E eq. 6, full scale (GPa) | moment zone, full | E eq. 6, 0.35 × 0.5 × 0.5 "
         "| reduced / full | E/E(65.5 %), full | E/E(65.5 %), reduced |", "|---|---|---|---|---|---|---|---|"]
    for s in study.SAMPLES:
        f, z, st = vals("full", s), vals("full", s, "E_zone"), vals("study", s)
        n = [r["particles"] for r in rows if r["scale"] == "full" and r["sample"] == s]
        cu = [r["copper_vol_percent"] for r in rows if r["sample"] == s][0]
        L.append(f"| {cu:.1f} | {int(np.mean(n))} | {f.mean():.3f} ± {f.std(ddof=1):.3f} | {z.mean():.3f} ± "
                 f"{z.std(ddof=1):.3f} | {st.mean():.3f} ± {st.std(ddof=1):.3f} | {st.mean() / f.mean():.3f} | "
                 f"{f.mean() / ref['full']:.3f} | {st.mean() / ref['study']:.3f} |")
    return "\n".join(L)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/fullscale_static")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    print(table(run(out, a.seeds)))


if __name__ == "__main__":
    main()
