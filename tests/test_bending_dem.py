"""Dynamic four-point bending (fix bend/roller + musen/elastic) against the
quasi-static linear solver on the same bonded network, serial vs MPI."""
import json

import pytest

from liggghts_bpm import bending, lattice
from liggghts_bpm import pictures as bending_pictures
from liggghts_bpm.params import BondParams

OPTIONS = dict(span=1.3e-3, bond=BondParams(6e9, 0.3, 1e12, 1e12, 20e-6), vload=0.01,
               deflection=1e-6, damping=0.1, roller_damping=0.5, viscous=0.7, quiet=True)


@pytest.fixture(scope="module")
def beam(tmp_path_factory):
    d = tmp_path_factory.mktemp("bend")
    lattice.make_bar(lattice.LatticeBar(shape=(40, 3, 4)), d / "beam.data", d / "beam.json")
    return d


@pytest.fixture(scope="module")
def runs(beam, driver):
    out = {}
    for np_ in (1, 2):
        out[np_] = bending.bend(bending.BendingOptions(
            data=str(beam / "beam.data"), out=str(beam / f"np{np_}"), np=np_,
            dumps=2 if np_ == 2 else 0, **OPTIONS))
    return out


def test_dem_modulus_matches_static_solver(runs):
    res = runs[2]
    ratio = res["E_beam"] / res["static_E_load"]
    print(f"DEM E = {res['E_beam'] / 1e9:.4f} GPa, static {res['static_E_load'] / 1e9:.4f} GPa, "
          f"ratio {ratio:.4f}; quasi-static {res['quasi_static']}")
    assert res["quasi_static"]
    assert abs(ratio - 1) < 0.03
    # the midspan cross-check tells the same story
    assert abs(res["E_mid"] / res["static_E_mid"] - 1) < 0.05


def test_np1_np2_same_modulus(runs):
    assert abs(runs[1]["E_beam"] / runs[2]["E_beam"] - 1) < 1e-6
    assert abs(runs[1]["F_max"] / runs[2]["F_max"] - 1) < 1e-6


def test_pictures_and_vtk(runs, beam):
    """Dumps become legacy-VTK files with every particle and bond, and the
    side view; the bonds on the beam's lower face are in tension."""
    run = beam / "np2"
    snaps = bending_pictures.snapshots(run)
    assert len(snaps) >= 2
    step, pfile, bfile = snaps[-1]
    p = bending_pictures.read_particle_dump(pfile)[1]
    b = bending_pictures.read_bond_dump(bfile)[1]
    assert len(p["id"]) == 480 and len(b["atom1"]) == 1148
    bending_pictures.write_vtk(run / "last.vtk", p, b)
    text = (run / "last.vtk").read_text()
    assert "POINTS 480 double" in text and "LINES 1148 3444" in text
    # lower face (z = 0 row) carries tension between the supports, upper face compression
    z = dict(zip(p["id"].astype(int), p["z"]))
    x = dict(zip(p["id"].astype(int), p["x"]))
    zlow = min(z.values()) + 20e-6      # the lowest lattice layer (spacing 40 um)
    xs = sorted(x.values())
    mid = 0.5 * (xs[0] + xs[-1])
    def face(zsel):
        return [f for a1, a2, f in zip(b["atom1"], b["atom2"], b["Fn"])
                if zsel(z[int(a1)]) and zsel(z[int(a2)]) and abs(x[int(a1)] - mid) < 2e-4
                and abs(x[int(a1)] - x[int(a2)]) > 20e-6]          # bonds along the beam
    lower = face(lambda zz: zz < zlow)
    upper = face(lambda zz: zz > max(z.values()) - 20e-6)
    assert len(lower) > 0 and min(lower) > 0
    assert len(upper) > 0 and max(upper) < 0
    info = {"dir": str(run), **__import__("json").loads((run / "run.json").read_text())}
    bending_pictures.side_view(run / "side.png", snaps, run_info=info)
    assert (run / "side.png").stat().st_size > 20000
