"""The main job's pipeline (liggghts_bpm.mainjob, `tools/bpm fourpoint`) end
to end on a small beam: density scaling does not change the modulus, the
DEM modulus and strength agree with the static path (an independent solver
on the same rollers), and the Fig. 3-like panels give the cumulative
broken-bond count of the bond style (compute bond/musen [2]), not the bonds
missing from the dump, and its lost count ([4]) apart
(tests/test_broken_lost.py: the two numbers, the stop after failure)."""
import json
from dataclasses import asdict
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from liggghts_bpm import bending, mainjob
from liggghts_bpm.loading import LoadingPlan
from liggghts_bpm.io import read_curve
from liggghts_bpm.params import PLAN_SPEEDUP
from liggghts_bpm.pictures import load_level_steps

SCALE = (0.15, 0.4, 0.4)          # ~380 particles, span 0.54 mm, h 94 um


@pytest.fixture(scope="module")
def job(tmp_path_factory, driver):
    d = tmp_path_factory.mktemp("mainjob")
    r = mainjob.run(mainjob.FourPointOptions(out=str(d), scale=SCALE, np=1, dumps=30, speedup=1.0,
                                             executable=str(driver), quiet=True))
    return r, d


def test_runs_to_failure_and_matches_the_static_path(job):
    r, d = job
    print(mainjob.report_lines(r))
    assert r.failed and r.quasi_static
    # E (eq. 6, moment zone): DEM vs the static solver on the same Hertz rollers
    assert abs(r.E_eq6 / r.static_E_eq6 - 1) < 0.05
    assert abs(r.E_zone / r.static_E_zone - 1) < 0.05
    # strength: the static path's peak is an upper estimate, within a few per cent
    assert r.static_F_max > 0 and abs(r.F_max / r.static_F_max - 1) < 0.08
    assert r.d_at_peak < r.travel
    c = read_curve(d / "dem" / "curve.txt", bending.COLS)
    assert c["F"][-1] < 0.5 * r.F_max          # the run went past the peak and stopped after failure
    assert (d / "dem" / "load_deflection.png").stat().st_size > 0
    # the run says which sample it bent (bpm collect groups fourpoint runs by it)
    info = json.loads((d / "dem" / "run.json").read_text())
    assert info["copper_vol_fraction"] == r.copper_vol_fraction and info["name"] == r.sample
    assert (d / "dem" / "side_view_bond_forces.png").stat().st_size > 0


def test_panel_titles_count_every_broken_bond(job):
    r, d = job
    c = read_curve(d / "dem" / "curve.txt", bending.COLS)
    assert len(r.panels) == 3
    steps = [p["step"] for p in r.panels]
    assert steps == sorted(steps)
    last = r.panels[-1]
    assert last["step"] > c["step"][np.argmax(c["F"])]     # after the peak
    assert last["broken"] > 0
    for p in r.panels:
        # the bond style's own cumulative counts at that step: broken, and lost apart (not added to it)
        k = int(np.where(c["step"] == p["step"])[0][0])
        assert p["broken"] == int(c["broken"][k]) and p["lost"] == int(c["lost"][k])
        assert f"broken bonds {p['broken']} (cumulative), lost {p['lost']}" in p["title"]
    assert [p["broken"] for p in r.panels] == sorted(p["broken"] for p in r.panels)


def test_load_levels_half_peak_peak_end():
    step = np.arange(0, 1100, 100)
    F = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 1, 0.5])
    assert load_level_steps(step, F, step) == [400, 800, 1000]


def test_mass_scaling_leaves_the_modulus(job, tmp_path, driver):
    """Elastic range of the same beam with real masses and with the main
    job's density scaling, at Table 1's roller speed: E within 2 %."""
    r, d = job
    E = {}
    for ms in (1.0, mainjob.MASS_SCALE):
        res = bending.bend(bending.BendingOptions(
            data=str(d / "beam.data"), out=str(tmp_path / f"ms{ms:g}"), summary=str(d / "beam.json"),
            deflection=0.3 * r.static_d_at_peak, mass_scale=ms, np=1,
            executable=str(driver), quiet=True))
        info = json.loads((tmp_path / f"ms{ms:g}" / "run.json").read_text())
        assert info["mass_scale"] == ms
        assert info["dt_run"] == pytest.approx(info["dt_real"] * np.sqrt(ms))
        assert res["quasi_static"] and not res["failed"]
        E[ms] = res["E_beam"]
    assert abs(E[mainjob.MASS_SCALE] / E[1.0] - 1) < 0.02


def test_mass_scale_appears_in_the_log(job):
    r, d = job
    log = (d / "dem" / "log.liggghts").read_text()
    m = re.search(r"^in\.4pb: density \(mass\) scaling x(\S+): time step (\S+) s \((\S+) s at the real",
                  log, re.M)
    assert m and float(m.group(1)) == r.mass_scale
    assert float(m.group(2)) == pytest.approx(float(m.group(3)) * np.sqrt(r.mass_scale), rel=1e-12)
    assert float(m.group(2)) == pytest.approx(r.dt, rel=1e-12)


def test_bad_mass_scale(tmp_path):
    with pytest.raises(ValueError, match="mass_scale"):
        bending.bend(bending.BendingOptions(data=str(ROOT / "tests" / "data" / "missing.data"),
                                           out=str(tmp_path), mass_scale=-1, span=1e-3))


def test_no_quasi_static_peak_while_the_supports_carry_nothing():
    """A start transient (the upper rollers push, the lower ones feel nothing yet) has no balanced peak: the
    'drag' (median F - F_lower) would be the whole load, so a point near the median must not pass as balanced."""
    from liggghts_bpm import bending
    F = np.linspace(0.0, 1e-4, 200)
    c = {"F": F, "Fsup": np.zeros_like(F)}
    assert bending.quasi_static_peak(c) == (None, None)
    # the same curve carried by the supports (a constant drag of 1 % of the peak): its maximum is the peak
    c = {"F": F, "Fsup": F - 1e-6}
    assert bending.quasi_static_peak(c)[0] == 199


def test_loading_plan_keeps_modulus_and_strength(job, tmp_path, driver):
    """The loading plan, the default (params.PLAN_SPEEDUP x faster until params.PLAN_SWITCH x the static path's
    first-break travel, slowing down over the last part of it, then Table 1's speed) on the same beam: the rollers
    travel exactly as the plan says (the deck's variable velocity against the closed form), in fewer steps, and E,
    the peak load and the strength stay close to the constant-speed run's."""
    r0, d0 = job
    r = mainjob.run(mainjob.FourPointOptions(out=str(tmp_path), scale=SCALE, np=1, dumps=5,
                                             executable=str(driver), quiet=True))
    plan = r.loading_plan
    assert plan["speedup"] == PLAN_SPEEDUP and plan["switch_step"] > 0
    assert r.broken_before_switch == 0       # every bond broke at Table 1's speed
    info = json.loads((tmp_path / "dem" / "run.json").read_text())
    c = read_curve(tmp_path / "dem" / "curve.txt", bending.COLS)
    c0 = read_curve(Path(d0) / "dem" / "curve.txt", bending.COLS)
    p = LoadingPlan(vload=plan["vload"], speedup=plan["speedup"], ramp_steps=plan["ramp_steps"],
                    switch_step=plan["switch_step"], decel_steps=plan["decel_steps"])
    assert plan["decel_steps"] > 0
    expected = np.array([p.travel(int(s), info["dt_run"]) for s in c["step"]])
    assert np.allclose(c["droll"], expected, rtol=1e-9, atol=0)
    assert r.failed and r.quasi_static and c["step"][-1] < c0["step"][-1]
    assert abs(r.E_eq6 / r0.E_eq6 - 1) < 0.03 and abs(r.E_zone / r0.E_zone - 1) < 0.03
    assert abs(r.F_max / r0.F_max - 1) < 0.02 and abs(r.strength / r0.strength - 1) < 0.02


def test_a_run_from_before_the_switch_option_resumes_with_its_switch(tmp_path):
    """A fourpoint.json written before --plan-switch and --timestep-safety existed resumes with the switch
    and the step it was run with (0.9, 1.2), not today's defaults; one that has them keeps them."""
    d = asdict(mainjob.FourPointOptions(out=str(tmp_path), speedup=4.0))
    d.pop("plan_switch"), d.pop("timestep_safety")
    (tmp_path / mainjob.OPTIONS_FILE).write_text(json.dumps(d))
    o = mainjob.resumed_options(mainjob.FourPointOptions(out=str(tmp_path)))
    assert o.plan_switch == 0.9 and o.speedup == 4.0 and o.resume
    assert o.timestep_safety == 1.2       # the step such runs were made with
    d["plan_switch"] = 0.6
    (tmp_path / mainjob.OPTIONS_FILE).write_text(json.dumps(d))
    assert mainjob.resumed_options(mainjob.FourPointOptions(out=str(tmp_path))).plan_switch == 0.6


def test_bonds_broken_before_the_plan_switch_are_not_quasi_static():
    """broken_before_switch counts the bonds broken at the last curve point before the plan's switch step: a hand-
    made curve whose first break comes one point before the switch counts it, one whose break comes at the switch
    counts none."""
    step = np.arange(1, 11) * 100.0
    broken = np.array([0, 0, 0, 0, 0, 0, 2, 3, 5, 9])
    c = {"step": step, "broken": broken}
    assert bending.broken_before_switch(c, {"planswitch": 701}) == 2     # points 100..700 before it
    assert bending.broken_before_switch(c, {"planswitch": 700}) == 0     # the break at the switch's point
    assert bending.broken_before_switch(c, {"planswitch": 50}) == 0      # no point before the switch
