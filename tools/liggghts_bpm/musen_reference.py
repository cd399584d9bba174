"""Independent Python reference of MUSEN's solid-bond time stepping, written
from the seed paper's equations (not from MUSEN's code), for cross-checking
`bond_style musen/elastic length center rotation musen`.

MUSEN integrates with a kick-drift leapfrog whose first step only half-kicks
and increments the bond history in that start-up step; `startup_increment`
switches that off, which is what liggghts-bpm does with velocity Verlet (the
positions of the two integrators are then identical step by step).
"""
from dataclasses import replace

import numpy as np

from .bondlaw import bond_radius, bond_section, shear_modulus
from .model import Beam
from .params import BondParams


def bond_forces(beam: Beam, v, w, hist, bond: BondParams, dt, increment):
    """Forces and torques of all bonds of `beam` (length center, rotation musen) moving with velocities v,
    spins w, bond law `bond`. hist: dict of arrays L0 (M,), Ft, Mt, Mn, dprev (M,3); updated in place."""
    x, r, bonds = beam.positions, beam.radii, beam.bonds
    E, Db = bond.E_b, bond.D_b
    G = shear_modulus(E, bond.nu_b)
    i, j = bonds[:, 0], bonds[:, 1]
    d = x[i] - x[j]
    Lc = np.linalg.norm(d, axis=1)
    n = d / Lc[:, None]
    A, I, J = bond_section(bond_radius(Db, r[i], r[j]))
    L0 = hist["L0"]
    Fn = (-E * A * (Lc - L0) / L0)[:, None] * n
    wsum = w[i] + w[j]
    vrel = v[i] - v[j] - np.cross(wsum, d / 2)
    wrel = w[i] - w[j]
    vt = vrel - np.sum(vrel * n, axis=1)[:, None] * n
    wn = np.sum(wrel * n, axis=1)[:, None] * n
    wt = wrel - wn
    if increment:
        t = np.cross(hist["dprev"], d)
        Phi = n * (np.sum(n * wsum, axis=1) * dt / 2)[:, None]
        for key in ("Ft", "Mt", "Mn"):
            X = hist[key]
            Y = X - np.cross(Phi, X)
            hist[key] = Y + np.cross(t, Y)
        hist["Ft"] -= vt * (dt * G / L0 * A)[:, None]
        hist["Mt"] -= wt * (dt * E / L0 * I)[:, None]
        hist["Mn"] -= wn * (dt * G / L0 * J)[:, None]
        hist["dprev"] = d.copy()
    Ft, M = hist["Ft"], hist["Mt"] + hist["Mn"]
    F = np.zeros_like(x)
    T = np.zeros_like(x)
    lever = np.cross(d / 2, Ft)
    np.add.at(F, i, Fn + Ft)
    np.add.at(F, j, -(Fn + Ft))
    np.add.at(T, i, M - lever)
    np.add.at(T, j, -M - lever)
    return F, T


def run(beam: Beam, v, w, m, bond: BondParams, dt, nsteps, startup_increment=True):
    """Leapfrog (kick-drift, half kick first) as MUSEN of `beam` starting with velocities v, spins w, masses m;
    returns positions."""
    x, v, w = (np.array(a, dtype=float) for a in (beam.positions, v, w))
    bonds, r = np.asarray(beam.bonds), beam.radii
    beam = replace(beam, bonds=bonds)
    inertia = 0.4 * m * r ** 2
    d = x[bonds[:, 0]] - x[bonds[:, 1]]
    M = len(bonds)
    hist = dict(L0=np.linalg.norm(d, axis=1), Ft=np.zeros((M, 3)),
                Mt=np.zeros((M, 3)), Mn=np.zeros((M, 3)), dprev=d.copy())
    for step in range(nsteps):
        F, T = bond_forces(replace(beam, positions=x), v, w, hist, bond, dt,
                           increment=(step > 0 or startup_increment))
        kick = 0.5 * dt if step == 0 else dt
        v += F / m[:, None] * kick
        w += T / inertia[:, None] * kick
        x += v * dt
    return x
