"""Write LIGGGHTS data files for `atom_style hybrid sphere molecular`.

Atoms lines: id type x y z diameter density molID
Velocities:  id vx vy vz wx wy wz
Bonds:       id type atom1 atom2   (atom1 owns the bond's history)
"""
from __future__ import annotations

import numpy as np


def write_data(path, positions, diameters, densities, bonds,
               box, velocities=None, omegas=None, types=None,
               bond_types=None, n_atom_types=None, n_bond_types=None,
               extra_bonds_per_atom=0, molecule_ids=None,
               title="liggghts-bpm data file"):
    """Write a data file.

    positions (N,3), diameters (N,), densities (N,) in SI units; bonds (M,2)
    of 0-based particle indices (first index owns the bond); box is
    ((xlo, xhi), (ylo, yhi), (zlo, zhi)).
    """
    x = np.asarray(positions, dtype=float)
    n = len(x)
    d = np.broadcast_to(np.asarray(diameters, dtype=float), (n,))
    rho = np.broadcast_to(np.asarray(densities, dtype=float), (n,))
    bonds = np.asarray(bonds, dtype=int).reshape(-1, 2)
    types = np.ones(n, dtype=int) if types is None else np.asarray(types, dtype=int)
    btypes = (np.ones(len(bonds), dtype=int) if bond_types is None
              else np.asarray(bond_types, dtype=int))
    mol = np.ones(n, dtype=int) if molecule_ids is None else np.asarray(molecule_ids)
    n_atom_types = int(types.max()) if n_atom_types is None else n_atom_types
    n_bond_types = (int(btypes.max()) if len(btypes) else 1) if n_bond_types is None \
        else n_bond_types
    if len(bonds) and (bonds.min() < 0 or bonds.max() >= n):
        raise ValueError("bond refers to a particle index outside 0..N-1")
    if np.any(d <= 0) or np.any(rho <= 0):
        raise ValueError("diameters and densities must be positive")
    with open(path, "w") as f:
        f.write(f"{title}\n\n")
        f.write(f"{n} atoms\n{len(bonds)} bonds\n")
        f.write(f"{n_atom_types} atom types\n{n_bond_types} bond types\n")
        if extra_bonds_per_atom:
            f.write(f"{int(extra_bonds_per_atom)} extra bond per atom\n")
        f.write("\n")
        for (lo, hi), ax in zip(box, "xyz"):
            f.write(f"{lo!r} {hi!r} {ax}lo {ax}hi\n")
        f.write("\nAtoms\n\n")
        for k in range(n):
            f.write(f"{k+1} {types[k]} {x[k,0]!r} {x[k,1]!r} {x[k,2]!r} "
                    f"{d[k]!r} {rho[k]!r} {mol[k]}\n")
        if velocities is not None or omegas is not None:
            v = np.zeros((n, 3)) if velocities is None else np.asarray(velocities, float)
            w = np.zeros((n, 3)) if omegas is None else np.asarray(omegas, float)
            f.write("\nVelocities\n\n")
            for k in range(n):
                f.write(f"{k+1} {v[k,0]!r} {v[k,1]!r} {v[k,2]!r} "
                        f"{w[k,0]!r} {w[k,1]!r} {w[k,2]!r}\n")
        if len(bonds):
            f.write("\nBonds\n\n")
            for k, (a, b) in enumerate(bonds):
                f.write(f"{k+1} {btypes[k]} {a+1} {b+1}\n")
