"""`gap benchmark` as a pipeline: twins of every library effect at two magnitudes, of effects outside the library,
of two library effects at once, and no-effect twins, each diagnosed blind from its files, scored and tabulated -- on
the analytic fake simulator (tests/gap_fake.py), whose right answers are known in closed form, so the plan, the
blindness, the scoring and the confusion table are tested in seconds. (The real simulator's benchmark is
bench/results_gap.md: it takes about an hour.)"""
import json

import gap_fake as fake
import numpy as np
import pytest
from scipy import stats

from liggghts_bpm.gap import benchmark, data, inference


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    res = benchmark.run_benchmark(out, benchmark.BenchmarkOptions(
        quiet=True, simulate=fake.make_fake(), infos=fake.INFOS, make_twin=fake.make_twin,
        campaign_json={"calibrate": ["E_b"]}, draws=1))
    return out, res


def test_plan_covers_library_outside_pairs_and_no_effect_twins():
    one = benchmark.plan(fake.INFOS, outside=fake.OUTSIDE, pairs=fake.PAIRS, draws=1)
    twins = benchmark.plan(fake.INFOS, outside=fake.OUTSIDE, pairs=fake.PAIRS, draws=2)
    for name, info in fake.INFOS.items():
        assert sorted(m for _, e, m, _, _ in twins if e == name) == sorted(info.twin_magnitudes * 2)
    for name, mags in fake.OUTSIDE.items():
        assert sorted(m for _, e, m, _, _ in twins if e == name) == sorted(mags * 2)
    assert [e for _, e, *_ in twins if e and "+" in e] == ["curve+trend"] * 2
    assert sum(e is None for _, e, _, _, _ in twins) >= 4
    assert len({s for *_, s, _ in twins}) == len(twins)                  # every twin its own scatter seed
    assert len({label for label, *_ in twins}) == len(twins)
    first = {label: t for label, *t in twins}
    assert all(first[label] == t for label, *t in one)                 # the first draw does not move
    # a twin drawn again has packings of its own (else its draws would share one packing draw)
    packings = {label: p for label, *_, p in twins if label.endswith("_d2")}
    assert packings and all(p != first[label.removesuffix("_d2")][-1] for label, p in packings.items())
    assert not set(packings.values()) & {p for *_, p in one}
    quick = benchmark.plan(fake.INFOS, quick=True)
    assert len(quick) < len(one) and any(e is None for _, e, *_ in quick)


def _diag(verdict, effects=(), candidates=(), absorbed=()):
    return dict(verdict=verdict, effects=list(effects), candidates=list(candidates),
                absorbed=[dict(effect=a) for a in absorbed])


@pytest.mark.parametrize("effect,diag,signal,ok", [
    # a uniform effect is right only as none: another name is wrong even though the effect is listed as absorbed
    ("level", _diag("none", absorbed=["level"]), 0.1, True),
    ("level", _diag("curve", ["curve"], absorbed=["level"]), 0.1, False),
    ("level", _diag("ambiguous", candidates=["trend", "trend_twin"], absorbed=["level"]), 0.1, False),
    ("level", _diag("unexplained", absorbed=["level"]), 0.1, False),
    # an identifiable effect: the effect, or ambiguous with it among the candidates
    ("curve", _diag("curve", ["curve"]), 8.0, True),
    ("curve", _diag("partial", ["curve"]), 8.0, False),
    ("trend", _diag("ambiguous", candidates=["trend", "trend_twin"]), 8.0, True),
    ("trend", _diag("curve", ["curve"]), 8.0, False),
    # a weak one: none / unexplained or the effect put forward; another name is wrong
    ("curve", _diag("none"), 1.0, True),
    ("curve", _diag("trend", ["trend"]), 1.0, False),
    # outside the library: unexplained or partial; a confident name is wrong
    ("softening", _diag("unexplained"), 9.0, True),
    ("softening", _diag("partial", ["trend"]), 9.0, True),
    ("softening", _diag("trend", ["trend"]), 9.0, False),
    ("softening", _diag("ambiguous", candidates=["trend", "trend_twin"]), 9.0, False),
    ("softening", _diag("none"), 9.0, False),
    ("softening", _diag("none"), 1.0, True),
    # two effects: the pair, or partial naming one of them; a single name is incomplete
    ("curve+trend", _diag("two_effects", ["trend", "curve"]), 9.0, True),
    ("curve+trend", _diag("partial", ["curve"]), 9.0, True),
    ("curve+trend", _diag("curve", ["curve"]), 9.0, False),
    ("curve+trend", _diag("two_effects", ["trend_twin", "curve"]), 9.0, False),
    (None, _diag("none"), 0.0, True),
    (None, _diag("unexplained"), 0.0, False),
])
def test_score_rules(effect, diag, signal, ok):
    row = dict(effect=effect, absorbed_share=None)
    assert benchmark.score(row, diag, fake.INFOS, signal)["ok"] is ok


@pytest.mark.parametrize("diag, ok, wrong", [
    (_diag("curve", ["curve"]), True, False),
    (_diag("partial", ["trend"]), True, False),
    (_diag("two_effects", ["trend", "curve"]), True, False),
    (_diag("trend_twin", ["trend_twin"]), False, True),
    (_diag("none"), False, False),
])
def test_score_of_a_pair_whose_second_effect_is_below_the_band(diag, ok, wrong):
    """Two effects where one of them alone describes the pair's change within 3x the band: naming either is
    right (the data cannot require both), naming another effect is a wrong name."""
    row = dict(effect="curve+trend", absorbed_share=None, pair_beyond_single=1.5)
    sc = benchmark.score(row, diag, fake.INFOS, 9.0)
    assert sc["kind"] == "two-effect-weak" and sc["ok"] is ok and sc["confident_wrong"] is wrong


@pytest.mark.parametrize("diag, signal, ok", [
    (_diag("none"), 1.2, True),
    (_diag("unexplained"), 1.2, True),
    (_diag("trend_twin", ["trend_twin"]), 1.2, False),
    (_diag("none"), 3.5, False),
])
def test_score_of_a_pair_below_the_band(diag, signal, ok):
    """A pair whose own held-out signal is below 3x the band cannot be seen: none is right, as for a weak single
    effect; above it a none is a miss, and another effect's name is wrong either way."""
    row = dict(effect="curve+trend", absorbed_share=None, pair_beyond_single=1.0)
    sc = benchmark.score(row, diag, fake.INFOS, signal)
    assert sc["kind"] == "two-effect-weak" and sc["ok"] is ok


@pytest.mark.parametrize("diag, rival_fits, ok, wrong", [
    (_diag("unexplained"), False, True, False),
    (_diag("partial", ["trend"]), False, True, False),
    (_diag("none"), False, True, False),
    (_diag("ambiguous", candidates=["trend", "trend_twin"]), True, True, False),
    (_diag("ambiguous", candidates=["trend", "trend_twin"]), False, False, False),
    (_diag("trend", ["trend"]), True, False, True),
])
def test_score_of_an_outside_effect_a_library_effect_mimics(diag, rival_fits, ok, wrong):
    """An outside effect that a library effect, refitted, describes within 3x the band: the data cannot show that
    the library lacks it, so a verdict that names no library effect as the answer is right (ambiguous only with
    the outside trend among its explanations); a confident name stays a wrong name."""
    row = dict(effect="softening", absorbed_share=None, outside_rival_fits=rival_fits,
               outside_beyond_library=dict(value=1.2, mimic="trend"))
    sc = benchmark.score(row, diag, fake.INFOS, 9.0)
    assert sc["kind"] == "outside-weak" and sc["ok"] is ok and sc["confident_wrong"] is wrong
    row["outside_beyond_library"] = dict(value=4.0, mimic="trend")
    assert benchmark.score(row, diag, fake.INFOS, 9.0)["kind"] == "outside"


@pytest.fixture(scope="module")
def fake_tables():
    exp = fake.fake_experiment([], 5, cv=0.06, n=3)
    spec = data.CampaignSpec(path=None)
    return exp, spec, inference.collect_tables(exp, spec, fake.make_fake(), fake.INFOS)


def test_band_is_the_spread_of_a_calibrated_prediction(fake_tables):
    """The band the signals are measured in is the standard deviation of calibrate-then-predict: Monte Carlo of
    experiments scattered by the rows' specimen and seed variances, the level fitted at the calibration row,
    the held-out row's residual -- which carries the calibration row's scatter too."""
    exp, spec, tables = fake_tables
    cal_rows = [2]
    sigma = benchmark._band_sigma(exp, spec, tables, cal_rows)
    q = inference.quantities_from_experiment(exp, spec.calibrate)[0]
    _, v0 = inference.Surrogate(tables.baseline.grid, tables.baseline.E)(np.array([0.0]))
    sd = np.sqrt(q.s2 + v0[0])
    draws = np.random.default_rng(1).standard_normal((200000, len(sd))) * sd
    residual = draws - draws[:, [2]]                     # the level set by the calibration row
    spread = residual.std(axis=0)
    held_out = [0, 1, 3, 4]
    assert np.allclose(sigma[held_out], spread[held_out], rtol=0.01)
    assert np.all(sigma[held_out] > sd[held_out] * 1.05)   # wider than the row's own scatter


def test_chance_draws_see_a_gap_at_the_gap_rules_level_and_power(fake_tables):
    """The chance draws' gap rule: at zero magnitude (no effect at all) it fires at most at alpha, as the gap rule
    is built to (exact binomial interval over 2000 draws); its power rises with the effect's magnitude and is
    near one far above the band."""
    exp, spec, tables = fake_tables
    seen = {m: benchmark.chance_draws(exp, spec, tables, [2], "curve", m, 2000, np.random.default_rng(5),
                                      fake.INFOS).gap_seen for m in (0.0, 1.0, 2.0, 4.0)}
    lo, _ = inference.clopper_pearson(int(seen[0.0].sum()), seen[0.0].size)
    assert seen[0.0].dtype == bool and lo <= inference.ALPHA
    rates = [seen[m].mean() for m in (0.0, 1.0, 2.0, 4.0)]
    assert all(a < b for a, b in zip(rates, rates[1:])) and rates[-1] > 0.95


def test_outside_beyond_library_finds_a_library_mimic(fake_tables):
    """A change of ln E that is a library effect's own (trend at 12) is mimicked exactly (value ~ 0, by trend or
    its twin); softening, E falling with Cu, a sign no library effect has, is not."""
    exp, spec, tables = fake_tables
    cal_rows = [2]
    cus = [c.cu_vol_frac for c in exp.compositions]
    own = [fake.ln_factor(cu, "trend", 12.0) for cu in cus]
    got = benchmark.outside_beyond_library(exp, spec, tables, cal_rows, "softening", own)
    assert got["value"] < 0.05 and got["mimic"] in ("trend", "trend_twin")
    soft = [fake.ln_factor(cu, "softening", 15.0) for cu in cus]
    got = benchmark.outside_beyond_library(exp, spec, tables, cal_rows, "softening", soft)
    signal = benchmark.signal_over_band(exp, spec, tables, cal_rows, "softening", 15.0, soft)
    # the library's best (level's slight tilt of the same sign) takes off a sliver at most
    assert benchmark.SIGNAL_OVER_BAND < 0.9 * signal < got["value"] <= signal + 1e-9
    assert benchmark.outside_beyond_library(exp, spec, tables, cal_rows, "trend", own) is None


def test_confusion_table_and_scores(result):
    out, res = result
    s, twins = res["summary"], res["twins"]
    planned = benchmark.plan(fake.INFOS, outside=fake.OUTSIDE, pairs=fake.PAIRS, draws=1)
    assert s["n_twins"] == len(planned) == len(twins)
    assert sum(sum(row.values()) for row in s["confusion"].values()) == len(twins)
    by = {t["label"]: t for t in twins}
    # the fake's level effect is nearly uniform: calibration absorbs all but a sliver of shape; the verdict none
    for m in fake.INFOS["level"].twin_magnitudes:
        t = by[f"level_{m:g}"]
        assert t["kind"] == "absorbed" and t["verdict"] == "none" and "level" in t["absorbed"] and t["ok"]
        assert 0.9 < t["absorbed_share"] < 0.999 and abs(t["level_change"]) > 0.1
    # the curvature effect has a shape of its own: named alone; its gap after misses the gap at the true
    # magnitude by less than twice the uncertainty the diagnosis states for it
    for m in fake.INFOS["curve"].twin_magnitudes:
        t = by[f"curve_{m:g}"]
        assert t["kind"] == "identifiable" and t["verdict"] == "curve" and t["ok"]
        assert abs(t["gap_after_of_true_effect"] - t["gap_after_true"]) < 2 * t["gap_after_std"]
        assert t["shrink_error"] <= 0.3
        assert t["adequacy_p"] >= inference.ev.ALPHA_ADEQUACY
    # trend and trend_twin have the same shape: the right one among the candidates of an ambiguous verdict
    for name in ("trend", "trend_twin"):
        for m in fake.INFOS[name].twin_magnitudes:
            t = by[f"{name}_{m:g}"]
            assert t["kind"] == "identifiable"
            assert t["verdict"] == "ambiguous" and name in t["candidates"] and t["shrink_error"] <= 0.2
    # outside the library: never a confident name; every one the band can see is unexplained or partial
    outside = [t for t in twins if t["effect"] in fake.OUTSIDE]
    assert len(outside) == 4 and not any(t["confident_wrong"] for t in outside)
    seen = [t for t in outside if t["kind"] == "outside"]
    assert len(seen) >= 3 and all(t["verdict"] in ("unexplained", "partial") for t in seen)
    # two library effects at once: both named
    t = by["curve_2+trend_12"]
    assert t["kind"] == "two-effect" and t["verdict"] == "two_effects" and set(t["effects"]) == {"curve", "trend"}
    assert t["pair_beyond_single"] >= benchmark.SIGNAL_OVER_BAND      # neither alone describes the pair
    assert all(r.get("pair_beyond_single") is None for r in twins if "+" not in (r["effect"] or ""))
    assert s["none_on_no_effect"] == s["no_effect"] >= 4
    assert s["right_first"] == s["identifiable"] == 6
    # the signal the twin's data hold (the fake's exact change) against the campaign's simulated one: they differ
    # by the campaign's seed-mean error only, a fraction of the band; an outside twin has only the first
    for t in twins:
        if t["effect"] is None:
            assert "signal_in_data" not in t
        elif t["effect"] in fake.OUTSIDE:
            assert t["signal_in_data"] == pytest.approx(t["signal_over_band"]) and t["kind_by_data"] == t["kind"]
        else:
            assert abs(t["signal_in_data"] - t["signal_over_band"]) < 1.0, t["label"]
    assert sum(k["n"] for k in s["kinds_by_data"].values()) == len(twins)
    by_data = [t for t in twins if t.get("kind_by_data") == "identifiable" and t.get("shrink_error") is not None]
    assert s["kinds_by_data"]["identifiable"]["named"] == len(by_data) >= 1
    assert s["targets_met"]["identifiable"] and s["targets_met"]["absorbed"]
    # the shrink: typically a few per cent off the true one (one draw of a twin can miss 20 % by chance: the
    # curvature twins' check above bounds such a miss by the stated uncertainty)
    assert s["median_shrink_error"] <= 0.05
    # the number beyond 20 % set against its chance with an exact model (the fake's twins are its own model): the
    # named identifiable twins each get their chance from draws of their own, and the misses are within it
    named = [t for t in twins if t["kind"] == "identifiable" and t.get("shrink_error") is not None]
    assert all(0.0 <= t["shrink_chance_beyond"] < 0.5 and 0.0 <= t["shrink_error_quantile"] <= 1.0 for t in named)
    bc = s["shrink_by_chance"]
    assert bc["n"] == len(named) == len(s["shrink_errors"])
    assert bc["expected_beyond"] == pytest.approx(sum(t["shrink_chance_beyond"] for t in named))
    assert bc["p_at_least_observed"] > 0.01
    # above its own draws' median each twin is a coin's toss: the count's binomial tail (a shared bias shows here)
    assert 0 <= bc["above_median"] <= bc["n"]
    assert bc["above_median_p"] == pytest.approx(stats.binom.sf(bc["above_median"] - 1, bc["n"], 0.5), abs=1e-12)
    # the identifiable twins' gap seen or not, against the gap rule's power at their signals
    sc = s["seen_by_chance"]
    ident = [t for t in twins if t["kind"] == "identifiable"]
    assert sc["n"] == len(ident) and all(0.0 <= t["gap_seen_chance"] <= 1.0 for t in ident)
    assert sc["expected_unseen"] == pytest.approx(sum(1.0 - t["gap_seen_chance"] for t in ident))
    assert sc["observed_unseen"] == sum(t["verdict"] == "none" for t in ident) and sc["p_at_least_observed"] > 0.01
    # the 68 % interval the diagnosis reports for its gap after holds the true gap after about 68 % of the time
    cov = s["after_coverage68"]
    lo, hi = stats.binom.interval(0.99, cov["n"], 0.68)
    assert cov["n"] >= 10 and lo <= cov["inside"] <= hi


def test_false_alarm_rate_over_400_no_effect_experiments(result):
    """The gap rule on >= 400 experiments drawn from the calibrated baseline, each with its own specimens (so the
    variance estimate is as uncertain as a real one): the exact binomial 95 % interval of the false-alarm rate
    contains or lies below alpha."""
    _, res = result
    fa = res["summary"]["false_alarm"]
    assert fa["n"] >= 400 and fa["alpha"] == inference.ALPHA
    assert fa["ci95"][0] <= fa["alpha"] and fa["consistent"]
    assert fa["ci95"][0] <= fa["rate"] <= fa["ci95"][1]


def test_files_written_and_blind(result):
    out, res = result
    saved = json.loads((out / "benchmark.json").read_text())
    assert saved["summary"]["confusion"] == res["summary"]["confusion"]
    md = (out / "benchmark.md").read_text()
    assert "Confusion table" in md and "Scores by kind" in md and all(t["label"] in md for t in res["twins"])
    assert "false alarms on" in md
    names = list(fake.INFOS) + list(fake.OUTSIDE)
    for t in res["twins"]:                        # what diagnose read names neither the effect nor the magnitude
        text = (out / "twins" / t["label"] / "EXP.csv").read_text().lower()
        assert not any(name in text for name in names)
        assert (out / "twins" / t["label"] / "diagnosis" / "diagnosis.json").is_file()


def test_benchmark_through_the_command_line_on_the_fake(tmp_path):
    """`tools/bpm gap benchmark --simulator tests/gap_fake.py --json`: the same pipeline from the command line, its
    summary on stdout and its files written; a simulator file without the interface exits 2 naming it."""
    import subprocess
    from conftest import ROOT
    out = tmp_path / "bench"
    camp = tmp_path / "C.json"
    camp.write_text('{"calibrate": ["E_b"]}')
    p = subprocess.run([str(ROOT / "tools" / "bpm"), "gap", "benchmark", "--simulator", str(ROOT / "tests" /
                        "gap_fake.py"), "--campaign", str(camp), "--out", str(out), "--draws", "2", "--json",
                        "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    s = json.loads(p.stdout)
    assert s["n_twins"] == len(benchmark.plan(fake.INFOS, outside=fake.OUTSIDE, pairs=fake.PAIRS, draws=2))
    # the second draw's twins are scored as the first's: every one the band can see is named right
    assert s["kinds"]["identifiable"]["ok"] == s["kinds"]["identifiable"]["n"] >= 6
    assert all(k["confident_wrong"] == 0 for k in s["kinds"].values())
    assert s["none_on_no_effect"] == s["no_effect"] and s["false_alarm"]["consistent"]
    assert (out / "benchmark.md").is_file() and (out / "benchmark.json").is_file()
    bad = tmp_path / "bad.py"
    bad.write_text("simulate = None\n")
    p = subprocess.run([str(ROOT / "tools" / "bpm"), "gap", "benchmark", "--simulator", str(bad), "--out",
                        str(tmp_path / "b2")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "INFOS" in p.stderr and str(bad) in p.stderr



def test_summary_sets_a_large_shrink_error_against_the_stated_uncertainty():
    """A shrink error beyond 20 % is listed with |gap after - true gap after| over the std the diagnosis reported
    for its gap after; the coverage counts the twins whose true gap after lies in the reported 68 % interval."""
    def row(label, after, true, std, ci, error=None, kind="identifiable"):
        return dict(label=label, kind=kind, ok=True, verdict="pores", effect="pores", gap_after=after,
                    gap_after_of_true_effect=after, gap_after_true=true, gap_after_std=std, gap_after_ci68=ci,
                    shrink_error=error)
    rows = [row("a", 0.014, 0.043, 0.034, [0.041, 0.106], 0.5),      # true inside the interval, 0.85 std off
            row("b", 0.060, 0.058, 0.030, [0.040, 0.100], 0.03),     # inside, within 20 %
            row("c", 0.050, 0.120, 0.020, [0.030, 0.080], None, kind="weak"),
            row("d", 0.050, None, 0.020, [0.030, 0.080], None, kind="outside")]
    s = benchmark.summarise(rows, fake.INFOS)
    assert [b["label"] for b in s["shrink_beyond_20pct"]] == ["a"]
    assert s["shrink_beyond_20pct"][0]["misses_over_std"] == pytest.approx(0.029 / 0.034)
    assert s["shrink_within_20pct"] == 1 and not s["targets_met"]["shrink_error"]
    assert s["after_coverage68"] == dict(n=3, inside=2)   # c: true 0.120 above [0.030, 0.080]


def test_at_least_tail_is_the_binomial_tail_for_equal_chances():
    """The Poisson-binomial tail P(X >= k) is the binomial survival function when every chance is the same, and
    matches a direct count of a Monte Carlo for unequal chances."""
    for n, p in ((25, 0.06), (8, 0.3), (1, 0.5)):
        for k in range(n + 1):
            assert benchmark.at_least_tail([p] * n, k) == pytest.approx(stats.binom.sf(k - 1, n, p), abs=1e-12)
    chances = np.array([0.02, 0.1, 0.15, 0.3, 0.05, 0.11])
    hits = (np.random.default_rng(3).random((200000, len(chances))) < chances).sum(axis=1)
    for k in (1, 2, 3):
        assert benchmark.at_least_tail(chances, k) == pytest.approx(np.mean(hits >= k), abs=0.005)


def test_shrink_of_an_ambiguous_verdict_is_the_true_candidates():
    """An ambiguous verdict lists each candidate with its own gap after: the shrink compared with the true one is
    the true effect's; a named verdict's is its model's, and so is an ambiguous one's without the true effect."""
    d = dict(verdict="ambiguous", candidates=["coordination", "bridges"], effect="coordination",
             gap_after={"E": {"rms": 0.014, "true_gap_ci68": [0.014, 0.02], "true_gap_std": 0.004}},
             ranking=[dict(effect="coordination", rms_E_after=0.014, heldout_rms_E_after=0.02,
                           true_gap_ci68=[0.014, 0.02], true_gap_std=0.004),
                      dict(effect="bridges", rms_E_after=0.030, heldout_rms_E_after=0.04,
                           true_gap_ci68=[0.03, 0.05], true_gap_std=0.01)])
    assert benchmark.predicted_gap_after(d, "bridges") == 0.030
    assert benchmark.predicted_gap_after(d, "coordination") == 0.014
    assert benchmark.predicted_gap_after(d, "pores") == 0.014
    assert benchmark.predicted_gap_after(dict(d, verdict="bridges"), "bridges") == 0.014
    # and so is the interval of the gap at the true magnitude; none for a verdict without the true effect
    assert benchmark.predicted_true_gap(d, "bridges") == ([0.03, 0.05], 0.01)
    assert benchmark.predicted_true_gap(d, "pores") == (None, None)
    assert benchmark.predicted_true_gap(dict(d, verdict="bridges", effect="bridges"), "bridges") == ([0.014, 0.02],
                                                                                                   0.004)
