"""Which b, h enter eq. (6): the beam's nominal section (the walls of a
flat-faced beam: what a caliper measures on a pressed specimen) when the beam
carries it, else the particles' extents, and every result says which.

With walls on all four long faces the two agree within 2 % (so does E); on
the cut periodic packing (particles protrude up to a radius) they do not,
which is why the choice has to be stated."""
import json
import subprocess

import numpy as np
import pytest

from conftest import ROOT
from liggghts_bpm import beam_theory, bending, bondlaw, generator, io, params, static
from liggghts_bpm.params import TABLE3
from liggghts_bpm.model import Beam, Loading, Rollers, SolveOptions

BPM = str(ROOT / "tools" / "bpm")
SCALE = [0.3, 0.45, 0.45]


def make(tmp_path_factory, flat):
    prm = generator.load_params(ROOT / "inputs" / "sample_65.5.json")
    prm.setdefault("generator", {})["flat_faces"] = flat
    g = generator.generate(prm, seed=2, scale=SCALE)
    d = tmp_path_factory.mktemp("flat" if flat else "cut")
    generator.write_outputs(g, d / "beam.data", d / "beam.json")
    nominal = (prm["beam"]["width"] * SCALE[1], prm["beam"]["height"] * SCALE[2])
    return dict(g=g, data=d / "beam.data", dir=d, nominal=nominal)


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    return make(tmp_path_factory, True)


@pytest.fixture(scope="module")
def cut(tmp_path_factory):
    return make(tmp_path_factory, False)


def extents(g):
    x, r = g["positions"], g["radii"]
    return ((x[:, 1] + r).max() - (x[:, 1] - r).min(), (x[:, 2] + r).max() - (x[:, 2] - r).min())


def test_section_record_picks_nominal_when_known_and_states_both():
    rec = beam_theory.section_record((1.1e-4, 1.2e-4), (1.0e-4, 1.0e-4))
    assert rec["section"] == "nominal" and (rec["b"], rec["h"]) == (1.0e-4, 1.0e-4)
    assert rec["ratio_measured_to_nominal"] == pytest.approx({"b": 1.1, "h": 1.2})
    rec = beam_theory.section_record((1.1e-4, 1.2e-4), (1.0e-4, 1.0e-4), "measured")
    assert rec["section"] == "measured" and (rec["b"], rec["h"]) == (1.1e-4, 1.2e-4)
    rec = beam_theory.section_record((1.1e-4, 1.2e-4))
    assert rec["section"] == "measured" and rec["nominal"] is None
    with pytest.raises(ValueError, match="no nominal b, h"):
        beam_theory.section_record((1.1e-4, 1.2e-4), None, "nominal")
    with pytest.raises(ValueError, match="'nominal' or 'measured'"):
        beam_theory.section_record((1.1e-4, 1.2e-4), None, "caliper")
    with pytest.raises(ValueError, match="b, h > 0"):
        beam_theory.section_record((1.1e-4, 1.2e-4), (0.0, 1e-4))


def test_four_walled_faces_nominal_and_measured_agree_within_2_percent(flat, cut):
    """Static E (Hertz supports) with the nominal and with the measured
    section: equal within 2 % on the flat-faced beam, as b and h are; the
    cut packing's extents exceed the nominal by more than 5 % each."""
    g, nominal = flat["g"], flat["nominal"]
    b_m, h_m = extents(g)
    assert abs(b_m / nominal[0] - 1) < 0.02 and abs(h_m / nominal[1] - 1) < 0.02
    span = g["summary"]["bending_geometry"]["support_span"]
    out = {}
    for use in ("nominal", "measured"):
        out[use] = static.four_point_bending(
            Beam(g["positions"], g["radii"], g["bonds"]), TABLE3, Rollers(span), Loading(steps=20),
            SolveOptions(nominal=nominal, section=use), supports="hertz")
        assert out[use]["section"]["section"] == use
    n, m = out["nominal"], out["measured"]
    assert (n["b"], n["h"]) == pytest.approx(nominal, rel=1e-12)
    assert (m["b"], m["h"]) == pytest.approx((b_m, h_m), rel=1e-12)
    # E ∝ 1/(b h^3): the same curve reduced with both sections
    assert m["E_load"] / n["E_load"] == pytest.approx(
        (nominal[0] * nominal[1] ** 3) / (b_m * h_m ** 3), rel=1e-9)
    assert abs(m["E_load"] / n["E_load"] - 1) < 0.02
    assert abs(m["E_zone"] / n["E_zone"] - 1) < 0.02
    bc, hc = extents(cut["g"])
    assert bc / cut["nominal"][0] > 1.05 and hc / cut["nominal"][1] > 1.05


def test_static_cli_states_the_section_of_a_generator_beam(flat):
    p = subprocess.run([BPM, "static", "--data", str(flat["data"]), "--supports", "hertz",
                        "--steps", "10", "--json", "-", "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["section"]["section"] == "nominal"
    assert (res["b"], res["h"]) == pytest.approx(flat["nominal"], rel=1e-12)
    p = subprocess.run([BPM, "static", "--data", str(flat["data"]), "--supports", "hertz",
                        "--steps", "10"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "section (eq. 6): nominal b = " in p.stdout and "measured/nominal" in p.stdout


def test_beam_without_nominal_section_uses_the_measured_one(flat, tmp_path):
    """A data file without bpm-geometry lines (a foreign beam): measured
    section, and asking for the nominal one is an error naming the problem."""
    d = io.read_data(flat["data"])
    path = tmp_path / "bare.data"
    io.write_data(path, io.DataFile(d["positions"], 2 * d["radii"], d["densities"], d["bonds"], d["box"]))
    span = flat["g"]["summary"]["bending_geometry"]["support_span"]
    o = bending.BendingOptions(data=str(path), span=span)
    assert bending.nominal_section(io.read_data(path), o) is None
    p = subprocess.run([BPM, "static", "--data", str(path), "--span", repr(span), "--json", "-",
                        "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["section"]["section"] == "measured" and res["section"]["nominal"] is None
    assert (res["b"], res["h"]) == pytest.approx(extents(flat["g"]), rel=1e-12)
    p = subprocess.run([BPM, "static", "--data", str(path), "--span", repr(span),
                        "--section", "nominal", "--quiet"], capture_output=True, text=True)
    assert p.returncode != 0 and "no nominal b, h" in p.stderr


def test_dem_run_records_and_analysis_reports_the_section(flat, tmp_path):
    """bpm bend's run.json carries the section record and analyse() reduces
    the curve with it (a synthetic linear curve: E from eq. 6 by hand)."""
    o = bending.BendingOptions(data=str(flat["data"]), out=str(tmp_path / "run"),
                               prepare_only=True, quiet=True)
    info = bending.bend(o)
    assert info["section"]["section"] == "nominal"
    assert (info["b"], info["h"]) == pytest.approx(flat["nominal"], rel=1e-12)
    # a beam's linear response, written as the deck's curve file
    k = 2.0e3                                              # N/m, load per beam deflection
    d = np.linspace(0, 1e-6, 60)
    rows = np.zeros((len(d), len(bending.COLS)))
    col = {c: i for i, c in enumerate(bending.COLS)}
    rows[:, col["step"]] = np.arange(len(d))
    rows[:, col["droll"]] = d
    rows[:, col["F"]] = k * d
    rows[:, col["Fsup"]] = k * d
    rows[:, col["zu"]] = -d                                # load rows go down by d, supports stay
    rows[:, col["zm"]] = -1.1 * d
    rows[:, col["zs1"]] = rows[:, col["zs3"]] = -d
    rows[:, col["zs2"]] = -1.05 * d
    np.savetxt(tmp_path / "run" / "curve.txt", rows)
    res = bending.analyse_dir(tmp_path / "run")
    assert res["section"]["section"] == "nominal"
    b, h = flat["nominal"]
    L, a = res["L_rows"], res["a_rows"]
    assert res["E_beam"] == pytest.approx(k * a ** 2 * (3 * L - 4 * a) / (b * h ** 3), rel=1e-6)
    saved = json.loads((tmp_path / "run" / "result.json").read_text())
    assert saved["section"]["section"] == "nominal"
    # a run.json without the record (older runs, decks): its b, h as measured,
    # with b_nominal/h_nominal as nominal
    assert bending.run_section(dict(b=1.2e-4, h=1.1e-4))["section"] == "measured"
    rec = bending.run_section(dict(b=1.2e-4, h=1.1e-4, b_nominal=1e-4, h_nominal=1e-4))
    assert rec["section"] == "nominal" and rec["b"] == 1e-4


def test_rigid_rows_clamp_a_walled_beam(flat):
    """Why tools/bpm offers only Hertz supports: on a flat-faced packed beam
    the rigid rows (particles within a contact reach of each roller, held in
    z both ways) give an E that depends on the reach by far more than the
    seed scatter, while the Hertz supports (unilateral, compliant) have no
    such parameter. Reaches 0.01 and 0.1 mean radius: more than 2x apart,
    and the 0.1 one (a row across the width) above 1.5x the Hertz E."""
    g, nominal = flat["g"], flat["nominal"]
    span = g["summary"]["bending_geometry"]["support_span"]
    args = (Beam(g["positions"], g["radii"], g["bonds"]), TABLE3, Rollers(span))
    rm = np.mean(g["radii"])
    hz = static.four_point_bending(*args, Loading(steps=20), SolveOptions(nominal=nominal))["E_load"]
    near = static.four_point_bending(*args, options=SolveOptions(nominal=nominal), supports="rows",
                                     contact_reach=0.01 * rm)
    row = static.four_point_bending(*args, options=SolveOptions(nominal=nominal), supports="rows",
                                    contact_reach=0.1 * rm)
    print(f"rigid rows: reach 0.01 r {near['rollers_rows']} E {near['E_load'] / 1e9:.3f} GPa, "
          f"0.1 r {row['rollers_rows']} E {row['E_load'] / 1e9:.3f} GPa; Hertz {hz / 1e9:.3f} GPa")
    assert min(row["rollers_rows"]) > max(near["rollers_rows"])
    assert row["E_load"] > 2 * near["E_load"] and row["E_load"] > 1.5 * hz


def test_time_step_safety_sets_the_deck_step(flat, tmp_path):
    """The deck's dt is safety / omega_max (bondlaw.stable_timestep): half the safety, half the step, and the
    default the params' safety; a safety where velocity Verlet is unstable (>= 2) is refused."""
    runs = iter(range(100))

    def dt_of(**kw):
        o = bending.BendingOptions(data=str(flat["data"]), out=str(tmp_path / f"run{next(runs)}"),
                                   prepare_only=True, quiet=True, **kw)
        return bending.bend(o)["vars"]["dt"]

    base = dt_of()
    expected, _ = bondlaw.stable_timestep(io.read_data(flat["data"]), TABLE3.E_b, TABLE3.D_b)
    assert base == pytest.approx(expected, rel=1e-12)
    assert dt_of(timestep_safety=params.TIMESTEP_SAFETY / 2) == pytest.approx(base / 2, rel=1e-12)
    for bad in (0.0, -1.0, 2.0, float("nan")):
        with pytest.raises(ValueError, match="time step's safety"):
            bondlaw.timestep_safety(bad)
        with pytest.raises(ValueError, match="time step's safety"):
            dt_of(timestep_safety=bad)
    assert bondlaw.timestep_safety(1.5) == 1.5
