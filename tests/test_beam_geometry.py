"""Geometry travels with the beam: a beam generated at a scale carries its
own bending set-up (Table 1's span and roller positions scaled with the
length, centred on the beam) in its data file and summary; the static solver
and the DEM runner use it, and a beam without it stops with a clear error
instead of falling back to the full-scale 3.6 mm span. Also: `--bond` takes
sigma_n and sigma_t separately (into the deck's bond_coeff)."""
import json
import subprocess

import numpy as np
import pytest

from conftest import ROOT
from liggghts_bpm import bending, generator, io, lattice, params

BPM = str(ROOT / "tools" / "bpm")
SCALE = [0.3, 0.45, 0.45]


@pytest.fixture(scope="module")
def scaled_beam(tmp_path_factory):
    d = tmp_path_factory.mktemp("scaled")
    prm = params.load_params(ROOT / "inputs" / "sample_65.5.json")
    g = generator.generate(prm, seed=1, scale=SCALE)
    generator.write_outputs(g, d / "beam.data", d / "beam.json")
    return d, prm


def table1(prm):
    return prm["beam"], prm["bending"]


def test_scaled_beam_carries_its_own_set_up(scaled_beam):
    d, prm = scaled_beam
    beam, bend = table1(prm)
    L = beam["length"] * SCALE[0]
    span = bend["support_span"] * SCALE[0]
    want = dict(support_span=span, support_x=[L / 2 - span / 2, L / 2 + span / 2],
                load_x=[L / 2 - span / 4, L / 2 + span / 4])
    from_data = io.read_data(d / "beam.data")["geometry"]
    from_summary = json.loads((d / "beam.json").read_text())["bending_geometry"]
    for g in (from_data, from_summary):
        assert g["support_span"] == pytest.approx(want["support_span"], rel=1e-12)
        assert g["support_x"] == pytest.approx(want["support_x"], rel=1e-12)
        assert g["load_x"] == pytest.approx(want["load_x"], rel=1e-12)
        assert g["width"] == pytest.approx(beam["width"] * SCALE[1], rel=1e-12)
        assert g["height"] == pytest.approx(beam["height"] * SCALE[2], rel=1e-12)
    # the supports lie on the beam (the full-scale span would not)
    assert from_data["support_x"][0] > 0 and from_data["support_x"][1] < L
    assert bend["support_span"] > L


def test_static_uses_the_scaled_span_and_rollers(scaled_beam):
    d, prm = scaled_beam
    span = prm["bending"]["support_span"] * SCALE[0]
    L = prm["beam"]["length"] * SCALE[0]
    p = subprocess.run([BPM, "static", "--data", str(d / "beam.data"), "--supports", "hertz",
                        "--json", "-", "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["span"] == pytest.approx(span, rel=1e-12)
    xr = res["x_rollers"]
    assert [xr["sup1"], xr["sup2"]] == pytest.approx([L / 2 - span / 2, L / 2 + span / 2])
    assert [xr["load1"], xr["load2"]] == pytest.approx([L / 2 - span / 4, L / 2 + span / 4])
    assert np.isfinite(res["E_load"]) and res["E_load"] > 0


def test_beam_without_geometry_stops_with_a_clear_error(tmp_path):
    lattice.make_bar(lattice.LatticeBar(shape=(12, 3, 3)), tmp_path / "bar.data",
                     tmp_path / "bar.json")
    for cmd in (["static"], ["bend", "--out", str(tmp_path / "run"), "--prepare-only"]):
        p = subprocess.run([BPM, *cmd, "--data", str(tmp_path / "bar.data")],
                           capture_output=True, text=True)
        assert p.returncode == 2
        assert "no bending geometry" in p.stderr and "--span" in p.stderr, p.stderr
        assert "Traceback" not in p.stderr
    # and a summary without it is named in the error
    (tmp_path / "old.json").write_text(json.dumps({"particles": 1}))
    p = subprocess.run([BPM, "static", "--data", str(tmp_path / "bar.data"), "--summary",
                        str(tmp_path / "old.json")], capture_output=True, text=True)
    assert p.returncode == 2 and "old.json has no 'bending_geometry'" in p.stderr, p.stderr


def test_bond_takes_sigma_n_and_sigma_t_separately(scaled_beam, tmp_path):
    d, _ = scaled_beam
    p = subprocess.run([BPM, "bend", "--data", str(d / "beam.data"), "--out", str(tmp_path),
                        "--bond", "6e9", "0.3", "1.5e8", "7.5e7", "2e-5", "--prepare-only",
                        "--no-static", "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["vars"]["sigma"] == 1.5e8 and info["vars"]["sigmat"] == 7.5e7
    cmd = info["command"]
    assert cmd[cmd.index("sigma") + 1] == "150000000.0"
    assert cmd[cmd.index("sigmat") + 1] == "75000000.0"
    # the deck passes both on to bond_coeff
    deck = (tmp_path / "in.bond_musen").read_text()
    assert "${sigma} ${sigmat} ${Db}" in deck
    # the span of the prepared run is the beam's
    assert info["span"] == pytest.approx(json.loads((d / "beam.json").read_text())
                                         ["bending_geometry"]["support_span"])
    # a bond with four numbers (the old form) is refused with a usage error
    p = subprocess.run([BPM, "bend", "--data", str(d / "beam.data"), "--bond", "6e9", "0.3",
                        "1.5e8", "2e-5"], capture_output=True, text=True)
    assert p.returncode == 2 and "--bond" in p.stderr


def test_bond_defaults_come_from_table3():
    t3 = json.loads((ROOT / "inputs" / "table3_bonds.json").read_text())["bonds"]
    b = params.table3_bonds()
    assert (b.E_b, b.nu_b, b.sigma_n, b.sigma_t, b.D_b) == (
        t3["E_b"], t3["nu_b"], t3["sigma_n"], t3["sigma_t"], t3["D_b"])
    assert bending.BendingOptions(data="x").bond == b
