#!/usr/bin/env python3
"""Summary of the tension-bar example: modulus vs the closed form, peak load
vs the bond strength, bonds broken; writes a force-elongation plot."""
import argparse
import json
import math
from pathlib import Path

import numpy as np


def analyse(curve_file, summary_file, sigma_n=150e6, plot=None):
    s = json.loads(Path(summary_file).read_text())
    data = np.loadtxt(curve_file, comments="#")
    elong, force, broken = data[:, 0], data[:, 1], data[:, 2]
    strain = (elong - elong[0]) / s["gauge_length"]
    stress = force / s["cross_section"]
    intact = broken == 0
    # linear fit over 20-80 % of the pre-failure peak
    peak = stress[intact].max()
    sel = intact & (stress > 0.2 * peak) & (stress < 0.8 * peak)
    E_fit = np.polyfit(strain[sel], stress[sel], 1)[0]
    F_peak_expected = sigma_n * s["bond_area"] * s["chains"]
    result = dict(E_measured=E_fit, E_closed_form=s["E_lattice_closed_form"],
                  E_rel_diff=E_fit / s["E_lattice_closed_form"] - 1,
                  F_peak=force.max(), F_peak_expected=F_peak_expected,
                  F_peak_rel_diff=force.max() / F_peak_expected - 1,
                  bonds=s["bonds"], broken_final=int(broken[-1]))
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
        ax.plot(strain * 100, stress / 1e6, lw=1.5, label="musen/elastic DEM")
        ax.plot(strain[sel] * 100, E_fit * strain[sel] / 1e6, "--", lw=2,
                label=f"fit: E = {E_fit / 1e9:.3f} GPa")
        ax.axhline(F_peak_expected / s["cross_section"] / 1e6, color="gray", lw=0.8,
                   ls=":", label=r"$\sigma_n A_b$ per chain")
        ax.set_xlabel("nominal strain (%)")
        ax.set_ylabel("nominal stress (MPa)")
        ax.set_title(f"Lattice bar in tension ({s['particles']} particles)")
        ax.legend(frameon=False)
        fig.tight_layout()
        fig.savefig(plot)
    return result


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--curve", default="curve.txt")
    p.add_argument("--summary", default="bar.json")
    p.add_argument("--plot", default="tension_bar.png")
    a = p.parse_args()
    r = analyse(a.curve, a.summary, plot=a.plot)
    print("=== liggghts-bpm tension-bar example ===")
    print(f"lattice modulus: DEM {r['E_measured'] / 1e9:.4f} GPa, closed form "
          f"{r['E_closed_form'] / 1e9:.4f} GPa ({100 * r['E_rel_diff']:+.2f} %)")
    print(f"peak load: {r['F_peak'] * 1e3:.3f} mN, chains x sigma_n x A_b = "
          f"{r['F_peak_expected'] * 1e3:.3f} mN ({100 * r['F_peak_rel_diff']:+.2f} %)")
    print(f"bonds broken at the end: {r['broken_final']} of {r['bonds']}")
    print(f"plot: {a.plot}")


if __name__ == "__main__":
    main()
