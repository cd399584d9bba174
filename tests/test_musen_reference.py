"""`length center rotation musen` against an independent Python reference of
MUSEN's time stepping (tools/musen_reference.py, written from the equations).
Same start-up convention: identical to round-off. MUSEN's own start-up (bond
history incremented with the initial velocities in the half-kick step): the
difference is one step's increment, bounded by ~omega*dt of the amplitude."""
import numpy as np
import pytest

from bonded_samples import R, RHO, SPACING
from conftest import bonded_run_setup, copper_mass, deck_head, read_dump, run_deck
from liggghts_bpm.io import write_data

from liggghts_bpm import musen_reference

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
    write_data(tmp / "s.data", x, 2 * R, RHO, bonds, box=((-2e-4, 2e-4),) * 3,
               velocities=v, omegas=w)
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
    return musen_reference.run(x, v, w, r, m, bonds, E, NU, DB, DT, NSTEPS,
                               startup_increment=startup_increment), x


def test_same_startup_identical(sample, liggghts_positions):
    ref, x0 = reference(sample, startup_increment=False)
    moved = np.abs(ref - x0).max()
    err = np.abs(liggghts_positions - ref).max()
    print(f"musen mode vs reference (same start-up): {err:.2e} m, motion {moved:.2e} m")
    assert moved > 1e-8
    assert err < 1e-9 * moved


def test_musen_startup_differs_by_one_increment(sample, liggghts_positions):
    ref_musen, x0 = reference(sample, startup_increment=True)
    ref_ours, _ = reference(sample, startup_increment=False)
    diff_startup = np.abs(ref_musen - ref_ours).max()
    err = np.abs(liggghts_positions - ref_musen).max()
    moved = np.abs(ref_musen - x0).max()
    print(f"musen mode vs MUSEN start-up: {err:.2e} m (motion {moved:.2e} m)")
    # the start-up increment is a real, small difference, not a different law
    assert 0 < diff_startup
    assert err < 0.02 * moved
