"""MPI correctness beyond 2 ranks (issue 11 §6): a generated, bonded
polydisperse Cu beam vibrating freely gives the same trajectory on 1 rank
and on 4 ranks (oversubscribed on this 2-core machine), cut along the beam
(4 1 1) and across it (2 2 1), with atoms migrating between the ranks."""
import numpy as np
import pytest

from conftest import bonded_run_setup, deck_head, read_dump, run_deck
from liggghts_bpm.generator import generate
from liggghts_bpm.params import load_params
from liggghts_bpm.io import write_data

ROOT_INPUTS = "inputs/sample_65.5.json"
DT = 1e-9
NSTEPS = 800


@pytest.fixture(scope="module")
def beam(tmp_path_factory):
    from conftest import ROOT
    params = load_params(ROOT / ROOT_INPUTS)
    params.setdefault("generator", {})["flat_faces"] = True
    g = generate(params, seed=4, scale=(0.25, 0.4, 0.4))
    x, r, bonds = g["positions"], g["radii"], g["bonds"]
    rng = np.random.default_rng(7)
    # a vibration large enough to move atoms across rank boundaries (drift
    # along x) and to load every bond mode (random velocities and spins)
    v = rng.normal(0, 0.05, x.shape)
    v -= v.mean(axis=0)
    v[:, 0] += 40.0
    w = rng.normal(0, 2000.0, x.shape)
    lo, hi = x.min(axis=0) - 1e-4, x.max(axis=0) + 1e-4
    lo[0], hi[0] = lo[0] - 2e-4, hi[0] + 2e-4
    d = tmp_path_factory.mktemp("np4")
    write_data(d / "beam.data", x, 2 * r, 8930.0, bonds,
               box=tuple(zip(lo, hi)), velocities=v, omegas=w)
    longest = float(np.max(np.linalg.norm(x[bonds[:, 0]] - x[bonds[:, 1]], axis=1)))
    return d, x, len(bonds), longest


def deck(cutoff, processors):
    return deck_head("beam.data", boundary="p f f", cutoff=cutoff, skin=1e-5,
                     processors=processors) + f"""
{bonded_run_setup("1 6e9 0.3 1e12 1e12 20e-6", DT)}compute         b all bond/musen
thermo_style    custom step atoms c_b[1] c_b[2]
thermo          200
dump            fin all custom {NSTEPS} final.dump id x y z
dump_modify     fin sort id format "%d %.17g %.17g %.17g"
run             {NSTEPS}
"""


def positions(path):
    step, cols, arr = read_dump(path)[-1]
    arr = arr[np.argsort(arr[:, cols.index("id")])]
    return step, arr[:, 1:4]


def test_np1_equals_np4(beam):
    d, x0, nbonds, longest = beam
    n = len(x0)
    out = {}
    for name, np_, procs in (("np1", 1, ""), ("np4_x", 4, "processors      4 1 1"),
                             ("np4_xy", 4, "processors      2 2 1")):
        w = d / name
        w.mkdir()
        (w / "beam.data").write_bytes((d / "beam.data").read_bytes())
        res = run_deck(w, deck(1.5 * longest, procs), np_=np_)
        th = res.thermo()
        assert np.all(th["Atoms"] == n)
        assert np.all(th["b[1]"] == nbonds) and np.all(th["b[2]"] == 0)
        if np_ > 1:
            assert "Neighbor list builds = 0" not in res.output
        out[name] = positions(w / "final.dump")
    step, x1 = out["np1"]
    assert step == NSTEPS
    # the beam drifted by ~32 um: atoms crossed the rank boundaries (slabs of
    # ~370 um along x at 4 1 1)
    assert np.mean(x1[:, 0] - x0[:, 0]) > 25e-6
    for name in ("np4_x", "np4_xy"):
        err = np.abs(out[name][1] - x1).max() / 20e-6
        print(f"{name} vs np1: max |dx| / D_b = {err:.2e}")
        assert err < 1e-8
