"""`gap benchmark` as a pipeline (issue 10): twins of every effect at two magnitudes plus no-effect twins, each
diagnosed blind from its files, scored and tabulated -- on the analytic fake simulator (tests/gap_fake.py), whose
right answers are known in closed form, so the plan, the blindness, the scoring and the confusion table are tested
in seconds. (The real simulator's benchmark is bench/results_gap.md: it takes about an hour.)"""
import json

import gap_fake as fake
import pytest

from liggghts_bpm.gap import benchmark


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    res = benchmark.run_benchmark(out, quiet=True, simulate=fake.make_fake(), infos=fake.INFOS,
                                  make_twin=fake.make_twin, campaign_json={"calibrate": ["E_b"]})
    return out, res


def test_plan_covers_every_effect_at_two_magnitudes_and_four_no_effect_twins():
    twins = benchmark.plan(fake.INFOS)
    for name, info in fake.INFOS.items():
        assert sorted(m for _, e, m, _, _ in twins if e == name) == sorted(info.twin_magnitudes)
    assert sum(e is None for _, e, _, _, _ in twins) >= 4
    assert len({s for *_, s, _ in twins}) == len(twins)                  # every twin its own scatter seed
    quick = benchmark.plan(fake.INFOS, quick=True)
    assert len(quick) < len(twins) and any(e is None for _, e, *_ in quick)


def test_confusion_table_and_scores(result):
    out, res = result
    s, twins = res["summary"], res["twins"]
    assert s["n_twins"] == len(benchmark.plan(fake.INFOS)) == len(twins)
    assert sum(sum(row.values()) for row in s["confusion"].values()) == len(twins)
    by = {t["label"]: t for t in twins}
    # the fake's level effect scales every composition alike: calibration absorbs it, never named
    for m in fake.INFOS["level"].twin_magnitudes:
        t = by[f"level_{m:g}"]
        assert t["kind"] == "non-identifiable" and t["verdict"] != "level" and "level" in t["absorbed"]
        # ... all of it: a level change and no change of shape
        assert t["absorbed_share"] > 0.99 and abs(t["level_change"]) > 0.01 and "absorbs" in t["why"]
    # the curvature effect has a shape of its own: named alone, shrink close to the true one
    for m in fake.INFOS["curve"].twin_magnitudes:
        t = by[f"curve_{m:g}"]
        assert t["kind"] == "identifiable" and t["verdict"] == "curve" and t["ok"]
        assert t["shrink_error"] < 0.5
        assert t["shape_change"] > 0.01 and t["absorbed_share"] < 0.9
    # trend and trend_twin have the same shape: the right one among the candidates of an ambiguous verdict
    for name in ("trend", "trend_twin"):
        for m in fake.INFOS[name].twin_magnitudes:
            t = by[f"{name}_{m:g}"]
            if t["kind"] == "identifiable":
                assert t["verdict"] == "ambiguous" and name in t["candidates"]
    assert s["none_on_no_effect"] == s["no_effect"] >= 4
    assert s["right_first"] == s["identifiable"]


def test_files_written_and_blind(result):
    out, res = result
    saved = json.loads((out / "benchmark.json").read_text())
    assert saved["summary"]["confusion"] == res["summary"]["confusion"]
    md = (out / "benchmark.md").read_text()
    assert "Confusion table" in md and all(t["label"] in md for t in res["twins"])
    for t in res["twins"]:                        # what diagnose read names neither the effect nor the magnitude
        text = (out / "twins" / t["label"] / "EXP.csv").read_text().lower()
        assert not any(name in text for name in fake.INFOS)
        assert (out / "twins" / t["label"] / "diagnosis" / "diagnosis.json").is_file()
