"""Dynamic four-point bending of a generated (random, polydisperse) beam
against the static solver with the DEM's own supports: rigid rollers in
frictionless Hertz contact with every particle (liggghts_bpm.static,
supports="hertz"). Rigid-row supports clamp such beams and are not offered
(tests/test_beam_section.py shows it)."""
import json

import pytest

from conftest import ROOT
from liggghts_bpm import bending, generator
from liggghts_bpm.params import BondParams

SEED = 1


@pytest.fixture(scope="module")
def result(tmp_path_factory, driver):
    d = tmp_path_factory.mktemp("random_beam")
    # ~1,000 particles, flat faces (walls on the four long faces); generation takes seconds
    params = generator.load_params(ROOT / "inputs" / "sample_65.5.json")
    params.setdefault("generator", {})["flat_faces"] = True
    g = generator.generate(params, seed=SEED, scale=[0.25, 0.5, 0.5])
    generator.write_outputs(g, d / "beam.data", d / "beam.json")
    s = g["summary"]
    bt = s["bond_types"][0]["bond_coeff"].split()
    bond = BondParams.from_coeff(bt[2:7])
    span = s["bending_scaled"]["support_span"]
    # the frictionless rollers leave sliding in x and y and turning about z to
    # the background drag only; --anchor holds the same particles the static
    # solver holds (its anchor force is a few % of the load on this beam)
    res = bending.bend(bending.BendingOptions(
        data=str(d / "beam.data"), out=str(d / "run"), span=span, bond=bond,
        deflection=1e-6, damping=0.1, roller_damping=0.5, viscous=0.7, anchor=True,
        np=2, quiet=True))
    res["run_info"] = json.loads((d / "run" / "run.json").read_text())
    return res


def test_dem_matches_static_with_hertz_supports(result):
    r = result
    info = r["run_info"]
    print(f"{info['particles']} particles: DEM E_beam {r['E_beam'] / 1e9:.4f} GPa, E_zone "
          f"{r['E_zone'] / 1e9:.4f}, E_mid {r['E_mid'] / 1e9:.4f}, E_roller {r['E_roller'] / 1e9:.4f}; "
          f"static Hertz {r['static_E_load'] / 1e9:.4f} / {r['static_E_zone'] / 1e9:.4f} / "
          f"{r['static_E_mid'] / 1e9:.4f} / {r['static_E_roller'] / 1e9:.4f}; "
          f"kinetic {r['kinetic_fraction']:.2e}, force balance {r['force_balance']:.2e}, "
          f"{r['wall_seconds']:.0f} s")
    assert info["static_supports"] == "hertz" and info["anchor"]
    assert r["quasi_static"]
    assert r["linear_range_found"] and info["static_hertz"]["linear_range_found"]
    assert abs(r["E_beam"] / r["static_E_load"] - 1) < 0.03
    assert abs(r["E_zone"] / r["static_E_zone"] - 1) < 0.03
    assert abs(r["E_mid"] / r["static_E_mid"] - 1) < 0.03
    # the roller travel includes the Hertz indentation: same in both
    assert abs(r["E_roller"] / r["static_E_roller"] - 1) < 0.03
