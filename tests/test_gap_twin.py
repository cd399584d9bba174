"""Twins of the gap diagnosis: the EXP.csv format, blindness (nothing names the effect), scatter and
level as documented, determinism; the shipped set in tests/data/gap/ with its answers file."""
import csv
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from liggghts_bpm.gap import effects as fx
from liggghts_bpm.gap import simulate as sim
from liggghts_bpm.gap.protocol import SimRequest
from liggghts_bpm.gap import twin

DATA = Path(__file__).resolve().parent / "data"
HEADER = ["cu_vol_frac", "porosity", "E_GPa", "E_std_GPa", "n", "strength_MPa", "strength_std_MPa", "curve_file"]
TINY = sim.Campaign(seeds=[1], scale=(0.2, 0.35, 0.4))


def read_csv(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], [dict(zip(rows[0], r)) for r in rows[1:]]


def check_twin_csv(path, effect):
    header, rows = read_csv(path)
    assert header == HEADER
    text = Path(path).read_text().lower()
    assert not any(name in text for name in fx.EFFECTS)              # blind: no effect named
    assert [float(r["cu_vol_frac"]) for r in rows] == list(twin.TWIN_COMPOSITIONS)
    for r in rows:
        n, E, s = int(r["n"]), float(r["E_GPa"]), float(r["E_std_GPa"])
        assert 3 <= n <= 5 and E > 0 and 0 < s < 0.25 * E
        S, s_S = float(r["strength_MPa"]), float(r["strength_std_MPa"])
        assert S > 0 and 0 < s_S < 0.5 * S
        por = float(r["porosity"])
        if effect == "pores":
            assert twin.PORE_POROSITY_RANGE[0] <= por <= twin.PORE_POROSITY_RANGE[1]
        else:
            assert por == 0.05
        d, F = np.loadtxt(Path(path).parent / r["curve_file"], delimiter=",", skiprows=1, unpack=True)
        assert open(Path(path).parent / r["curve_file"]).readline().strip() == "deflection_m,force_N"
        assert d[0] == 0 and np.all(np.diff(d) > 0) and F[-1] > 0 and np.all(np.diff(F) > 0)
    return rows


def test_shipped_twins_and_answers():
    answers = json.loads((DATA / "gap_answers.json").read_text())
    effects = {a["effect"] for a in answers.values()}
    assert set(fx.EFFECTS) <= effects and None in effects
    assert sum(a["effect"] is None for a in answers.values()) >= 2
    for name, a in answers.items():
        rows = check_twin_csv(DATA / "gap" / a["csv"], a["effect"])
        assert 0.3 <= a["level"] <= 3.0
        for r, t in zip(rows, a["compositions"]):
            # the twin's mean is the level times its packings' mean, up to the specimen factors (lognormal,
            # log-std specimen_sigma: the mean of n within ~4 sigma/sqrt(n))
            s_spec = t["specimen_sigma"]         # this composition's specimen factor (tops up its packing CV)
            se = s_spec / np.sqrt(int(r["n"]))
            assert abs(np.log(float(r["E_GPa"]) / t["E_true_GPa"])) < 4 * se + 0.5 * s_spec ** 2
            assert t["E_true_GPa"] == pytest.approx(t["E_model_GPa"] * a["level"])
            se_s = a["strength_specimen_sigma"] / np.sqrt(int(r["n"]))
            assert abs(np.log(float(r["strength_MPa"]) / t["strength_true_MPa"])) < 4 * se_s + \
                0.5 * a["strength_specimen_sigma"] ** 2
        # the scatter each twin was made with: per composition its packings' CV topped up by the specimen
        # factor (log-std specimen_sigma), so the pooled variance of the n - 1 degrees of freedom follows
        # chi2(dof)/dof about the pooled expected CV^2 (two-sided 99.9 %)
        dof = np.array([int(r["n"]) - 1 for r in rows])
        measured = np.array([(float(r["E_std_GPa"]) / float(r["E_GPa"])) ** 2 for r in rows])
        expected = np.array([t["packing_cv"] ** 2 + t["specimen_sigma"] ** 2 for t in a["compositions"]])
        ratio = (dof * measured).sum() / (dof * expected).sum()
        lo, hi = stats.chi2.ppf([0.0005, 0.9995], dof.sum()) / dof.sum()
        assert lo < ratio < hi, (name, ratio, lo, hi)
        target = np.sqrt(np.maximum(a["total_cv_target"] ** 2, [t["packing_cv"] ** 2 + 0.01 ** 2
                                                                   for t in a["compositions"]]))
        assert np.allclose(np.sqrt(expected), target, rtol=1e-9)      # the top-up reaches the twin's own target


def test_a_shipped_twin_is_regenerated_byte_for_byte(tmp_path):
    """The shipped no-effect twin (twin_02: seed 12, the benchmark's packing set 101) made again by today's code:
    every file equal to the byte, so the shipped answers describe what the generator makes."""
    answers = json.loads((DATA / "gap_answers.json").read_text())
    a = answers["twin_02"]
    name, effect, mag, seed, packing = next(t for t in twin.SHIPPED if t[0] == "twin_02")
    assert effect is None and a["effect"] is None and a["seed"] == seed
    twin.make_twin(sim.Campaign(), effect, mag, seed, tmp_path / "EXP.csv",
                   twin.TwinOptions(cache_dir=tmp_path / "cache", packing_seed=packing))
    shipped = sorted((DATA / "gap" / "twin_02").iterdir())
    assert len(shipped) == 6
    for f in shipped:
        assert (tmp_path / f.name).read_bytes() == f.read_bytes(), f.name


def test_make_twin_format_determinism_and_seed(tmp_path):
    comps = (0.62, 0.69)
    a1 = twin.make_twin(TINY, "compliance", 6e-5, 3, tmp_path / "a" / "EXP.csv", twin.TwinOptions(compositions=comps))
    a2 = twin.make_twin(TINY, "compliance", 6e-5, 3, tmp_path / "b" / "EXP.csv", twin.TwinOptions(compositions=comps))
    assert (tmp_path / "a" / "EXP.csv").read_text() == (tmp_path / "b" / "EXP.csv").read_text()
    assert a1["level"] == a2["level"] and 0.3 <= a1["level"] <= 3.0
    assert all(s >= 1000 for s in a1["packing_seeds"])          # never the diagnosis's own packings
    b = twin.make_twin(TINY, "none", None, 4, tmp_path / "c" / "EXP.csv", twin.TwinOptions(compositions=comps))
    assert b["effect"] is None and b["level"] != a1["level"]
    header, rows = read_csv(tmp_path / "a" / "EXP.csv")
    assert header == HEADER and len(rows) == 2
    # the curve is the machine's: compliance included (its slope gives the twin's modulus scale)
    d, F = np.loadtxt(tmp_path / "a" / rows[0]["curve_file"], delimiter=",", skiprows=1, unpack=True)
    p = sim.simulate(SimRequest(0.62, 0.05, "compliance", 6e-5, a1["packing_seeds"][0]),
                     twin.dataclasses.replace(TINY, seeds=a1["packing_seeds"]), want_curve=True)
    assert np.allclose(d, p.curve[0], rtol=1e-6)


def test_make_twin_rejects_unknown_effect(tmp_path):
    with pytest.raises(ValueError, match="unknown effect"):
        twin.make_twin(TINY, "gravity", 1.0, 1, tmp_path / "EXP.csv")
