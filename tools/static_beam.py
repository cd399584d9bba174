#!/usr/bin/env python3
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
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parent))
from liggghts_data import read_data  # noqa: E402


def skew(v):
    """(M,3) -> (M,3,3) cross-product matrices: skew(v) @ w = v x w."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def bond_geometry(x, r, bonds, Db, length_mode="surface"):
    i, j = bonds[:, 0], bonds[:, 1]
    d = x[i] - x[j]
    Lc = np.linalg.norm(d, axis=1)
    Rb = 0.5 * np.minimum(Db, 2 * np.minimum(r[i], r[j]))
    if length_mode == "surface":
        L0 = Lc - np.sqrt(np.maximum(r[i] ** 2 - Rb ** 2, 0)) \
            - np.sqrt(np.maximum(r[j] ** 2 - Rb ** 2, 0))
    else:
        L0 = Lc
    if np.any(L0 <= 0):
        raise ValueError(f"{np.sum(L0 <= 0)} bonds have L0 <= 0 in 'length {length_mode}'")
    return d, Rb, L0


def bond_blocks(x, r, bonds, E, nu, Db, length_mode="surface"):
    """12x12 stiffness of every bond, DOF order (u_i, th_i, u_j, th_j)."""
    G = E / (2 * (1 + nu))
    d, Rb, L0 = bond_geometry(x, r, bonds, Db, length_mode)
    A = np.pi * Rb ** 2
    I = np.pi * Rb ** 4 / 4
    kn, kt, kb, ktor = E * A / L0, G * A / L0, E * I / L0, G * 2 * I / L0
    n = d / np.linalg.norm(d, axis=1)[:, None]
    N = n[:, :, None] * n[:, None, :]
    P = np.eye(3)[None] - N
    S = skew(d / 2)
    KtP = kt[:, None, None] * P
    Kuu = kn[:, None, None] * N + KtP                  # -dF_i/du_i
    Kut = KtP @ S                                      # -dF_i/dth_i (= -dF_i/dth_j)
    Krot = kb[:, None, None] * P + ktor[:, None, None] * N
    StPS = np.transpose(S, (0, 2, 1)) @ KtP @ S        # S^T kt P S
    M = len(bonds)
    K = np.zeros((M, 12, 12))
    blocks = {  # (row block, col block): matrix; blocks 0=u_i 1=th_i 2=u_j 3=th_j
        (0, 0): Kuu, (0, 1): Kut, (0, 2): -Kuu, (0, 3): Kut,
        (1, 1): Krot + StPS, (1, 2): -np.transpose(Kut, (0, 2, 1)), (1, 3): -Krot + StPS,
        (2, 2): Kuu, (2, 3): -Kut,
        (3, 3): Krot + StPS,
    }
    for (a, b), blk in blocks.items():
        K[:, 3 * a:3 * a + 3, 3 * b:3 * b + 3] = blk
        if a != b:
            K[:, 3 * b:3 * b + 3, 3 * a:3 * a + 3] = np.transpose(blk, (0, 2, 1))
    return K


def assemble(x, r, bonds, E, nu, Db, length_mode="surface"):
    K = bond_blocks(x, r, bonds, E, nu, Db, length_mode)
    i, j = bonds[:, 0], bonds[:, 1]
    dof = np.concatenate([6 * i[:, None] + np.arange(6), 6 * j[:, None] + np.arange(6)], axis=1)
    rows = np.repeat(dof, 12, axis=1).ravel()
    cols = np.tile(dof, (1, 12)).ravel()
    n = 6 * len(x)
    return sp.csr_matrix((K.ravel(), (rows, cols)), shape=(n, n))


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
    u[free] = spla.spsolve(Kff, rhs)   # COLAMD ordering (MMD is 100x slower here)
    reactions = K[fixed_dofs] @ u
    return u, reactions


def modulus_from_load_points(F, d, L, a, b, h):
    """Four-point bending, total load F on two load points a from each support
    (span L), load-point deflection d: E = F a^2 (3L - 4a)/(b h^3 d); with
    a = L/4 this is the seed's eq. (6), E = F L^3/(8 b h^3 d)."""
    return F * a ** 2 * (3 * L - 4 * a) / (b * h ** 3 * d)


def modulus_from_midspan(F, delta_mid, L, a, b, h):
    """Same from the midspan deflection: E = F a (3L^2 - 4a^2)/(4 b h^3 delta);
    a = L/4 gives E = 11 F L^3/(64 b h^3 delta)."""
    return F * a * (3 * L ** 2 - 4 * a ** 2) / (4 * b * h ** 3 * delta_mid)


def modulus_from_moment_zone(F, delta_rel, a, l, b, h):
    """Between the load points the moment is constant, M = F a/2; the
    midspan deflects relative to the two load-point cross-sections by
    delta_rel = M l^2/(8 E I) (l = distance of the load points), so
    E = 3 F a l^2/(4 b h^3 delta_rel). Insensitive to how the rollers
    contact the beam."""
    return 3 * F * a * l ** 2 / (4 * b * h ** 3 * delta_rel)


def section_halfwidth(x, r, X):
    """Half-width of the cross-section slab at x = X: one mean radius, or up
    to the column nearest to X on a lattice."""
    return max(np.mean(r), np.abs(x[:, 0] - X).min() + 0.5 * np.mean(r))


def section_members(x, r, X):
    """Particles of the cross-section at x = X."""
    return np.where(np.abs(x[:, 0] - X) < section_halfwidth(x, r, X))[0]


def flexural_strength(F_max, L, a, b, h):
    """Max bending stress 3 F a/(b h^2); a = L/4 gives 3 F L/(4 b h^2)."""
    return 3 * F_max * a / (b * h ** 2)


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


def four_point_bending(x, r, bonds, E, nu, Db, span, length_mode="surface",
                       roller_radius=0.25e-3, deflection=1e-7, center=None,
                       load_offset=None):
    """Linear 4PB: lower rollers at center +- span/2 under the beam, upper at
    center +- load_offset (default span/4, i.e. L/4 from each support) on top.
    Returns the modulus from eq. (6) and from the midspan deflection."""
    t0 = time.time()
    xc = 0.5 * (x[:, 0].min() + x[:, 0].max()) if center is None else center
    zlo, zhi = (x[:, 2] - r).min(), (x[:, 2] + r).max()
    ylo, yhi = (x[:, 1] - r).min(), (x[:, 1] + r).max()
    b, h = yhi - ylo, zhi - zlo
    a = span / 4 if load_offset is None else span / 2 - load_offset
    load_x = span / 2 - a
    y_bin = 2 * np.mean(r)
    lower = [roller_row(x, r, xc + s * span / 2, zlo - roller_radius, roller_radius, y_bin)
             for s in (-1, 1)]
    upper = [roller_row(x, r, xc + s * load_x, zhi + roller_radius, roller_radius, y_bin)
             for s in (-1, 1)]
    K = assemble(x, r, bonds, E, nu, Db, length_mode)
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
                delta_mid=delta_mid, b=b, h=h, span=span, load_offset=load_x,
                rollers_rows=[len(rw) for rw in lower + upper],
                dofs=6 * len(x), bonds=len(bonds), seconds=time.time() - t0)


def tension(x, r, bonds, E, nu, Db, axis=0, length_mode="surface", strain=1e-6,
            area=None):
    """Axial modulus: the end layers (particles within one mean radius of the
    two ends) are displaced along `axis`, everything else free. `area`
    defaults to the particles' extent across the other two axes."""
    lo, hi = x[:, axis].min(), x[:, axis].max()
    tol = np.mean(r) * 0.5
    left = np.where(x[:, axis] < lo + tol)[0]
    right = np.where(x[:, axis] > hi - tol)[0]
    length = np.mean(x[right, axis]) - np.mean(x[left, axis])
    K = assemble(x, r, bonds, E, nu, Db, length_mode)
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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="LIGGGHTS data file")
    p.add_argument("--bond-coeff", nargs=5, type=float, required=True,
                   metavar=("E_b", "nu_b", "sigma_n", "sigma_t", "D_b"))
    p.add_argument("--length", choices=("surface", "center"), default="surface")
    p.add_argument("--span", type=float, default=3.6e-3)
    p.add_argument("--roller-radius", type=float, default=0.25e-3)
    p.add_argument("--json", help="write the result here")
    a = p.parse_args(argv)
    dat = read_data(a.data)
    E, nu, _, _, Db = a.bond_coeff
    res = four_point_bending(dat["positions"], dat["radii"], dat["bonds"], E, nu, Db,
                             a.span, a.length, a.roller_radius)
    print(f"static 4PB: E (eq. 6, load points) = {res['E_load'] / 1e9:.3f} GPa, "
          f"E (midspan) = {res['E_mid'] / 1e9:.3f} GPa, E (moment zone) = "
          f"{res['E_zone'] / 1e9:.3f} GPa; F = {res['F']:.4e} N at "
          f"d = {res['deflection']:.1e} m; {res['dofs']} DOF, {res['seconds']:.1f} s")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
