"""MPI correctness beyond 2 ranks: a generated, bonded
polydisperse Cu beam vibrating freely gives the same trajectory on 1 rank
and on 4 ranks (oversubscribed on this 2-core machine), cut along the beam
(4 1 1) and across it (2 2 1), with atoms migrating between the ranks; and
the same kind of beam in four-point bending (fix bend/roller, breakable
bonds) gives the same load curves, broken-bond counts, positions and forces
on 1 and 4 ranks."""
import numpy as np
import pytest

from conftest import bonded_run_setup, deck_head, read_dump, run_deck
from liggghts_bpm.decomposition import decomposition
from liggghts_bpm.generator import generate
from liggghts_bpm.params import load_params
from liggghts_bpm.io import DataFile, write_data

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
    write_data(d / "beam.data", DataFile(x, 2 * r, 8930.0, bonds,
               box=tuple(zip(lo, hi)), velocities=v, omegas=w))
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


# ------------------------------------------------- four-point bending, np 4
BEND_STEPS = 2000
V_LOAD = 0.5            # m/s: fast, so that bonds break within a few thousand steps
SIGMA = 5e6             # bond strength (Pa), low enough for bonds under the rollers to break
R_ROLLER = 2.5e-4


@pytest.fixture(scope="module")
def bending_beam(tmp_path_factory):
    """The same kind of beam at rest in a closed box, with its four rollers
    from its own bending geometry (span and load points scaled with it),
    the upper ones just touching the beam, the supports pressed 0.05 um into
    it (free ends flip up under a fast load: the supports would otherwise
    lose contact within the run)."""
    from conftest import ROOT
    params = load_params(ROOT / ROOT_INPUTS)
    params.setdefault("generator", {})["flat_faces"] = True
    g = generate(params, seed=5, scale=(0.25, 0.4, 0.4))
    x, r, bonds = g["positions"], g["radii"], g["bonds"]
    geo = g["summary"]["bending_geometry"]
    lo, hi = x.min(axis=0) - 1e-4, x.max(axis=0) + 1e-4
    d = tmp_path_factory.mktemp("np4_bend")
    write_data(d / "beam.data", DataFile(x, 2 * r, 8930.0, bonds, box=tuple(zip(lo, hi))))
    zlo, zhi = float(np.min(x[:, 2] - r)), float(np.max(x[:, 2] + r))
    press = 0.05e-6
    rollers = dict(sup1=(geo["support_x"][0], zlo - R_ROLLER + press, ""),
                   sup2=(geo["support_x"][1], zlo - R_ROLLER + press, ""),
                   load1=(geo["load_x"][0], zhi + R_ROLLER, f"velocity 0 0 -{V_LOAD} "),
                   load2=(geo["load_x"][1], zhi + R_ROLLER, f"velocity 0 0 -{V_LOAD} "))
    longest = float(np.max(np.linalg.norm(x[bonds[:, 0]] - x[bonds[:, 1]], axis=1)))
    return d, x, len(bonds), longest, rollers


def bending_deck(cutoff, processors, rollers):
    fixes = "".join(f"fix             {k} all bend/roller axis y x {x0!r} z {z0!r} radius "
                    f"{R_ROLLER} {extra}youngs 200e9 poisson 0.3 damping 0.3\n"
                    for k, (x0, z0, extra) in rollers.items())
    return deck_head("beam.data", boundary="f f f", cutoff=cutoff, skin=1e-5,
                     processors=processors) + f"""hard_particles  yes
fix             m1 all property/global youngsModulus peratomtype 1.2e11
fix             m2 all property/global poissonsRatio peratomtype 0.34
{bonded_run_setup(f"1 6e9 0.3 {SIGMA} {SIGMA} 20e-6", DT)}{fixes}compute         b all bond/musen
thermo_style    custom step atoms c_b[1] c_b[2] f_load1[3] f_load2[3] f_sup1[3] f_sup2[3]
thermo_modify   format float %.17g
thermo          100
dump            fin all custom {BEND_STEPS} final.dump id x y z fx fy fz
dump_modify     fin sort id format "%d %.17g %.17g %.17g %.17g %.17g %.17g"
run             {BEND_STEPS}
"""


def test_bending_np1_equals_np4(bending_beam):
    """Four-point bending of a generated bonded beam to bond breakage: the
    roller load curves, the broken-bond count at every thermo step, the final
    positions and forces are the same on 1 rank and on 4 ranks (the default
    grid and 2 2 1), the beam cut where bonds break."""
    d, x0, nbonds, longest, rollers = bending_beam
    out = {}
    for name, np_, procs in (("np1", 1, ""), ("np4", 4, ""),
                             ("np4_xy", 4, "processors      2 2 1")):
        w = d / name
        w.mkdir()
        (w / "beam.data").write_bytes((d / "beam.data").read_bytes())
        res = run_deck(w, bending_deck(1.5 * longest, procs, rollers), np_=np_)
        th = res.thermo()
        assert np.all(th["Atoms"] == len(x0))
        step, cols, arr = read_dump(w / "final.dump")[-1]
        arr = arr[np.argsort(arr[:, cols.index("id")])]
        out[name] = (th, arr[:, 1:4], arr[:, 4:7])
    th1, x1, f1 = out["np1"]
    load = th1["load1[3]"] + th1["load2[3]"]
    broken = th1["b[2]"]
    support = th1["sup1[3]"] + th1["sup2[3]"]
    # the rollers loaded the beam and bonds broke
    assert np.max(np.abs(load)) > 1e-3 and np.max(np.abs(support)) > 1e-4
    assert broken[-1] >= 5 and broken[0] == 0
    assert np.all(th1["b[1]"] + broken == nbonds)
    for name in ("np4", "np4_xy"):
        th, x, f = out[name]
        assert np.array_equal(th["b[2]"], broken), name
        dload = np.abs(th["load1[3]"] + th["load2[3]"] - load).max() / np.abs(load).max()
        dsup = np.abs(th["sup1[3]"] + th["sup2[3]"] - support).max() / np.abs(support).max()
        dx = np.abs(x - x1).max() / 20e-6
        df = np.abs(f - f1).max() / np.abs(f1).max()
        print(f"{name} vs np1: {int(broken[-1])} broken bonds; max |dF_load|/F {dload:.1e}, "
              f"|dF_sup|/F {dsup:.1e}, |dx|/D_b {dx:.1e}, |df|/f_max {df:.1e}")
        assert dload < 1e-8 and dsup < 1e-8 and dx < 1e-8 and df < 1e-7


def test_decomposition_model_matches_liggghts(bending_beam):
    """liggghts_bpm.decomposition (bench/scaling_projection.py's model)
    reproduces what LIGGGHTS 3.8 does at np 4: its default processor grid for
    the box and, on that grid and on 2 2 1, the ghost count of every rank
    (Nghost ave / max / min of the run's histogram)."""
    import re
    d, x0, nbonds, longest, rollers = bending_beam
    cutoff, skin = 1.5 * longest, 1e-5
    from liggghts_bpm.io import read_data
    dat = read_data(d / "beam.data")
    (lo, hi) = np.array(dat["box"]).T
    for name, procs in (("grid_default", ""), ("grid_221", "processors      2 2 1")):
        w = d / name
        w.mkdir()
        (w / "beam.data").write_bytes((d / "beam.data").read_bytes())
        text = deck_head("beam.data", boundary="f f f", cutoff=cutoff, skin=skin,
                         processors=procs) + bonded_run_setup("1 6e9 0.3 1e12 1e12 20e-6", DT) \
            + "run             1\n"
        out = run_deck(w, text, np_=4).output
        grid = tuple(int(v) for v in re.findall(r"(\d+) by (\d+) by (\d+) MPI processor grid",
                                                out)[-1])
        ave, mx, mn = (float(v) for v in re.findall(
            r"Nghost:\s+(\S+) ave (\S+) max (\S+) min", out)[-1])
        model = decomposition(dat["positions"], dat["bonds"], (lo, hi), 4, cutoff,
                              radii=dat["radii"], skin=skin, grid=grid if procs else None)
        g = model["ghosts"]
        print(f"{name}: LIGGGHTS grid {grid}, Nghost {ave} / {mx} / {mn}; model grid "
              f"{model['grid']}, {g.mean()} / {g.max()} / {g.min()}, "
              f"{model['crossing_bonds']} crossing bonds, {model['missing']} missing partners")
        assert tuple(model["grid"]) == grid
        assert (g.mean(), g.max(), g.min()) == pytest.approx((ave, mx, mn), abs=0.01)
        assert model["missing"] == 0 and model["crossing_bonds"] > 0
