"""`tools/bpm collect` (liggghts_bpm.study.collect_runs): a campaign of
finished runs (examples/cluster) grouped by composition, mean and sample
standard deviation over the seeds, calibration at 65.5 vol% by linear
scaling, unfinished runs listed, not averaged. The per-run analysis
(bending.analyse, tested elsewhere) is replaced by known values here."""
import json
import subprocess

import numpy as np
import pytest

from conftest import ROOT
from liggghts_bpm import bending, study

# (composition %, seed) -> (E_beam, E_zone, strength or None)
VALUES = {(62, 1): (4.0e9, 4.2e9, 50e6), (62, 2): (5.0e9, 5.1e9, 54e6), (62, 3): (6.0e9, 6.3e9, None),
          (65.5, 1): (7.0e9, 7.0e9, 70e6), (65.5, 2): (9.0e9, 8.8e9, 80e6)}


def make_campaign(root):
    for (c, s), _ in VALUES.items():
        d = root / f"sample_{c}" / f"seed{s}"
        d.mkdir(parents=True)
        (d / "run.json").write_text(json.dumps(dict(
            name=f"sample_{c}", copper_vol_fraction=c / 100, vars=dict(Eb=6e9, sigma=150e6))))
        (d / "curve.txt").write_text("# stands for a finished run\n")
    unfinished = root / "sample_67" / "seed1"          # a task that died before its curve
    unfinished.mkdir(parents=True)
    (unfinished / "run.json").write_text(json.dumps(dict(copper_vol_fraction=0.67, vars={})))
    return unfinished


@pytest.fixture
def fake_analyse(monkeypatch):
    def analyse(run_dir, plot=False, lo=0.15, hi=0.6):
        c = float(run_dir.parent.name.split("_")[1])
        E, Ez, S = VALUES[(int(c) if c.is_integer() else c, int(run_dir.name[4:]))]
        return dict(particles=1000, E_beam=E, E_zone=Ez, strength=S, failed=S is not None,
                    F_max=1e-3, quasi_static=(c, run_dir.name) != (62.0, "seed3"),
                    broken_bonds=10 if S else 0)
    monkeypatch.setattr(bending, "analyse_dir", analyse)


def test_mean_std_calibration_and_incomplete(tmp_path, fake_analyse):
    unfinished = make_campaign(tmp_path / "runs")
    s = study.collect_runs(tmp_path / "runs", tmp_path / "study",
                           study.CollectOptions(target_E=10e9, target_strength=100e6))
    rows = {r["copper_vol_percent"]: r for r in s["compositions"]}
    assert sorted(rows) == [62.0, 65.5]
    r62, r655 = rows[62.0], rows[65.5]
    # E 4, 5, 6 GPa: mean 5, sample std 1; strengths of the two failed runs only
    assert r62["E_beam"] == pytest.approx(dict(mean=5e9, std=1e9, n=3))
    assert r62["strength"] == pytest.approx(dict(mean=52e6, std=np.sqrt(8) * 1e6, n=2))
    assert r62["runs"] == 3 and r62["failed"] == 2
    assert r655["E_beam"]["mean"] == pytest.approx(8e9)
    # calibrated at 65.5 %: E scaled by 10/8, strength by 100/75, everywhere
    cal = s["calibration"]
    assert cal["E_b"] == pytest.approx(6e9 * 10 / 8) and cal["sigma"] == pytest.approx(150e6 * 100 / 75)
    assert r655["calibrated"]["E_beam"]["mean"] == pytest.approx(10e9)
    assert r62["calibrated"]["E_beam"]["mean"] == pytest.approx(5e9 * 10 / 8)
    assert r62["calibrated"]["E_beam"]["std"] == pytest.approx(1e9 * 10 / 8)
    assert r62["calibrated"]["strength"]["mean"] == pytest.approx(52e6 * 100 / 75)
    assert [i["dir"] for i in s["incomplete"]] == [str(unfinished)]
    assert (tmp_path / "study" / "modulus_strength_vs_copper.png").stat().st_size > 10000
    saved = json.loads((tmp_path / "study" / "campaign.json").read_text())
    assert saved["compositions"][0]["E_beam"]["mean"] == pytest.approx(5e9)
    table = study.campaign_table(s)
    assert any("INCOMPLETE" in line for line in table)
    assert sum("NOT QUASI-STATIC" in line for line in table) == 1 and r62["quasi_static"] == 2


def test_quasi_static_only_leaves_failed_checks_out(tmp_path, fake_analyse):
    make_campaign(tmp_path / "runs")
    s = study.collect_runs(tmp_path / "runs", tmp_path / "study", study.CollectOptions(quasi_static_only=True))
    r62 = s["compositions"][0]
    assert r62["runs"] == 2 and r62["E_beam"] == pytest.approx(dict(mean=4.5e9, std=np.sqrt(0.5) * 1e9, n=2))
    assert len(s["runs"]) == 5          # every finished run is still listed


def test_a_run_without_a_linear_range_gives_no_modulus(tmp_path, monkeypatch):
    """A run whose curve has no linear range (bending.analyse: linear_range_found False) has no modulus: its
    E is left out of the means (its strength is kept) and the table says so."""
    make_campaign(tmp_path / "runs")

    def analyse(run_dir, plot=False, lo=0.15, hi=0.6):
        c = float(run_dir.parent.name.split("_")[1])
        E, Ez, S = VALUES[(int(c) if c.is_integer() else c, int(run_dir.name[4:]))]
        return dict(particles=1000, E_beam=E, E_zone=Ez, strength=S, failed=S is not None, F_max=1e-3,
                    quasi_static=True, broken_bonds=10 if S else 0,
                    linear_range_found=(c, run_dir.name) != (62.0, "seed1"))
    monkeypatch.setattr(bending, "analyse_dir", analyse)
    s = study.collect_runs(tmp_path / "runs", tmp_path / "study")
    r62 = s["compositions"][0]
    assert r62["runs"] == 3 and r62["E_beam"] == pytest.approx(dict(mean=5.5e9, std=np.sqrt(0.5) * 1e9, n=2))
    assert r62["strength"]["n"] == 2
    assert sum("E NOT DETERMINED" in line for line in study.campaign_table(s)) == 1


def test_calibration_needs_the_calibration_runs(tmp_path, fake_analyse):
    make_campaign(tmp_path / "runs")
    for d in (tmp_path / "runs" / "sample_65.5").iterdir():
        (d / "curve.txt").unlink()
    with pytest.raises(ValueError, match="65.5"):
        study.collect_runs(tmp_path / "runs", tmp_path / "study", study.CollectOptions(target_E=10e9))


def test_generated_beams_group_and_calibrate_by_their_sample(tmp_path, fake_analyse):
    """A generated beam's own copper fraction is its sample's to within the packing's rounding (65.498 % for
    sample_65.5 at full scale): the seeds group as one composition, and it is the calibration composition."""
    make_campaign(tmp_path / "runs")
    for d, frac in zip(sorted((tmp_path / "runs" / "sample_65.5").iterdir()), (0.65498, 0.655021)):
        info = json.loads((d / "run.json").read_text())
        (d / "run.json").write_text(json.dumps(dict(info, copper_vol_fraction=frac)))
    s = study.collect_runs(tmp_path / "runs", tmp_path / "study", study.CollectOptions(target_E=10e9))
    assert [r["copper_vol_percent"] for r in s["compositions"]] == [62.0, 65.5]
    assert s["compositions"][1]["E_beam"]["n"] == 2
    assert s["calibration"]["factor_E"] == pytest.approx(10 / 8)


def test_cli_empty_root_exits_2(tmp_path):
    p = subprocess.run([str(ROOT / "tools" / "bpm"), "collect", str(tmp_path)],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "no finished run" in p.stderr


def test_bend_runs_take_their_composition_from_the_beam(tmp_path, monkeypatch):
    """`bpm bend` / `bpm fourpoint` runs: the copper fraction from run.json when it has one, else from the beam
    summary beside the run (fourpoint: OUT/beam.json, run in OUT/dem) or the generator's data-file title; a run
    that says nothing of its composition is listed as incomplete, not averaged, and nothing crashes."""
    def analyse(run_dir, plot=False, lo=0.15, hi=0.6):
        return dict(particles=10, E_beam=5e9, E_zone=5e9, strength=40e6, failed=True, F_max=1e-3,
                    quasi_static=True, broken_bonds=3)
    monkeypatch.setattr(bending, "analyse_dir", analyse)
    root = tmp_path / "runs"
    run = dict(vars=dict(Eb=6e9, sigma=150e6))
    a = root / "a" / "dem"                      # fourpoint layout, summary one level up
    a.mkdir(parents=True)
    (root / "a" / "beam.json").write_text(json.dumps(dict(name="sample_64", copper_vol_fraction=0.6421)))
    b = root / "b"                              # data file with the generator's title line only
    b.mkdir()
    (b / "beam.data").write_text("copper beam sample_69: 10 particles, 12 bonds, phi_Cu 0.6879, seed 2\n")
    c = root / "c"                              # nothing says the composition
    c.mkdir()
    for d in (a, b, c):
        (d / "run.json").write_text(json.dumps(run))
        (d / "curve.txt").write_text("# stands for a finished run\n")
    s = study.collect_runs(root, tmp_path / "study")
    assert sorted(r["copper_vol_percent"] for r in s["compositions"]) == [64.2, 68.8]
    assert [i["dir"] for i in s["incomplete"]] == [str(c)] and "no copper fraction" in s["incomplete"][0]["reason"]
    # and bending.run's own run.json carries it from now on (the summary wins over the title)
    assert bending.beam_composition(b / "beam.data") == dict(name="sample_69", copper_vol_fraction=0.6879)
    assert bending.beam_composition(b / "beam.data", root / "a" / "beam.json")["copper_vol_fraction"] == 0.6421


def test_fourpoint_runs_bring_their_static_path(tmp_path, monkeypatch):
    """A `bpm fourpoint` run (OUT/result.json beside its DEM run OUT/dem) brings the static path's E (eq. 6) and
    strength solved on the same beam: collect averages them beside the DEM's without re-solving; a result.json of
    another beam (other particle count) is not taken for this run's."""
    def analyse(run_dir, plot=False, lo=0.15, hi=0.6):
        return dict(particles=10, E_beam=5e9, E_zone=5e9, strength=40e6, failed=True, F_max=1e-3,
                    quasi_static=True, broken_bonds=3)
    monkeypatch.setattr(bending, "analyse_dir", analyse)
    root = tmp_path / "runs"
    for name, particles, E_st, S_st in (("s1", 10, 6e9, 42e6), ("s2", 10, 8e9, 46e6), ("other", 11, 1e9, 1e6)):
        d = root / name / "dem"
        d.mkdir(parents=True)
        (d / "run.json").write_text(json.dumps(dict(copper_vol_fraction=0.655, vars=dict(Eb=6e9, sigma=150e6))))
        (d / "curve.txt").write_text("# stands for a finished run\n")
        (root / name / "result.json").write_text(json.dumps(dict(
            particles=particles, static_E_eq6=E_st, static_E_zone=E_st, static_strength=S_st)))
    s = study.collect_runs(root, tmp_path / "study")
    (row,) = s["compositions"]
    assert row["runs"] == 3
    assert row["static_E_load"]["n"] == 2 and row["static_E_load"]["mean"] == pytest.approx(7e9)
    assert row["static_strength"]["mean"] == pytest.approx(44e6)
    assert row["static_strength"]["std"] == pytest.approx(np.std([42e6, 46e6], ddof=1))
    assert [r["static"] for r in s["runs"] if "other" in r["dir"]] == [None]
    assert row["static_sources"] == ["bpm fourpoint result.json"]
    # the static path's own record (static_strength.json: a later re-solve) gives the strength where there is one
    (root / "s1" / "static_strength.json").write_text(json.dumps(dict(strength=50e6, F_max=2e-3)))
    again = study.collect_runs(root, tmp_path / "study3")
    assert again["compositions"][0]["static_strength"]["mean"] == pytest.approx(48e6)
    (root / "s1" / "static_strength.json").write_text("{")                      # unreadable: result.json's
    assert study.collect_runs(root, tmp_path / "study4")["compositions"][0]["static_strength"]["mean"] == \
        pytest.approx(44e6)
    (root / "s2" / "result.json").write_text('{"particles": 10, "static_E')      # half written: skipped
    assert study.collect_runs(root, tmp_path / "study2")["compositions"][0]["static_E_load"]["n"] == 1
    assert "static strength" in study.campaign_table(s)[0]
