"""LIGGGHTS I/O: data files for `atom_style hybrid sphere molecular`.

Atoms lines: id type x y z diameter density molID [ix iy iz]
Velocities:  id vx vy vz wx wy wz
Bonds:       id type atom1 atom2   (atom1 owns the bond's history)

Also the one reader of text dumps (dump custom / dump local), of thermo
blocks in a log or screen output, and of curve files (fix print columns).
A data file's header may carry the beam's bending geometry as comment lines
`# bpm-geometry KEY VALUE...` after the title (written by the generator,
read back by read_data as dat["geometry"]; LIGGGHTS skips '#' comments in
the header, and every line stays far below its 256-character line buffer).
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

GEOMETRY_TAG = "# bpm-geometry"
MAX_HEADER_LINE = 200       # LIGGGHTS reads the header with fgets into 256 characters


def geometry_lines(geometry):
    """Header comment lines carrying `geometry` (a dict of numbers, lists
    of numbers and strings): '# bpm-geometry key json-value'."""
    out = []
    for k, v in (geometry or {}).items():
        line = f"{GEOMETRY_TAG} {k} {json.dumps(v, separators=(',', ':'))}"
        if len(line) > MAX_HEADER_LINE:
            if not isinstance(v, str):
                raise ValueError(f"geometry entry {k!r} too long for a data file header line")
            line = f"{GEOMETRY_TAG} {k} {json.dumps(v[:MAX_HEADER_LINE - len(k) - 30] + '...')}"
        out.append(line)
    return out


def header_geometry(lines):
    """The geometry dict of the header comment lines written by
    geometry_lines, else None."""
    g = {}
    for line in lines:
        if line.startswith(GEOMETRY_TAG + " "):
            key, _, value = line[len(GEOMETRY_TAG) + 1:].partition(" ")
            g[key] = json.loads(value)
    return g or None


@dataclass(frozen=True, eq=False)
class DataFile:
    """What a data file holds.

    positions (N,3), diameters (N,), densities (N,) in SI units; bonds (M,2)
    of 0-based particle indices (first index owns the bond); box is
    ((xlo, xhi), (ylo, yhi), (zlo, zhi)); geometry: the beam's bending
    set-up (dict), written as header comment lines (geometry_lines);
    images (N,3) integers: image flags after molID (else none, i.e. 0).
    """
    positions: object
    diameters: object
    densities: object
    bonds: object
    box: object
    velocities: object = None
    omegas: object = None
    types: object = None
    bond_types: object = None
    n_atom_types: int | None = None
    n_bond_types: int | None = None
    extra_bonds_per_atom: int = 0
    molecule_ids: object = None
    bond_coeffs: object = None
    title: str = "liggghts-bpm data file"
    geometry: dict | None = None
    images: object = None


def write_data(path, data: DataFile):
    """Write the data file `data` to path."""
    positions, diameters, densities, bonds, box = data.positions, data.diameters, data.densities, data.bonds, \
        data.box
    velocities, omegas, types, bond_types = data.velocities, data.omegas, data.types, data.bond_types
    n_atom_types, n_bond_types, extra_bonds_per_atom = data.n_atom_types, data.n_bond_types, \
        data.extra_bonds_per_atom
    molecule_ids, bond_coeffs, geometry, images = data.molecule_ids, data.bond_coeffs, data.geometry, data.images
    title = data.title.replace("\n", " ")
    x = np.asarray(positions, dtype=float)
    n = len(x)
    d = np.broadcast_to(np.asarray(diameters, dtype=float), (n,))
    rho = np.broadcast_to(np.asarray(densities, dtype=float), (n,))
    bonds = np.asarray(bonds, dtype=int).reshape(-1, 2)
    types = np.ones(n, dtype=int) if types is None else np.asarray(types, dtype=int)
    btypes = (np.ones(len(bonds), dtype=int) if bond_types is None
              else np.asarray(bond_types, dtype=int))
    mol = np.ones(n, dtype=int) if molecule_ids is None else np.asarray(molecule_ids)
    img = None if images is None else np.asarray(images, dtype=int).reshape(n, 3)
    n_atom_types = int(types.max()) if n_atom_types is None else n_atom_types
    n_bond_types = (int(btypes.max()) if len(btypes) else 1) if n_bond_types is None \
        else n_bond_types
    if len(bonds) and (bonds.min() < 0 or bonds.max() >= n):
        raise ValueError("bond refers to a particle index outside 0..N-1")
    if np.any(d <= 0) or np.any(rho <= 0):
        raise ValueError("diameters and densities must be positive")
    with open(path, "w") as f:
        f.write(f"{title}\n")
        for line in geometry_lines(geometry):
            f.write(line + "\n")
        f.write("\n")
        f.write(f"{n} atoms\n{len(bonds)} bonds\n")
        f.write(f"{n_atom_types} atom types\n{n_bond_types} bond types\n")
        if extra_bonds_per_atom:
            f.write(f"{int(extra_bonds_per_atom)} extra bond per atom\n")
        f.write("\n")
        for (lo, hi), ax in zip(box, "xyz"):
            f.write(f"{lo!r} {hi!r} {ax}lo {ax}hi\n")
        f.write("\nAtoms\n\n")
        for k in range(n):
            flags = "" if img is None else f" {img[k,0]} {img[k,1]} {img[k,2]}"
            f.write(f"{k+1} {types[k]} {x[k,0]!r} {x[k,1]!r} {x[k,2]!r} "
                    f"{d[k]!r} {rho[k]!r} {mol[k]}{flags}\n")
        if bond_coeffs is not None:
            f.write("\nBond Coeffs\n\n")
            for k, c in enumerate(bond_coeffs):
                f.write(f"{k+1} {c}\n")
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


def read_data(path):
    """Read a data file written for `hybrid sphere molecular` (as above).

    Returns dict with ids, types, positions (N,3), radii (N,), densities,
    bonds (M,2) as 0-based indices in file order, bond_types, box, title and
    geometry (the header's bpm-geometry lines, or None).
    """
    with open(path) as f:
        lines = f.read().splitlines()
    box = [None, None, None]
    counts = {}
    k = 1
    while k < len(lines):
        s = lines[k].split("#")[0].strip()
        if s in ("Atoms", "Velocities", "Bonds", "Masses", "Bond Coeffs") or \
                s.startswith("Atoms"):
            break
        parts = s.split()
        if len(parts) >= 2 and parts[-1] in ("atoms", "bonds"):
            counts[parts[-1]] = int(parts[0])
        for a, ax in enumerate("xyz"):
            if s.endswith(f"{ax}lo {ax}hi"):
                box[a] = (float(parts[0]), float(parts[1]))
        k += 1
    header = lines[:k]
    sections = {}
    while k < len(lines):
        name = lines[k].split("#")[0].strip()
        if not name:
            k += 1
            continue
        k += 1
        while k < len(lines) and not lines[k].strip():
            k += 1
        rows = []
        while k < len(lines) and lines[k].strip():
            rows.append(lines[k].split("#")[0].split())
            k += 1
        sections[name.split()[0]] = rows
    if "Atoms" not in sections:
        raise ValueError(f"{path}: no Atoms section")
    atoms = np.array(sections["Atoms"], dtype=float)
    if atoms.shape[1] < 8:
        raise ValueError(f"{path}: Atoms lines need 'id type x y z diameter density molID'")
    order = np.argsort(atoms[:, 0])
    atoms = atoms[order]
    ids = atoms[:, 0].astype(int)
    index = {i: n for n, i in enumerate(ids)}
    bonds = np.zeros((0, 2), dtype=int)
    btypes = np.zeros(0, dtype=int)
    if "Bonds" in sections:
        b = np.array(sections["Bonds"], dtype=int)
        btypes = b[:, 1]
        try:
            bonds = np.array([[index[a], index[c]] for a, c in b[:, 2:4]], dtype=int)
        except KeyError as e:
            raise ValueError(f"{path}: bond refers to unknown atom {e}") from None
    if counts.get("atoms", len(ids)) != len(ids):
        raise ValueError(f"{path}: header says {counts['atoms']} atoms, found {len(ids)}")
    if counts.get("bonds", len(bonds)) != len(bonds):
        raise ValueError(f"{path}: header says {counts['bonds']} bonds, found {len(bonds)}")
    return dict(ids=ids, types=atoms[:, 1].astype(int), positions=atoms[:, 2:5],
                radii=atoms[:, 5] / 2, densities=atoms[:, 6], bonds=bonds,
                bond_types=btypes, box=box, title=lines[0] if lines else "",
                geometry=header_geometry(header))


# --- dumps ---------------------------------------------------------------

BOND_COLS = ["atom1", "atom2", "type", "strain", "Fn", "Ft", "Mn", "Mt", "sigma", "tau", "broken"]


def read_dump_snapshots(path, item="ITEM: ATOMS", columns=None):
    """Every snapshot of a LAMMPS text dump: list of (step, columns, array).
    `item`: the section header ("ITEM: ATOMS" for dump custom, "ITEM:
    ENTRIES" for dump local, whose columns are given)."""
    with open(path) as f:
        lines = f.read().splitlines()
    snaps = []
    k = 0
    while k < len(lines):
        if not lines[k].startswith("ITEM: TIMESTEP"):
            k += 1
            continue
        step, n = int(lines[k + 1]), int(lines[k + 3])
        j = k + 4
        while not lines[j].startswith(item):
            j += 1
        cols = list(columns or lines[j].split()[2:])
        arr = np.loadtxt(lines[j + 1:j + 1 + n], ndmin=2) if n else np.zeros((0, len(cols)))
        snaps.append((step, cols, arr))
        k = j + 1 + n
    return snaps


def read_dump(path, item="ITEM: ATOMS", columns=None):
    """The first snapshot of a text dump: (step, {column: array})."""
    snaps = read_dump_snapshots(path, item, columns)
    if not snaps:
        raise ValueError(f"{path}: no 'ITEM: TIMESTEP' snapshot")
    step, cols, arr = snaps[0]
    return step, {c: arr[:, i] for i, c in enumerate(cols)}


def read_particle_dump(path):
    return read_dump(path, "ITEM: ATOMS")


def read_bond_dump(path):
    """A dump local of compute bond/musen/local (columns BOND_COLS)."""
    return read_dump(path, "ITEM: ENTRIES", BOND_COLS)


# --- logs and curve files -----------------------------------------------

def parse_thermo_blocks(text):
    """Every thermo block of a log or screen text (header 'Step ...' until
    'Loop time'): list of (columns, array)."""
    lines = text.splitlines()
    blocks = []
    for k, line in enumerate(lines):
        if line.strip().startswith("Step "):
            cols = line.split()
            rows = []
            for row in lines[k + 1:]:
                if row.startswith("Loop time"):
                    break
                parts = row.split()
                if len(parts) != len(cols):
                    continue
                try:
                    rows.append([float(p) for p in parts])
                except ValueError:
                    continue
            blocks.append((cols, np.array(rows)))
    return blocks


def parse_thermo(text):
    """The last thermo block as a dict of column -> array."""
    blocks = parse_thermo_blocks(text)
    if not blocks:
        raise AssertionError("no thermo output found")
    cols, data = blocks[-1]
    return {c: data[:, i] for i, c in enumerate(cols)}


def thermo_row(line, ncols):
    """The numbers of one thermo line with `ncols` columns (an integer step
    first), else None: for following a run line by line."""
    parts = line.split()
    if len(parts) != ncols or not parts[0].isdigit():
        return None
    try:
        return [float(p) for p in parts]
    except ValueError:
        return None


def read_curve(path, columns=None):
    """A curve file (fix print / text columns, '#' comments): the array, or
    a dict column -> array when `columns` names them."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    if columns is None:
        return data
    return {c: data[:, k] for k, c in enumerate(columns)}
