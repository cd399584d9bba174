#!/usr/bin/python3
"""Speed of the static strength (sequentially linear analysis, liggghts_bpm.strength):
the low-rank (Woodbury) bond removal on one sparse LU against refactorising the
network after every break, on the gap simulator's default beam (generator,
sample 65.5, flat faces, scale 0.3 x 0.4 x 0.5: ~950 particles, ~2900 bonds).

    PYTHONPATH=tools /usr/bin/python3 bench/bench_strength.py [--seeds 1 2 3] [--scale 0.3 0.4 0.5]

Both variants must give the same break sequence and peak load (checked). Not a test.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from liggghts_bpm import generator, strength
from liggghts_bpm.model import BreakableNetwork
from liggghts_bpm.params import TABLE3, BeamGeometry


class Refactorised(strength.HertzBending):
    """The same loading, rebuilt from scratch (new LU, new contact columns) after each break."""

    def __init__(self, *args, **kw):
        self.args, self.kw = args, kw
        super().__init__(*args, **kw)
        self.removed = np.zeros(len(self.pairs), bool)

    def remove(self, k):
        self.removed[np.atleast_1d(k)] = True
        x, r, pairs, blocks = self.args[:4]
        reduced = blocks.copy()
        reduced[self.removed] *= self.model.residual
        super().__init__(x, r, pairs, reduced, *self.args[4:], **self.kw)


def run(beam, loading_cls, geo):
    x, r, bonds = beam["positions"], beam["radii"], beam["bonds"]
    blocks, Rb = strength.bond_network(x, r, bonds, TABLE3.E_b, TABLE3.nu_b, TABLE3.D_b)
    t0 = time.perf_counter()
    load = loading_cls(x, r, bonds, blocks, geo.support_span, geo.roller_radius, geo.load_offset,
                       geo.center)
    network = BreakableNetwork(x, bonds, blocks, Rb, TABLE3.sigma_n, TABLE3.sigma_t)
    res = strength.sequentially_linear(load, network,
                                       d_start=1e-3 * geo.support_span)
    return res, time.perf_counter() - t0


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--scale", type=float, nargs=3, default=[0.3, 0.4, 0.5])
    a = p.parse_args()
    params = generator.load_params("inputs/sample_65.5.json")
    params.setdefault("generator", {})["flat_faces"] = True
    print("| seed | particles | bonds | breaks | peak (mN) | Woodbury (s) | refactorised (s) | speed-up |")
    print("|---|---|---|---|---|---|---|---|")
    for seed in a.seeds:
        g = generator.generate(params, seed=seed, scale=tuple(a.scale), log=lambda m: None)
        geo = BeamGeometry.from_dict(g["summary"]["bending_geometry"])
        fast, t_fast = run(g, strength.HertzBending, geo)
        slow, t_slow = run(g, Refactorised, geo)
        same = [b["bond"] for b in fast["breaks"]] == [b["bond"] for b in slow["breaks"]]
        Ff = max(s["F"] for s in fast["steps"])
        Fs = max(s["F"] for s in slow["steps"])
        assert same and abs(Ff / Fs - 1) < 1e-6, (same, Ff, Fs)
        print(f"| {seed} | {len(g['radii'])} | {len(g['bonds'])} | {len(fast['breaks'])} | "
              f"{Ff * 1e3:.3f} | {t_fast:.2f} | {t_slow:.2f} | {t_slow / t_fast:.1f}x |")


if __name__ == "__main__":
    main()
