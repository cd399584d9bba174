"""`length center rotation musen` against an independent Python reference of
MUSEN's time stepping (liggghts_bpm.musen_reference, written from the equations).
Same start-up convention: identical to round-off. MUSEN's own start-up (bond
history incremented with the initial velocities in the half-kick step): the
history carries one extra step's increment, a self-equilibrated load f0 =
-k (v_rel dt) on every bond from step 0 on. The difference of the two
trajectories is the linear response to that step load, mode by mode
  dq(t) = sum_k phi_k phi_k^T f0 (1 - cos w~_k t) / w_k^2,
cos(w~_k dt) = 1 - (w_k dt)^2/2 (leapfrog, exact for a linear system), with
the modes of the 12-DOF bond blocks (bondlaw.bond_blocks); each mode moves by
at most twice its static shift, i.e. by ~ one step's relative displacement
v_rel dt = omega dt of the amplitude."""
import numpy as np
import pytest

from bonded_samples import R, RHO, SPACING
from conftest import bonded_run_setup, copper_mass, deck_head, read_dump, run_deck
from liggghts_bpm.io import DataFile, write_data

from liggghts_bpm import bondlaw, musen_reference
from liggghts_bpm.model import Beam
from liggghts_bpm.params import TABLE3

E, NU, DB, DT, NSTEPS = 6e9, 0.3, 20e-6, 1e-9, 3000


@pytest.fixture(scope="module")
def sample():
    rng = np.random.default_rng(7)
    x = np.array([[0, 0, 0], [SPACING, 2e-6, 0], [2 * SPACING, -1e-6, 3e-6],
                  [SPACING, SPACING, -2e-6]], dtype=float)
    bonds = np.array([[0, 1], [2, 1], [1, 3], [3, 0]])
    v = rng.normal(0, 0.02, x.shape)
    w = rng.normal(0, 2000.0, x.shape)
    return x, v, w, bonds


@pytest.fixture(scope="module")
def liggghts_positions(sample, tmp_path_factory):
    x, v, w, bonds = sample
    tmp = tmp_path_factory.mktemp("musen")
    write_data(tmp / "s.data", DataFile(x, 2 * R, RHO, bonds, box=((-2e-4, 2e-4),) * 3,
               velocities=v, omegas=w))
    deck = deck_head("s.data") + f"""
{bonded_run_setup(f"1 {E} {NU} 1e15 1e15 {DB}", DT, style="musen/elastic length center rotation musen")}dump            d all custom {NSTEPS} final.dump id x y z
dump_modify     d sort id format "%d %.17g %.17g %.17g"
run             {NSTEPS}
"""
    run_deck(tmp, deck)
    return read_dump(tmp / "final.dump")[-1][2][:, 1:4]


def reference(sample, startup_increment):
    x, v, w, bonds = sample
    r = np.full(len(x), R)
    m = copper_mass(r, RHO)
    return musen_reference.run(Beam(x, r, bonds), v, w, m, TABLE3.replace(E_b=E, nu_b=NU, D_b=DB), DT, NSTEPS,
                               startup_increment=startup_increment), x


def test_same_startup_identical(sample, liggghts_positions):
    ref, x0 = reference(sample, startup_increment=False)
    moved = np.abs(ref - x0).max()
    err = np.abs(liggghts_positions - ref).max()
    print(f"musen mode vs reference (same start-up): {err:.2e} m, motion {moved:.2e} m")
    assert moved > 1e-8
    assert err < 1e-9 * moved


def startup_increment_response(sample):
    """(dq positions (N,3), one step's largest relative slip |v_t,rel| dt (m)):
    the linear response at t = NSTEPS dt to the extra start-up increment."""
    x, v, w, bonds = sample
    n = len(x)
    r = np.full(n, R)
    m = copper_mass(r, RHO)
    i, j = bonds[:, 0], bonds[:, 1]
    d = x[i] - x[j]
    L0 = np.linalg.norm(d, axis=1)
    axis = d / L0[:, None]
    A, I, J = bondlaw.bond_section(bondlaw.bond_radius(DB, r[i], r[j]))
    G = bondlaw.shear_modulus(E, NU)
    v_rel = v[i] - v[j] - np.cross(w[i] + w[j], d / 2)
    w_rel = w[i] - w[j]
    v_t = v_rel - np.sum(v_rel * axis, axis=1)[:, None] * axis
    w_n = np.sum(w_rel * axis, axis=1)[:, None] * axis
    w_t = w_rel - w_n
    # one increment of eq. 4 at step 0: F_t = -k_t v_t dt, M = -(k_b w_t + k_tor w_n) dt
    F_t = -v_t * (DT * G * A / L0)[:, None]
    M = -(w_t * (E * I / L0)[:, None] + w_n * (G * J / L0)[:, None]) * DT
    f0 = np.zeros((n, 6))
    lever = np.cross(d / 2, F_t)
    np.add.at(f0, i, np.hstack([F_t, M - lever]))
    np.add.at(f0, j, np.hstack([-F_t, -M - lever]))
    K = np.zeros((6 * n, 6 * n))
    for blk, (a, b) in zip(bondlaw.bond_blocks(x, r, bonds, E, NU, DB, "center"), bonds):
        dofs = np.r_[6 * a:6 * a + 6, 6 * b:6 * b + 6]
        K[np.ix_(dofs, dofs)] += blk
    mass = np.concatenate([[mi] * 3 + [0.4 * mi * R ** 2] * 3 for mi in m])
    scale = 1 / np.sqrt(mass)
    w2, modes = np.linalg.eigh(scale[:, None] * K * scale[None, :])
    f_modal = modes.T @ (scale * f0.ravel())
    elastic = w2 > 1e-9 * w2.max()
    assert np.all(np.abs(f_modal[~elastic]) < 1e-9 * np.abs(f_modal).max())  # no rigid-body load
    w_discrete = np.arccos(1 - w2[elastic] * DT ** 2 / 2) / DT
    amplitude = f_modal[elastic] / w2[elastic] * (1 - np.cos(w_discrete * NSTEPS * DT))
    dq = scale * (modes[:, elastic] @ amplitude)
    return dq.reshape(n, 6)[:, :3], np.linalg.norm(v_t, axis=1).max() * DT


def test_musen_startup_differs_by_one_increment(sample, liggghts_positions):
    ref_musen, x0 = reference(sample, startup_increment=True)
    predicted, slip_per_step = startup_increment_response(sample)
    diff = liggghts_positions - ref_musen
    err = np.abs(diff).max()
    moved = np.abs(ref_musen - x0).max()
    mismatch = np.abs(-diff - predicted).max()
    print(f"musen mode vs MUSEN start-up: {err:.3e} m (motion {moved:.2e} m, one step's "
          f"slip {slip_per_step:.2e} m); linear response to the start-up increment "
          f"{np.abs(predicted).max():.3e} m, mismatch {mismatch / err:.1e}")
    # the difference is one step's increment: at most ~2 x the slip of one step
    assert err < 2 * slip_per_step
    # ... and exactly its linear response (nonlinearity: rotations ~1e-2 rad)
    assert mismatch < 0.01 * np.abs(predicted).max()
