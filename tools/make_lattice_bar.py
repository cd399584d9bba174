#!/usr/bin/env python3
"""Simple-cubic lattice bar of bonded copper spheres for the tension example.

Bonds join lattice neighbours. Writes a LIGGGHTS data file and prints the
closed-form axial modulus of the lattice, E_lattice = k_n / a with
k_n = E_b A_b / L0 (each x-chain carries the load; transverse bonds are not
strained in uniform uniaxial stretch).
"""
import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from liggghts_data import write_data  # noqa: E402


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


def closed_form_modulus(E_b, D_b, radius, spacing, length_mode="surface"):
    rb = min(D_b, 2 * radius) / 2
    A = math.pi * rb ** 2
    L0 = spacing - 2 * math.sqrt(radius ** 2 - rb ** 2) if length_mode == "surface" \
        else spacing
    return E_b * A / L0 / spacing, A, L0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--shape", type=int, nargs=3, default=(20, 4, 4))
    p.add_argument("--spacing", type=float, default=40e-6)
    p.add_argument("--radius", type=float, default=15e-6)
    p.add_argument("--density", type=float, default=8930.0)
    p.add_argument("--E-b", type=float, default=6e9)
    p.add_argument("--D-b", type=float, default=20e-6)
    p.add_argument("--out", default="bar.data")
    p.add_argument("--summary", default="bar.json")
    a = p.parse_args(argv)
    idx, x, bonds = lattice_bar(*a.shape, a.spacing)
    types = np.where(idx[:, 0] == 0, 2, np.where(idx[:, 0] == a.shape[0] - 1, 3, 1))
    margin = 4 * a.spacing
    box = [(x[:, k].min() - margin, x[:, k].max() + margin) for k in range(3)]
    write_data(a.out, x, 2 * a.radius, a.density, bonds, box, types=types,
               n_atom_types=3, title="lattice bar: type 2 clamped end, type 3 pulled end")
    E_lat, A, L0 = closed_form_modulus(a.E_b, a.D_b, a.radius, a.spacing)
    summary = dict(particles=len(x), bonds=len(bonds), shape=list(a.shape),
                   spacing=a.spacing, bond_area=A, L0=L0,
                   chains=a.shape[1] * a.shape[2],
                   gauge_length=(a.shape[0] - 1) * a.spacing,
                   cross_section=a.shape[1] * a.shape[2] * a.spacing ** 2,
                   E_lattice_closed_form=E_lat)
    Path(a.summary).write_text(json.dumps(summary, indent=2))
    print(f"wrote {a.out}: {len(x)} particles, {len(bonds)} bonds; "
          f"closed-form lattice modulus {E_lat / 1e9:.4f} GPa")


if __name__ == "__main__":
    main()
