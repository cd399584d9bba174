"""The quasi-static linear solver (liggghts_bpm.static) against closed forms."""
import numpy as np
import pytest

from liggghts_bpm import bondlaw, lattice, static
from liggghts_bpm.model import Beam, Rollers
from liggghts_bpm.params import TABLE3
from test_pair_oscillation import LC, R, DB, E, NU, linearised_stiffness

A_LAT = 40e-6


def test_bond_block_equals_linearised_bond_law():
    """Same 12x12 matrix as the independent finite-difference linearisation
    of the bond law used in the oscillation tests."""
    x = np.array([[LC / 2, 0, 0], [-LC / 2, 0, 0]])
    K = bondlaw.bond_blocks(x, np.full(2, R), np.array([[0, 1]]), E, NU, DB)[0]
    ref = linearised_stiffness()
    assert np.allclose(K, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_rigid_body_modes_carry_no_force():
    rng = np.random.default_rng(3)
    idx, x, bonds = lattice.lattice_bar(4, 3, 3, A_LAT)
    x = x + rng.uniform(-2e-6, 2e-6, x.shape)
    r = rng.uniform(14e-6, 16e-6, len(x))
    K = static.assemble(x, r, bonds, E, NU, DB)
    scale = np.abs(K).max() * A_LAT
    for k in range(3):
        u = np.zeros((len(x), 6))
        u[:, k] = 1e-6                                      # translation
        assert np.abs(K @ u.ravel()).max() < 1e-12 * scale
        w = np.zeros(3)
        w[k] = 1e-3                                         # rotation: u = w x x, th = w
        u = np.zeros((len(x), 6))
        u[:, :3] = np.cross(w, x)
        u[:, 3:] = w
        assert np.abs(K @ u.ravel()).max() < 1e-9 * scale * 1e-3
    # and a non-rigid mode does
    u = np.zeros((len(x), 6))
    u[0, 0] = 1e-6
    assert np.abs(K @ u.ravel()).max() > 1e-3 * scale * 1e-6 / A_LAT


def test_lattice_tension_modulus_is_kn_over_a():
    idx, x, bonds = lattice.lattice_bar(30, 4, 4, A_LAT)
    res = static.tension(Beam(x, np.full(len(x), R), bonds), TABLE3.replace(E_b=E, nu_b=NU, D_b=DB),
                         area=16 * A_LAT ** 2)
    E_lat, _, _ = lattice.closed_form_modulus(E, DB, R, A_LAT)
    assert abs(res["E"] / E_lat - 1) < 1e-9


def test_slender_lattice_beam_four_point_bending_matches_euler_bernoulli():
    """Four-point bending of a slender simple-cubic lattice beam (L/h = 30):
    E from eq. (6) and from the midspan deflection match the lattice's axial
    modulus (measured in tension) with the lattice's own second moment of
    area, I = sum over chains a^2 z^2, within 3 %."""
    nx, ny, nz = 191, 3, 6          # odd: centre and rollers (span 180 a) over columns
    idx, x, bonds = lattice.lattice_bar(nx, ny, nz, A_LAT)
    r = np.full(len(x), R)
    beam, bond = Beam(x, r, bonds), TABLE3.replace(E_b=E, nu_b=NU, D_b=DB)
    E_lat = static.tension(beam, bond, area=ny * nz * A_LAT ** 2)["E"]
    span = 30 * nz * A_LAT
    res = static.four_point_bending(beam, bond, Rollers(span), supports="rows")
    b, h = ny * A_LAT, nz * A_LAT
    z = (np.arange(nz) - (nz - 1) / 2) * A_LAT
    I_lattice = ny * A_LAT ** 2 * np.sum(z ** 2)
    # eq. (6) uses b h^3/12 of the particles' bounding box: convert to E I
    EI_load = res["E_load"] * res["b"] * res["h"] ** 3 / 12
    EI_mid = res["E_mid"] * res["b"] * res["h"] ** 3 / 12
    print(f"lattice 4PB: EI(load) / E_lat I = {EI_load / (E_lat * I_lattice):.4f}, "
          f"EI(mid) / E_lat I = {EI_mid / (E_lat * I_lattice):.4f}")
    assert abs(EI_load / (E_lat * I_lattice) - 1) < 0.03
    assert abs(EI_mid / (E_lat * I_lattice) - 1) < 0.03
    # the supports hold one row each, and the rollers balance
    assert res["rollers_rows"] == [ny] * 4
    assert abs(res["F_lower"] - res["F"]) < 1e-6 * res["F"]


def test_calibration_premise_modulus_linear_in_bond_modulus():
    """predict_compositions calibrates E_b by scaling: the linear network's
    modulus must be exactly proportional to E_b (at fixed nu_b, D_b), and
    rise with the bond diameter (a real dependence, so the test can fail)."""
    idx, x, bonds = lattice.lattice_bar(40, 3, 4, A_LAT)
    rng = np.random.default_rng(5)
    x = x + rng.uniform(-2e-6, 2e-6, x.shape)
    r = rng.uniform(13e-6, 16e-6, len(x))
    span = 1.3e-3
    beam, bond = Beam(x, r, bonds), TABLE3.replace(E_b=6e9, nu_b=NU, D_b=DB)
    e1 = static.four_point_bending(beam, bond, Rollers(span), supports="rows")["E_load"]
    e2 = static.four_point_bending(beam, bond.replace(E_b=9e9), Rollers(span), supports="rows")["E_load"]
    e3 = static.four_point_bending(beam, bond.replace(D_b=1.2 * DB), Rollers(span), supports="rows")["E_load"]
    assert abs(e2 / e1 - 1.5) < 1e-9
    assert e3 > 1.1 * e1
