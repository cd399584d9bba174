"""The musen/elastic bond law's geometry and linearisation: the one copy the
static solver, the MUSEN reference, the lattice example, the time-step
estimate and the harmonic substitute use.

Cross-section rule (bond_style musen/elastic): D = min(D_b, 2 r_i, 2 r_j),
R_b = D/2, A = pi R_b^2, I = pi R_b^4/4, J = 2 I. Length: 'center'
L0 = |x_i - x_j|, 'surface' L0 = |x_i - x_j| - sqrt(r_i^2 - R_b^2) -
sqrt(r_j^2 - R_b^2) (between the bond's end faces on the two spheres).
Stiffnesses (seed eqs. 1-4): k_n = E A/L0, k_t = G A/L0, k_b = E I/L0,
k_tor = G J/L0 with G = E/(2(1 + nu)).
"""
from __future__ import annotations

import math

import numpy as np


def bond_radius(D_b, r_i, r_j):
    """R_b = min(D_b, 2 r_i, 2 r_j)/2 (arrays or scalars)."""
    return 0.5 * np.minimum(D_b, 2 * np.minimum(r_i, r_j))


def bond_section(Rb):
    """(A, I, J) of a circular bond of radius Rb."""
    A = np.pi * Rb ** 2
    I = np.pi * Rb ** 4 / 4
    return A, I, 2 * I


def shear_modulus(E, nu):
    return E / (2 * (1 + nu))


def surface_length(Lc, r_i, r_j, Rb):
    """'length surface' L0: centre distance less the two spheres' caps."""
    return Lc - np.sqrt(np.maximum(r_i ** 2 - Rb ** 2, 0)) \
        - np.sqrt(np.maximum(r_j ** 2 - Rb ** 2, 0))


def bond_length(Lc, r_i, r_j, Rb, length_mode="surface"):
    if length_mode == "surface":
        return surface_length(Lc, r_i, r_j, Rb)
    if length_mode == "center":
        return Lc
    raise ValueError(f"length mode {length_mode!r} (surface | center)")


def bond_geometry(x, r, bonds, Db, length_mode="surface"):
    """(d = x_i - x_j (M,3), R_b (M,), L0 (M,)) of every bond."""
    i, j = bonds[:, 0], bonds[:, 1]
    d = x[i] - x[j]
    Lc = np.linalg.norm(d, axis=1)
    Rb = bond_radius(Db, r[i], r[j])
    L0 = bond_length(Lc, r[i], r[j], Rb, length_mode)
    if np.any(L0 <= 0):
        raise ValueError(f"{np.sum(L0 <= 0)} bonds have L0 <= 0 in 'length {length_mode}'")
    return d, Rb, L0


def bond_stiffnesses(E, nu, Rb, L0):
    """(k_n, k_t, k_b, k_tor) of bonds of radius Rb and length L0."""
    G = shear_modulus(E, nu)
    A, I, J = bond_section(Rb)
    return E * A / L0, G * A / L0, E * I / L0, G * J / L0


def skew(v):
    """(M,3) -> (M,3,3) cross-product matrices: skew(v) @ w = v x w."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def bond_blocks(x, r, bonds, E, nu, Db, length_mode="surface"):
    """12x12 stiffness of every bond, DOF order (u_i, th_i, u_j, th_j).

    Linearised about the bonded configuration (no geometric stiffness): with
    du = u_i - u_j, phi = th_i - th_j, S = [d/2]x,
      Delta = du + S (th_i + th_j)     (tangential slip at the midpoint)
      F_i = -k_n N du - k_t P Delta    N = n n^T, P = I - N
      T_i = -(k_b P + k_tor N) phi - S F_t,  F_j = -F_i,
      T_j = (k_b P + k_tor N) phi - S F_t."""
    d, Rb, L0 = bond_geometry(x, r, bonds, Db, length_mode)
    kn, kt, kb, ktor = bond_stiffnesses(E, nu, Rb, L0)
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


def normal_stiffness(x, r, bonds, E_b, D_b, length_mode="surface"):
    """(d, k_n = E_b A/L0) of every bond."""
    d, Rb, L0 = bond_geometry(x, r, bonds, D_b, length_mode)
    return d, E_b * bond_section(Rb)[0] / L0


def timestep_safety(safety):
    """The time step's safety dt omega_max, checked: velocity Verlet is stable below 2 (the runs of
    bench/results_bending.md, "time step", went unstable between 1.8 and 2.4 of omega_max's estimate)."""
    if not isinstance(safety, (int, float)) or not 0.0 < safety < 2.0:
        raise ValueError(f"the time step's safety (dt x omega_max) must lie in (0, 2), where velocity Verlet is "
                         f"stable, not {safety}")
    return float(safety)


def stable_timestep(dat, E_b, D_b, length_mode="surface", safety=None):
    """(dt, longest bond centre distance) of a bonded packing `dat` (io.read_data): dt = safety/omega_max
    (default params.TIMESTEP_SAFETY)."""
    if safety is None:
        from .params import TIMESTEP_SAFETY as safety
    safety = timestep_safety(safety)
    x, r, bonds = dat["positions"], dat["radii"], dat["bonds"]
    m = dat["densities"] * 4 / 3 * np.pi * r ** 3
    d, kn = normal_stiffness(x, r, bonds, E_b, D_b, length_mode)
    i, j = bonds[:, 0], bonds[:, 1]
    # the stiffest mode of a bond: ~3 k_n (1/m_i + 1/m_j) (shear-rotation coupling)
    w2 = 3 * kn * (1 / m[i] + 1 / m[j])
    # a particle's bonds act together: sum k_n per particle
    ksum = np.bincount(i, kn, len(r)) + np.bincount(j, kn, len(r))
    w2 = max(w2.max(), (3 * ksum / m).max())
    return safety / math.sqrt(w2), float(d.__len__() and np.linalg.norm(d, axis=1).max())


def closed_form_modulus(E_b, D_b, radius, spacing, length_mode="surface"):
    """Axial modulus of a simple-cubic lattice of equal spheres (spacing a):
    each x-chain carries the load, E = k_n/a. Returns (E, A, L0)."""
    rb = float(bond_radius(D_b, radius, radius))
    A = bond_section(rb)[0]
    L0 = float(bond_length(spacing, radius, radius, rb, length_mode))
    return E_b * A / L0 / spacing, A, L0
