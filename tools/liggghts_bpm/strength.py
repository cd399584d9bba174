"""Strength from the static fast path: a sequentially linear analysis (SLA) of
a bonded network with the DEM's breakage criterion.

The network is the static solver's linearised one (bondlaw.bond_blocks: one
12x12 block per pair, DOF order u_i, th_i, u_j, th_j). Some pairs are
breakable bonds (musen/elastic), others are not (e.g. the gap simulator's
Cu-Cu contacts). One SLA step:

1. solve the network at a trial load parameter d (the upper rollers' travel
   on the DEM's frictionless Hertz rollers, or a prescribed displacement);
2. compute every intact breakable bond's loads and its breakage stresses as
   the C++ kernel does (src_plugin/bpm_bond_batch.h, batch_stresses; seed
   eq. 5):
       sigma = s |F_n|/A + |M_t| R_b/I     s = -1 in compression, +1 otherwise
       tau   = |F_t|/A + |M_n| R_b/J
   (F_n axial force, F_t shear force, M_t bending and M_n torsion moment of
   the bond's own springs: -k_t P Delta, -k_b P phi, -k_tor N phi);
3. scale d so that the most critical bond reaches max(sigma/sigma_n,
   tau/sigma_t) = 1 (secant iteration: the Hertz supports make the response
   slightly non-linear in d);
4. record (d, load, deflections) and remove that bond -- and every other
   bond within `tie_tol` of the same ratio (symmetric lattices) -- and repeat
   until the load the network carries under displacement control drops below
   `drop_fraction` of the peak, or a bond-count / travel limit. That load is
   the state's secant at the largest travel reached so far, F d_record/d: a
   state whose critical d lies below d_record breaks at once at d_record (a
   low critical load alone, one stressed bond at a crack tip, is not failure).
   stop_rule "critical" stops on the critical load itself instead (the gap
   simulator's networks, whose linear contacts carry load across a crack).

The envelope of the critical states is the SLA's load-deflection curve
(it may snap back: d can decrease from one step to the next, where a
displacement-controlled DEM run drops dynamically).

Speed: the network's stiffness is factorised once (sparse LU). Removing a
bond subtracts its block, K_new = K0 - W W^T with W = U V sqrt(1 - residual)
(U: the bond's 12 DOFs, B = V V^T its block, rank 6), and K_new^-1 follows
from the Woodbury identity
    K_new^-1 = K0^-1 + Z C^-1 Z^T,  Z = K0^-1 W,  C = I - W^T Z,
with 6 solves with the LU per bond and C's Cholesky factor grown by one
bordered block per removal. `residual` (default 1e-6) is the fraction of a
removed bond's stiffness that is kept so that particles or fragments that
lose all their bonds do not make K singular (they then carry ~1e-6 of a
bond's load).

The search of step 3 runs on the most stressed bonds (focused_critical_state,
on the rollers): a trial's displacement is u = X g_c + Z C^-1 Z_A^T g_c (X the
contact columns, g_c the contact loads), so its rows at those bonds' DOFs
and at the x, z of the particles near the rollers need only those rows of X
and Z -- the same products row by row (with the reference BLAS the same numbers, with an optimised
one equal to round-off: it sums a row in other blocks than the full product). The whole
network is evaluated once per critical state, at the one found, and checked
there (every other bond below 0.95 of the largest ratio, no other particle
on a roller); where the check fails, the full search is done from the same
start.
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .beam_theory import flexural_strength
from .bondlaw import bond_blocks, bond_geometry, bond_section
from .static import (HertzSupports, ScaledLU, assemble_blocks, hertz_coefficient, roller_anchors,
                     roller_geometry)
from .model import Beam, BreakableNetwork, Rollers, StrengthOptions
from .params import BondParams


# --------------------------------------------------------------------------- bond loads, eq. (5)

def pair_dofs(pairs):
    """(M,12) global DOFs of every pair (u_i, th_i, u_j, th_j)."""
    i, j = pairs[:, 0], pairs[:, 1]
    return np.concatenate([6 * i[:, None] + np.arange(6), 6 * j[:, None] + np.arange(6)], axis=1)


class BondLoads:
    """Loads in each bond of a linear solution u (6 DOF per particle): axial
    force N (tension > 0), |F_t|, bending |M_t| and torsion |M_n| magnitudes,
    as the DEM's bond stores them. From the block: the force and torque on i
    are f_i = -(K_b u_e)[:3], t_i = -(K_b u_e)[3:6]; F_t = P f_i; the moment
    of the bond's rotational springs is t_i + (d/2) x F_t (the torque less the
    shear force's lever arm, as bpm_bond_kernel.h applies it: torque_i = M -
    d/2 x F_t). The bonds' DOFs, rows and axes are set up once; calling it on
    u evaluates the loads."""

    def __init__(self, x, pairs, blocks):
        self.dofs = pair_dofs(pairs)
        self.rows_i = np.ascontiguousarray(blocks[:, :6, :])     # the rows of f_i, t_i
        self.half_d = 0.5 * (x[pairs[:, 0]] - x[pairs[:, 1]])
        self.n = self.half_d / np.linalg.norm(self.half_d, axis=1)[:, None]

    def __call__(self, u, bonds=None):
        """The loads of every bond, or of the bonds `bonds` only (the same numbers, bond by bond)."""
        rows, dofs, n, half_d = self.rows_i, self.dofs, self.n, self.half_d
        if bonds is not None:
            rows, dofs, n, half_d = rows[bonds], dofs[bonds], n[bonds], half_d[bonds]
        fi = -np.einsum("mab,mb->ma", rows, u[dofs])
        fn = np.einsum("ma,ma->m", fi[:, :3], n)
        N = -fn                                          # a stretched bond pulls i towards j
        Ft = fi[:, :3] - fn[:, None] * n
        M = fi[:, 3:] + np.cross(half_d, Ft)
        mn = np.einsum("ma,ma->m", M, n)
        Mt = M - mn[:, None] * n
        return dict(N=N, Ft=np.linalg.norm(Ft, axis=1), Mt=np.linalg.norm(Mt, axis=1), Mn=np.abs(mn))


def bond_loads(x, pairs, blocks, u):
    """BondLoads(x, pairs, blocks)(u): the loads of every bond in one solution."""
    return BondLoads(x, pairs, blocks)(u)


def breakage_stresses(N, Ft, Mt, Mn, Rb):
    """Seed eq. (5) as batch_stresses (bpm_bond_batch.h): sigma = s|F_n|/A +
    |M_t| R/I with s = -1 in compression (the axial stress is signed, a
    compressed bond breaks only by bending), tau = |F_t|/A + |M_n| R/J."""
    A, I, J = bond_section(Rb)
    return N / A + Mt * Rb / I, Ft / A + Mn * Rb / J


def stress_ratios(sigma, tau, sigma_n, sigma_t):
    """(max(sigma/sigma_n, tau/sigma_t), normal mode?) per bond."""
    rn, rt = sigma / sigma_n, tau / sigma_t
    return np.maximum(rn, rt), rn >= rt


# --------------------------------------------------------------------------- removing blocks

def removal_columns(block, dofs, pos, residual):
    """W (free-DOF rows, columns) with W W^T = (1 - residual) x the block on
    the free DOFs `pos[dofs]` (pos < 0: a held DOF, dropped)."""
    keep = pos[dofs] >= 0
    B = block[np.ix_(keep, keep)]
    # Jacobi-scaled eigen-decomposition: the rotational entries are ~1e-10 of
    # the translational ones, and W W^T must reproduce both to round-off
    dg = np.abs(np.diagonal(B))
    s = 1.0 / np.sqrt(np.where(dg > 0, dg, 1.0))
    lam, Q = np.linalg.eigh(0.5 * (B + B.T) * s[:, None] * s[None, :])
    big = lam > 1e-12 * max(lam.max(initial=0.0), 1e-300)
    V = (Q[:, big] / s[:, None]) * np.sqrt(lam[big] * (1.0 - residual))
    return pos[dofs][keep], V


class UpdatedFactor:
    """K^-1 of a factorised sparse K (free DOFs) less removed low-rank blocks
    (the Woodbury identity, module docstring). solve(B) = K_new^-1 B.
    Z = K0^-1 W grows by a few columns per removal in a buffer that doubles
    (no copy of all of Z per bond; room for 64 bonds at first)."""

    def __init__(self, lu, n_free):
        self.lu, self.nf = lu, n_free
        self._Z = np.zeros((n_free, 0), order="F")   # K0^-1 W in its first `rank` columns
        self._rank = 0
        self.L = np.zeros((0, 0))               # Cholesky factor of C = I - W^T Z
        self.solves = 0

    @property
    def rank(self):
        return self._rank

    @property
    def Z(self):
        return self._Z[:, :self._rank]

    def _append(self, Znew):
        m, k = self._rank, Znew.shape[1]
        if m + k > self._Z.shape[1]:
            grown = np.empty((self.nf, max(2 * self._Z.shape[1], m + k, 384)), order="F")
            grown[:, :m] = self._Z[:, :m]
            self._Z = grown
        self._Z[:, m:m + k] = Znew
        self._rank = m + k

    def remove(self, rows, V):
        """Subtract W W^T, W = V on the free rows `rows` (len(rows) x k)."""
        if V.shape[1] == 0:
            return
        W = np.zeros((self.nf, V.shape[1]))
        W[rows] = V
        Znew = self.lu.solve(W)
        self.solves += V.shape[1]
        C12 = -(self.Z[rows].T @ V)                 # -W_old^T K0^-1 W_new
        C22 = np.eye(V.shape[1]) - V.T @ Znew[rows]
        if self.rank:
            L21 = sla.solve_triangular(self.L, C12, lower=True, check_finite=False).T
        else:
            L21 = np.zeros((V.shape[1], 0))
        S = C22 - L21 @ L21.T
        try:
            L22 = np.linalg.cholesky(0.5 * (S + S.T))
        except np.linalg.LinAlgError:
            raise RuntimeError("removing the bond leaves a singular network (raise `residual`)")
        m = self.rank
        L = np.zeros((m + V.shape[1],) * 2)
        L[:m, :m], L[m:, :m], L[m:, m:] = self.L, L21, L22
        self.L = L
        self._append(Znew)

    def forward(self, y):
        """L^-1 y (y: rank x k)."""
        return sla.solve_triangular(self.L, y, lower=True, check_finite=False) if self.rank else y

    def backward(self, y):
        """L^-T y."""
        return sla.solve_triangular(self.L, y, lower=True, trans="T", check_finite=False) if self.rank else y

    def capacitance_solve(self, y):
        """C^-1 y (y: rank x k)."""
        return self.backward(self.forward(y))

    def correction(self, Zrows_T_b):
        """Z C^-1 (Z^T b) from Z^T b."""
        return self.Z @ self.capacitance_solve(Zrows_T_b)

    def solve(self, B):
        Y = self.lu.solve(B)
        self.solves += 1 if B.ndim == 1 else B.shape[1]
        if not self.rank:
            return Y
        return Y + self.correction(self.Z.T @ B)


# --------------------------------------------------------------------------- loadings

class BreakableHertzSupports(HertzSupports):
    """HertzSupports whose network loses bonds: the contact columns of the
    original K''^-1 are kept in full and every quantity the contact problem
    needs (compliance of the contact set, the particles' x, z, the outputs,
    the full displacement) gets its Woodbury correction (UpdatedFactor).

    With Z_A the rows of Z at the contact DOFs and Y = L^-1 Z_A^T (C = L L^T),
    the contact compliance gains Z_A C^-1 Z_A^T = Y^T Y and a contact load
    g_c the displacement Z L^-T (Y g_c). Y and Y^T Y are extended, not
    recomputed: a removal appends rows (forward substitution with the new
    block rows of L), a new contact particle appends columns. The displacement
    of the last g_c is kept: the contact check, the outputs and the full
    displacement of one load step share one product with Z."""

    def __init__(self, *args, residual=1e-6, **kw):
        self._Xfull = []
        self.residual = residual
        self.factor = None
        self._Y = np.zeros((0, 0))                  # L^-1 Z_A^T of the first rows, columns
        self._YtY = np.zeros((0, 0))
        self._last = None                           # (g_c, rank, free displacement)
        self._focus, self._last_rows = None, None
        super().__init__(*args, **kw)
        self.factor = UpdatedFactor(self.lu, len(self.free))

    def factorise(self, A):
        return ScaledLU(A)

    def keep_columns(self, X):
        self._Xfull.append(X)

    @property
    def Xfull(self):
        if len(self._Xfull) > 1:
            self._Xfull = [np.concatenate(self._Xfull, axis=1)]
        return self._Xfull[0]

    def _cp_free(self):
        return self.pos[np.stack([6 * self.cp, 6 * self.cp + 2], axis=1).ravel()]

    def _sync_Y(self):
        """Bring Y = L^-1 Z_A^T to the current contact set and rank."""
        f = self.factor
        m, c = self._Y.shape
        rank, cpf = f.rank, self._cp_free()
        if len(cpf) > c:                            # new contact DOFs: their columns
            new = sla.solve_triangular(f.L[:m, :m], f.Z[cpf[c:], :m].T, lower=True, check_finite=False) \
                if m else np.zeros((0, len(cpf) - c))
            self._Y = np.concatenate([self._Y, new], axis=1)
            self._YtY = self._Y.T @ self._Y
        if rank > m:                                # removals: forward substitution of the new rows
            rhs = f.Z[cpf, m:].T - f.L[m:, :m] @ self._Y
            Y2 = sla.solve_triangular(f.L[m:, m:], rhs, lower=True, check_finite=False)
            self._Y = np.concatenate([self._Y, Y2], axis=0)
            self._YtY = self._YtY + Y2.T @ Y2

    def contact_compliance(self, rows):
        C = self.Xxz[rows]
        if self.factor is not None and self.factor.rank:
            self._sync_Y()
            C = C + self._YtY
        return C

    def _free_displacement(self, g_c):
        """u on the free DOFs under the contact loads g_c (K_new^-1 E_A g_c), the last one kept."""
        rank = self.factor.rank
        if self._last is not None and self._last[1] == rank and np.array_equal(self._last[0], g_c):
            return self._last[2]
        uf = self.Xfull @ g_c
        if rank:
            self._sync_Y()
            uf = uf + self.factor.Z @ self.factor.backward(self._Y @ g_c)
        self._last = (np.array(g_c, copy=True), rank, uf)
        return uf

    def contact_xz(self, g_c):
        if self._focus is not None:
            return self._focus_xz(g_c)
        if self.factor is None or not self.factor.rank:
            return self.Xxz @ g_c
        out = self._free_displacement(g_c)[self.xz_pos]
        out[self.xz_pos < 0] = 0.0
        return out

    def output_values(self, g_c):
        if self._focus is not None:                 # a focused load step: the outputs wait for its expansion
            return None
        if not self.factor.rank:
            return self.WX @ g_c
        return self.W.T @ self._free_displacement(g_c)

    # ---- the response on a few rows (the focused search of strength.focused_critical_state)

    def focus(self, rows, watched):
        """Evaluate the load steps on the free-DOF rows `rows` (sorted) only, and check only the particles
        `watched` (sorted; their x, z DOFs among the rows) against the rollers; focus(None, None): every row
        and particle again. The rows' displacement is the full one's rows: the same products, row by row
        (X_r g_c + Z_r L^-T Y g_c; equal to round-off where the BLAS blocks a row's sum differently)."""
        self._last_rows = None
        if rows is None:
            self._focus, self.watched = None, None
            return
        self._sync_Y()
        xz = self.xz_pos[np.stack([2 * watched, 2 * watched + 1], axis=1).ravel()]
        self._focus = dict(rows=rows, X=self.Xfull[rows], Z=self.factor.Z[rows], rank=self.factor.rank,
                           xz=np.searchsorted(rows, xz), held=xz < 0)
        self.watched = watched

    def rows_displacement(self, g_c):
        """u on the focused rows under the contact loads g_c (the last one kept)."""
        f = self._focus
        if f["rank"] != self.factor.rank:
            raise RuntimeError("the network changed under a focused search")
        if self._last_rows is not None and np.array_equal(self._last_rows[0], g_c):
            return self._last_rows[1]
        if f["X"].shape[1] < len(g_c):              # contact particles joined: their columns' rows
            f["X"] = self.Xfull[f["rows"]]
        self._sync_Y()
        u = f["X"] @ g_c
        if f["rank"]:
            u = u + f["Z"] @ self.factor.backward(self._Y @ g_c)
        self._last_rows = (np.array(g_c, copy=True), u)
        return u

    def _focus_xz(self, g_c):
        f = self._focus
        out = self.rows_displacement(g_c)[f["xz"]]
        out[f["held"]] = 0.0
        return out

    SNAPSHOT = ("v", "v_prev", "d_prev", "d_last", "cp", "pairs", "pair_slot", "Xxz", "WX", "S", "D0",
                "_Y", "_YtY", "_last", "solves")

    def snapshot(self):
        """The load-step state (the last solution, its extrapolation, the contact set and its columns):
        restore(snapshot()) undoes every load step since. Nothing here is changed in place."""
        return {k: getattr(self, k) for k in self.SNAPSHOT} | {"_Xfull": list(self._Xfull)}

    def restore(self, snap):
        for k, v in snap.items():
            setattr(self, k, list(v) if k == "_Xfull" else v)

    def full_displacement(self, g_c):
        u = np.zeros(self.n)
        u[self.free] = self._free_displacement(g_c)
        return u

    def remove(self, dofs, block):
        rows, V = removal_columns(block, dofs, self.pos, self.residual)
        self.factor.remove(rows, V)
        self.solves += V.shape[1]

    def refresh(self):
        """After removals: new Schur complement, no extrapolation across the change."""
        self.condense()
        self.v_prev = None


class OutOfFocus(Exception):
    """A focused search left the rows or particles it watches: the full search must be done."""


class HertzBending:
    """Four-point bending on the DEM's rollers (static.roller_geometry:
    frictionless Hertz steel rollers, each just touching the beam; upper
    rollers moving down by d) as an SLA loading: solve(d), remove(k)."""

    def __init__(self, x, r, pairs, blocks, span, roller_radius, load_offset=None,
                 center=None, hertz_c=None, travel_scale=None, residual=1e-6, tol=1e-10):
        self.x, self.r, self.pairs, self.blocks = x, r, pairs, blocks
        self.tol = tol
        geo = roller_geometry(x, r, span, roller_radius, load_offset, center)
        names = ("sup1", "sup2", "load1", "load2")
        rollers = [dict(x=geo[k]["x"], z=geo[k]["z"],
                        dir=(0.0, 0.0 if k.startswith("sup") else -1.0)) for k in names]
        low = np.concatenate([geo["sup1"]["rows"], geo["sup2"]["rows"]])
        up = np.concatenate([geo["load1"]["rows"], geo["load2"]["rows"]])
        outputs = [(low, 2), (up, 2), (geo["mid"], 2)] + [(geo[k]["rows"], 2) for k in names]
        c = hertz_coefficient(r, roller_radius) if hertz_c is None else hertz_c
        K = assemble_blocks(len(x), pairs, blocks)
        base = np.concatenate([geo[k]["rows"] for k in names])
        travel_scale = 0.02 * span if travel_scale is None else travel_scale
        self.anchors = roller_anchors(x, r, geo, rollers, roller_radius, travel_scale)
        self.model = BreakableHertzSupports(K, x, r, rollers, roller_radius, c,
                                            self.anchors[2], base, outputs, residual=residual)
        self.geo, self.names, self.span = geo, names, span
        self.dofs = pair_dofs(pairs)
        self._focus = None
        self.focus_gap, self.focus_travel = 6.0 * np.mean(r), 2.0 * np.mean(r)

    def solve(self, d):
        return self._state(self.model.solve(d, tol=self.tol))

    def _state(self, sol):
        fz = sol["contacts"]["f"][:, 1]
        up = self.model.pairs[:, 1] >= 2
        o = self.model.output_values(sol["g_c"]) if sol["outputs"] is None else sol["outputs"]
        u = self.model.full_displacement(sol["g_c"])
        return dict(u=u, F=float(-fz[up].sum()), F_support=float(fz[~up].sum()),
                    d_rows=float(o[0] - o[1]), d_mid=float(o[0] - o[2]),
                    d_rows_per_roller=float(0.5 * (o[3] + o[4]) - 0.5 * (o[5] + o[6])))

    # ---- the focused search (strength.focused_critical_state)

    def focus(self, bond_dofs, u, d):
        """Load steps on the DOFs `bond_dofs` (global) only, for travels within focus_travel of d; the
        particles checked against the rollers are those within focus_gap of one in the full solution u at d
        (one farther away would have to close that gap while the rollers move by at most focus_travel).
        Returns the numbers of rows and of watched particles."""
        m = self.model
        watched = np.where(self.clearance(u, d) < self.focus_gap)[0]
        xz = np.stack([6 * watched, 6 * watched + 2], axis=1).ravel()
        rows = m.pos[np.concatenate([np.ravel(bond_dofs), xz])]
        m.focus(np.unique(rows[rows >= 0]), watched)
        self._focus = (d, self.focus_travel)
        return len(m._focus["rows"]), len(watched)

    def clearance(self, u, d):
        """Each particle's smallest gap to a roller surface, |(x, z) + u_xz - axis| - r - R, at travel d."""
        pxz = self.x[:, [0, 2]] + u.reshape(-1, 6)[:, [0, 2]]
        ax = self.model.axes(d)
        dist = np.hypot(pxz[:, 0, None] - ax[None, :, 0], pxz[:, 1, None] - ax[None, :, 1]).min(axis=1)
        return dist - self.r - self.model.R

    def unfocus(self):
        self.model.focus(None, None)
        self._focus = None

    def solve_focused(self, d):
        """A load step at d on the focused DOFs: dict(u: zero off them, F, g_c)."""
        d_ref, travel = self._focus
        if abs(d - d_ref) > travel:
            raise OutOfFocus(f"travel {d:g} farther than {travel:g} from {d_ref:g}")
        m = self.model
        sol = m.solve(d, tol=self.tol)
        u = np.zeros(m.n)
        u[m.free[m._focus["rows"]]] = m.rows_displacement(sol["g_c"])
        return dict(sol, u=u)

    def expand(self, sol):
        """The full solution (solve's) of a focused load step; OutOfFocus if an unwatched particle touches
        a roller there (the full step would have taken it into the contact set)."""
        m = self.model
        self.unfocus()
        new, _ = m.touching(m.contact_xz(sol["g_c"]).reshape(-1, 2), m.d_last)
        if len(new):
            raise OutOfFocus(f"{len(new)} particle-roller contacts outside the watched particles")
        return self._state(sol)

    def snapshot(self):
        return self.model.snapshot()

    def restore(self, snap):
        self.unfocus()
        self.model.restore(snap)

    def remove(self, k):
        for b in np.atleast_1d(k):
            self.model.remove(self.dofs[b], self.blocks[b])
        self.model.refresh()


class PrescribedDisplacement:
    """Linear loading: DOFs `driven` move by d * pattern, DOFs `held` stay at
    zero, the rest is free. F = pattern . reactions (the work-conjugate
    load: the force of a driven end, or the sum of its moments)."""

    def __init__(self, n_particles, pairs, blocks, driven, pattern, held, residual=1e-6):
        self.pairs, self.blocks = pairs, blocks
        self.K = assemble_blocks(n_particles, pairs, blocks).tocsr()
        n = self.K.shape[0]
        self.driven = np.asarray(driven, int)
        self.pattern = np.asarray(pattern, float) * np.ones(len(self.driven))
        fixed = np.unique(np.concatenate([self.driven, np.asarray(held, int)]))
        if len(fixed) != len(self.driven) + len(np.unique(held)):
            raise ValueError("a DOF is both driven and held")
        self.fixed = fixed
        self.free = np.setdiff1d(np.arange(n), fixed)
        self.pos = -np.ones(n, int)
        self.pos[self.free] = np.arange(len(self.free))
        Kff = self.K[self.free][:, self.free].tocsc()
        self.factor = UpdatedFactor(ScaledLU(Kff), len(self.free))
        self.residual = residual
        self.dofs = pair_dofs(pairs)

    def solve(self, d):
        n = self.K.shape[0]
        u = np.zeros(n)
        u[self.driven] = d * self.pattern
        rhs = -(self.K[self.free] @ u)
        u[self.free] = self.factor.solve(rhs)
        reac = self.K[self.driven] @ u
        return dict(u=u, F=float(self.pattern @ reac))

    def remove(self, k):
        for b in np.atleast_1d(k):
            rows, V = removal_columns(self.blocks[b], self.dofs[b], self.pos, self.residual)
            self.factor.remove(rows, V)
            dof = self.dofs[b]
            blk = (1.0 - self.residual) * self.blocks[b]
            self.K = (self.K - sp.csr_matrix((blk.ravel(), (np.repeat(dof, 12), np.tile(dof, 12))),
                                             shape=self.K.shape)).tocsr()


# --------------------------------------------------------------------------- the SLA

def critical_state(loading, ratio_of, d0, tol=1e-9, maxit=40, bisect_tol=1e-6):
    """The load parameter d at which the largest stress ratio is 1 (root_search on the whole network).
    ratio_of(u) -> per-bond ratios. Returns (d, solution, ratios)."""
    def trial(d):
        sol = loading.solve(d)
        rat = ratio_of(sol["u"])
        return (sol, rat), float(rat.max(initial=0.0))
    d, (sol, rat) = root_search(trial, d0, tol, maxit, bisect_tol)
    return d, sol, rat


def focused_critical_state(loading, ratio_of, bonds, d0, tol=1e-9, guard=0.05, maxit=40, bisect_tol=1e-6):
    """critical_state with the trials evaluated on the bonds `bonds` only (loading.solve_focused: their
    DOFs' rows of the response) and the whole network only at the state found (loading.expand). The
    trials' ratios are the full ones bond by bond, so where the largest ratio of every trial is among
    `bonds` the search is the full one, trial for trial. Checked at the state found: every other bond
    must lie below (1 - guard) of its largest ratio, and no unwatched particle may touch a roller; else
    (or if a trial leaves the loading's focus) the loading is put back and the full search is done.
    Returns (d, solution, ratios of every bond, focused?)."""
    snap = loading.snapshot()

    def trial(d):
        sol = loading.solve_focused(d)
        return sol, float(ratio_of(sol["u"], bonds).max(initial=0.0))
    try:
        d, sol = root_search(trial, d0, tol, maxit, bisect_tol)
        full = loading.expand(sol)
        rat = ratio_of(full["u"])
        if np.delete(rat, bonds).max(initial=0.0) < (1.0 - guard) * rat[bonds].max(initial=0.0):
            return d, full, rat, True
    except (OutOfFocus, RuntimeError):
        pass
    loading.restore(snap)
    return (*critical_state(loading, ratio_of, d0, tol, maxit, bisect_tol), False)


def root_search(trial, d0, tol=1e-9, maxit=40, bisect_tol=1e-6):
    """The load parameter d at which the largest stress ratio r(d) is 1 (secant iteration on r(d) - 1 from
    d0 and d0/r(d0)). trial(d) -> (state, r). Returns (d, state). Where the secant does not converge (the
    Hertz supports gain or lose a contact between two trials, so r(d) has a kink), bisection on the
    bracket [r < 1, r > 1] seen so far, to |r - 1| <= bisect_tol."""
    lo, hi = (0.0, None), (None, None)           # (d, ratio) below and above 1

    def at(d):
        nonlocal lo, hi
        state, r = trial(d)
        if r < 1.0 and d > lo[0]:
            lo = (d, r)
        if r > 1.0 and (hi[0] is None or d < hi[0]):
            hi = (d, r)
        return state, r
    d_a = d0
    state, r_a = at(d_a)
    if not r_a > 0:
        raise RuntimeError(f"no bond is loaded at d = {d_a:g} (a mechanism?)")
    d_b = d_a / r_a
    for _ in range(maxit):
        state, r_b = at(d_b)
        if abs(r_b - 1.0) <= tol:
            return d_b, state
        if r_b != r_a and d_b != d_a:
            d_next = d_b + (1.0 - r_b) * (d_b - d_a) / (r_b - r_a)
        else:
            d_next = d_b / r_b
        if not d_next > 0:                      # guard: back to the proportional step
            d_next = d_b / max(r_b, 1e-300)
        d_a, r_a, d_b = d_b, r_b, d_next
    while hi[0] is None:                        # no trial above 1 yet: grow until one is
        state, r = at(2.0 * max(lo[0], d0))
        if lo[0] > 1e6 * d0:
            break
    if hi[0] is not None:
        for _ in range(200):
            d = 0.5 * (lo[0] + hi[0])
            state, r = at(d)
            if abs(r - 1.0) <= bisect_tol:
                return d, state
            # a jump across 1 (a contact switch), or a bond over its strength at any load (a loose
            # fragment held by the residual stiffness): it breaks at the bracket's top
            if hi[0] - lo[0] <= 1e-12 * hi[0] or hi[0] <= 1e-9 * d0:
                state, r = at(hi[0])
                return hi[0], state
    raise RuntimeError(f"critical load not found (ratio {r_b:.9f} after {maxit} iterations)")


# The focused search (focused_critical_state): its bonds are those within FOCUS_RATIO of the largest ratio at
# the last critical state and those within FOCUS_REACH median bond lengths of the bonds broken there
FOCUS_RATIO = 0.5
FOCUS_REACH = 3.0

def search_bonds(rat, intact, near):
    """The next focused search's bonds: the intact ones within FOCUS_RATIO of the largest ratio `rat` at
    this critical state and those `near` the bonds broken there."""
    return np.where(intact & ((rat >= FOCUS_RATIO * rat.max()) | near))[0]


STOP_RULES = {"displacement": "load at the largest travel", "critical": "critical load"}   # what falls


def sequentially_linear(loading, network: BreakableNetwork, d_start, options: StrengthOptions | None = None):
    """The SLA loop (module docstring) on a loading (solve(d) -> dict(u, F,
    ...), remove(k)) of `network`, from the travel d_start. Returns dict(steps: one record per critical state,
    breaks: one per removed bond, stop: why it ended)."""
    o = options or StrengthOptions()
    x, pairs, blocks = network.positions, network.pairs, network.blocks
    drop_fraction, stop_rule, max_breaks, max_travel = o.drop_fraction, o.stop_rule, o.max_breaks, o.max_travel
    tie_tol, tol, progress = o.tie_tol, o.tol, o.progress
    M = len(pairs)
    breakable = np.asarray(network.breakable, bool) * np.ones(M, bool)
    Rb = np.asarray(network.bond_radius, float) * np.ones(M)
    sn = np.asarray(network.sigma_n, float) * np.ones(M)
    st = np.asarray(network.sigma_t, float) * np.ones(M)
    if np.any(Rb[breakable] <= 0) or np.any(sn[breakable] <= 0) or np.any(st[breakable] <= 0):
        raise ValueError("breakable bonds need positive bond radius, sigma_n and sigma_t")
    if not 0 < drop_fraction < 1:
        raise ValueError(f"drop_fraction {drop_fraction} must lie in (0, 1)")
    if stop_rule not in STOP_RULES:
        raise ValueError(f"stop_rule {stop_rule!r}: one of {', '.join(STOP_RULES)}")
    if max_breaks is not None and max_breaks < 1:
        raise ValueError(f"max_breaks {max_breaks} must be at least 1")
    idx = np.where(breakable)[0]
    if not len(idx):
        raise ValueError("no breakable bonds")
    max_breaks = len(idx) if max_breaks is None else int(max_breaks)
    intact = np.ones(len(idx), bool)
    mid = 0.5 * (x[pairs[idx, 0]] + x[pairs[idx, 1]])
    state = {}

    loads = BondLoads(x, pairs[idx], blocks[idx])
    Rb_i, sn_i, st_i = Rb[idx], sn[idx], st[idx]

    def ratio_of(u, bonds=None):
        """The stress ratios of every bond (kept with their stresses and modes for the break records), or
        of the bonds `bonds` only."""
        if bonds is not None:
            ld = loads(u, bonds)
            sig, tau = breakage_stresses(ld["N"], ld["Ft"], ld["Mt"], ld["Mn"], Rb_i[bonds])
            return np.where(intact[bonds], stress_ratios(sig, tau, sn_i[bonds], st_i[bonds])[0], 0.0)
        ld = loads(u)
        sig, tau = breakage_stresses(ld["N"], ld["Ft"], ld["Mt"], ld["Mn"], Rb_i)
        rat, normal = stress_ratios(sig, tau, sn_i, st_i)
        state.update(sigma=sig, tau=tau, normal=normal)
        return np.where(intact, rat, 0.0)

    focused = o.subset_search and hasattr(loading, "solve_focused")
    reach = FOCUS_REACH * np.median(np.linalg.norm(x[pairs[idx, 0]] - x[pairs[idx, 1]], axis=1))
    subset, searches = None, dict(focused=0, full=0)
    steps, breaks, peak, d, d_record = [], [], 0.0, d_start, 0.0
    stop = "bond limit"
    t0 = time.perf_counter()
    while len(breaks) < max_breaks:
        if not intact.any():
            stop = "every breakable bond broken"
            break
        try:
            if subset is not None:
                d, sol, rat, on_subset = focused_critical_state(loading, ratio_of, subset, d, tol)
            else:
                (d, sol, rat), on_subset = critical_state(loading, ratio_of, d, tol), False
        except RuntimeError as e:
            stop = f"solver: {e}"
            break
        searches["focused" if on_subset else "full"] += 1
        F = sol["F"]
        peak = max(peak, F)
        d_record = max(d_record, d)
        # displacement control: this state's load at the largest travel yet (a state at d = 0: its own load)
        carried = F * d_record / d if d > 0 else F
        crit = np.where(intact & (rat >= rat.max() * (1.0 - tie_tol)))[0]
        rec = {k: v for k, v in sol.items() if k != "u"}
        rec.update(d=d, broken_before=len(breaks), breaking=[int(idx[k]) for k in crit], carried=carried)
        steps.append(rec)
        if {"displacement": carried, "critical": F}[stop_rule] < drop_fraction * peak:
            stop = f"{STOP_RULES[stop_rule]} below {drop_fraction:g} of the peak"
            rec["breaking"] = []
            break
        if max_travel is not None and d > max_travel:
            stop = "travel limit"
            rec["breaking"] = []
            break
        for k in crit:
            breaks.append(dict(bond=int(idx[k]), step=len(steps) - 1, x=float(mid[k, 0]),
                               y=float(mid[k, 1]), z=float(mid[k, 2]),
                               mode="normal" if state["normal"][k] else "shear",
                               sigma=float(state["sigma"][k]), tau=float(state["tau"][k]),
                               load=F, d=d))
        intact[crit] = False
        if focused:
            near = np.min(np.linalg.norm(mid[:, None, :] - mid[None, crit, :], axis=2), axis=1) <= reach
            subset = search_bonds(rat, intact, near)
        loading.remove(idx[crit])
        if focused:
            loading.focus(loads.dofs[subset], sol["u"], d)
        if progress:
            progress(len(breaks), max_breaks, time.perf_counter() - t0)
    return dict(steps=steps, breaks=breaks, stop=stop, searches=searches, seconds=time.perf_counter() - t0)


def bond_network(x, r, bonds, E, nu, Db, length_mode="surface"):
    """(blocks, bond radii) of musen/elastic bonds (E, Db scalars or per bond)."""
    blocks = bond_blocks(x, r, bonds, E, nu, Db, length_mode)
    return blocks, bond_geometry(x, r, bonds, Db, length_mode)[1]


def sequentially_linear_bending(network: BreakableNetwork, rollers: Rollers,
                                options: StrengthOptions | None = None):
    """Four-point bending to failure by the SLA on the DEM's rollers.

    network (model.BreakableNetwork, with its radii): pairs (M,2), blocks (M,12,12): every stiffness block
    (bonds and any non-breakable extras, e.g. contacts); breakable (M,)
    bool; bond_radius, sigma_n, sigma_t: scalars or (M,) (used where
    breakable). Rollers as static.roller_geometry (span about the centre of
    the particles' extent, load points at load_offset, default L/4); the rollers' radius, the Hertz
    coefficient of their contacts from options.hertz_c, else from the roller radius.

    Returns the envelope (travel d = the upper rollers' travel, F, d_rows =
    load rows' travel relative to the support rows as the DEM's d_beam,
    d_rows_per_roller as the gap simulator's d, d_mid), the peak load and
    the deflections at the peak, the flexural strength
    (beam_theory.flexural_strength with the roller axes' L, a and the
    particles' b, h, as bending.analyse), the break sequence (bond, x, y, z,
    mode, load at break; zone: moment zone / shear span, face: position
    through the depth, 0 = bottom (tension) face, 1 = top), and the first
    cracks' summary.

    options.anchor_travel: the anchors (static.roller_anchors: two particles that hold
    the rigid x, y and turn-about-z modes the frictionless rollers leave free)
    are chosen farther than 2 anchor_travel + 2 mean radii from every roller
    (default 2 % of the span; pass the DEM run's travel to hold the same
    particles as `bpm bend --anchor`)."""
    t0 = time.perf_counter()
    o = options or StrengthOptions()
    x, r = np.asarray(network.positions, float), np.asarray(network.radii, float)
    pairs, blocks, span = np.asarray(network.pairs, int), network.blocks, rollers.span
    network = replace(network, positions=x, radii=r, pairs=pairs)
    loading = HertzBending(x, r, pairs, blocks, span, rollers.radius, rollers.load_offset, rollers.center,
                           o.hertz_c, travel_scale=o.anchor_travel, residual=o.residual)
    setup = time.perf_counter() - t0
    res = sequentially_linear(loading, network, 1e-3 * span, o)
    geo = loading.geo
    xr = {k: geo[k]["x"] for k in loading.names}
    L = xr["sup2"] - xr["sup1"]
    a = 0.5 * ((xr["load1"] - xr["sup1"]) + (xr["sup2"] - xr["load2"]))
    b, h = geo["b"], geo["h"]
    zlo = (x[:, 2] - r).min()
    for br in res["breaks"]:
        br["zone"] = "moment zone" if xr["load1"] <= br["x"] <= xr["load2"] else "shear span"
        br["face"] = (br["z"] - zlo) / h
    st = res["steps"]
    curve = {k: np.array([s[k] for s in st]) for k in
             ("d", "F", "d_rows", "d_rows_per_roller", "d_mid")} if st else {}
    out = dict(res, curve=curve, L=L, a=a, b=b, h=h, span=span, support_x=[xr["sup1"], xr["sup2"]],
               load_x=[xr["load1"], xr["load2"]], particles=len(x),
               breakable=int(np.sum(np.asarray(network.breakable, bool) * np.ones(len(pairs), bool))),
               pairs=len(pairs), solves=loading.model.solves,
               factor_seconds=loading.model.factor_seconds, setup_seconds=setup,
               anchors=[int(loading.anchors[0]), int(loading.anchors[1])])
    if st:
        k = int(np.argmax(curve["F"]))
        out.update(F_max=float(curve["F"][k]), d_at_peak=float(curve["d"][k]),
                   d_rows_at_peak=float(curve["d_rows"][k]),
                   d_rows_per_roller_at_peak=float(curve["d_rows_per_roller"][k]),
                   peak_step=k, strength=float(flexural_strength(curve["F"][k], L, a, b, h)),
                   broken_at_peak=int(st[k]["broken_before"]))
        out["first_cracks"] = crack_summary(res["breaks"][:max(1, min(10, len(res["breaks"])))])
    out["seconds"] = time.perf_counter() - t0
    return out


def break_sequence(res):
    """The SLA's path as plain data (the main job writes it as static_strength.json): per critical state the
    upper rollers' travel d, the load F and the bonds broken before it; per break the bond, its midpoint, mode,
    load, travel, zone and face; the peak. Under displacement control only the states at a record travel are
    reached (a state whose d lies below an earlier one breaks at once): `displacement_controlled` says which."""
    st = res["steps"]
    d = np.array([s["d"] for s in st], float)
    out = {k: res[k] for k in ("F_max", "d_at_peak", "broken_at_peak", "strength", "stop", "L", "a", "b", "h")
           if k in res}
    out["states"] = dict(d=d.tolist(), F=[float(s["F"]) for s in st],
                         broken_before=[int(s["broken_before"]) for s in st],
                         displacement_controlled=(d >= np.maximum.accumulate(d)).tolist() if len(d) else [])
    keys = ("bond", "step", "x", "y", "z", "mode", "load", "d", "zone", "face", "sigma", "tau")
    out["breaks"] = [{k: (v if isinstance(v, (str, int)) else float(v)) for k, v in b.items() if k in keys}
                     for b in res["breaks"]]
    return out


def crack_summary(breaks):
    """Where a set of breaks lies: fractions in the moment zone, in the lower
    (tension) third, in normal mode; mean x, face height."""
    if not breaks:
        return dict(count=0)
    zone = np.array([b["zone"] == "moment zone" for b in breaks])
    face = np.array([b["face"] for b in breaks])
    normal = np.array([b["mode"] == "normal" for b in breaks])
    return dict(count=len(breaks), moment_zone=float(zone.mean()),
                lower_third=float(np.mean(face < 1 / 3)), normal_mode=float(normal.mean()),
                mean_x=float(np.mean([b["x"] for b in breaks])), mean_face=float(face.mean()))


def bending_strength(beam: Beam, bond: BondParams, rollers: Rollers, options: StrengthOptions | None = None):
    """sequentially_linear_bending of a musen/elastic network (every pair a
    breakable bond) with the bond law `bond`."""
    o = options or StrengthOptions()
    blocks, Rb = bond_network(beam.positions, beam.radii, beam.bonds, bond.E_b, bond.nu_b, bond.D_b,
                              o.length_mode)
    net = BreakableNetwork(beam.positions, beam.bonds, blocks, Rb, bond.sigma_n, bond.sigma_t,
                           np.ones(len(beam.bonds), bool), beam.radii)
    return sequentially_linear_bending(net, rollers, o)


def network_strength(net, sigma_n, sigma_t, rollers: Rollers, options: StrengthOptions | None = None):
    """sequentially_linear_bending of a gap-simulator Network (duck-typed:
    x, r, bonds, E, nu, D per bond, extra_pairs/extra_blocks the
    non-breakable contacts); sigma_n, sigma_t scalars or per bond. Stops on
    the critical load (stop_rule "critical") unless the options say otherwise (None: the defaults with
    "critical"): the linear contacts go on carrying load across a crack, so the load at the
    largest travel need not fall and the displacement rule runs on through
    most of the bonds."""
    options = options or StrengthOptions(stop_rule="critical")
    M = len(net.bonds)
    blocks, Rb = bond_network(net.x, net.r, net.bonds, net.E, net.nu, net.D)
    pairs, allb = net.bonds, blocks
    ne = len(net.extra_pairs)
    if ne:
        pairs = np.concatenate([net.bonds, net.extra_pairs])
        allb = np.concatenate([blocks, net.extra_blocks])
    breakable = np.r_[np.ones(M, bool), np.zeros(ne, bool)]
    pad = np.ones(ne)
    network = BreakableNetwork(
        net.x, pairs, allb, np.r_[Rb, pad], np.r_[np.asarray(sigma_n, float) * np.ones(M), pad],
        np.r_[np.asarray(sigma_t, float) * np.ones(M), pad], breakable, net.r)
    return sequentially_linear_bending(network, rollers, options)
