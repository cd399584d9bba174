"""`tools/bpm` commands run once each on small beams (np 1), their files and figures checked: fourpoint,
pictures, analyse (a constructed curve), tension, tension-analyse (a constructed curve), predict, study,
bend --model cohesion, bend --pair gran, gap twin (success and a missing magnitude). Numbers are checked
against independent computations (hand-computed closed forms, eq. (6) and 3 F a/(b h^2) from the beam's own
geometry, the calibration's linear scaling), not only against the package's own output."""
import json
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT

from liggghts_bpm.io import read_data

BPM = ROOT / "tools" / "bpm"
SCALE = ("0.15", "0.4", "0.4")       # the main job's test beam: 382 particles, span 0.54 mm
E_B, SIGMA = 6e9, 150e6              # Table 3 (inputs/table3_bonds.json)
TWIN_HEADER = ["cu_vol_frac", "porosity", "E_GPa", "E_std_GPa", "n", "strength_MPa", "strength_std_MPa",
               "curve_file"]


def bpm(*args, cwd=None):
    return subprocess.run([str(BPM), *map(str, args)], capture_output=True, text=True, cwd=cwd)


def bpm_ok(*args, cwd=None):
    p = bpm(*args, cwd=cwd)
    assert p.returncode == 0, f"bpm {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr[-3000:]}"
    return p


def check_png(path, min_size=(300, 200)):
    """A real figure: PNG signature, at least min_size pixels, and drawn on (dark ink, many colours)."""
    import matplotlib.image
    raw = Path(path).read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    w, h = struct.unpack(">II", raw[16:24])
    assert w >= min_size[0] and h >= min_size[1], (path, w, h)
    img = matplotlib.image.imread(str(path))
    rgb = img[..., :3].reshape(-1, 3)
    assert (rgb.mean(axis=1) < 0.5).mean() > 0.002, f"{path}: no dark ink (blank figure)"
    assert len(np.unique(np.round(rgb * 255).astype(int), axis=0)) > 20, f"{path}: a few flat colours only"


def strength_by_hand(F, geo):
    """3 F a/(b h^2) with a = load roller - support roller, b, h the beam's nominal section."""
    a = geo["load_x"][0] - geo["support_x"][0]
    return 3 * F * a / (geo["width"] * geo["height"] ** 2)


def curve(path):
    return np.loadtxt(path, comments="#", ndmin=2)


# ------------------------------------------------------------------------------------------ shared runs

@pytest.fixture(scope="module")
def beam(tmp_path_factory):
    d = tmp_path_factory.mktemp("beam")
    bpm_ok("generate", "--params", ROOT / "inputs" / "sample_65.5.json", "--out", d / "beam.data",
           "--summary", d / "beam.json", "--flat-faces", "--seed", 1, "--scale", *SCALE, "--quiet")
    return dict(data=d / "beam.data", summary=d / "beam.json", info=json.loads((d / "beam.json").read_text()))


@pytest.fixture(scope="module")
def fourpoint(tmp_path_factory, driver):
    d = tmp_path_factory.mktemp("fourpoint")
    p = bpm_ok("fourpoint", "--scale", *SCALE, "--np", 1, "--dumps", 16, "--out", d / "fp",
               "--executable", driver, "--json", d / "fp.json")
    return dict(dir=d / "fp", json=json.loads((d / "fp.json").read_text()), stdout=p.stdout)


# ------------------------------------------------------------------------------------------ the tests

def test_fourpoint(fourpoint):
    """bpm fourpoint on the 382-particle beam: beam, result.json (= --json), static_strength.json and both
    figures written; the beam failed and stopped after failure (curve ends below half the peak); DEM E (eq. 6,
    zone) within 5 % and peak within 8 % of the static path; strength = 3 F_max a/(b h^2) from beam.json's
    geometry; broken bonds = the curve's last count; the printed summary carries the JSON's numbers."""
    d, r, out = fourpoint["dir"], fourpoint["json"], fourpoint["stdout"]
    assert json.loads((d / "result.json").read_text()) == r
    assert r["particles"] == 382 and r["bonds"] == 1146
    for f in ("beam.data", "beam.json", "static_strength.json", "dem/curve.txt", "dem/log.liggghts"):
        assert (d / f).stat().st_size > 100, f
    check_png(d / "dem" / "load_deflection.png")
    check_png(d / "dem" / "side_view_bond_forces.png")
    assert r["failed"] and r["quasi_static"] and r["stopped_after_failure"]
    assert abs(r["E_eq6"] / r["static_E_eq6"] - 1) < 0.05
    assert abs(r["E_zone"] / r["static_E_zone"] - 1) < 0.05
    assert abs(r["F_max"] / r["static_F_max"] - 1) < 0.08
    assert 2e9 < r["E_eq6"] < 20e9
    geo = json.loads((d / "beam.json").read_text())["bending_geometry"]
    assert r["strength"] == pytest.approx(strength_by_hand(r["F_max"], geo), rel=1e-9)
    c = curve(d / "dem" / "curve.txt")
    assert c[:, 2].max() == pytest.approx(r["F_max"], rel=0.02) and c[-1, 2] < 0.5 * r["F_max"]
    assert int(c[-1, 9]) == r["broken_bonds"] > 0
    assert f"flexural strength DEM {r['strength'] / 1e6:.2f} MPa" in out
    assert f"E (eq. 6)        DEM {r['E_eq6'] / 1e9:.3f} GPa" in out
    assert f"broken bonds: {r['broken_bonds']} at the end of the run" in out


def test_pictures(fourpoint, tmp_path):
    """bpm pictures --at-load-levels on the fourpoint run's dumps (copied without its figures): one VTK per
    snapshot whose POINTS and LINES are the dump's atoms and bond entries (all 382 and 1146 at step 0); three
    panels at about half the peak, near the peak and the last snapshot, each with the curve's cumulative
    broken-bond count at its step in the result and in its title; a drawn side view."""
    src = fourpoint["dir"] / "dem"
    run = tmp_path / "run"
    run.mkdir()
    for f in [*src.glob("dump.*"), src / "run.json", src / "curve.txt", src / "log.liggghts"]:
        shutil.copy(f, run / f.name)
    res = json.loads(bpm_ok("pictures", run, "--at-load-levels", "--json", "-").stdout)
    steps = sorted(int(p.name.split(".")[-1]) for p in run.glob("dump.particles.*"))
    assert res["snapshots"] == len(steps) >= 10
    assert sorted(Path(v).name for v in res["vtk"]) == [f"beam_{s:09d}.vtk" for s in steps]
    for s in steps:
        text = (run / f"beam_{s:09d}.vtk").read_text().split("\n")
        n = int(next(ln for ln in text if ln.startswith("POINTS")).split()[1])
        m = int(next(ln for ln in text if ln.startswith("LINES")).split()[1])
        atoms = int((run / f"dump.particles.{s}").read_text().split("\n")[3])
        entries = int((run / f"dump.bonds.{s}").read_text().split("\n")[3])
        assert (n, m) == (atoms, entries), s
        if s == 0:
            assert (n, m) == (382, 1146)
    check_png(res["side_view"])
    c = curve(run / "curve.txt")
    F_peak = c[:, 2].max()
    panels = res["panels"]
    assert [p["step"] for p in panels] == sorted(p["step"] for p in panels) and len(panels) == 3
    assert panels[-1]["step"] == steps[-1]
    assert 0.3 < panels[0]["F"] / F_peak < 0.7
    assert panels[1]["F"] > 0.75 * F_peak
    assert panels[2]["F"] < 0.5 * F_peak
    for p in panels:
        k = int(np.where(c[:, 0] == p["step"])[0][0])
        assert p["broken"] == int(c[k, 9]) and p["F"] == pytest.approx(c[k, 2], rel=1e-9)
        assert f"broken bonds {p['broken']} (cumulative)" in p["title"]
    assert panels[0]["broken"] == 0 < panels[-1]["broken"] == fourpoint["json"]["broken_bonds"]


def test_analyse(tmp_path):
    """bpm analyse of a constructed run (a start toe below 15 % of the peak, then straight lines to a balanced
    peak, bonds breaking after it): E from the load rows, the roller travel, midspan and the moment zone are the
    moduli built into the curve (eq. (6) E = k L^3/(8 b h^3) and its midspan/zone forms, by hand), the strength is
    3 F_max L/(4 b h^2) on the roller axes, quasi-static; result.json and the plot written."""
    L, b, h = 0.54e-3, 102.4e-6, 94e-6              # rows: supports at 0, L, load rows at L/4, 3L/4
    Lr = 0.55e-3                                    # roller axes: supports at -5 um, L + 5 um, loads at Lr/4
    E, E_roll, E_mid, E_zone = 6.0e9, 4.8e9, 5.7e9, 6.6e9
    k_beam = 8 * b * h ** 3 * E / L ** 3            # load vs the load rows' deflection (eq. 6)
    k_roll = 8 * b * h ** 3 * E_roll / Lr ** 3      # load vs the roller travel
    n, ip, t_toe = 300, 200, 0.8e-6
    t = np.arange(n) * 2e-8
    F = np.where(t < t_toe, k_roll * t ** 2 / (2 * t_toe), k_roll * (t - t_toe / 2))
    F_peak = F[ip]
    F[ip + 1:] = F_peak * (1 - 0.9 * np.arange(1, n - ip) / (n - ip - 1))
    broken = np.where(np.arange(n) > ip, (np.arange(n) - ip) // 5 + 1, 0)
    d_beam, d_mid = F / k_beam, 11 * F * L ** 3 / (64 * b * h ** 3 * E_mid)
    d_zone = 3 * F * L ** 3 / (64 * b * h ** 3 * E_zone)
    z0 = 50e-6
    cols = np.column_stack([np.arange(n) * 100, t, F, F - 1e-4 * F_peak, np.full(n, z0), z0 - d_beam,
                            z0 - d_mid, np.full(n, 1e-13), 1e-12 * np.arange(n), broken, np.full(n, z0),
                            z0 - d_zone, np.full(n, z0), np.zeros(n)])
    run = tmp_path / "run"
    run.mkdir()
    np.savetxt(run / "curve.txt", cols, header="step droll F Fsup zl zu zm kin ebond broken zs1 zs2 zs3 lost")
    xl1, xl2 = -5e-6, L + 5e-6
    info = dict(vars=dict(xl1=xl1, xl2=xl2, xu1=xl1 + Lr / 4, xu2=xl2 - Lr / 4, vload=0.01, every=100),
                x_rows=dict(sup1=0.0, sup2=L, load1=L / 4, load2=3 * L / 4), section_x=[L / 4, L / 2, 3 * L / 4],
                b=b, h=h, particles=382, bonds=1146)
    (run / "run.json").write_text(json.dumps(info))
    p = bpm_ok("analyse", run, "--json", "-")
    r = json.loads(p.stdout)
    assert r["E_beam"] == pytest.approx(E, rel=1e-9)
    assert r["E_roller"] == pytest.approx(E_roll, rel=1e-9)
    assert r["E_mid"] == pytest.approx(E_mid, rel=1e-9)
    assert r["E_zone"] == pytest.approx(E_zone, rel=1e-9)
    assert r["F_max"] == pytest.approx(F_peak, rel=1e-12) and r["d_at_peak"] == pytest.approx(t[ip], rel=1e-12)
    assert r["failed"] and r["strength"] == pytest.approx(3 * F_peak * Lr / (4 * b * h ** 2), rel=1e-9)
    assert r["quasi_static"] and r["E_determined"] and r["broken_bonds"] == broken[-1]
    assert json.loads((run / "result.json").read_text()) == r
    check_png(run / "load_deflection.png")
    text = bpm_ok("analyse", run).stdout
    assert f"E (eq. 6, beam deflection at the load rows) = {E / 1e9:.3f} GPa" in text
    assert f"flexural strength 3 F_max L/(4 b h^2) = {r['strength'] / 1e6:.2f} MPa" in text


def test_tension(tmp_path, driver):
    """bpm tension on an 8 x 2 x 2 bar with a non-default bond (E_b 4 GPa, D_b 24 um, sigma 120 MPa): the DEM
    modulus is k_n/a with k_n = E_b (pi D_b^2/4)/L0, L0 = a - 2 sqrt(r^2 - (D_b/2)^2) (by hand) within 1 %, the peak
    load 4 chains x sigma x A_b within 2 %, every chain broken; bar files, curve and plot written."""
    Eb, Db, sigma, a, r = 4e9, 24e-6, 120e6, 40e-6, 15e-6
    p = bpm_ok("tension", "--shape", 8, 2, 2, "--np", 1, "--nsteps", 60000, "--E-b", Eb, "--D-b", Db,
               "--sigma-n", sigma, "--out", tmp_path / "t", "--executable", driver, "--json", "-")
    res = json.loads(p.stdout)
    A = np.pi * Db ** 2 / 4
    L0 = a - 2 * np.sqrt(r ** 2 - (Db / 2) ** 2)
    E_hand = Eb * A / L0 / a
    assert res["E_closed_form"] == pytest.approx(E_hand, rel=1e-9)
    assert res["E_measured"] == pytest.approx(E_hand, rel=0.01)
    assert res["F_peak"] == pytest.approx(4 * sigma * A, rel=0.02)
    assert res["F_peak_expected"] == pytest.approx(4 * sigma * A, rel=1e-9)
    assert res["bonds"] == 7 * 4 + 8 * 4 and res["broken_final"] >= 4
    bar = json.loads((tmp_path / "t" / "bar.json").read_text())
    assert bar["particles"] == 32 and bar["chains"] == 4
    c = curve(tmp_path / "t" / "curve.txt")
    assert c[:, 1].max() == pytest.approx(res["F_peak"], rel=1e-12) and c[-1, 2] == res["broken_final"]
    check_png(tmp_path / "t" / "tension_bar.png")


def test_tension_analyse(tmp_path):
    """bpm tension-analyse of a constructed curve (a slack toe below 20 % of the peak, then stress = E strain,
    bonds breaking after the peak): the modulus built in, the peak, the expected peak chains x sigma_n x A_b of
    --sigma-n and the final broken count are returned; the plot is written."""
    gauge, area, A_b, chains, E = 7 * 40e-6, 4 * (40e-6) ** 2, 3.1416e-10, 4, 3.3e9
    (tmp_path / "bar.json").write_text(json.dumps(dict(gauge_length=gauge, cross_section=area, bond_area=A_b,
                                                       chains=chains, E_lattice_closed_form=3.0e9, bonds=60,
                                                       particles=32)))
    s_toe, s_peak = 0.002, 0.012
    strain = np.linspace(0, 0.016, 161)
    stress = np.where(strain < s_toe, E * strain ** 2 / (2 * s_toe), E * (strain - s_toe / 2))
    after = strain > s_peak
    stress[after] = E * (s_peak - s_toe / 2) * np.exp(-(strain[after] - s_peak) / 5e-4)
    broken = np.where(after, 20, 0)
    elong = 1e-7 + strain * gauge
    np.savetxt(tmp_path / "curve.txt", np.column_stack([elong, stress * area, broken]),
               header="elongation(m) force(N) broken_bonds")
    p = bpm_ok("tension-analyse", "--curve", tmp_path / "curve.txt", "--summary", tmp_path / "bar.json",
               "--plot", tmp_path / "t.png", "--sigma-n", 100e6, "--json", "-")
    r = json.loads(p.stdout)
    assert r["E_measured"] == pytest.approx(E, rel=1e-9)
    assert r["E_rel_diff"] == pytest.approx(E / 3.0e9 - 1, rel=1e-9)
    assert r["F_peak"] == pytest.approx(E * (s_peak - s_toe / 2) * area, rel=1e-12)
    assert r["F_peak_expected"] == pytest.approx(100e6 * A_b * chains, rel=1e-12)
    assert r["broken_final"] == 20 and r["bonds"] == 60
    check_png(tmp_path / "t.png")


def test_predict(tmp_path):
    """bpm predict --calibrate-to 5 GPa at 62, 65.5 and 69 vol% (scale 0.4): compositions.json lists exactly the
    requested samples in order, each at its sample file's copper fraction within 1 vol%, E (eq. 6) at 65.5 % is
    the target within 0.1 %, E rises with the copper content, midspan and zone E within 15 % of eq. (6); the plot
    is drawn and the table has one row per sample."""
    samples = ["sample_62.json", "sample_65.5.json", "sample_69.json"]
    p = bpm_ok("predict", "--out", tmp_path / "pr", "--scale", 0.4, "--samples", *samples, "--calibrate-to", 5e9,
               "--json", tmp_path / "pr.json")
    res = json.loads((tmp_path / "pr.json").read_text())
    saved = json.loads((tmp_path / "pr" / "compositions.json").read_text())
    assert [r["sample"] for r in saved["samples"]] == samples == [r["sample"] for r in res["samples"]]
    for r in saved["samples"]:
        target = json.loads((ROOT / "inputs" / r["sample"]).read_text())["copper_vol_fraction"]
        assert abs(r["copper_vol_percent"] - 100 * target) < 1.0
        assert r["particles"] > 500 and r["bonds"] > 2 * r["particles"]
        assert abs(r["E_mid"] / r["E_load"] - 1) < 0.15 and abs(r["E_zone"] / r["E_load"] - 1) < 0.15
    E = [r["E_load"] for r in saved["samples"]]
    assert E[1] == pytest.approx(5e9, rel=1e-3)
    assert E[0] < E[1] < E[2]
    assert saved["calibrated_to"] == 5e9 and 0.3 * E_B < saved["E_b"] < 3 * E_B
    check_png(tmp_path / "pr" / "modulus_vs_copper.png")
    assert sum(1 for ln in p.stdout.splitlines() if ln.strip()[:5].replace(".", "").isdigit()) == 3


def test_study(beam, tmp_path, driver):
    """bpm study of 65.5 and 69 vol% (the fixture's beam reused for 65.5), calibrated to 5 GPa and 40 MPa with
    --predict scaled: DEM E within 5 % of the static path on both beams, the failure run's strength
    3 F_max a/(b h^2) from the beam's geometry, the calibrated bond E_b x E_target/E and sigma x S_target/S
    (linear scaling), the check run at that E_b within 2 % of the target, the scaled 69 % prediction E x
    E_b*/E_b; study.json and the plot written."""
    out = tmp_path / "st"
    out.mkdir()
    shutil.copy(beam["data"], out / "beam_sample_65.5_s1.data")
    shutil.copy(beam["summary"], out / "beam_sample_65.5_s1.json")
    p = bpm_ok("study", "--out", out, "--scale", *SCALE, "--samples", "sample_65.5.json", "sample_69.json",
               "--np", 1, "--failure-deflection", 0.01, "--target-E", 5e9, "--target-strength", 40e6,
               "--predict", "scaled", "--seed", 1, "--executable", driver, "--json", "-")
    s = json.loads(p.stdout)
    assert json.loads((out / "study.json").read_text())["rows"][0]["uncalibrated"]["E_beam"] == \
        s["rows"][0]["uncalibrated"]["E_beam"]
    check_png(out / "modulus_strength_vs_copper.png")
    cal, other = s["rows"]
    assert [cal["sample"], other["sample"]] == ["sample_65.5.json", "sample_69.json"]
    for r in s["rows"]:
        summ = json.loads(Path(r["data"]).with_suffix(".json").read_text())
        assert r["copper_vol_percent"] == pytest.approx(100 * summ["copper_vol_fraction"], rel=1e-12)
        u = r["uncalibrated"]
        assert u["quasi_static"] and abs(u["E_beam"] / u["static_E_load"] - 1) < 0.05
    assert cal["particles"] == beam["info"]["particles"]
    f = cal["failure"]
    assert f["failed"] and f["strength"] == pytest.approx(strength_by_hand(f["F_max"],
                                                                           beam["info"]["bending_geometry"]), rel=1e-9)
    E_u, S_u = cal["uncalibrated"]["E_beam"], f["strength"]
    Eb_cal, _, sn_cal, st_cal, _ = s["calibrated_bond"]
    assert Eb_cal == pytest.approx(E_B * 5e9 / E_u, rel=1e-12)
    assert sn_cal == pytest.approx(SIGMA * 40e6 / S_u, rel=1e-12) and st_cal == pytest.approx(sn_cal, rel=1e-12)
    chk = json.loads((out / "sample_65.5_cal" / "run.json").read_text())["vars"]
    assert chk["Eb"] == pytest.approx(Eb_cal, rel=1e-12)
    assert abs(cal["calibrated"]["E_beam"] / 5e9 - 1) < 0.02
    assert abs(s["calibration_residual"]["E"]) < 0.02
    assert other["calibrated"]["scaled_from_uncalibrated"]
    assert other["calibrated"]["E_beam"] == pytest.approx(other["uncalibrated"]["E_beam"] * Eb_cal / E_B, rel=1e-12)


def test_bend_cohesion(beam, tmp_path, driver):
    """bpm bend --model cohesion (0.5 um): the run's data file has no bonds, the deck ran pair gran with sJKR
    cohesion after a damped relaxation, no bond broke, the particles carry under 5 % of the load the bonded
    beam's static solution carries at the same travel, and the modulus is refused (E NOT DETERMINED)."""
    out = tmp_path / "coh"
    p = bpm_ok("bend", "--data", beam["data"], "--summary", beam["summary"], "--out", out, "--model", "cohesion",
               "--deflection", 0.5e-6, "--np", 1, "--executable", driver, "--json", out.with_suffix(".json"))
    r = json.loads(out.with_suffix(".json").read_text())
    info = json.loads((out / "run.json").read_text())
    assert info["model"] == "cohesion" and info["pair"] == "gran_cohesion" and info["relax_steps"] > 0
    assert len(read_data(out / "beam.data")["bonds"]) == 0
    assert len(read_data(out / "beam.data")["radii"]) == beam["info"]["particles"]
    log = (out / "log.liggghts").read_text()
    assert "pair_style      gran model hertz tangential history cohesion sjkr" in log
    assert (out / "relax.txt").stat().st_size > 100 and 0.9 * info["relax_steps"] <= r["relaxation"]["steps"] <= info["relax_steps"]
    assert r["broken_bonds"] == 0 and r["model"] == "cohesion"
    assert r["F_max"] < 0.05 * info["static_hertz"]["F"]
    assert not r["E_determined"] and "!!! E: NOT DETERMINED" in p.stdout
    check_png(out / "load_deflection.png")


def test_bend_pair_gran(beam, tmp_path, driver):
    """bpm bend --pair gran (musen bonds, 0.5 um): Hertz contacts without cohesion in the deck, the relaxation
    run by default, and the generator's overlapping bonded pairs pushed apart: more than half the bonds broken
    before loading starts (curve's first row), the modulus refused."""
    out = tmp_path / "gran"
    p = bpm_ok("bend", "--data", beam["data"], "--summary", beam["summary"], "--out", out, "--pair", "gran",
               "--deflection", 0.5e-6, "--np", 1, "--executable", driver, "--json", "-")
    r = json.loads(p.stdout)
    info = json.loads((out / "run.json").read_text())
    assert info["model"] == "musen" and info["pair"] == "gran" and info["relax_steps"] > 0
    assert len(read_data(out / "beam.data")["bonds"]) == beam["info"]["bonds"]
    log = (out / "log.liggghts").read_text()
    assert "pair_style      gran model hertz tangential history\n" in log and "cohesion sjkr" not in log
    assert "bond_style      musen/elastic" in log
    assert beam["info"]["overlaps"]["max_rel"] > 0
    c = curve(out / "curve.txt")
    assert c[0, 9] > 0.5 * beam["info"]["bonds"]
    assert r["broken_bonds"] == int(c[-1, 9]) and r["pair"] == "gran"
    assert not r["E_determined"]


def test_gap_twin(tmp_path):
    """bpm gap twin --effect none on a tiny campaign: EXP.csv with the twin header and the five Table 4
    compositions at porosity 0.05, 3-5 specimens, positive moduli and strengths with standard deviations below
    25 % / 50 % of them, E rising from 62 to 69 vol%, and a rising deflection/force curve file per row."""
    (tmp_path / "CAMPAIGN.json").write_text(json.dumps({"scale": [0.2, 0.35, 0.4], "seeds": [1, 2]}))
    p = bpm_ok("gap", "twin", "--effect", "none", "--seed", 1, "--campaign", tmp_path / "CAMPAIGN.json",
               "--out", tmp_path / "X" / "EXP.csv", "--json")
    assert json.loads(p.stdout) == {"out": str(tmp_path / "X" / "EXP.csv")}
    lines = (tmp_path / "X" / "EXP.csv").read_text().splitlines()
    assert lines[0].split(",") == TWIN_HEADER and len(lines) == 6
    rows = [dict(zip(TWIN_HEADER, ln.split(","))) for ln in lines[1:]]
    assert [float(r["cu_vol_frac"]) for r in rows] == [0.62, 0.64, 0.655, 0.67, 0.69]
    for r in rows:
        assert float(r["porosity"]) == 0.05 and 3 <= int(r["n"]) <= 5
        E, sE, S, sS = (float(r[k]) for k in ("E_GPa", "E_std_GPa", "strength_MPa", "strength_std_MPa"))
        assert 0 < sE < 0.25 * E and 0 < sS < 0.5 * S
        cf = tmp_path / "X" / r["curve_file"]
        assert cf.read_text().splitlines()[0] == "deflection_m,force_N"
        d, F = np.loadtxt(cf, delimiter=",", skiprows=1, unpack=True)
        assert len(d) > 5 and d[0] == 0 and np.all(np.diff(d) > 0) and np.all(np.diff(F) > 0)
    assert float(rows[-1]["E_GPa"]) > float(rows[0]["E_GPa"])


def test_gap_twin_needs_a_magnitude(tmp_path):
    """bpm gap twin --effect bridges without --magnitude exits 2 with an error naming --magnitude and writes
    nothing."""
    p = bpm("gap", "twin", "--effect", "bridges", "--seed", 1, "--out", tmp_path / "X" / "EXP.csv")
    assert p.returncode == 2
    assert "--magnitude" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "X").exists()
