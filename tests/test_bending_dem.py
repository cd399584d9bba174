"""Dynamic four-point bending (fix bend/roller + musen/elastic) against the
quasi-static linear solver on the same bonded network, serial vs MPI."""
import json

import pytest

import make_lattice_bar
import run_bending

ARGS = ["--span", "1.3e-3", "--bond", "6e9", "0.3", "1e12", "20e-6", "--vload", "0.01",
        "--deflection", "1e-6", "--damping", "0.1", "--roller-damping", "0.5",
        "--viscous", "0.7", "--quiet"]


@pytest.fixture(scope="module")
def beam(tmp_path_factory):
    d = tmp_path_factory.mktemp("bend")
    make_lattice_bar.main(["--shape", "40", "3", "4", "--out", str(d / "beam.data"),
                           "--summary", str(d / "beam.json")])
    return d


@pytest.fixture(scope="module")
def runs(beam, driver):
    out = {}
    for np_ in (1, 2):
        out[np_] = run_bending.main(["--data", str(beam / "beam.data"), "--out",
                                     str(beam / f"np{np_}"), "--np", str(np_), *ARGS])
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
