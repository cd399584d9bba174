"""The tension-bar example: a simple-cubic lattice bar of bonded copper
spheres (bonds join lattice neighbours), its closed-form axial modulus
E_lattice = k_n / a with k_n = E_b A_b / L0 (each x-chain carries the load;
transverse bonds are not strained in uniform uniaxial stretch;
bondlaw.closed_form_modulus), and the analysis of its DEM run (modulus vs
the closed form, peak load vs the bond strength, bonds broken)."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .bondlaw import closed_form_modulus  # noqa: F401
from .io import DataFile, read_curve, write_data
from .params import COPPER, TABLE3


def lattice_bar(nx, ny, nz, spacing):
    idx = np.array([(i, j, k) for i in range(nx) for j in range(ny) for k in range(nz)])
    x = idx * spacing
    bonds = []
    lookup = {tuple(v): n for n, v in enumerate(idx)}
    for n, (i, j, k) in enumerate(idx):
        for di, dj, dk in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
            m = lookup.get((i + di, j + dj, k + dk))
            if m is not None:
                bonds.append((n, m))
    return idx, x, np.array(bonds)


@dataclass
class LatticeBar:
    """The `bpm lattice` options: lattice shape and spacing are the
    example's (not paper values); density (Table 2) and the bond (Table 3)."""
    shape: tuple = (20, 4, 4)
    spacing: float = 40e-6
    radius: float = 15e-6
    density: float = COPPER.density
    E_b: float = TABLE3.E_b
    D_b: float = TABLE3.D_b


def make_bar(bar: LatticeBar, out="bar.data", summary="bar.json"):
    """Write the bar's data file (type 2 clamped end, type 3 pulled end) and
    its summary JSON; returns the summary."""
    idx, x, bonds = lattice_bar(*bar.shape, bar.spacing)
    types = np.where(idx[:, 0] == 0, 2, np.where(idx[:, 0] == bar.shape[0] - 1, 3, 1))
    margin = 4 * bar.spacing
    box = [(x[:, k].min() - margin, x[:, k].max() + margin) for k in range(3)]
    write_data(out, DataFile(x, 2 * bar.radius, bar.density, bonds, box, types=types,
               n_atom_types=3, title="lattice bar: type 2 clamped end, type 3 pulled end"))
    E_lat, A, L0 = closed_form_modulus(bar.E_b, bar.D_b, bar.radius, bar.spacing)
    s = dict(particles=len(x), bonds=len(bonds), shape=list(bar.shape),
             spacing=bar.spacing, bond_area=A, L0=L0,
             chains=bar.shape[1] * bar.shape[2],
             gauge_length=(bar.shape[0] - 1) * bar.spacing,
             cross_section=bar.shape[1] * bar.shape[2] * bar.spacing ** 2,
             E_lattice_closed_form=E_lat)
    if summary:
        Path(summary).write_text(json.dumps(s, indent=2))
    return s


def analyse(curve_file, summary_file, sigma_n=TABLE3.sigma_n, plot=None):
    """Tension-bar summary: modulus fitted over 20-80 % of the pre-failure
    peak vs the closed form, peak load vs chains x sigma_n x A_b."""
    s = json.loads(Path(summary_file).read_text())
    data = read_curve(curve_file)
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
