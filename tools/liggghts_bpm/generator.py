"""Bonded polydisperse copper beam for the four-point bending set-up.

    tools/bpm generate --params inputs/sample_65.5.json --out beam.data \
        --summary beam.json [--seed N] [--scale S | --scale SX SY SZ]

Steps (all vectorised numpy/scipy):

1. Particles: N = round(phi_Cu * V_box / <v>) copper spheres, <v> the mean
   particle volume of the size distribution (4 discrete fractions); the
   count of each fraction follows its number share (largest remainder), so
   the copper volume is phi_Cu * V_box up to one particle.
2. Packing: random start in the beam box, taken as periodic (with
   generator.flat_faces / --flat-faces: rigid flat walls at y = 0, b and
   z = 0, h instead of the y and z periods, x stays periodic; every sphere
   stays inside the walls, a bound of the minimisation); overlaps are
   removed by minimising the overlap energy sum (delta_ij / d_min,ij)^2 with
   L-BFGS while the radii grow in stages to their final size (a collective
   rearrangement, "force-biased"-like), then a final stage with the slightly
   inflated radii (1 + margin) and, if overlaps remain (jammed), one with the
   quartic energy that flattens the largest overlaps. The periodic packing is
   then cut at the box faces: every centre lies in the box, particles
   protrude through the faces by up to their radius (like a beam machined
   out of the bulk composite), so the copper fraction of the box is the bulk
   fraction and there is no wall layer of lower density. With flat faces
   every particle lies inside the four walls (a pressed specimen: the
   measured b, h equal the nominal ones; summary "section"). The wall
   layers pack looser than the bulk, so the same copper volume makes the
   interior denser and the overlaps larger; the last stage then uses the
   8th power (default peak_power 8 with flat faces, 4 without), which
   flattens the largest overlaps: on a section about 4 particles across
   (scale 0.45, 65.5 %) mean 4.7 %, max 7.3 % of the smaller diameter, on
   the Table 1 section (about 9 across) 1.9 % and 3.0 %.
3. Bonds: candidate pairs up to a surface gap g_max (non-periodic, inside
   the beam), ranked by surface gap. A minimum spanning tree on the ranks
   makes the network one connected component (every particle has >= 1
   bond); the remaining bonds are the smallest gaps, so that the bond count
   is round(Z * N / 2) (mean coordination Z). Tree edges that are not among
   the round(Z N/2) smallest gaps replace the largest-gap ones and are
   reported ("joining bonds").
4. Output: LIGGGHTS data file (atom_style hybrid sphere molecular, atom type
   1, density of copper) via liggghts_bpm.io.write_data, and a JSON
   summary. Both carry the beam's bending geometry (support span, roller
   positions, section; Table 1 scaled with the beam): the summary as
   "bending_geometry", the data file in header comment lines (io.geometry_lines), so the
   static solver and the DEM runner use this beam's set-up.

Geometry: x along the length (0..L), y across the width b (0..b), z the
height h (0..h), SI units. Importable: generate(params, seed, scale) returns
a dict with positions, radii, bonds, bond_types and summary.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
from scipy.spatial import cKDTree

from .beam_theory import beam_section
from .bondlaw import surface_length
from .io import DataFile, write_data
from .params import COPPER, load_params, scale3, scaled_geometry  # noqa: F401  (load_params: generator.load_params)

UM = 1e-6  # the packing works in micrometres
FLAT_FACE_AXES = (1, 2)  # flat_faces: walls on the four long faces (y = 0, b and z = 0, h)


# --------------------------------------------------------------------------
# parameters

def psd_number_shares(psd):
    """(diameters [m], number shares) of the fractions of a "psd" block.

    Each fraction gives "diameter" and either "number_share" or
    "volume_share" (all fractions the same kind); shares are normalised."""
    fr = psd["fractions"]
    d = np.array([f["diameter"] for f in fr], dtype=float)
    if all("number_share" in f for f in fr):
        p = np.array([f["number_share"] for f in fr], dtype=float)
    elif all("volume_share" in f for f in fr):
        q = np.array([f["volume_share"] for f in fr], dtype=float)
        p = q / d ** 3
    else:
        raise ValueError("psd fractions need all 'number_share' or all 'volume_share'")
    if np.any(d <= 0) or np.any(p < 0) or p.sum() <= 0:
        raise ValueError("psd: diameters must be positive, shares non-negative")
    return d, p / p.sum()


def psd_moments(d, p):
    """Mean diameters of a discrete distribution (d, number shares p)."""
    d = np.asarray(d, float)
    p = np.asarray(p, float) / np.sum(p)
    m = {k: float(np.sum(p * d ** k)) for k in range(5)}
    q = p * d ** 3 / m[3]
    order = np.argsort(d)
    cq = np.cumsum(q[order])
    d50_3 = float(d[order][np.searchsorted(cq, 0.5)])
    return {
        "d10_number_mean": m[1],
        "d30_volume_equivalent": m[3] ** (1 / 3),
        "d32_sauter_surface_weighted": m[3] / m[2],
        "d43_volume_weighted_mean": m[4] / m[3],
        "d50_3_volume_median_class": d50_3,
        "number_std_rel": float(math.sqrt(max(m[2] - m[1] ** 2, 0.0)) / m[1]),
        "mean_particle_volume": math.pi / 6 * m[3],
    }


def largest_remainder(p, n):
    raw = np.asarray(p, float) * n
    c = np.floor(raw).astype(int)
    rest = n - c.sum()
    if rest:
        c[np.argsort(-(raw - c), kind="stable")[:rest]] += 1
    return c


# --------------------------------------------------------------------------
# packing

class _OverlapEnergy:
    """Overlap energy of spheres in a periodic box with a two-level Verlet
    pair list (outer list from a k-d tree, rebuilt rarely; inner list
    filtered from it).

    E = sum over overlapping pairs of (delta/w)^k / k, delta = s(r_i + r_j) -
    |x_i - x_j|, w = 2 min(r_i, r_j) (so the energy is in relative overlaps
    of the smaller sphere), k = 2 or 4."""

    def __init__(self, r, box, skin, outer_skin):
        self.r = r
        self.box = np.asarray(box, float)
        self.skin = skin
        self.outer_skin = outer_skin
        self.ref = None
        self.oref = None
        self.s = None
        self.builds = 0
        self.outer_builds = 0
        self.evals = 0
        self.power = 2

    def build_outer(self, x, s):
        xw = np.mod(x, self.box)
        shift0 = x - xw                      # x = xw + shift0
        tree = cKDTree(xw, boxsize=self.box)
        rc = 2 * s * self.r.max() + self.outer_skin
        p = tree.query_pairs(rc, output_type="ndarray")
        i, j = p[:, 0], p[:, 1]
        dx = xw[i] - xw[j]
        img = -self.box * np.round(dx / self.box)  # minimum image of the xw pair
        dx += img
        d2 = np.einsum("ij,ij->i", dx, dx)
        keep = d2 < (s * (self.r[i] + self.r[j]) + self.outer_skin) ** 2
        self.oi, self.oj = i[keep], j[keep]
        # constant offset: minimum-image dx = x_i - x_j + off for the unwrapped x
        self.ooff = img[keep] - (shift0[self.oi] - shift0[self.oj])
        self.oref = x.copy()
        self.os = s
        self.outer_builds += 1

    def build(self, x, s):
        if self.oref is None or s > self.os or \
                np.max(np.abs(x - self.oref)) > 0.5 * self.outer_skin - self.skin:
            self.build_outer(x, s)
        dx = x[self.oi] - x[self.oj] + self.ooff
        d2 = np.einsum("ij,ij->i", dx, dx)
        keep = d2 < (s * (self.r[self.oi] + self.r[self.oj]) + self.skin) ** 2
        i, j = self.oi[keep], self.oj[keep]
        self.i, self.j, self.off = i, j, self.ooff[keep]
        self.sig0 = self.r[i] + self.r[j]
        self.w = 2 * np.minimum(self.r[i], self.r[j])
        m = len(i)
        ar = np.arange(m)
        self.B = csr_matrix((np.r_[np.ones(m), -np.ones(m)], (np.r_[i, j], np.r_[ar, ar])),
                            shape=(len(x), m))
        self.ref = x.copy()
        self.s = s
        self.builds += 1

    def pair_overlaps(self, x, s):
        if self.ref is None or s != self.s or \
                np.max(np.abs(x - self.ref)) > 0.5 * self.skin:
            self.build(x, s)
        dx = x[self.i] - x[self.j] + self.off
        d = np.sqrt(np.einsum("ij,ij->i", dx, dx))
        return dx, d, s * self.sig0 - d

    def __call__(self, xf, s):
        x = xf.reshape(-1, 3)
        self.evals += 1
        dx, d, delta = self.pair_overlaps(x, s)
        delta = np.maximum(delta, 0.0)
        u = delta / self.w
        k = self.power
        e = np.sum(u ** k) / k
        c = -(u ** (k - 1)) / self.w / np.maximum(d, 1e-12)
        g = self.B @ (c[:, None] * dx)
        return float(e), g.ravel()


def wall_bounds(r, box, walls, s):
    """L-BFGS-B bounds of the flattened positions for rigid flat walls at
    c = 0 and c = box[a] on each walled axis a: s r_i <= c_i <= box[a] - s r_i
    (sphere i, grown by s, inside both walls); the other axes are free."""
    lo = np.full((len(r), 3), -np.inf)
    hi = np.full((len(r), 3), np.inf)
    for a in walls:
        lo[:, a] = s * r
        hi[:, a] = box[a] - s * r
    return np.stack([lo.ravel(), hi.ravel()], axis=1)


@dataclass(frozen=True)
class PackingSchedule:
    """The packing's minimisation: the volume fractions of its quadratic stages (those below the target)
    and their iterations, the final stage's at the target grown by the radius margin, and the iterations
    and power of the stage that flattens the largest overlaps at the true size (0 iterations: none)."""
    stages: tuple = (0.50, 0.58, 0.62)
    stage_iter: int = 150
    final_iter: int = 800
    margin: float = 1e-3
    quartic_iter: int = 800
    peak_power: int = 4

    @classmethod
    def of_generator(cls, gen, peak_power):
        """From the parameter file's "generator" block (its keys override the defaults); peak_power: the
        power when the block gives none."""
        d = cls()
        return cls(stages=tuple(gen.get("stages", d.stages)),
                   stage_iter=int(gen.get("stage_iterations", d.stage_iter)),
                   final_iter=int(gen.get("final_iterations", d.final_iter)),
                   margin=float(gen.get("radius_margin", d.margin)),
                   quartic_iter=int(gen.get("quartic_iterations", d.quartic_iter)),
                   peak_power=int(gen.get("peak_power", peak_power)))


def pack_periodic(r, box, rng, schedule: PackingSchedule | None = None, log=None, walls=()):
    """Positions (N,3) in [0, box) of spheres with radii r (same length unit
    as box), packed in the periodic box by `schedule`; returns (x, info). walls: the axes
    (of 0, 1, 2) with rigid flat walls at 0 and box[axis] instead of the
    period (flat faces: every sphere inside them, a hard bound of the
    minimisation, wall_bounds); the other axes stay periodic."""
    sched = schedule or PackingSchedule()
    stages, stage_iter, final_iter, margin = sched.stages, sched.stage_iter, sched.final_iter, sched.margin
    quartic_iter, peak_power = sched.quartic_iter, sched.peak_power
    box = np.asarray(box, float)
    r = np.asarray(r, float)
    walls = tuple(sorted(set(int(a) for a in walls)))
    if any(a not in (0, 1, 2) for a in walls):
        raise ValueError(f"walls: axes 0, 1, 2 (x, y, z), not {walls}")
    phi = np.sum(4 / 3 * np.pi * r ** 3) / np.prod(box)
    if 2 * (2 * r.max() + 0.2 * r.mean()) >= box.min():
        raise ValueError("box side %.3g too small for periodic packing of spheres "
                         "up to %.3g across (use a larger --scale)" % (box.min(), 2 * r.max()))
    x = rng.random((len(r), 3)) * box
    pbox = box.copy()
    for a in walls:
        pbox[a] = box[a] + 6 * r.max()      # no pair meets across this period
        x[:, a] = r + rng.random(len(r)) * (box[a] - 2 * r)
    en = _OverlapEnergy(r, pbox, skin=0.15 * r.mean(), outer_skin=0.8 * r.mean())
    info = {"stages": []}
    seq = [(p, stage_iter, 2) for p in stages if p < phi]
    seq += [(phi * (1 + margin) ** 3, final_iter, 2)]
    t0 = time.perf_counter()
    for ph, it, power in seq:
        s = (ph / phi) ** (1 / 3)
        en.power = power
        bounds = wall_bounds(r, box, walls, s) if walls else None
        x0 = x.ravel() if bounds is None else np.clip(x.ravel(), bounds[:, 0], bounds[:, 1])
        res = minimize(en, x0, args=(s,), jac=True, method="L-BFGS-B", bounds=bounds,
                       options=dict(maxiter=it, maxcor=8, gtol=1e-10, ftol=1e-15))
        x = res.x.reshape(-1, 3)
        info["stages"].append(dict(phi=ph, energy=res.fun, nit=int(res.nit),
                                   time=time.perf_counter() - t0))
        if log:
            log(f"  packing stage phi={ph:.4f}: E={res.fun:.3e} after {res.nit} "
                f"iterations ({time.perf_counter() - t0:.1f} s)")
    # jammed: flatten the largest overlaps at the true size
    _, _, delta = en.pair_overlaps(x, 1.0)
    if quartic_iter and np.any(delta > 0):
        en.power = int(peak_power)
        bounds = wall_bounds(r, box, walls, 1.0) if walls else None
        res = minimize(en, x.ravel(), args=(1.0,), jac=True, method="L-BFGS-B", bounds=bounds,
                       options=dict(maxiter=quartic_iter, maxcor=8, gtol=1e-14,
                                    ftol=1e-18))
        x = res.x.reshape(-1, 3)
        info["stages"].append(dict(phi=phi, energy=res.fun, nit=int(res.nit),
                                   power=int(peak_power), time=time.perf_counter() - t0))
        if log:
            log(f"  quartic stage: E4={res.fun:.3e} after {res.nit} iterations "
                f"({time.perf_counter() - t0:.1f} s)")
    info.update(builds=en.builds, outer_builds=en.outer_builds, evals=en.evals)
    return np.mod(x, pbox), info


# --------------------------------------------------------------------------
# bonds

def candidate_pairs(x, r, need, gap0):
    """Pairs (i<j) with surface gap <= g, doubling g until there are at least
    `need` of them and they connect all particles; sorted by gap."""
    tree = cKDTree(x)
    g = gap0
    n = len(x)
    for _ in range(30):
        p = tree.query_pairs(2 * r.max() + g, output_type="ndarray")
        i, j = p[:, 0], p[:, 1]
        dist = np.linalg.norm(x[i] - x[j], axis=1)
        gap = dist - r[i] - r[j]
        k = gap <= g
        i, j, dist, gap = i[k], j[k], dist[k], gap[k]
        if len(i) >= need:
            ncomp, _ = connected_components(
                coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)), directed=False)
            if ncomp == 1:
                order = np.lexsort((j, i, gap))
                return i[order], j[order], dist[order], gap[order], g
        g *= 2
    raise RuntimeError("no connected candidate network found")


def select_bonds(n, ci, cj, target_z):
    """Bond set of round(Z n/2) pairs from the gap-sorted candidates: the
    minimum spanning tree on the ranks plus the smallest remaining gaps."""
    m_target = int(round(target_z * n / 2))
    m_target = max(m_target, n - 1)
    if m_target > len(ci):
        raise RuntimeError("not enough candidate pairs")
    rank = np.arange(len(ci))
    greedy = rank < m_target
    ncomp_greedy, _ = connected_components(
        coo_matrix((np.ones(m_target), (ci[:m_target], cj[:m_target])),
                   shape=(n, n)), directed=False)
    isolated = int(n - np.count_nonzero(
        np.bincount(np.r_[ci[:m_target], cj[:m_target]], minlength=n)))
    w = coo_matrix((rank + 1.0, (ci, cj)), shape=(n, n)).tocsr()
    mst = minimum_spanning_tree(w).tocoo()
    in_tree = np.zeros(len(ci), bool)
    in_tree[np.round(mst.data).astype(int) - 1] = True
    joining = in_tree & ~greedy
    n_join = int(joining.sum())
    chosen = greedy | in_tree
    if n_join:
        droppable = np.flatnonzero(greedy & ~in_tree)
        chosen[droppable[-n_join:]] = False
    sel = np.flatnonzero(chosen)
    info = dict(components_of_smallest_gaps=int(ncomp_greedy),
                isolated_in_smallest_gaps=isolated,
                joining_bonds=n_join)
    return sel, info


# --------------------------------------------------------------------------
# the beam

def particle_counts(params, scale=1.0):
    """(scale3, box, fraction diameters, number shares, N, counts per
    fraction) of a parameter set: N is the count whose integer fractions
    (largest remainder of the number shares) give the copper volume closest
    to copper_vol_fraction * box volume, unless "n_particles" is given."""
    sc = np.asarray(scale3(scale))
    beam = params["beam"]
    box = np.array([beam["length"], beam["width"], beam["height"]], float) * sc
    vbox = float(np.prod(box))
    phi = float(params["copper_vol_fraction"])
    d_frac, p_frac = psd_number_shares(params["psd"])
    if "n_particles" in params:
        n = int(params["n_particles"])
        return sc, box, d_frac, p_frac, n, largest_remainder(p_frac, n)
    n0 = int(round(phi * vbox / psd_moments(d_frac, p_frac)["mean_particle_volume"]))
    best = None
    for n_try in range(max(n0 - 5, 2), n0 + 6):
        c = largest_remainder(p_frac, n_try)
        err = abs(np.sum(c * np.pi / 6 * d_frac ** 3) / vbox - phi)
        if best is None or err < best[0]:
            best = (err, n_try, c)
    return sc, box, d_frac, p_frac, best[1], best[2]


def section_summary(x, r, box, flat_faces):
    """The beam's cross-section: nominal b, h (the walls, i.e. the box) and
    the measured ones (particle extents), with measured/nominal."""
    sec = beam_section(x, r, nominal=(box[1], box[2]))
    return dict(nominal=sec["nominal"], measured=sec["measured"],
                ratio_measured_to_nominal=sec["ratio_measured_to_nominal"],
                walls="y = 0, b and z = 0, h" if flat_faces else "none (cut periodic packing)")


def generate(params, seed=None, scale=1.0, log=None):
    """Generate the bonded beam described by `params` (dict, see inputs/;
    load_params reads a file). scale: one factor or three (x, y, z) applied
    to the beam size; the particle sizes are kept.

    Returns dict(positions (N,3) [m], radii (N,) [m], bonds (M,2) 0-based
    with the owner first, bond_types (M,), box, data_box, summary)."""
    t_start = time.perf_counter()
    seed = int(params.get("seed", 0) if seed is None else seed)
    rng = np.random.default_rng(seed)
    sc, box, d_frac, p_frac, n, counts = particle_counts(params, scale)
    vbox = float(np.prod(box))
    phi = float(params["copper_vol_fraction"])
    porosity = float(params.get("porosity", 0.0))
    cls = rng.permutation(np.repeat(np.arange(len(d_frac)), counts))
    radii = d_frac[cls] / 2
    gen = params.get("generator", {})
    flat_faces = bool(gen.get("flat_faces", False))

    # ---- packing (micrometres) ----
    t0 = time.perf_counter()
    # walled packings jam with larger overlaps: an 8th-power stage flattens the
    # largest of them (keeps every bond's L0 > 0 on sections ~3 particles across)
    schedule = PackingSchedule.of_generator(gen, 8 if flat_faces else PackingSchedule.peak_power)
    x_um, pinfo = pack_periodic(radii / UM, box / UM, rng, schedule, log=log,
                                walls=FLAT_FACE_AXES if flat_faces else ())
    t_pack = time.perf_counter() - t0
    # sort along the beam (locality for LIGGGHTS; ids grow with x)
    order = np.lexsort((x_um[:, 2], x_um[:, 1], x_um[:, 0]))
    x_um, radii, cls = x_um[order], radii[order], cls[order]
    r_um = radii / UM

    # ---- overlaps (non-periodic: inside the beam) ----
    tree = cKDTree(x_um)
    pr = tree.query_pairs(2 * r_um.max(), output_type="ndarray")
    oi, oj = pr[:, 0], pr[:, 1]
    od = np.linalg.norm(x_um[oi] - x_um[oj], axis=1)
    ov = r_um[oi] + r_um[oj] - od
    k = ov > 0
    oi, oj, od, ov = oi[k], oj[k], od[k], ov[k]
    dmin = 2 * np.minimum(r_um[oi], r_um[oj])
    rel = ov / dmin
    # lens volumes of the overlaps (counted twice in the particle volume sum)
    ri_, rj_ = r_um[oi], r_um[oj]
    lens = (np.pi * (ri_ + rj_ - od) ** 2 *
            (od ** 2 + 2 * od * (ri_ + rj_) - 3 * (ri_ - rj_) ** 2) / (12 * od))
    vol_um = 4 / 3 * np.pi * r_um ** 3
    vbox_um = vbox / UM ** 3

    # ---- bonds ----
    t0 = time.perf_counter()
    z_target = float(params["bonds"]["target_coordination"])
    ci, cj, cdist, cgap, gcut = candidate_pairs(
        x_um, r_um, need=int(round(z_target * n / 2)) + n,
        gap0=float(gen.get("candidate_gap", 0.1)) * 2 * r_um.mean())
    sel, binfo = select_bonds(n, ci, cj, z_target)
    bi, bj, bdist, bgap = ci[sel], cj[sel], cdist[sel], cgap[sel]
    t_bond = time.perf_counter() - t0
    bonds = np.stack([bi, bj], axis=1)
    coord = np.bincount(bonds.ravel(), minlength=n)
    ncomp, _ = connected_components(
        coo_matrix((np.ones(len(bi)), (bi, bj)), shape=(n, n)), directed=False)

    # ---- bond diameters / types ----
    bp = params["bonds"]
    rule = bp.get("diameter_rule", "min")
    rmin_b = np.minimum(radii[bi], radii[bj])
    if rule == "min":
        btypes = np.ones(len(bi), int)
        db_types = [float(bp["D_b"])]
        D = np.minimum(bp["D_b"], 2 * rmin_b)
    elif rule == "ratio":
        ratio = float(bp["diameter_ratio"])
        # one bond type per fraction of the smaller particle: D_b(k) = ratio r_k
        small_cls = np.where(radii[bi] <= radii[bj], cls[bi], cls[bj])
        btypes = small_cls + 1
        db_types = [ratio * dk / 2 for dk in d_frac]
        D = np.minimum(np.array(db_types)[small_cls], 2 * rmin_b)
    else:
        raise ValueError(f"bond diameter_rule must be 'min' or 'ratio', not {rule!r}")
    Rb = D / 2 / UM
    L0_surface = surface_length(bdist, r_um[bi], r_um[bj], Rb)

    # ---- volume inside the box (spherical caps cut by the faces) ----
    cap = 0.0
    protr = 0.0
    for dist_face in (x_um, box / UM - x_um):
        t = np.clip(r_um[:, None] - dist_face, 0, None)
        cap += np.sum(np.pi * t ** 2 * (3 * r_um[:, None] - t) / 3)
        protr = max(protr, float(np.max(t / r_um[:, None])))

    section = section_summary(x_um * UM, radii, box, flat_faces)

    # ---- summary ----
    mat = params.get("materials", {}).get("copper", {})
    density = float(mat.get("density", COPPER.density))
    hist = np.bincount(coord)
    frac_tab = []
    for kf, (dk, pk) in enumerate(zip(d_frac, p_frac)):
        frac_tab.append(dict(diameter=float(dk), number_share_spec=float(pk),
                             count=int(counts[kf]),
                             number_share=float(counts[kf] / n),
                             volume_share=float(counts[kf] * dk ** 3 /
                                                np.sum(counts * d_frac ** 3))))
    t4 = params.get("table4_particles")
    bend = params.get("bending", {})
    xc = box[0] / 2
    bend_scaled, geometry = {}, None
    if "support_span" in bend:
        geometry = scaled_geometry(params, sc).to_dict()
        span = bend["support_span"] * sc[0]
        bend_scaled = dict(support_span=span,
                           support_x=[xc - span / 2, xc + span / 2],
                           load_x=[xc - span / 4, xc + span / 4],
                           upper_roller_velocity=bend.get("upper_roller_velocity"))
    margin = np.broadcast_to(np.asarray(params.get("data_box_margin", 1e-4), float), (3,))
    data_box = [(-float(margin[a]), float(box[a] + margin[a])) for a in range(3)]
    summary = {
        "name": params.get("name"),
        "parameter_files": params.get("_files", []),
        "seed": seed,
        "scale": sc.tolist(),
        "box": [[0.0, float(b)] for b in box],
        "data_box": data_box,
        "geometry": ("x length, y width, z height; packed between flat walls at y = 0, b "
                     "and z = 0, h (the four long faces), x periodic, cut at the ends"
                     if flat_faces else
                     "x length, y width, z height; centres inside the box, particles "
                     "protrude through the faces by up to their radius (periodic "
                     "packing cut at the faces)"),
        "flat_faces": flat_faces,
        "section": section,
        "particles": n,
        "table4_particles": t4,
        "table4_particles_scaled": (None if t4 is None else t4 * float(np.prod(sc))),
        "count_vs_table4": (None if t4 is None else n / (t4 * float(np.prod(sc))) - 1),
        "fractions": frac_tab,
        "psd_moments_um": {k: (v / UM if k.startswith("d") else v)
                           for k, v in psd_moments(d_frac, counts).items()
                           if k != "mean_particle_volume"},
        "psd_matched_mean": params["psd"].get("matched_mean"),
        "copper_vol_fraction_target": phi,
        "copper_vol_fraction": float(np.sum(vol_um) / vbox_um),
        "copper_vol_fraction_net_of_overlaps": float((np.sum(vol_um) - np.sum(lens)) / vbox_um),
        "copper_vol_fraction_inside_box": float((np.sum(vol_um) - cap) / vbox_um),
        "porosity": porosity,
        "polymer_vol_fraction": 1 - phi - porosity,
        "max_protrusion_rel_radius": protr,
        "overlaps": {
            "pairs": int(len(ov)),
            "pairs_per_particle": len(ov) / n,
            "max_rel": float(rel.max()) if len(rel) else 0.0,
            "mean_rel_overlapping_pairs": float(rel.mean()) if len(rel) else 0.0,
            "p99_rel": float(np.quantile(rel, 0.99)) if len(rel) else 0.0,
            "pairs_over_1pct": int(np.sum(rel > 0.01)),
            "pairs_over_2pct": int(np.sum(rel > 0.02)),
            "max_abs_m": float(ov.max() * UM) if len(ov) else 0.0,
            "definition": "overlap / smaller diameter, over overlapping pairs",
        },
        "bonds": int(len(bi)),
        "target_coordination": z_target,
        "mean_coordination": float(2 * len(bi) / n),
        "coordination_histogram": {str(z): int(c) for z, c in enumerate(hist) if c},
        "min_coordination": int(coord.min()),
        "max_coordination": int(coord.max()),
        "max_bonds_owned_per_atom": int(np.bincount(bi, minlength=n).max()),
        "connectivity": dict(components=int(ncomp), **binfo),
        "bond_lengths_m": {
            "center_distance": dict(min=float(bdist.min() * UM), mean=float(bdist.mean() * UM),
                                    max=float(bdist.max() * UM)),
            "surface_gap": dict(min=float(bgap.min() * UM), mean=float(bgap.mean() * UM),
                                max=float(bgap.max() * UM)),
            "L0_length_surface": dict(min=float(L0_surface.min() * UM),
                                      mean=float(L0_surface.mean() * UM)),
            "candidate_gap_limit": float(gcut * UM),
        },
        "bond_diameter_rule": rule,
        "bond_types": [
            dict(type=t + 1, D_b=db_types[t], count=int(np.sum(btypes == t + 1)),
                 bond_coeff=f"bond_coeff {t + 1} {bp['E_b']!r} {bp['nu_b']!r} "
                            f"{bp['sigma_n']!r} {bp['sigma_t']!r} {db_types[t]!r}")
            for t in range(len(db_types))],
        "bond_diameter_m": dict(min=float(D.min()), mean=float(D.mean()), max=float(D.max())),
        "density": density,
        "bending_scaled": bend_scaled,
        "bending_geometry": geometry,
        "packing": dict(builds=pinfo["builds"], outer_builds=pinfo["outer_builds"], energy_evaluations=pinfo["evals"],
                        stages=pinfo["stages"]),
        "timing_s": dict(packing=t_pack, bonding=t_bond),
        "load_average": (list(os.getloadavg()) if hasattr(os, "getloadavg") else None),
    }
    summary["timing_s"]["generate_total"] = time.perf_counter() - t_start
    return dict(positions=x_um * UM, radii=radii, fraction_index=cls, bonds=bonds,
                bond_types=btypes, n_bond_types=len(db_types), box=box,
                data_box=data_box, density=density, summary=summary)


def write_outputs(result, data_path=None, summary_path=None, extra_bonds_per_atom=0):
    s = result["summary"]
    if data_path:
        t0 = time.perf_counter()
        write_data(data_path, DataFile(result["positions"], 2 * result["radii"], result["density"],
                   result["bonds"], result["data_box"], bond_types=result["bond_types"],
                   n_atom_types=1, n_bond_types=result["n_bond_types"],
                   extra_bonds_per_atom=extra_bonds_per_atom,
                   title=f"copper beam {s['name']}: {s['particles']} particles, "
                         f"{s['bonds']} bonds, phi_Cu {s['copper_vol_fraction']:.4f}, "
                         f"seed {s['seed']}", geometry=s.get("bending_geometry")))
        s["timing_s"]["write_data"] = time.perf_counter() - t0
        s["data_file"] = str(data_path)
        s["extra_bonds_per_atom"] = int(extra_bonds_per_atom)
    if summary_path:
        Path(summary_path).write_text(json.dumps(s, indent=2) + "\n")
