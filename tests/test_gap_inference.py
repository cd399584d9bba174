"""The inference of the gap diagnosis on an analytic fake simulator (tests/gap_fake.py): independent of the physics.

The fake's effects have known shapes (linear trend, a copy of it, curvature, a uniform level), so the right
verdict, the fitted parameter and the absorbed effects are known in closed form.
"""
import dataclasses

import numpy as np
import pytest
from scipy import stats

import gap_fake as fake
from liggghts_bpm.gap import data, inference, report

SPEC = data.CampaignSpec(path=None)
CAL = [2]  # 0.655 is the third of the five compositions


@pytest.fixture(scope="module")
def run():
    sim, memo = fake.make_fake(), {}

    def diagnose(effects, seed, **kw):
        exp = fake.fake_experiment(effects, seed, **kw)
        tables = inference.collect_tables(exp, SPEC, sim, fake.INFOS, inference.SimulationRuns(memo))
        return exp, tables, inference.diagnose(exp, SPEC, tables, fake.INFOS, CAL, inference.Resampling(n_boot=100))
    return diagnose


def test_chi2_matches_explicit_covariance():
    """Sherman-Morrison chi2 of the calibrated residuals == r^T C^-1 r with C = diag + var(ln k) 11^T."""
    rng = np.random.default_rng(3)
    C, J = 5, 4
    y = rng.normal(size=C)
    s2 = rng.uniform(0.001, 0.01, C)
    m = rng.normal(size=(J, C))
    v = rng.uniform(0.0005, 0.002, (J, C))
    cal, pred = np.array([1, 3]), np.array([0, 2, 4])
    logk, vk, chi = inference.level_and_chi2(y, s2, m, v, cal, pred)
    for j in range(J):
        w = 1 / (s2[cal] + v[j, cal])
        lk = np.sum(w * (y[cal] - m[j, cal])) / w.sum()
        r = y[pred] - m[j, pred] - lk
        cov = np.diag(s2[pred] + v[j, pred]) + np.full((3, 3), 1 / w.sum())
        assert logk[j] == pytest.approx(lk)
        assert chi[j] == pytest.approx(r @ np.linalg.solve(cov, r))


def test_pair_change_is_the_product_or_the_series_law():
    """Closed forms: effects that scale E multiply; a compliance c in series gives E_app = E/(1 + c E), so with an
    effect that makes the network's E_X the pair's change is ln[E_X/(1 + c E_X)] - ln E_0; two compliances
    add. Either effect at its baseline value (change 0) gives the other exactly."""
    E0, EX, c1, c2 = 2.0, np.array([1.5, 2.0, 2.9]), 0.7, 0.2
    d_x = np.log(EX / E0)
    d_c1, d_c2 = -np.log1p(c1 * E0), -np.log1p(c2 * E0)
    truth = np.log(EX / (1 + c1 * EX)) - np.log(E0)
    assert inference.pair_change(d_x, d_c1, (False, True)) == pytest.approx(truth, rel=1e-12)
    assert inference.pair_change(d_c1, d_x, (True, False)) == pytest.approx(truth, rel=1e-12)
    assert inference.pair_change(d_c1, d_c2, (True, True)) == pytest.approx(-np.log1p((c1 + c2) * E0), rel=1e-12)
    assert inference.pair_change(d_x, d_c1, (False, False)) == pytest.approx(d_x + d_c1, rel=1e-12)
    for series in ((False, True), (True, False), (False, False)):
        assert inference.pair_change(d_x, 0.0 * d_x, series) == pytest.approx(d_x, abs=1e-14)
        assert inference.pair_change(0.0 * d_x, d_x, series) == pytest.approx(d_x, abs=1e-14)
    m, v = inference.combine_effects(np.log(EX), 0.02, np.log(E0) + d_c1, 0.01, np.log(E0), 0.04, (False, True))
    assert m == pytest.approx(np.log(E0) + truth, rel=1e-12) and v == pytest.approx(0.005)


def test_gap_test_is_calibrated_under_the_null():
    """Data drawn from the model with the stated covariance: the gap p-value is uniform (KS test)."""
    rng = np.random.default_rng(11)
    C = 5
    s2 = np.full(C, 0.03 ** 2)
    m = np.log(np.array([[4.0, 5.0, 6.0, 7.0, 8.0]]))
    v = np.full((1, C), 0.01 ** 2)
    y = m[0] + 0.4 + rng.standard_normal((4000, C)) * np.sqrt(s2 + v[0])
    _, _, chi = inference.level_and_chi2(y, s2, m, v, np.array([2]), np.array([0, 1, 3, 4]))
    p = stats.chi2.sf(chi[:, 0], 4)
    assert stats.kstest(p, "uniform").pvalue > 0.01
    assert 0.035 < np.mean(p < 0.05) < 0.065


def test_calibration_reproduces_the_calibration_composition(run):
    exp, tables, d = run([], 1, cv=0.0)
    base = d.per_composition["baseline"]
    assert base[2]["E_sim"] == pytest.approx(exp.compositions[2].E, rel=1e-12)
    # the experiment is 1.3 x the fake's mean: the level factor is ~1.3 (seed noise of 2 %/sqrt(3) at most)
    assert d.calibration["E_level_factor"] == pytest.approx(1.3, rel=0.05)


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_no_effect_twins_get_none(run, seed):
    _, _, d = run([], seed)
    assert d.verdict == "none" and d.effect is None
    assert not d.tests["gap"]["significant"]


def test_curvature_twin_is_named_with_its_parameter(run):
    _, _, d = run([("curve", 2.5)], 7)
    assert d.verdict == "curve" and d.candidates == ["curve"]
    row = next(r for r in d.ranking if r["effect"] == "curve")
    lo, hi = row["value_interval68"]  # profile-likelihood interval (delta chi2 = 1)
    assert lo < d.value < hi and hi - lo < 1.5
    assert abs(d.value - 2.5) < 3 * (hi - lo) / 2
    assert d.shape["label"] == "curvature in Cu"
    assert d.gap_after["E"]["rms"] < 0.3 * d.gap_before["E"]["rms"]
    row = next(r for r in d.ranking if r["effect"] == "curve")
    assert row["rank"] == 1 and row["significantly_better"]
    assert all(v == pytest.approx(2.5, abs=0.6) for v in row["heldout_values"])


def test_same_shape_effects_are_ambiguous_with_the_separating_measurement(run):
    _, _, d = run([("trend", 12.0)], 8)
    assert d.verdict == "ambiguous"
    assert set(d.candidates) == {"trend", "trend_twin"}
    assert d.shape["label"] == "linear trend in Cu"
    assert "second span" in d.next_measurement["summary"] and "strength" in d.next_measurement["summary"]
    fitted = {r["effect"]: r["value"] for r in d.ranking}
    assert fitted["trend"] == pytest.approx(12.0, abs=1.5)
    assert fitted["trend_twin"] == pytest.approx(6.0, abs=0.8)  # ln factor 2 p x
    # each candidate its own interval of the gap at its true magnitude; the first one's is gap_after's
    rows = {r["effect"]: r for r in d.ranking}
    assert rows[d.effect]["true_gap_ci68"] == d.gap_after["E"]["true_gap_ci68"]
    for name in d.candidates:
        lo, hi = rows[name]["true_gap_ci68"]
        assert 0.0 <= lo < hi and rows[name]["true_gap_std"] > 0.0


def test_uniform_effect_is_absorbed_not_chosen(run):
    _, _, d = run([("level", 0.5)], 9)
    assert d.verdict == "none"
    assert [a["effect"] for a in d.absorbed] == ["level"]
    assert "not identifiable from moduli alone" in d.absorbed[0]["reason"]
    row = next(r for r in d.ranking if r["effect"] == "level")
    assert not row["identifiable"] and not row["significantly_better"]


def test_gap_outside_the_library_is_not_forced_onto_an_effect(run):
    """A downward trend the library cannot make (trend grid is >= 0, curvature has the wrong shape)."""
    _, _, d = run([("trend", -10.0)], 10)
    assert d.tests["gap"]["significant"]
    assert d.verdict == "unexplained" and d.effect is None and d.effects == []
    assert any("no effect of the library" in n for n in d.notes)
    assert "the cause is outside the library" in report.verdict_sentence(dataclasses.asdict(d))
    # the baseline's own held-out residual is inconsistent with its band, and "none of these" outweighs it
    assert not d.adequacy["adequate"] and d.adequacy["p_value"] < 0.01
    assert d.weights["weights"]["none of these"] > d.weights["weights"]["baseline"]


def test_held_out_fit_does_not_see_the_left_out_composition():
    sim = fake.make_fake()
    exp = fake.fake_experiment([("curve", 2.0)], 12)
    comps = list(exp.compositions)
    tables = inference.collect_tables(exp, SPEC, sim, fake.INFOS)
    q = inference.quantities_from_experiment(exp, SPEC.calibrate)
    fam = inference.ModelFamily(tables.effects["curve"], q, np.array(CAL), np.array([0, 1, 3, 4]))
    _, values = fam.held_out()
    # corrupt the last composition's mean (same CV): its own held-out fit must not change, the others must
    import dataclasses
    comps[4] = dataclasses.replace(comps[4], E=comps[4].E * 1.5, E_std=comps[4].E_std * 1.5)
    exp2 = dataclasses.replace(exp, compositions=tuple(comps))
    q2 = inference.quantities_from_experiment(exp2, SPEC.calibrate)
    fam2 = inference.ModelFamily(tables.effects["curve"], q2, np.array(CAL), np.array([0, 1, 3, 4]))
    _, values2 = fam2.held_out()
    assert values2[3] == pytest.approx(values[3], rel=1e-6)
    assert all(abs(a - b) > 1e-3 for a, b in zip(values[:3], values2[:3]))


def test_two_effects_needed_when_one_leaves_a_residual(run):
    """Curvature and a trend at once: no single effect is adequate, the pair is, and the verdict names both
    (the trend as trend or its same-shape copy trend_twin)."""
    _, _, d = run([("curve", 2.0), ("trend", 15.0)], 13, cv=0.02)
    assert d.verdict == "two_effects" and d.effect is None
    assert "curve" in d.effects and len(set(d.effects) & {"trend", "trend_twin"}) == 1
    assert d.two_effects["needed"] and d.two_effects["better"] and d.adequacy["adequate"]
    singles = d.tests["adequacy_of_candidates"]                       # every single effect leaves a residual
    assert singles and not any(a["adequate"] for a in singles.values())
    assert max(d.weights["weights"], key=d.weights["weights"].get) == d.named_model
    assert d.named_model == "+".join(d.two_effects["pair"]) and d.named_model in d.per_composition
    assert d.explained["fraction_removed"] > 0.7


def test_residual_shape_labels():
    cu = np.array(fake.CUS)
    s2 = np.full(5, 1e-4)
    v0 = np.zeros(5)
    assert inference.residual_shape(cu, 0.3 + 0 * cu, s2, 0 * cu, v0)["label"] == "constant"
    assert inference.residual_shape(cu, 5 * (cu - 0.655), s2, 0 * cu, v0)["label"] == "linear trend in Cu"
    assert inference.residual_shape(cu, 300 * (cu - 0.655) ** 2, s2, 0 * cu, v0)["label"] == "curvature in Cu"


def test_curve_features_toe_and_nonlinearity():
    d = np.linspace(0, 1e-5, 50)
    lin = inference.curve_features(d, 2e4 * d)
    assert lin["toe"] == pytest.approx(0, abs=1e-9) and lin["secant_ratio"] == pytest.approx(1)
    toe = 2e-6  # a start-up toe: nothing carried until 2 um, then linear
    f = np.where(d > toe, 2e4 * (d - toe), 0.0)
    ft = inference.curve_features(d, f)
    d60 = toe + 0.6 * f.max() / 2e4
    assert ft["toe"] == pytest.approx(toe / d60, rel=0.02)
    soft = inference.curve_features(d, 2e4 * d * (1 - d / 2e-5))  # softening before the peak
    assert soft["secant_ratio"] < 0.95


@pytest.mark.parametrize("effects,expect", [([], False), ([("level", 0.5)], True)])
def test_curves_reveal_the_absorbed_effect_only_when_present(effects, expect):
    sim = fake.make_fake()
    exp = fake.fake_experiment(effects, 21, curves=True)
    tables = inference.collect_tables(exp, SPEC, sim, fake.INFOS)
    d = inference.diagnose(exp, SPEC, tables, fake.INFOS, CAL, inference.Resampling(n_boot=50))
    assert d.verdict == "none"  # never chosen from moduli
    cur, plot = inference.curve_evidence(exp, SPEC, sim, fake.INFOS, d, CAL)
    assert cur["mismatch"] is expect and len(plot) == 5
    assert cur["explaining"] == (["level"] if expect else [])
    level = next(a for a in d.absorbed if a["effect"] == "level")
    assert ("support it" in level["curve_evidence"]) is expect
    if expect:
        assert next(e for e in cur["evidence"] if e["effect"] == "level")["value"] == 0.5


def test_one_predicted_composition_is_never_fitted_in_sample():
    """Calibration + one other composition: the held-out fit has nothing to fit on, so no effect can beat the
    baseline held out (an in-sample fit would match the one point exactly)."""
    sim = fake.make_fake()
    exp = fake.fake_experiment([("curve", 3.0)], 5, cus=(0.62, 0.655))
    tables = inference.collect_tables(exp, SPEC, sim, fake.INFOS)
    d = inference.diagnose(exp, SPEC, tables, fake.INFOS, [1], inference.Resampling(n_boot=30))
    assert d.verdict == ("unexplained" if d.tests["gap"]["significant"] else "none") and d.effects == []
    for r in d.ranking:
        assert r["heldout_rms_E_after"] == pytest.approx(r["heldout_rms_E_before"], rel=1e-9)
    # nor is the gap then put outside the library: one predicted row cannot tell
    assert d.verdict == "unexplained"
    assert any("one predicted row" in n and "may still be in the library" in n for n in d.notes), d.notes
    text = report.verdict_sentence(dataclasses.asdict(d))
    assert "one predicted row" in text and "the cause is outside the library" not in text


def test_files_in_report_out(tmp_path):
    """diagnose_files on CSV + curve files (fake simulator): diagnosis.json keys, report with the verdict first."""
    import json
    from liggghts_bpm.gap.pipeline import DiagnoseOptions, diagnose_files
    fake.write_csv(fake.fake_experiment([("curve", 2.5)], 7, curves=True), tmp_path / "EXP.csv")
    d = diagnose_files(tmp_path / "EXP.csv", None, tmp_path / "out", DiagnoseOptions(simulate=fake.make_fake(),
                                                                                    infos=fake.INFOS))
    saved = json.loads((tmp_path / "out" / "diagnosis.json").read_text())
    for key in ("verdict", "effect", "parameter", "value", "candidates", "next_measurement", "ranking",
                "gap_before", "gap_after", "per_composition"):
        assert key in saved
    assert saved["verdict"] == d["verdict"] == "curve" and saved["parameter"] == "k_curve"
    assert set(saved["per_composition"]) >= {"baseline", "curve"}
    row = saved["per_composition"]["curve"][0]
    assert set(row) >= {"cu_vol_frac", "E_exp", "E_sim", "E_sim_std", "residual", "z"}
    md = (tmp_path / "out" / "report.md").read_text()
    assert md.splitlines()[2].startswith("**Verdict: curve**")
    for png in saved["figures"].values():
        assert (tmp_path / "out" / png).stat().st_size > 1000 and png in md
    assert "curves.png" in md  # curves given -> the curve comparison is drawn


N_NULL = 5000
NULL_LIMIT = int(stats.binom.ppf(0.999, N_NULL, inference.ALPHA))   # 73 of 5000


@pytest.mark.parametrize("seed", [101, 102])
def test_gap_rule_keeps_the_family_wise_error_under_the_null(seed):
    """'There is a gap' = omnibus chi2 at alpha/2 or an effect's LR test at alpha/(2 n): on 5000 experiments drawn
    from the calibrated baseline within its band (vectorised) it fires at most at the rate alpha. The test passes
    when at most 73 fire: probability 0.9992 if the true rate is alpha = 1 %, 0.0026 if it is 2 %."""
    sim = fake.make_fake()
    exp = fake.fake_experiment([], seed)
    tables = inference.collect_tables(exp, SPEC, sim, fake.INFOS)
    fa = inference.false_alarm_rate(exp, SPEC, tables, fake.INFOS, CAL, n=N_NULL, seed=seed)
    assert fa["n"] == N_NULL and fa["testable"] == ["trend", "trend_twin", "curve"]
    assert fa["fired"] <= NULL_LIMIT, fa


def test_variance_from_few_specimens_is_widened_to_a_predictive_variance():
    """A variance estimated with nu = dof + 4 degrees of freedom enters the band as nu/(nu - 2) times its
    shrunk value (Student-t predictive variance); equal estimates stay equal to the pooled value times it."""
    cv2 = np.array([0.0025, 0.0025, 0.0025])
    dof = np.array([2.0, 3.0, 4.0])
    out = inference.predictive_variance(cv2, dof)
    assert out == pytest.approx(0.0025 * (dof + 4) / (dof + 2))


def test_a_trend_too_weak_for_the_omnibus_test_is_found_by_its_effect(run):
    """A linear trend in ln E across the held-out compositions: the omnibus chi2 (4 dof) misses it at alpha/2, the
    trend effect's likelihood-ratio test (1 dof) does not -- the gap is found and named."""
    for seed in range(40, 60):
        exp, tables, d = run([("trend", 1.5)], seed, cv=0.04)
        g = d.tests["gap"]
        if not g["omnibus_significant"] and g["significant"]:
            assert g["by_effect_lr"] and d.verdict in ("trend", "ambiguous")
            assert "trend" in ([d.verdict] + d.candidates)
            return
    pytest.fail("no twin of the weak trend where only the effect's LR test finds the gap")


def test_effect_lr_p_value_is_calibrated_at_the_boundary():
    """An effect switched on from zero (p >= 0), data drawn from the baseline: the fitted value is the baseline
    about half of the time, and the boundary-mixture p-value of the LR test is uniform where it is < 1/2
    (P(p < 0.05) = 0.05), where the plain chi2_1 p-value would fire at half the rate."""
    rng = np.random.default_rng(5)
    cus = np.array(fake.CUS)
    C, S = len(cus), 3
    grid = np.array([0.0, 5.0, 10.0, 20.0])
    x = cus - fake.X0
    seed_factor = np.exp(0.01 * rng.standard_normal((1, C, S)))
    lnE = np.log(5e9) + 8 * x
    base_table = inference.ModelTable("baseline", np.array([0.0]), np.exp(lnE)[None, :, None] * seed_factor)
    eff_table = inference.ModelTable("trend", grid, np.exp(lnE[None, :] + grid[:, None] * x)[:, :, None]
                                     * seed_factor)
    s2 = np.full(C, 0.03 ** 2)
    cal, pred = np.array([2]), np.array([0, 1, 3, 4])
    m0, v0 = inference.Surrogate(base_table.grid, base_table.E)(np.array([0.0]))
    ps, at_zero = [], 0
    for _ in range(1500):
        y = m0[0] + 0.3 + rng.standard_normal(C) * np.sqrt(s2 + v0[0])
        q = [inference.Quantity("E", np.exp(y), y, s2, True)]
        base = inference.ModelFamily(base_table, q, cal, pred)
        fam = inference.ModelFamily(eff_table, q, cal, pred, baseline_value=0.0)
        f = fam.fit()
        at_zero += f.value < 1e-3
        ps.append(inference.lr_p_value(base.fit().deviance - f.deviance))
    ps = np.array(ps)
    assert 0.4 < at_zero / len(ps) < 0.6
    lo, hi = stats.binom.interval(0.999, len(ps), 0.05)
    assert lo <= np.sum(ps < 0.05) <= hi
    assert np.all(ps[ps < 0.5] >= 0) and np.mean(ps >= 0.5) == pytest.approx(at_zero / len(ps), abs=0.05)


def test_fit_is_not_drawn_to_a_wide_seed_band():
    """A weakly identified effect whose seed scatter grows with its parameter (as pores of growing size do):
    data drawn at p = 5. Minimising chi2 alone would run to the grid end, where the band is widest and every
    residual looks small; the deviance (chi2 + ln det of the band) fits near the truth."""
    rng = np.random.default_rng(7)
    cus = np.array(fake.CUS)
    C, S = len(cus), 3
    grid = np.array([0.0, 2.5, 5.0, 10.0, 20.0])
    x = cus - fake.X0
    z = rng.standard_normal((1, C, S))
    z = (z - z.mean(axis=2, keepdims=True)) / z.std(axis=2, ddof=1, keepdims=True)
    seed_cv = 0.01 + 0.01 * grid ** 1.5                       # 1 % at p = 0, 90 % at the grid end
    lnE = np.log(5e9) + 8 * x
    table = inference.ModelTable("widening", grid, np.exp(lnE[None, :] + 0.3 * grid[:, None] * x)[:, :, None]
                                 * np.exp(seed_cv[:, None, None] * z))
    s2 = np.full(C, 0.03 ** 2)
    cal, pred = np.array([2]), np.array([0, 1, 3, 4])
    m, v = inference.Surrogate(table.grid, table.E)(np.array([5.0]))
    fitted, chi2_only = [], []
    for _ in range(300):
        y = m[0] + 0.3 + rng.standard_normal(C) * np.sqrt(s2 + v[0])
        fam = inference.ModelFamily(table, [inference.Quantity("E", np.exp(y), y, s2, True)], cal, pred,
                                    baseline_value=0.0)
        fitted.append(fam.fit().value)
        chi2_only.append(fam.P[np.argmin(fam.chi2_all(deviance=False))])
    fitted, chi2_only = np.array(fitted), np.array(chi2_only)
    assert np.mean(chi2_only == grid[-1]) > 0.5              # the failure this guards against
    assert 3.5 < np.median(fitted) < 6.5
    assert np.mean(fitted > 10.0) < 0.05


def _bending_effect():
    """An effect that tilts and bends E(Cu): ln E = ln E0 + 8 x + p (6 x + 300 x^2), x = Cu - X0, p on 0..4, three
    seeds 0.4 % apart; 3 % specimen scatter, calibrated at the middle row. Returns (table, s2, cal, pred, ln E0 row)."""
    x = np.array(fake.CUS) - fake.X0
    grid = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    lnE = np.log(5e9) + 8 * x
    shape = 6.0 * x + 300.0 * x ** 2
    table = inference.ModelTable("bend", grid, np.exp(lnE[None, :, None] + grid[:, None, None] * shape[None, :, None]
                                                      + 0.004 * np.array([-1.0, 0.0, 1.0])[None, None, :]))
    return table, np.full(len(x), 0.03 ** 2), np.array([2]), np.array([0, 1, 3, 4]), lnE


def test_gap_after_at_the_fit_is_nearer_the_true_gap_than_leave_one_out():
    """The gap left once an effect is added is the RMS error at its TRUE magnitude. Estimated with the parameter
    fitted to the predicted rows, its error is second order in the parameter's error and optimistic; leaving each
    row out of the fit makes it first order and pessimistic. Data drawn at p = 2 of an effect that tilts and bends
    E(Cu): the two bracket the truth on average, and the fitted one is the nearer."""
    rng = np.random.default_rng(5)
    table, s2, cal, pred, lnE = _bending_effect()
    C = len(s2)
    y0 = lnE + 0.3
    fam = inference.ModelFamily(table, [inference.Quantity("E", np.exp(y0), y0, s2, True)], cal, pred,
                                baseline_value=0.0)
    m, v = inference.Surrogate(table.grid, table.E)(np.array([2.0]))
    ys = m[0] + 0.3 + rng.standard_normal((3000, C)) * np.sqrt(s2 + v[0])
    logk, _, _ = inference.level_and_chi2(ys, s2, m, v, cal, pred)
    true = inference.rms(np.exp(m[0, pred] + logk - ys[:, pred]) - 1.0)
    at_fit = inference.rms(fam.at_fit({"E": ys})["E"])
    loco = inference.rms(fam.held_out({"E": ys})[0]["E"][0])
    assert np.mean(at_fit) < np.mean(true) < np.mean(loco)
    assert np.median(np.abs(at_fit - true)) < 0.6 * np.median(np.abs(loco - true))
    # the observed-data path (refined fit) is the replicated path's up to the dense grid's spacing
    q1 = inference.Quantity("E", np.exp(ys[0]), ys[0], s2, True)
    fam1 = inference.ModelFamily(table, [q1], cal, pred, baseline_value=0.0)
    assert inference.rms(fam1.at_fit()["E"]) == pytest.approx(at_fit[0], abs=2e-3)


def test_interval_of_the_true_gap_covers_it():
    """The interval of the gap at the effect's true magnitude (gap_after's true_gap_ci68, and each candidate's of an
    ambiguous verdict): the true gap lies inside it about 68 % of the time (a little more: the error's spread is
    taken at the fitted value). 600 experiments drawn at p = 2 of an effect that tilts and bends E(Cu), each with
    its own parametric bootstrap from its own fit."""
    rng = np.random.default_rng(2)
    table, s2, cal, pred, lnE = _bending_effect()
    C = len(s2)
    m, v = inference.Surrogate(table.grid, table.E)(np.array([2.0]))
    n, inside = 600, 0
    for _ in range(n):
        y = m[0] + 0.3 + rng.standard_normal(C) * np.sqrt(s2 + v[0])
        fam = inference.ModelFamily(table, [inference.Quantity("E", np.exp(y), y, s2, True)], cal, pred,
                                    baseline_value=0.0)
        ci = inference.candidate_true_gap(fam, fam.fit(), fam.quantities, 300, rng)["true_gap_ci68"]
        lkt, _, _ = inference.level_and_chi2(y, s2, m, v, cal, pred)
        true = inference.rms(np.exp(m[0, pred] + lkt[0] - y[pred]) - 1.0)
        inside += ci[0] <= true <= ci[1]
    assert 0.62 < inside / n < 0.82


def test_band_report_with_more_seeds_or_a_larger_beam(run):
    """The band report at the campaign's own seeds and specimens is the rows' own band (the calibrated level's
    variance computed independently); a beam lambda x larger in every dimension divides the seed variance by
    lambda^3 (volume^-1), so it sits where lambda^3 x the seeds would: 1.5x (3.375) between 10 and 20 seeds
    from 3, 2x (8) below 20."""
    _, tables, d = run([("curve", 2.5)], 3)
    b = d.band
    assert b["seeds"] == len(tables.seeds) == 3 and b["seed_variance_volume_exponent"] == 1.0
    own = np.mean([r["total_sd"] for r in b["rows"] if r["role"] == "predicted"])
    by = {(o["seeds"], o["specimens_factor"]): o["band_sd_mean"] for o in b["by_campaign"]}
    assert by[(3, 1)] == pytest.approx(own, rel=1e-9)
    beam = {o["beam_factor"]: o["band_sd_mean"] for o in b["by_beam"]}
    assert by[(10, 1)] > beam[1.5] > by[(20, 1)] > beam[2.0]
    assert all(o["particles_factor"] == pytest.approx(o["beam_factor"] ** 3) for o in b["by_beam"])

def test_seed_correlation_across_rows_is_measured():
    """A common seed factor (every row's packing alike) gives a pooled correlation near 1 and is flagged;
    independent seeds are consistent with independence, and none of it enters the band."""
    rng = np.random.default_rng(4)
    common = rng.standard_normal(20)
    shared = 0.05 * common[None, :] + 0.005 * rng.standard_normal((5, 20))
    c = inference.seed_correlation(shared)
    assert c["rho"] > 0.9 and not c["consistent_with_independent"]
    assert c["rho_in_covariance"] == pytest.approx(c["rho"] - c["null_interval"][1])
    assert c["rho_in_covariance"] > 0.6
    indep = 0.05 * rng.standard_normal((5, 20))
    c = inference.seed_correlation(indep)
    assert abs(c["rho"]) < 2 * c["resolution"] and c["consistent_with_independent"]
    assert c["rho_in_covariance"] == 0.0


def test_independent_seeds_rarely_put_a_correlation_into_the_band():
    """Seeds independent across rows: the permutation null holds the pooled correlation's spread (its standard
    deviation is about 1/sqrt((S - 1) C (C - 1)/2), the closed form for independent pairs), and a correlation
    enters the band in about SEED_RHO_LEVEL of such campaigns, half of them narrowing it."""
    rng = np.random.default_rng(11)
    for C, S in ((5, 3), (5, 10), (7, 4)):
        draws = [inference.seed_correlation(rng.standard_normal((C, S))) for _ in range(800)]
        rho = np.array([d["rho"] for d in draws])
        assert abs(rho.std() * np.sqrt((S - 1) * C * (C - 1) / 2) - 1.0) < 0.1
        assert abs(draws[0]["resolution"] / rho.std() - 1.0) < 0.1
        used = np.array([d["rho_in_covariance"] for d in draws])
        assert np.mean(used != 0.0) < 2.5 * inference.SEED_RHO_LEVEL
        assert np.mean(used > 0.0) < 1.5 * inference.SEED_RHO_LEVEL


def test_shared_seed_scatter_narrows_the_calibrated_band_to_what_it_is():
    """Seeds that share a factor across rows (rho = 0.8): the calibrated held-out residual
    ln E_h - ln E_cal - (m_h - m_cal) has variance s2_h + s2_cal + (1 - rho)(v_h + v_cal) (the shared part cancels).
    With the true rho in the band its z-scores have unit variance (up to the band's nu/(nu - 2) inflation); with
    rho estimated from the seeds (a lower bound: soft-thresholded) the band is wider, never narrower, and still
    closer to the truth than seeds treated as independent (z variance about 1 - rho)."""
    rng = np.random.default_rng(5)
    C, S, rho, sd_seed, s2 = 5, 20, 0.8, 0.05, 1e-6
    cal, pred = np.array([2]), np.array([0, 1, 3, 4])
    truth = np.log(5e9) + 8 * (np.array(fake.CUS) - 0.655)
    z = {"true": [], "estimated": [], "independent": []}
    used = []
    for _ in range(300):
        dev = sd_seed * (np.sqrt(rho) * rng.standard_normal(S)[None, :]
                         + np.sqrt(1 - rho) * rng.standard_normal((C, S)))
        table = inference.ModelTable(name="baseline", grid=np.array([0.0]), E=np.exp(truth[None, :, None] + dev[None]))
        y = truth + np.sqrt(s2) * rng.standard_normal(C)
        q = [inference.Quantity("E", np.exp(y), y, np.full(C, s2), True)]
        est = inference.seed_rho(table)
        used.append(est["E"])
        for kind, sr in (("true", {"E": rho}), ("estimated", est), ("independent", None)):
            fam = inference.ModelFamily(table, q, cal, pred, seed_rho=sr)
            z[kind].append(fam.held_out()[0]["E"][1])
    var = {k: float(np.var(np.concatenate(v))) for k, v in z.items()}
    assert 0 < np.median(used) < rho
    assert 0.8 < var["true"] < 1.05, var
    assert 2 * var["independent"] < var["estimated"] < var["true"], var
    assert var["independent"] < 0.3, var


def test_simulators_say_what_they_support():
    """The pipeline asks a simulator what it does beyond E (its `supports`), never tries and catches: the real
    simulator gives curves, per-bond forces and other tests; the fake curves and other tests; a bare function
    nothing."""
    from liggghts_bpm.gap import simulate
    assert all(inference.supports(simulate.simulate, f) for f in ("curve", "bonds", "measurement"))
    sim = fake.make_fake()
    assert inference.supports(sim, "measurement") and inference.supports(sim, "curve")
    assert not inference.supports(sim, "bonds")
    assert not inference.supports(lambda *a, **k: None, "measurement")


def test_an_effect_that_only_tilts_E_is_not_confirmed_against_an_outside_trend():
    """With `trend` alone in the library (its rival trend_twin left out), a trend twin is still not named alone:
    its signature, ln E tilted linearly in Cu, is what the mechanism-free rival gives, so the data cannot tell it
    from an effect outside the library (ambiguous, the rival not separated). `curve` has a shape no tilt makes:
    named alone, the rival separated. An outside softening is unexplained, and the report gives the tilt's sign."""
    from liggghts_bpm.gap import report
    sim = fake.make_fake()
    lib = {k: fake.INFOS[k] for k in ("trend", "curve")}

    def diag(effects, seed):
        exp = fake.fake_experiment(effects, seed)
        tables = inference.collect_tables(exp, SPEC, sim, lib)
        return inference.diagnose(exp, SPEC, tables, lib, CAL, inference.Resampling(n_boot=100))
    d = diag([("trend", 15.0)], 8)
    assert d.verdict == "ambiguous" and d.candidates == ["trend"] and d.effect == "trend"
    assert d.outside_rival["separated"] is False and d.outside_rival["bayes_factor"] < 10
    assert d.outside_rival["slope_per_unit_cu"] == pytest.approx(15.0, abs=3.0)    # the twin's own tilt
    assert inference.TREND_RIVAL in d.weights["weights"]
    text = report.verdict_sentence(dataclasses.asdict(d))
    assert "outside the library" in text and "do not confirm the mechanism of trend" in text
    c = diag([("curve", 3.0)], 8)
    assert c.verdict == "curve" and c.outside_rival["separated"] is True
    s = diag([("softening", 15.0)], 8)
    assert s.verdict == "unexplained" and s.outside_rival["slope_per_unit_cu"] < -5
    assert "slower with Cu" in report.verdict_sentence(dataclasses.asdict(s))


def test_an_adequate_effect_beaten_by_the_outside_trend_is_partial():
    """trend_twin simulated only up to 5 (a tilt of 10 per unit Cu) against data tilted by 14: at its grid end it
    closes most of the gap and its residual passes the adequacy test at this scatter, but the mechanism-free trend
    describes the data better, separated the other way round (bootstrap under trend_twin, Bayes factor >= 10 for
    the trend): partial, trend_twin named as at most part of the answer."""
    from liggghts_bpm.gap import evidence, report
    sim = fake.make_fake()
    lib = {"trend_twin": dataclasses.replace(fake.INFOS["trend_twin"], grid=(0.0, 2.5, 5.0))}
    exp = fake.fake_experiment([("trend", 14.0)], 5, cv=0.08)
    tables = inference.collect_tables(exp, SPEC, sim, lib)
    d = inference.diagnose(exp, SPEC, tables, lib, CAL, inference.Resampling(n_boot=200))
    o = d.outside_rival
    assert d.adequacy["adequate"] and o["trend_better"] and o["bayes_factor"] < 0.1 and o["p_value_trend_better"] < 0.05
    assert d.verdict == "partial" and d.effects == ["trend_twin"]
    # the same tests without the outside rival's verdict would have named it alone
    assert evidence.decide(True, ["trend_twin"], ["trend_twin"], d.adequacy, None) == ("trend_twin", ["trend_twin"])
    assert "describes the data better" in report.verdict_sentence(dataclasses.asdict(d))


def test_a_grid_value_the_simulator_cannot_make_leaves_the_grid():
    """A simulation that fails (RuntimeError or ValueError, e.g. a network the rollers cannot load) takes its value
    out of that effect's grid, named in the notes, and the diagnosis still finds the effect on the values left; a
    failed baseline is an error naming the row and seed."""
    good = fake.make_fake()

    def simulate(request, campaign, **kw):
        if request.effect == "curve" and request.value == 4.0 and request.cu_vol_frac > 0.68:
            raise RuntimeError("the rollers carry no load")
        return good(request, campaign, **kw)
    exp = fake.fake_experiment([("curve", 2.0)], seed=4)
    tables = inference.collect_tables(exp, SPEC, simulate, fake.INFOS)
    assert list(tables.effects["curve"].grid) == [0.0, 1.0, 2.0]
    assert list(tables.effects["trend"].grid) == list(fake.INFOS["trend"].grid)
    assert any("curve = 4" in n and "0, 1, 2" in n for n in tables.notes), tables.notes
    d = inference.diagnose(exp, SPEC, tables, fake.INFOS, CAL, inference.Resampling(n_boot=50))
    assert d.verdict == "curve" and any("curve = 4" in n for n in d.notes)
    assert d.ranking[0]["value"] == pytest.approx(2.0, abs=0.5)

    def no_baseline(request, campaign, **kw):
        if request.effect is None and request.seed == 2 and request.cu_vol_frac == 0.64:
            raise ValueError("3 bonds have L0 <= 0")
        return good(request, campaign, **kw)
    with pytest.raises(inference.SimulationError, match=r"baseline simulation of 64 vol.% Cu .* seed 2 failed: 3 bonds"):
        inference.collect_tables(exp, SPEC, no_baseline, fake.INFOS)


def test_a_pair_answers_for_the_trend_only_when_separated_from_it():
    """The verdict rule (evidence.decide) when the trend beats an adequate best single effect: two_effects if a
    pair is significantly better than that effect, adequate and separated from the trend; partial otherwise."""
    from liggghts_bpm.gap import evidence
    ok, bad = {"adequate": True}, {"adequate": False}
    pair = dict(pair=["a", "b"], better=True, adequacy=ok, outside_separated=True)
    args = (True, ["a", "b"], ["a"], ok)
    assert evidence.decide(*args, pair, outside_better=True) == ("two_effects", ["a", "b"])
    assert evidence.decide(*args, dict(pair, outside_separated=False), outside_better=True) == ("partial", ["a"])
    assert evidence.decide(*args, dict(pair, adequacy=bad), outside_better=True) == ("partial", ["a"])
    assert evidence.decide(*args, dict(pair, better=False), outside_better=True) == ("partial", ["a"])
    assert evidence.decide(*args, None, outside_better=True) == ("partial", ["a"])
    # without the trend's verdict the adequate single effect stands, whatever the pair
    assert evidence.decide(*args, pair) == ("a", ["a"])


def test_a_none_verdict_says_which_effect_the_data_lean_towards(run):
    """Below significance the verdict stays `none`, but a curvature the data favour (its own LR p < alpha, not
    below the family's alpha/(2n); weight above the baseline's) is reported as a leaning with the measurement
    that would show it, and never another effect; no-effect experiments lean nowhere."""
    leaned = []
    for k, seed in ((0.4, 1), (0.6, 1), (0.6, 2), (1.0, 2), (1.0, 3)):
        _, _, d = run([("curve", k)], seed)
        if d.verdict != "none" or d.leaning is None:
            continue
        lean = d.leaning
        assert lean["effect"] == "curve"
        assert lean["p_needed"] <= lean["p_value"] < inference.ALPHA and lean["weight"] > lean["baseline_weight"]
        assert d.next_measurement["versus_baseline"] and d.next_measurement["candidates"] == ["curve"]
        text = report.verdict_sentence(dataclasses.asdict(d))
        assert "lean towards curve" in text and "a hint, not a finding" in text
        leaned.append((k, seed))
    assert len(leaned) >= 2
    for seed in range(1, 11):
        _, _, d = run([], seed)
        assert d.verdict == "none" and d.leaning is None and d.next_measurement is None


def test_a_pair_with_one_effect_at_its_baseline_value_is_the_other_effect():
    """Two effects combined from their single-effect simulations: with one of them at its baseline value the pair
    is the other effect exactly -- its mean, its seed band and so its deviance at every value. Here one effect
    narrows the seeds' scatter (as machine compliance does: E_app = E/(1 + C k) compresses differences of E), so
    a pair whose band were a mix of its members' would fit better than its one working member."""
    exp = fake.fake_experiment([], 4)
    cu = np.array([c.cu_vol_frac for c in exp.compositions])
    rng = np.random.default_rng(8)
    seeds = 1.0 + 0.05 * rng.standard_normal((1, len(cu), 3))
    e0 = 5e9 * np.exp(8.0 * (cu - 0.655))[None, :, None] * seeds                  # (1, C, S)
    squeeze = np.array([0.0, 0.5, 1.0])                                            # scatter x (1 - 0.9 p)
    mean0 = e0.mean(axis=2, keepdims=True)
    e_sq = np.concatenate([mean0 * (e0 / mean0) ** (1.0 - 0.9 * p) * (1.0 - 0.2 * p) for p in squeeze])
    slopes = np.array([0.0, 10.0, 20.0])
    e_tr = np.concatenate([e0 * np.exp(k * (cu - 0.655))[None, :, None] for k in slopes])
    quantities = [q for q in inference.quantities_from_experiment(exp, SPEC.calibrate) if q.name == "E"]
    pred = [i for i in range(len(cu)) if i not in CAL]
    base = inference.ModelFamily(inference.ModelTable("baseline", np.array([0.0]), e0), quantities, CAL, pred)
    a = inference.ModelFamily(inference.ModelTable("trend", slopes, e_tr), quantities, CAL, pred, baseline_value=0.0)
    b = inference.ModelFamily(inference.ModelTable("squeeze", squeeze, e_sq), quantities, CAL, pred,
                              baseline_value=0.0)
    assert b.MV["E"][1][-1].max() < 0.05 * base.MV["E"][1][0].min()             # the scatter narrowed 10x
    pair = inference.ModelFamily(None, quantities, CAL, pred, combine=("trend+squeeze", a, b, base))
    at_base = np.flatnonzero(pair.P[:, 0] == 0.0)                                 # trend at 0, squeeze over its grid
    assert len(at_base) == len(b.P)
    m, v = pair.MV["E"]
    mb, vb = b.MV["E"]
    assert np.allclose(m[at_base], mb, rtol=0, atol=1e-12) and np.allclose(v[at_base], vb, rtol=1e-10)
    assert np.allclose(pair.chi2_all()[at_base], b.chi2_all(), rtol=1e-10)
    at_base = np.flatnonzero(pair.P[:, 1] == 0.0)                                 # and the other way round
    assert np.allclose(pair.MV["E"][1][at_base], a.MV["E"][1], rtol=1e-10)


@pytest.mark.parametrize("better, adequate, separated, verdict", [
    ([], None, True, "two_effects"),
    ([], None, False, "unexplained"),
    (["curve"], False, True, "two_effects"),
    (["curve"], False, False, "partial"),
])
def test_a_pair_is_named_only_when_separated_from_the_trend(better, adequate, separated, verdict):
    """Whether or not a single effect is adequate, a pair that fits is named only when the data separate it from
    the trend outside the library, as a named single effect must be; else nothing (no single effect better) or
    the best single effect as partial."""
    pair = dict(pair=["curve", "trend"], better=True, adequacy=dict(adequate=True), outside_separated=separated)
    adequacy_best = None if adequate is None else dict(adequate=adequate)
    got, named = inference.ev.decide(True, better, better[:1], adequacy_best, pair)
    assert got == verdict
    assert named == (["curve", "trend"] if verdict == "two_effects" else better[:1])
