"""A fair comparison with the stock LIGGGHTS models (bench/results_stock.md).

- harmonic_bond_types: stock `bond_style harmonic` (E = K (r - r0)^2, one K and
  r0 per bond type) with every bond at its own rest length: the bonds are
  binned into the fewest types for which no bond starts pre-strained by more
  than max_prestrain, |r - r0|/r0, and whose K lies within stiffness_tol of
  K = k_n/2, k_n = E_b A_b/L0 of musen/elastic (the same normal stiffness: a
  central spring of the same axial law, F = 2K (r - r0) = k_n (L - L0)).
- relaxation: the damped relaxation run before loading (in.relax_damped).
- modulus_verdict: whether a bending run determined a modulus at all.
- maxwell_count / central_force_floppy_modes: why a central-force network at
  mean coordination Z ~ 6 is floppy (Maxwell counting, and the rank of the
  network's rigidity matrix).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .bondlaw import normal_stiffness

MAX_PRESTRAIN = 1e-4
STIFFNESS_TOL = 1e-3


def greedy_classes(values, rel_halfwidth):
    """Class index of every value such that each class [lo, hi] has its centre
    c = (lo + hi)/2 within rel_halfwidth of every member, |v - c|/c <=
    (hi - lo)/(hi + lo) <= rel_halfwidth, with the fewest classes (greedy on
    the sorted values is optimal in 1D). Returns (classes, centres)."""
    v = np.asarray(values, float)
    if v.size and v.min() <= 0:
        raise ValueError("greedy_classes needs positive values")
    order = np.argsort(v, kind="stable")
    cls = np.empty(len(v), dtype=int)
    k, lo = -1, None
    for idx in order:
        x = v[idx]
        if lo is None or (x - lo) > rel_halfwidth * (x + lo):
            k += 1
            lo = x
        cls[idx] = k
    centres = np.array([0.5 * (v[cls == c].min() + v[cls == c].max()) for c in range(k + 1)])
    return cls, centres


def bond_prestrain(x, bonds, btypes, r0_of_type):
    """|r - r0|/r0 of every bond at the positions x: the strain a harmonic
    bond starts with. btypes 1-based, r0_of_type: mapping or array (index type)."""
    d = np.linalg.norm(x[bonds[:, 0]] - x[bonds[:, 1]], axis=1)
    r0 = np.array([r0_of_type[int(t)] for t in btypes])
    return np.abs(d - r0) / r0


def harmonic_bond_types(dat, E_b, D_b, ntypes=None, max_prestrain=MAX_PRESTRAIN,
                        stiffness_tol=STIFFNESS_TOL):
    """Bond types of the stock harmonic model for the bonded packing dat
    (io.read_data). ntypes None: the fewest types with pre-strain <=
    max_prestrain and K within stiffness_tol of each bond's k_n/2 (classes in
    centre distance, then in K within each); ntypes N: N quantile classes of
    the centre distance (K the class's mean k_n/2), pre-strain reported, not
    bounded. Returns dict(types (1-based per bond), coeffs [(K, r0)],
    max_prestrain, max_stiffness_dev, ntypes)."""
    x, r, bonds = dat["positions"], dat["radii"], dat["bonds"]
    if len(bonds) == 0:
        raise ValueError("the harmonic model needs a bonded beam: the data file has no bonds")
    d, kn = normal_stiffness(x, r, bonds, E_b, D_b, "surface")
    Lc = np.linalg.norm(d, axis=1)
    K_bond = 0.5 * kn                               # E = K (r - r0)^2  =>  F = 2K dr = k_n dr
    if ntypes is None:
        lcls, _ = greedy_classes(Lc, max_prestrain)
        cls = np.empty(len(Lc), dtype=int)
        n = 0
        for c in np.unique(lcls):
            members = np.where(lcls == c)[0]
            kcls, _ = greedy_classes(K_bond[members], stiffness_tol)
            cls[members] = n + kcls
            n += kcls.max() + 1
    else:
        if ntypes < 1:
            raise ValueError(f"--harmonic-types must be >= 1 (got {ntypes})")
        edges = np.quantile(Lc, np.linspace(0, 1, ntypes + 1))
        cls = np.clip(np.searchsorted(edges, Lc, side="right") - 1, 0, ntypes - 1)
    used = np.unique(cls)
    remap = np.full(cls.max() + 1, -1)
    remap[used] = np.arange(len(used))
    cls = remap[cls]
    coeffs = []
    for c in range(len(used)):
        m = cls == c
        r0 = 0.5 * (Lc[m].min() + Lc[m].max())
        K = 0.5 * (K_bond[m].min() + K_bond[m].max()) if ntypes is None else K_bond[m].mean()
        coeffs.append((float(K), float(r0)))
    K_type = np.array([coeffs[c][0] for c in cls])
    types = cls + 1
    pre = bond_prestrain(x, bonds, types, {k + 1: c[1] for k, c in enumerate(coeffs)})
    return dict(types=types, coeffs=coeffs, ntypes=len(coeffs),
                max_prestrain=float(pre.max()),
                max_stiffness_dev=float(np.max(np.abs(K_type - K_bond) / K_bond)))


def harmonic_coeff_lines(coeffs):
    """The bond_coeff lines of harmonic_coeffs.in (exact reprs: r0 is the rest length)."""
    return "".join(f"bond_coeff {k + 1} {K!r} {r0!r}\n" for k, (K, r0) in enumerate(coeffs))


def read_harmonic_coeffs(path):
    """{type: (K, r0)} of a harmonic_coeffs.in."""
    out = {}
    for line in Path(path).read_text().splitlines():
        w = line.split()
        if w and w[0] == "bond_coeff":
            out[int(w[1])] = (float(w[2]), float(w[3]))
    return out


def relaxation(omega1, mass_mean, dt, decay_times=8.0):
    """(gamma, steps) of the damped relaxation before loading: fix viscous
    gamma = 2 omega1 m (critical for the first bending mode; every
    underdamped mode's amplitude then decays as exp(-gamma t/2m) =
    exp(-omega1 t)), run for decay_times/omega1."""
    if omega1 <= 0 or dt <= 0:
        raise ValueError("relaxation needs omega1 > 0 and dt > 0")
    return 2.0 * omega1 * mass_mean, int(math.ceil(decay_times / (omega1 * dt)))


RELAX_COLS = ["step", "kin", "F", "Fsup"]


def relax_summary(path):
    """What the relaxation run did (relax.txt of in.relax_damped): final
    kinetic energy against its maximum, final net loads on the still rollers."""
    a = np.loadtxt(path, comments="#", ndmin=2)
    kin, F, Fsup = a[:, 1], a[:, 2], a[:, 3]
    return dict(steps=int(a[-1, 0] - a[0, 0]), kinetic_max=float(kin.max()),
                kinetic_end=float(kin[-1]),
                kinetic_end_rel=float(kin[-1] / kin.max()) if kin.max() > 0 else 0.0,
                F_upper_end=float(F[-1]), F_lower_end=float(Fsup[-1]),
                F_upper_max=float(np.abs(F).max()))


def modulus_verdict(res):
    """(determined, reason) of a bending result: a modulus needs a linear
    range of the load-deflection curve and a quasi-static run."""
    if not res.get("linear_range_found", True):
        return False, ("no linear range: the load never rises through 15-60 % of its "
                       "pre-failure peak before that peak (a start transient or a "
                       "mechanism)")
    if not res.get("quasi_static", True):
        return False, (f"run not quasi-static: kinetic energy/roller work "
                       f"{res.get('kinetic_fraction', float('nan')):.2e} (limit 1e-2), "
                       f"|dF_lower/dF_upper - 1| {res.get('force_balance', float('nan')):.2e} "
                       f"(limit 2e-2)")
    return True, "linear range found, quasi-static"


def maxwell_count(n_nodes, n_bonds, dim=3, constraints_per_bond=1, dof_per_node=None):
    """Maxwell's count for a bonded network: dof - rigid-body modes -
    constraints = floppy modes (a lower bound; redundant bonds add to it).
    Central bonds: 1 constraint per bond on dim dof per node, rigid when
    Z = 2 N_b/N >= 2 dim (less the rigid-body correction). Beam bonds: 6 per
    bond on 6 dof per node."""
    dof_per_node = dof_per_node or dim
    rigid = dim * (dim + 1) // 2
    dof = n_nodes * dof_per_node
    cons = n_bonds * constraints_per_bond
    return dict(Z=2 * n_bonds / n_nodes, Z_isostatic=2 * dof_per_node / constraints_per_bond,
                dof=dof, rigid_modes=rigid, constraints=cons,
                floppy_lower_bound=max(0, dof - rigid - cons))


def central_force_floppy_modes(x, pairs, tol=1e-9):
    """Floppy modes (zero modes less the 6 rigid-body ones) of the
    central-force network x, pairs: nullity of its rigidity matrix R (one row
    per pair, n_ij^T on i, -n_ij^T on j), from the singular values of R."""
    n = len(x)
    R = np.zeros((len(pairs), 3 * n))
    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    u = d / np.linalg.norm(d, axis=1)[:, None]
    rows = np.arange(len(pairs))
    for k in range(3):
        R[rows, 3 * pairs[:, 0] + k] = u[:, k]
        R[rows, 3 * pairs[:, 1] + k] = -u[:, k]
    s = np.linalg.svd(R, compute_uv=False)
    rank = int((s > tol * s.max()).sum())
    return dict(rank=rank, zero_modes=3 * n - rank, floppy=3 * n - rank - 6,
                self_stress=len(pairs) - rank)


def contact_pairs(x, r, bonds):
    """Non-bonded touching/overlapping pairs (|x_i - x_j| < r_i + r_j): the
    contacts `pair gran` adds to a harmonic network."""
    from scipy.spatial import cKDTree
    tree = cKDTree(x)
    cand = np.array(sorted(tree.query_pairs(2 * r.max())), dtype=int).reshape(-1, 2)
    if len(cand) == 0:
        return cand
    dist = np.linalg.norm(x[cand[:, 0]] - x[cand[:, 1]], axis=1)
    touch = cand[dist < r[cand[:, 0]] + r[cand[:, 1]]]
    bonded = {(min(i, j), max(i, j)) for i, j in bonds}
    return np.array([p for p in touch if (p[0], p[1]) not in bonded], dtype=int).reshape(-1, 2)
