"""How the packing seeds' scatter of E falls with the beam's size: the baseline's E (static path, linear) on
SEEDS packing seeds at three compositions for the campaign's beam and beams FACTORS x larger in every dimension;
the pooled variance of ln E over the seeds (each composition about its own mean) per size, and the exponent a of
var ln E ~ volume^-a fitted over the sizes (a = 1: independent regions of a fixed size average out). The gap
diagnosis's band report extrapolates the seed part of its band to a larger beam with a = 1.

  PYTHONPATH=tools /usr/bin/python3 bench/gap_band_scale.py [--seeds 8] [--factors 1,1.5,2] [--cache-dir DIR]
"""
import argparse
import json
import time
from multiprocessing import Pool

import numpy as np
from scipy import stats

from liggghts_bpm.gap import simulate as S

COMPOSITIONS = (0.62, 0.655, 0.69)


def solve(args):
    cu, seed, scale, cache_dir = args
    t0 = time.perf_counter()
    campaign = S.Campaign()
    beam = S.make_beam(cu, seed, scale, campaign, cache_dir)
    span, radius = S.geometry(scale)
    E = S.bend(S.base_network(beam), span, radius, want_bonds=False, want_strength=False)["E_app"]
    return dict(cu=cu, seed=seed, scale=list(scale), E=float(E), particles=int(len(beam["r"])),
                seconds=time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--factors", default="1,1.5,2")
    ap.add_argument("--cache-dir", default=None)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--out", default=None, help="write the solves and the fit as JSON here")
    a = ap.parse_args()
    factors = [float(f) for f in a.factors.split(",")]
    base = S.scale3(S.DEFAULT_SCALE)
    jobs = [(cu, s, tuple(f * x for x in base), a.cache_dir) for f in factors for cu in COMPOSITIONS
            for s in range(1, a.seeds + 1)]
    with Pool(a.processes) as pool:
        rows = pool.map(solve, sorted(jobs, key=lambda j: -j[2][0]))
    out = []
    for f in factors:
        sc = [f * x for x in base]
        mine = [r for r in rows if np.allclose(r["scale"], sc)]
        dev = []
        for cu in COMPOSITIONS:
            ln = np.log([r["E"] for r in mine if r["cu"] == cu])
            dev += list(ln - ln.mean())
        dof = len(dev) - len(COMPOSITIONS)
        var = float(np.sum(np.square(dev)) / dof)
        lo, hi = (dof * var / stats.chi2.ppf(q, dof) for q in (0.975, 0.025))
        out.append(dict(factor=f, volume=float(np.prod(sc)), particles=float(np.mean([r["particles"] for r in mine])),
                        seconds_per_solve=float(np.mean([r["seconds"] for r in mine])), var_lnE=var, dof=dof,
                        var_ci95=[float(lo), float(hi)], sd_percent=100 * var ** 0.5))
        print(f"beam x{f:g} ({out[-1]['particles']:.0f} particles, {out[-1]['seconds_per_solve']:.1f} s per solve): "
              f"seed sd of ln E {out[-1]['sd_percent']:.2f} % (var 95 % interval {lo:.2e}-{hi:.2e}, {dof} dof)")
    x = np.log([o["volume"] for o in out])
    y = np.log([o["var_lnE"] for o in out])
    w = np.array([o["dof"] / 2.0 for o in out])          # var of ln(var estimate) ~ 2 / dof
    A = np.vstack([np.ones_like(x), x]).T
    cov = np.linalg.inv(A.T @ (w[:, None] * A))
    coef = cov @ (A.T @ (w * y))
    a_hat, a_se = -coef[1], float(np.sqrt(cov[1, 1]))
    print(f"var ln E ~ volume^-a: a = {a_hat:.2f} +- {a_se:.2f} (a = 1: {abs(a_hat - 1) / a_se:.1f} standard errors "
          "away)")
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(dict(sizes=out, exponent=a_hat, exponent_se=a_se, solves=rows), fh, indent=1)


if __name__ == "__main__":
    main()
