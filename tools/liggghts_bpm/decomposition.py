"""Domain decomposition of a bonded beam as LIGGGHTS 3.8 does it
(bench/scaling_projection.py): the default `processors * * *` grid, the atoms,
bonds and ghost atoms of each rank, the bonds crossing rank boundaries, and a
per-rank cost model of the step time.

Grid: among the factorisations px py pz = P (px, then py ascending) the
first with the least subdomain surface Lx Ly/(px py) + Lx Lz/(px pz) +
Ly Lz/(py pz) (LIGGGHTS's ProcMap). Uniform slabs of the box; an atom
belongs to the slab holding its centre. Ghosts: LIGGGHTS's granular
optimisation (atoms with radii, orthogonal box) exchanges a slab of
cutghost/2 + skin/2 beyond each face and takes an atom whose centre lies
within that plus its own radius (ghost_reach)."""
from __future__ import annotations

import numpy as np


def factorisations(nprocs):
    """All (px, py, pz) with px py pz = nprocs, px then py ascending."""
    out = []
    for px in range(1, nprocs + 1):
        if nprocs % px:
            continue
        rest = nprocs // px
        for py in range(1, rest + 1):
            if rest % py == 0:
                out.append((px, py, rest // py))
    return out


def processor_grid(nprocs, lengths):
    """LIGGGHTS's `processors * * *` grid: the factorisation with the least
    subdomain surface area (the first such one on ties)."""
    lx, ly, lz = lengths
    area_xy, area_xz, area_yz = lx * ly, lx * lz, ly * lz
    best, best_surface = None, 2.0 * (area_xy + area_xz + area_yz)
    for px, py, pz in factorisations(nprocs):
        surface = area_xy / (px * py) + area_xz / (px * pz) + area_yz / (py * pz)
        if surface < best_surface:
            best, best_surface = (px, py, pz), surface
    return best


def owner_cells(x, lo, lengths, grid):
    """Subdomain index (ix, iy, iz) of each atom: uniform slabs, centre inside."""
    cell = np.floor((x - lo) / lengths * np.asarray(grid)).astype(int)
    return np.clip(cell, 0, np.asarray(grid) - 1)


def ghost_reach(radii, cutoff, skin):
    """How far beyond a subdomain face LIGGGHTS 3.8 takes an atom as a ghost.
    With atom radii in an orthogonal box (its granular optimisation,
    Comm::setup and Comm::decide) the exchange slab is cutghost/2 + skin/2
    wide and an atom joins it when its centre lies within that plus its own
    radius: reach_i = cut/2 + skin/2 + r_i, not the full cutoff."""
    return 0.5 * cutoff + 0.5 * skin + radii


def decomposition(x, bonds, box, nprocs, cutoff, radii=None, skin=0.0, grid=None):
    """Per-rank owned atoms, bonds, ghosts and crossing bonds in the box (lo, hi) on the default
    grid (or the given one; see the module doc); radii given: LIGGGHTS's granular ghost reach
    (ghost_reach), else the plain cutoff. 'missing' counts the bonds whose
    second atom is not among the ghosts of the rank that owns the first one
    (the bond is stored with its first atom, newton_bond on): a run on this
    grid would stop with the bond style's cutoff error."""
    lo, hi = (np.asarray(v, float) for v in box)
    reach = (np.full(len(x), cutoff) if radii is None
             else ghost_reach(np.asarray(radii), cutoff, skin))[:, None]
    lengths = hi - lo
    grid = tuple(grid) if grid is not None else processor_grid(nprocs, lengths)
    if int(np.prod(grid)) != nprocs:
        raise ValueError(f"processor grid {grid} does not hold {nprocs} ranks")
    g = np.asarray(grid)
    cell = owner_cells(x, lo, lengths, grid)
    rank = (cell[:, 0] * g[1] + cell[:, 1]) * g[2] + cell[:, 2]
    atoms = np.bincount(rank, minlength=nprocs)
    owner_bond = rank[bonds[:, 0]]
    nbonds = np.bincount(owner_bond, minlength=nprocs)
    crossing = rank[bonds[:, 0]] != rank[bonds[:, 1]]
    crossing_per_rank = np.bincount(owner_bond[crossing], minlength=nprocs)
    sub = lengths / g
    ghosts = np.zeros(nprocs, dtype=int)
    needed = np.zeros(nprocs, dtype=int)      # ghosts that are partners of crossing bonds
    missing = 0
    cb = bonds[crossing]
    for r in range(nprocs):
        c = np.array(np.unravel_index(r, grid))
        slo, shi = lo + c * sub, lo + (c + 1) * sub
        inside = np.all((x >= slo - reach) & (x <= shi + reach), axis=1)
        ghost = inside & (rank != r)
        ghosts[r] = int(np.sum(ghost))
        mine = cb[rank[cb[:, 0]] == r]
        missing += int(np.sum(~ghost[mine[:, 1]]))
        needed[r] = len(np.unique(mine[:, 1]))
    need = np.minimum(np.floor(cutoff * g / lengths).astype(int) + 1, g - 1)   # non-periodic box
    messages = int(2 * 2 * np.sum(need * (g > 1)))      # forward + reverse, both directions
    return dict(ranks=nprocs, grid=grid, subdomain=sub.tolist(), atoms=atoms, bonds=nbonds,
                ghosts=ghosts, needed_ghosts=needed, crossing_bonds=int(crossing.sum()),
                missing=missing,
                crossing_per_rank=crossing_per_rank, need=need.tolist(), messages=messages)


def step_time(d, costs, latency=0.0):
    """Projected time per step: the slowest rank plus the message latency."""
    t = costs["bond"] * d["bonds"] + costs["atom"] * d["atoms"] + costs["ghost"] * d["ghosts"]
    return float(t.max() + d["messages"] * latency)
