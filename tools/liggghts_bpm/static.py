"""Quasi-static linear solver for a bonded-particle network (musen/elastic).

Each bond's linearised law about the bonded configuration (seed eqs. 1-4,
no geometric stiffness): with du = u_i - u_j, phi = th_i - th_j,
  Delta = du + S (th_i + th_j)           S = [d/2]x (tangential slip at the midpoint)
  F_i  = -k_n N du - k_t P Delta          N = n n^T, P = I - N
  T_i  = -(k_b P + k_tor N) phi - S F_t
  F_j  = -F_i,  T_j = (k_b P + k_tor N) phi - S F_t
k_n = E A/L0, k_t = G A/L0, k_b = E I/L0, k_tor = G J/L0. The global stiffness
(6 DOF per particle) is assembled sparse and solved with supports given as
displacement constraints. Used as the fast path for E of a beam in four-point
bending and to verify the dynamic DEM runs.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .beam_theory import (beam_section, curve_moduli, modulus_from_load_points, modulus_from_midspan,
                          modulus_from_moment_zone)
from .bondlaw import bond_blocks
from .model import Beam, Loading, Rollers, SolveOptions
from .params import COPPER, STATIC_STEPS, STEEL, BondParams
from .triangular import TriangularFactor


def assemble(x, r, bonds, E, nu, Db, length_mode="surface"):
    return assemble_blocks(len(x), bonds, bond_blocks(x, r, bonds, E, nu, Db, length_mode))


def assemble_blocks(n_particles, bonds, K):
    """Global sparse stiffness (6 DOF per particle) from 12x12 blocks K (DOF
    order u_i, th_i, u_j, th_j) of the pairs `bonds`."""
    i, j = bonds[:, 0], bonds[:, 1]
    dof = np.concatenate([6 * i[:, None] + np.arange(6), 6 * j[:, None] + np.arange(6)], axis=1)
    rows = np.repeat(dof, 12, axis=1).ravel()
    cols = np.tile(dof, (1, 12)).ravel()
    n = 6 * n_particles
    return sp.csr_matrix((K.ravel(), (rows, cols)), shape=(n, n))


class ScaledLU:
    """Sparse factorisation of a symmetric positive definite stiffness A, as the LU of D A D with
    D = diag(A)^-1/2 (Jacobi scaling: the translations' and rotations' stiffnesses differ by ~1e10 in SI units,
    and the Woodbury capacitance needs accurate solves), in SuperLU's symmetric mode: diagonal pivots and the
    minimum-degree ordering of A + A^T (on a full-scale beam 2.9x less fill and 3x faster than COLAMD with
    partial pivoting: bench/results_fullscale_static.md). solve(B) = A^-1 B, by the project's triangular
    solves where they are built (triangular.py: one pass over the factors for all columns), else SuperLU's."""

    def __init__(self, A):
        A = sp.csc_matrix(A)
        dg = A.diagonal()
        if np.any(dg <= 0):
            raise ValueError("stiffness matrix with a non-positive diagonal entry "
                             "(a DOF without stiffness: hold it or connect it)")
        self.D = 1.0 / np.sqrt(dg)
        Ds = sp.diags(self.D)
        lu = spla.splu((Ds @ A @ Ds).tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))
        triangular = TriangularFactor.of(lu)
        self.backend = "triangular" if triangular else "superlu"
        self._solve = triangular.solve if triangular else lu.solve     # SuperLU's factor freed with the former

    def solve(self, B):
        D = self.D if B.ndim == 1 else self.D[:, None]
        return D * self._solve(D * B)


def solve_constrained(K, fixed_dofs, fixed_values):
    """Solve K u = f with u[fixed] prescribed and f = 0 elsewhere; returns
    u and the reaction forces at the fixed DOFs."""
    n = K.shape[0]
    fixed_dofs = np.asarray(fixed_dofs)
    free = np.setdiff1d(np.arange(n), fixed_dofs)
    u = np.zeros(n)
    u[fixed_dofs] = fixed_values
    Kff = K[free][:, free].tocsc()
    rhs = -K[free][:, fixed_dofs] @ u[fixed_dofs]
    u[free] = ScaledLU(Kff).solve(rhs)
    reactions = K[fixed_dofs] @ u
    return u, reactions


def section_halfwidth(x, r, X):
    """Half-width of the cross-section slab at x = X: one mean radius, or up
    to the column nearest to X on a lattice."""
    return max(np.mean(r), np.abs(x[:, 0] - X).min() + 0.5 * np.mean(r))


def section_members(x, r, X):
    """Particles of the cross-section at x = X."""
    return np.where(np.abs(x[:, 0] - X) < section_halfwidth(x, r, X))[0]


def roller_row(x, r, X0, Z0, R, y_bin):
    """Particles a roller (axis y at x=X0, z=Z0, radius R) touches first: in
    each y-slice, the particle with the smallest gap to the roller surface."""
    gap = np.hypot(x[:, 0] - X0, x[:, 2] - Z0) - R - r
    ybin = np.floor((x[:, 1] - x[:, 1].min()) / y_bin).astype(int)
    chosen = []
    for b in np.unique(ybin):
        members = np.where(ybin == b)[0]
        chosen.append(members[np.argmin(gap[members])])
    return np.array(chosen)


ROLLER_CONTACT_REACH = 0.1   # rigid rows: surface within this many mean radii of the roller


def roller_contacts(x, r, X0, Z0, R, reach):
    """Particles a rigid roller (axis y at x=X0, z=Z0, radius R) holds: those
    whose surface lies within `reach` of the roller surface at the unloaded
    position, gap = |(x, z) - (X0, Z0)| - R - r <= reach. A roller that
    touches none is an error (it would hold nothing)."""
    gap = np.hypot(x[:, 0] - X0, x[:, 2] - Z0) - R - r
    held = np.where(gap <= reach)[0]
    if len(held) == 0:
        raise ValueError(f"the roller at x = {X0:.6g} m, z = {Z0:.6g} m touches no particle "
                         f"(nearest surface {gap.min():.3g} m away, contact reach {reach:.3g} m)")
    return held


ROWS_DEFLECTION = 1e-7     # the upper rows' travel of the rigid-row solver (linear: any small value)


def four_point_bending(beam: Beam, bond: BondParams, rollers: Rollers, loading: Loading | None = None,
                       options: SolveOptions | None = None, supports="hertz", contact_reach=None,
                       deflection=ROWS_DEFLECTION):
    """4PB of `beam` with the bond law `bond`: lower rollers at center +- span/2 under the beam, upper at
    center +- load_offset (default span/4, i.e. L/4 from each support) on top (model.Rollers).
    Returns the modulus from eq. (6), from the midspan deflection and of the
    constant-moment zone.

    supports="hertz" (default): the DEM's rollers, frictionless Hertz
    contacts with every particle, nonlinear (four_point_bending_hertz, which
    takes `loading`; `deflection` does not apply).

    supports="rows" (not offered by tools/bpm): rigid rollers, each placed as
    the DEM's (roller_geometry: just touching its first particle), hold the
    z displacement of the particles they touch, those whose surface lies
    within contact_reach (default 0.1 mean radius) of the roller surface
    (roller_contacts), a linear problem, the upper rows moved by `deflection`. Exact on a lattice (a roller
    holds the column under it); on a packed beam the held band is bilateral and
    clamps: with walled faces E is 0.6x to 9x the Hertz one as the reach
    goes from 1e-6 to 0.3 mean radii (doc/bending_analysis.md).

    options (model.SolveOptions): the bond length mode and the b, h of eq. (6): nominal, the beam's nominal
    (b, h) (walls / box), or None; section "nominal", "measured" or None (nominal when given, else the
    particles' extents), stated in the result's "section" (beam_theory.beam_section)."""
    options = options or SolveOptions()
    if supports == "hertz":
        return four_point_bending_hertz(beam, bond, rollers, loading, options)
    if supports != "rows" or loading is not None:
        raise ValueError(f"supports={supports!r} (rows | hertz), a loading {loading} (hertz only)")
    x, r, bonds = beam.positions, beam.radii, beam.bonds
    span, center, roller_radius = rollers.span, rollers.center, rollers.radius
    nominal, section = options.nominal, options.section
    t0 = time.time()
    xc = 0.5 * (x[:, 0].min() + x[:, 0].max()) if center is None else center
    sec = beam_section(x, r, nominal, section)
    b, h = sec["b"], sec["h"]
    a = span / 4 if rollers.load_offset is None else span / 2 - rollers.load_offset
    load_x = span / 2 - a
    reach = ROLLER_CONTACT_REACH * np.mean(r) if contact_reach is None else contact_reach
    geo = roller_geometry(x, r, span, roller_radius, load_x, xc)
    lower, upper = ([roller_contacts(x, r, geo[k]["x"], geo[k]["z"], roller_radius, reach)
                     for k in pair] for pair in (("sup1", "sup2"), ("load1", "load2")))
    K = assemble(x, r, bonds, bond.E_b, bond.nu_b, bond.D_b, options.length_mode)
    fixed, values = [], []
    for rows in lower:
        fixed += list(6 * rows + 2)
        values += [0.0] * len(rows)
    for rows in upper:
        fixed += list(6 * rows + 2)
        values += [-deflection] * len(rows)
    # remove the rigid modes left (x, y translation; rotation about z)
    p0, p1 = lower[0][0], lower[1][0]
    fixed += [6 * p0 + 0, 6 * p0 + 1, 6 * p1 + 1]
    values += [0.0, 0.0, 0.0]
    u, reac = solve_constrained(K, fixed, values)
    nup = sum(len(rw) for rw in upper)
    F = -np.sum(reac[len(values) - 3 - nup:len(values) - 3])   # load on upper rollers
    F_lower = np.sum(reac[:len(values) - 3 - nup])
    dist = np.abs(x[:, 0] - xc)
    mid = dist < dist.min() + 0.5 * np.mean(r)      # the particles nearest midspan
    delta_mid = -np.mean(u[6 * np.where(mid)[0] + 2])
    # the lines the rows actually sit on (discrete particles): effective span
    # L and shear-span a; with a = L/4 these are eq. (6) and 11 F L^3/(64 b h^3 d)
    xs = [np.mean(x[rw, 0]) for rw in lower + upper]
    L_eff = xs[1] - xs[0]
    a_eff = 0.5 * ((xs[2] - xs[0]) + (xs[1] - xs[3]))
    E_load = modulus_from_load_points(F, deflection, L_eff, a_eff, b, h)
    E_mid = modulus_from_midspan(F, delta_mid, L_eff, a_eff, b, h)
    # constant-moment zone: whole cross-sections at midspan and at the load lines
    uz = u[2::6]
    secs = [section_members(x, r, X) for X in (xc - load_x, xc, xc + load_x)]
    delta_rel = np.mean(uz[secs[0]]) / 2 + np.mean(uz[secs[2]]) / 2 - np.mean(uz[secs[1]])
    l_load = xs[3] - xs[2]
    E_zone = modulus_from_moment_zone(F, delta_rel, a_eff, l_load, b, h)
    return dict(E_load=E_load, E_mid=E_mid, E_zone=E_zone, delta_rel=delta_rel,
                section_x=[xc - load_x, xc, xc + load_x], L_eff=L_eff, a_eff=a_eff, F=F, F_lower=F_lower, deflection=deflection,
                delta_mid=delta_mid, b=b, h=h, section=sec, span=span, load_offset=load_x,
                rollers_rows=[len(rw) for rw in lower + upper], contact_reach=reach,
                dofs=6 * len(x), bonds=len(bonds), seconds=time.time() - t0)


def anchor_clearance(x, r, rollers, roller_radius):
    """Every particle's surface distance in (x, z) from the nearest roller at zero load."""
    axes = np.array([[rl["x"], rl["z"]] for rl in rollers])
    return np.min([np.hypot(x[:, 0] - X, x[:, 2] - Z) - roller_radius - r for X, Z in axes], axis=0)


def roller_anchors(x, r, geo, rollers, roller_radius, travel):
    """The two particles that hold the modes frictionless rollers leave free
    (x, y translation, turn about z): one near the beam's centre (held in x
    and y) and one near an end (held in y), both farther than 2 travel + 2
    mean radii from every roller. Returns (centre particle, end particle,
    the fixed DOFs)."""
    ok = np.where(anchor_clearance(x, r, rollers, roller_radius) > 2 * travel + 2 * np.mean(r))[0]
    cen = np.array([geo["xc"], 0.5 * (x[:, 1].min() + x[:, 1].max()),
                    0.5 * (x[:, 2].min() + x[:, 2].max())])
    pm = ok[np.argmin(np.linalg.norm(x[ok] - cen, axis=1))]
    end = cen + [0.45 * (x[:, 0].max() - x[:, 0].min()), 0, 0]
    pe = ok[np.argmin(np.linalg.norm(x[ok] - end, axis=1))]
    return pm, pe, [6 * pm, 6 * pm + 1, 6 * pe + 1]


def roller_geometry(x, r, span, roller_radius, load_offset=None, center=None):
    """The DEM's roller set-up (liggghts_bpm.bending): support span L about
    the centre of the particles' extent in x, load rollers at +-load_offset
    (default L/4) from it; each roller (axis along y) is moved onto the
    first particle it would touch, so the test starts with every roller
    just touching one particle. Returns the roller axes (x, z), the rows
    they touch first (roller_row), the midspan particles and b, h.
    center: the supports' centre (default: the centre of the particles'
    extent in x)."""
    xc = 0.5 * ((x[:, 0] - r).min() + (x[:, 0] + r).max()) if center is None else center
    zlo, zhi = (x[:, 2] - r).min(), (x[:, 2] + r).max()
    load_x = span / 4 if load_offset is None else load_offset
    y_bin = 2 * np.mean(r)
    geo = {}
    for name, X0, below in (("sup1", xc - span / 2, True), ("sup2", xc + span / 2, True),
                            ("load1", xc - load_x, False), ("load2", xc + load_x, False)):
        Z0 = zlo - roller_radius if below else zhi + roller_radius
        gap = np.hypot(x[:, 0] - X0, x[:, 2] - Z0) - roller_radius - r
        # move the roller onto the first particle it would touch
        Z0 += gap.min() if below else -gap.min()
        rows = roller_row(x, r, X0, Z0, roller_radius, y_bin)
        geo[name] = dict(x=X0, z=Z0, rows=rows)
    dist = np.abs(x[:, 0] - xc)
    geo["mid"] = np.where(dist < dist.min() + np.mean(r))[0]
    geo["xc"], geo["b"] = xc, (x[:, 1] + r).max() - (x[:, 1] - r).min()
    geo["h"] = zhi - zlo
    return geo


# --- elastic (Hertz) roller supports -------------------------------------
# The DEM's rollers (fix bend/roller, doc/fix_bend_roller.txt): a rigid
# cylinder, axis along y through (X, Z), pushes particle i (centre x_i,
# radius r) along n = (x_i - axis)/|x_i - axis| (perpendicular to the axis)
# with F_n = 4/3 E* sqrt(R_e) delta^(3/2), delta = r + R - |x_i - axis|,
# E* = 1/((1 - nu_p^2)/E_p + (1 - nu_r^2)/E_r), R_e = sqrt(r (1/r + 1/R)^-1).
# The deck (examples/four_point_bending/in.4pb) uses no roller friction, so
# the contact is frictionless, unilateral and conservative: potential
# 8/15 E* sqrt(R_e) delta^(5/2), no torque (the force passes through the
# centre), no y component.

def hertz_coefficient(r, roller_radius, E_particle=COPPER.youngs_modulus,
                      nu_particle=COPPER.poisson, E_roller=STEEL.youngs_modulus,
                      nu_roller=STEEL.poisson):
    """c in F_n = c delta^(3/2), as fix bend/roller computes it."""
    Estar = 1.0 / ((1 - nu_particle ** 2) / E_particle + (1 - nu_roller ** 2) / E_roller)
    Rpp = r * roller_radius / (r + roller_radius)
    return 4.0 / 3.0 * Estar * np.sqrt(np.sqrt(r * Rpp))


def roller_contact(pxz, r, axis_xz, roller_radius, c):
    """Contacts of particles (centres' (x, z), (M,2)) with rollers (axes'
    (x, z), (M,2) or (2,)): overlap delta, force on the particle f (M,2),
    tangent stiffness K = -df/du (M,2,2) and the contact energy.
    K = k_n n n^T - F_n/|d| (I - n n^T), k_n = 3/2 c delta^(1/2): the second
    term is the rotation of the normal as the particle moves around the
    roller."""
    d = pxz - axis_xz
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    delta = r + roller_radius - dist
    dp = np.maximum(delta, 0.0)
    sq = np.sqrt(dp)
    Fn = c * dp * sq
    kn = 1.5 * c * sq
    f = Fn[:, None] * n
    nn = n[:, :, None] * n[:, None, :]
    K = kn[:, None, None] * nn - (Fn / dist)[:, None, None] * (np.eye(2)[None] - nn)
    energy = 0.4 * c * dp * dp * sq
    return dict(delta=delta, Fn=Fn, f=f, K=K, energy=energy, n=n)


class HertzSupports:
    """Quasi-static equilibrium of a linear bonded network (stiffness K, 6
    DOF per particle) on rigid rollers with unilateral, frictionless Hertz
    contacts (roller_contact).

    The bonds are linear and the contacts act on the (x, z) DOFs of a few
    particles only, so the bond part is condensed onto those DOFs: one sparse
    LU of K'' = K + k0 I_b (k0 on the x, z DOFs of the `base` particles,
    which removes the rigid-body modes the rollers hold) and two solves per
    contact particle give the compliance C_A of the contact set A and the
    Schur complement S_A = C_A^-1 - k0 I_b. A load step is then a small
    dense problem: minimise 1/2 v^T S_A v + sum 8/15 c delta^(5/2) over the
    contact DOFs v (Newton, line search on the directional derivative;
    contacts open and close with delta, an active set). The displacement of
    every particle follows from the contact forces (u = K''^-1 E_A g), so
    after each step every particle is checked against the rollers; one that
    touches joins A (two more solves) and the step is repeated.

    `fixed`: DOFs held at zero (the rigid-body modes the rollers leave
    free). `rollers`: dicts x, z (axis at zero load) and dir (axis
    displacement per unit load parameter d, (dx, dz)). `outputs`: (particle
    indices, component) whose mean displacement is reported. The contact
    set starts with each base particle paired with its nearest roller.
    """

    def __init__(self, K, x, r, rollers, roller_radius, c, fixed, base,
                 outputs=(), k0=None):
        t0 = time.time()
        self.x, self.r, self.R = x, r, roller_radius
        self.c = np.asarray(c) * np.ones(len(r))
        self.rollers = rollers
        self.n = K.shape[0]
        self.K = K.tocsr()
        self.xscale = float(np.abs(x).max()) + roller_radius
        self.fixed = np.asarray(fixed, dtype=int)
        free = np.setdiff1d(np.arange(self.n), self.fixed)
        pos = -np.ones(self.n, dtype=int)
        pos[free] = np.arange(len(free))
        self.free, self.pos = free, pos
        base = np.unique(np.asarray(base, dtype=int))
        bdof = np.stack([6 * base, 6 * base + 2], axis=1).ravel()
        if np.any(pos[bdof] < 0):
            raise ValueError("a contact DOF is among the fixed DOFs")
        Kff = self.K[free][:, free].tocsc()
        self.k0 = float(np.median(self.K.diagonal()[bdof])) if k0 is None else float(k0)
        D0 = sp.csc_matrix((np.full(len(bdof), self.k0), (pos[bdof], pos[bdof])),
                           shape=Kff.shape)
        t1 = time.time()
        self.lu = self.factorise((Kff + D0).tocsc())
        self.factor_seconds = time.time() - t1
        self.base = base
        # x and z DOFs of every particle (for the contact checks) and the outputs
        self.xz_pos = pos[np.stack([6 * np.arange(len(x)), 6 * np.arange(len(x)) + 2], 1).ravel()]
        self.outputs = list(outputs)
        W = np.zeros((len(free), len(self.outputs)))
        for k, (idx, comp) in enumerate(self.outputs):
            idx = np.asarray(idx)
            W[pos[6 * idx + comp], k] = 1.0 / len(idx)
        self.W = W
        self.cp = np.zeros(0, dtype=int)
        self.pairs = np.zeros((0, 2), dtype=int)
        self.Xxz = np.zeros((2 * len(x), 0))      # u(x, z of all particles) per unit contact load
        self.WX = np.zeros((len(self.outputs), 0))
        self.solves = 0
        self.v = np.zeros(0)
        self.v_prev, self.d_prev, self.d_last = None, 0.0, 0.0
        self.add_pairs(np.stack([base, self.nearest_roller(base)], axis=1))
        self.setup_seconds = time.time() - t0

    def nearest_roller(self, p):
        ax = np.array([[rl["x"], rl["z"]] for rl in self.rollers])
        gap = np.hypot(self.x[p, 0][:, None] - ax[None, :, 0], self.x[p, 2][:, None] - ax[None, :, 1])
        return np.argmin(gap, axis=1)

    def add_pairs(self, pairs, v_new=None):
        """Add (particle, roller) pairs to the contact set; new particles get
        their columns of K''^-1 at their x, z (v_new: their displacements)."""
        pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
        self.pairs = np.unique(np.concatenate([self.pairs, pairs]), axis=0)
        ps, first = np.unique(pairs[:, 0], return_index=True)
        keep = ~np.isin(ps, self.cp)
        ps = ps[keep]
        if v_new is not None:
            v_new = np.asarray(v_new).reshape(-1, 2)[first[keep]].ravel()
        if not len(ps):
            self.pair_slot = np.array([np.where(self.cp == q)[0][0] for q in self.pairs[:, 0]])
            return
        if np.any(self.pos[6 * ps] < 0) or np.any(self.pos[6 * ps + 2] < 0):
            raise RuntimeError("an anchor particle would touch a roller")
        dof = np.stack([6 * ps, 6 * ps + 2], axis=1).ravel()
        cols = []
        block = 64
        for s in range(0, len(dof), block):
            dd = dof[s:s + block]
            B = np.zeros((len(self.free), len(dd)))
            B[self.pos[dd], np.arange(len(dd))] = 1.0
            X = self.lu.solve(B)
            self.solves += len(dd)
            Xxz = X[self.xz_pos]
            Xxz[self.xz_pos < 0] = 0.0              # the anchors' held DOFs
            cols.append((Xxz, self.W.T @ X))
            self.keep_columns(X)
        self.Xxz = np.concatenate([self.Xxz] + [c[0] for c in cols], axis=1)
        self.WX = np.concatenate([self.WX] + [c[1] for c in cols], axis=1)
        v_old = self.v
        self.cp = np.concatenate([self.cp, ps])
        self.condense()
        self.pair_slot = np.array([np.where(self.cp == q)[0][0] for q in self.pairs[:, 0]])
        self.v = np.concatenate([v_old, np.zeros(2 * len(ps)) if v_new is None else v_new])
        self.v_prev = None

    def factorise(self, A):
        """Sparse factorisation of K'' (an object with solve(B))."""
        return ScaledLU(A)

    def keep_columns(self, X):
        """Hook: the new contact DOFs' full columns of K''^-1 (subclasses keep them)."""

    def touching(self, uxz, d, particles=None):
        """(particle, roller) pairs not yet in the contact set whose particle overlaps its roller at load
        parameter d, delta = r + R - |(x, z) + u_xz - axis| > 0, and those particles' u_xz; uxz: the x, z
        displacements of `particles` (sorted; None: every particle)."""
        p = np.arange(len(self.x)) if particles is None else particles
        pxz = self.x[p][:, [0, 2]] + uxz
        new = []
        for k, (X, Z) in enumerate(self.axes(d)):
            delta = self.r[p] + self.R - np.hypot(pxz[:, 0] - X, pxz[:, 1] - Z)
            delta[np.isin(p, self.pairs[self.pairs[:, 1] == k, 0])] = -np.inf
            new += [(q, k) for q in np.where(delta > 0)[0]]
        new = np.array(new, dtype=int).reshape(-1, 2)
        return np.stack([p[new[:, 0]], new[:, 1]], axis=1), uxz[new[:, 0]]

    def contact_compliance(self, rows):
        """C_A: the x, z displacements of the contact particles (rows of Xxz) per unit contact load."""
        return self.Xxz[rows]

    watched = None      # the particles checked against the rollers after a load step (None: every one)

    def contact_xz(self, g_c):
        """x, z displacements of the watched particles (every particle) under the contact loads g_c."""
        return self.Xxz @ g_c

    def output_values(self, g_c):
        return self.WX @ g_c

    def condense(self):
        """Schur complement S_A = C_A^-1 - k0 I_b of the current contact set."""
        import scipy.linalg as sla
        rows = np.stack([2 * self.cp, 2 * self.cp + 1], axis=1).ravel()   # x, z rows in Xxz
        C = self.contact_compliance(rows)
        C = 0.5 * (C + C.T)
        Cinv = sla.cho_solve(sla.cho_factor(C), np.eye(len(C)))
        isbase = np.isin(self.cp, self.base)
        D0 = self.k0 * np.repeat(isbase, 2).astype(float)
        self.S = 0.5 * (Cinv + Cinv.T) - np.diag(D0)
        self.D0 = D0

    def axes(self, d):
        return np.array([[rl["x"] + d * rl["dir"][0], rl["z"] + d * rl["dir"][1]]
                         for rl in self.rollers])

    def contacts(self, v, d):
        """Contact state of every pair; f: the forces summed per contact particle."""
        p, k = self.pairs[:, 0], self.pairs[:, 1]
        pxz = self.x[p][:, [0, 2]] + v.reshape(-1, 2)[self.pair_slot]
        ct = roller_contact(pxz, self.r[p], self.axes(d)[k], self.R, self.c[p])
        f = np.zeros((len(self.cp), 2))
        np.add.at(f, self.pair_slot, ct["f"])
        Kc = np.zeros((len(self.cp), 2, 2))
        np.add.at(Kc, self.pair_slot, ct["K"])
        ct["f_particle"], ct["K_particle"] = f, Kc
        return ct

    def energy_grad_hess(self, v, d, hess=True):
        """Energy 1/2 v^T S v + contact energy, its gradient S v - f and
        Hessian S + contact tangent; f: contact forces per contact particle."""
        ct = self.contacts(v, d)
        Sv = self.S @ v
        f = ct["f_particle"]
        E = 0.5 * v @ Sv + ct["energy"].sum()
        if not hess:
            return E, Sv - f.ravel(), None, f, ct
        H = self.S.copy()
        idx = np.arange(len(self.cp))
        for a in range(2):
            for b in range(2):
                H[2 * idx + a, 2 * idx + b] += ct["K_particle"][:, a, b]
        return E, Sv - f.ravel(), H, f, ct

    def newton(self, v, d, tol=1e-10, maxit=500):
        import scipy.linalg as sla
        fscale = None
        for it in range(maxit):
            Pi, g, H, f, ct = self.energy_grad_hess(v, d)
            # force scale (a floor for a body that floats free of the rollers); and
            # the round-off floors of S v (S ~ k0, cancelling terms) and of the
            # overlaps (differences of coordinates ~ the beam's size)
            fscale = max(ct["Fn"].max(initial=0.0), 1e-3 * self.k0 * abs(d))
            eps = np.finfo(float).eps
            kc = np.abs(np.diagonal(H)).max() if len(v) else 0.0
            floor = 1e3 * eps * ((np.abs(self.S) @ np.abs(v)).max(initial=0.0)
                                 + kc * self.xscale)
            if np.abs(g).max(initial=0.0) <= max(tol * fscale, floor):
                return v, it, f, ct
            mu = 0.0
            hs = np.abs(np.diag(H)).max()
            while True:
                try:
                    step = sla.cho_solve(sla.cho_factor(H + mu * np.eye(len(v))), -g)
                    break
                except np.linalg.LinAlgError:
                    mu = max(10 * mu, 1e-12 * hs)
            # trust region: the kinematics are linear, so a rigid mode the closed contacts do not yet hold
            # (near-zero Hertz stiffness at first touch) must not take a step far beyond the travel, where
            # a linearised turn dilates the body and it floats clear of every roller
            reach = 2.0 * max(abs(d), np.abs(v).max(initial=0.0), 1e-6 * float(np.mean(self.r)))
            longest = np.abs(step).max(initial=0.0)
            if longest > reach:
                step = step * (reach / longest)
            # line search on the directional derivative phi'(t) = g(v + t step).step
            # (the energy itself is too flat to compare near a mechanism: its
            # changes drown in round-off while the gradient is still accurate)
            slope0 = g @ step
            vt = v + step
            gt = self.energy_grad_hess(vt, d, hess=False)[1]
            if gt @ step > -0.1 * slope0:           # overshoot: bisect for phi' ~ 0
                lo_t, hi_t = 0.0, 1.0
                for _ in range(60):
                    t = 0.5 * (lo_t + hi_t)
                    vt = v + t * step
                    gt = self.energy_grad_hess(vt, d, hess=False)[1]
                    sl = gt @ step
                    if abs(sl) <= -0.1 * slope0:
                        break
                    if sl < 0:
                        lo_t = t
                    else:
                        hi_t = t
            v = vt
        raise RuntimeError(f"Hertz supports: no convergence at d = {d:g} "
                           f"(residual {np.abs(g).max():.3e} N, force scale {fscale:.3e} N)")

    def solve(self, d, tol=1e-10, maxit=500, grow=True):
        """Equilibrium for roller load parameter d (Newton from the last
        solution, extrapolated); particles that touch a roller join the
        contact set and the step is repeated."""
        iters = 0
        for _ in range(100):
            if self.v_prev is not None and self.d_prev != self.d_last:
                v = self.v + (self.v - self.v_prev) * (d - self.d_last) / (self.d_last - self.d_prev)
            else:
                v = self.v.copy()
            v, it, f, ct = self.newton(v, d, tol, maxit)
            iters += it
            g_c = f.ravel() + self.D0 * v          # loads on K'' at the contact DOFs
            uxz = self.contact_xz(g_c).reshape(-1, 2)
            if not grow:
                break
            new, v_new = self.touching(uxz, d, self.watched)
            if not len(new):
                break
            self.v = v
            self.add_pairs(new, v_new)
        else:
            raise RuntimeError("Hertz supports: contact set did not settle")
        self.v_prev, self.d_prev = self.v, self.d_last
        self.v, self.d_last = v, d
        return dict(v=v, f=f, contacts=ct, outputs=self.output_values(g_c), iterations=iters,
                    g_c=g_c, uxz=uxz)

    def reset(self):
        """Back to the unloaded state (d = 0, every contact displacement 0), keeping the factorisation and
        the contact particles' columns: a second load path on the same network costs no solve for them.
        Contacts found on the first path stay in the set; at d = 0 they are open."""
        self.v = np.zeros(2 * len(self.cp))
        self.v_prev, self.d_prev, self.d_last = None, 0.0, 0.0

    def full_displacement(self, g_c):
        """All DOFs of the solution with contact loads g_c (one solve)."""
        b = np.zeros(len(self.free))
        dof = np.stack([6 * self.cp, 6 * self.cp + 2], axis=1).ravel()
        b[self.pos[dof]] = g_c
        u = np.zeros(self.n)
        u[self.free] = self.lu.solve(b)
        return u


class HertzFourPoint:
    """Four-point bending with the DEM's supports on one network, for one or more load paths: the four rollers
    of liggghts_bpm.bending (roller_geometry: each just touching the beam) in frictionless Hertz contact with
    every particle (HertzSupports). curve(loading) moves the upper rollers down in loading.steps equal increments
    up to loading.travel (default params.TRAVEL_OVER_SPAN of the span, tools/bpm bend's default) and reduces the
    load-deflection curve (the DEM's curve columns: roller travel, load on the upper and on the lower rollers,
    mean z of the rows, midspan and sections) with the DEM analysis' own fits (curve_moduli): E_load (eq. 6 at
    the rows, the DEM's E_beam), E_roller, E_mid, E_zone.

    The frictionless rollers leave x, y translation and the turn about z free: one particle near the beam's
    centre is held in x and y, one near an end in y (`anchors`; `anchor_reaction_rel` is their largest force
    relative to the load: what the DEM's beam lacks without them). A second curve whose travel leaves the first
    one's anchors clear of the rollers reuses its factorisation and contact columns (HertzSupports.reset)."""

    def __init__(self, beam: Beam, bond: BondParams, rollers: Rollers, options: SolveOptions | None = None):
        self.beam, self.rollers, self.options = beam, rollers, options or SolveOptions()
        x, r = beam.positions, beam.radii
        span, center, load_offset = rollers.span, rollers.center, rollers.load_offset
        self.geo = geo = roller_geometry(x, r, span, rollers.radius, load_offset, center)
        self.names = names = ("sup1", "sup2", "load1", "load2")
        self.axes = [dict(x=geo[k]["x"], z=geo[k]["z"], dir=(0.0, 0.0 if k.startswith("sup") else -1.0))
                     for k in names]
        load_x = span / 4 if load_offset is None else load_offset
        section_x = self.options.section_x
        if section_x is None:      # as four_point_bending (and the DEM deck via bending.prepare)
            xcc = 0.5 * (x[:, 0].min() + x[:, 0].max()) if center is None else center
            section_x = [xcc - load_x, xcc, xcc + load_x]
        self.section_x = section_x
        secs = [section_members(x, r, X) for X in section_x]
        low = np.concatenate([geo["sup1"]["rows"], geo["sup2"]["rows"]])
        up = np.concatenate([geo["load1"]["rows"], geo["load2"]["rows"]])
        self.outputs = [(low, 2), (up, 2), (geo["mid"], 2), (secs[0], 2), (secs[1], 2), (secs[2], 2)]
        self.c = hertz_coefficient(r, rollers.radius, rollers.particle.youngs_modulus, rollers.particle.poisson,
                                   rollers.roller.youngs_modulus, rollers.roller.poisson)
        self.K = assemble(x, r, beam.bonds, bond.E_b, bond.nu_b, bond.D_b, self.options.length_mode)
        # the contact set starts with the rows under the rollers (they also hold
        # the z, x-turn and y-turn modes of the factorised matrix); the anchors
        # are away from the rollers
        self.base = np.concatenate([geo[k]["rows"] for k in names])
        self.model, self.anchors = None, None

    def supports(self, travel):
        """The HertzSupports for a path to `travel`: the last one, reset, while its anchors stay clear of the
        rollers at this travel (roller_anchors' criterion; the anchors hold only the modes the frictionless
        rollers leave free, so which clear particles they are changes E by round-off), else a new one."""
        x, r = self.beam.positions, self.beam.radii
        if self.model is not None:
            clear = anchor_clearance(x, r, self.axes, self.rollers.radius)[list(self.anchors)]
            if np.all(clear > 2 * travel + 2 * np.mean(r)):
                self.model.reset()
                return self.model, self.anchors
        pm, pe, fixed = roller_anchors(x, r, self.geo, self.axes, self.rollers.radius, travel)
        self.model = HertzSupports(self.K, x, r, self.axes, self.rollers.radius, self.c, fixed, self.base,
                                   self.outputs)
        self.anchors = (pm, pe)
        return self.model, self.anchors

    def curve(self, loading: Loading | None = None):
        t0 = time.time()
        loading, options = loading or Loading(), self.options
        x, r, rollers, geo, names = self.beam.positions, self.beam.radii, self.rollers, self.geo, self.names
        travel, tol = loading.travel_for(rollers.span), options.tol
        steps = STATIC_STEPS if loading.steps is None else loading.steps
        model, (pm, pe) = self.supports(travel)
        solves0 = model.solves
        rows, iters = [], 0
        for k, d in enumerate(travel * np.arange(steps + 1) / steps):
            sol = model.solve(d, tol=tol)
            if options.progress:
                options.progress(k, steps, time.time() - t0)
            iters += sol["iterations"]
            fz = sol["contacts"]["f"][:, 1]
            up_roll = model.pairs[:, 1] >= 2
            rows.append([d, -fz[up_roll].sum(), fz[~up_roll].sum(), *sol["outputs"]])
        u = model.full_displacement(sol["g_c"])
        reac = (model.K @ u)[model.fixed]
        cur = np.array(rows)
        curve = dict(droll=cur[:, 0], F=cur[:, 1], Fsup=cur[:, 2], zl=cur[:, 3], zu=cur[:, 4],
                     zm=cur[:, 5], zs1=cur[:, 6], zs2=cur[:, 7], zs3=cur[:, 8])
        x_rows = {k: float(np.mean(x[geo[k]["rows"], 0])) for k in names}
        x_roll = {k: geo[k]["x"] for k in names}
        sec = beam_section(x, r, options.nominal, options.section)
        m = curve_moduli(curve, x_rows, x_roll, sec["b"], sec["h"], options.fit)
        act = sol["contacts"]["delta"] > 0
        active = [int(np.sum(act & (model.pairs[:, 1] == k))) for k in range(4)]
        E_particle, nu_particle = rollers.particle.youngs_modulus, rollers.particle.poisson
        E_roller, nu_roller = rollers.roller.youngs_modulus, rollers.roller.poisson
        return dict(E_load=m["E_beam"], E_roller=m["E_roller"], E_mid=m["E_mid"], E_zone=m["E_zone"],
                    linear_range_found=m["linear"], fit_points=int(m["sel"].sum()),
                    F=float(cur[-1, 1]), F_lower=float(cur[-1, 2]), travel=travel, steps=steps,
                    curve={k: v.tolist() for k, v in curve.items()},
                    active_contacts=active, contact_set=int(len(model.cp)), solves=model.solves - solves0,
                    newton_iterations=iters, anchors=[int(pm), int(pe)],
                    anchor_reactions=reac.tolist(),
                    anchor_reaction_rel=float(np.abs(reac).max() / max(abs(cur[-1, 1]), 1e-300)),
                    section_x=list(self.section_x), x_rows=x_rows, x_rollers=x_roll,
                    rollers_rows=[len(geo[k]["rows"]) for k in names],
                    b=sec["b"], h=sec["h"], section=sec, L_eff=x_rows["sup2"] - x_rows["sup1"],
                    a_eff=0.5 * ((x_rows["load1"] - x_rows["sup1"]) + (x_rows["sup2"] - x_rows["load2"])),
                    span=rollers.span, dofs=6 * len(x), bonds=len(self.beam.bonds),
                    E_contact=float(1.0 / ((1 - nu_particle ** 2) / E_particle
                                           + (1 - nu_roller ** 2) / E_roller)),
                    seconds=time.time() - t0, factor_seconds=model.factor_seconds)


def four_point_bending_hertz(beam: Beam, bond: BondParams, rollers: Rollers, loading: Loading | None = None,
                             options: SolveOptions | None = None):
    """Four-point bending with the DEM's supports, one load path (HertzFourPoint.curve)."""
    return HertzFourPoint(beam, bond, rollers, options).curve(loading)


def tension(beam: Beam, bond: BondParams, axis=0, strain=1e-6, area=None, length_mode="surface"):
    """Axial modulus: the end layers (particles within one mean radius of the
    two ends) are displaced along `axis`, everything else free. `area`
    defaults to the particles' extent across the other two axes."""
    x, r = beam.positions, beam.radii
    lo, hi = x[:, axis].min(), x[:, axis].max()
    tol = np.mean(r) * 0.5
    left = np.where(x[:, axis] < lo + tol)[0]
    right = np.where(x[:, axis] > hi - tol)[0]
    length = np.mean(x[right, axis]) - np.mean(x[left, axis])
    K = assemble(x, r, beam.bonds, bond.E_b, bond.nu_b, bond.D_b, length_mode)
    fixed = list(6 * left + axis) + list(6 * right + axis)
    values = [0.0] * len(left) + [strain * length] * len(right)
    other = [k for k in range(3) if k != axis]
    p = left[0]
    fixed += [6 * p + other[0], 6 * p + other[1]]
    values += [0.0, 0.0]
    q = left[-1]
    fixed += [6 * q + other[0], 6 * q + other[1]]
    values += [0.0, 0.0]
    u, reac = solve_constrained(K, fixed, values)
    F = np.sum(reac[len(left):len(left) + len(right)])
    if area is None:
        ext = [(x[:, k] + r).max() - (x[:, k] - r).min() for k in other]
        area = ext[0] * ext[1]
    return dict(E=F / area / strain, F=F, length=length, area=area)
