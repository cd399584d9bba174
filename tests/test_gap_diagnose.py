"""`gap diagnose` end to end on the real simulator: verdicts on the shipped twins (tests/data/gap/, answers in
tests/data/gap_answers.json, read only here), the command line on one twin, malformed inputs -> exit 2.

Runtime: every twin of tests/data/gap/ shares the Table 4 compositions, so the diagnosis's simulations are run
once per session (reduced campaign: two packing seeds) into a session cache folder and reused by every twin and
by the command-line run.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "gap"
ANSWERS = ROOT / "tests" / "data" / "gap_answers.json"
CLI = [sys.executable if "python3" in Path(sys.executable).name else "/usr/bin/python3", "-m",
       "liggghts_bpm.gap.cli", "gap"]
CAMPAIGN = {"calibrate": ["E_b", "sigma_b"]}  # as the benchmark: the twins give strengths (default three seeds)


def answers():
    if not ANSWERS.is_file():
        return {}
    raw = json.loads(ANSWERS.read_text())
    return raw.get("twins", raw) if isinstance(raw, dict) else {}


def twin_csv(name):
    """The twin's EXP.csv: the answer's "csv" (relative to tests/data/gap, tests/data or the repository) or
    tests/data/gap/<name>/EXP.csv."""
    rel = answers().get(name, {}).get("csv")
    if rel:
        for base in (DATA, DATA.parent, ROOT):
            if (base / rel).is_file():
                return base / rel
    p = DATA / name
    return p if p.suffix == ".csv" else p / "EXP.csv"


TWINS = sorted(answers())


def test_shipped_twins_are_present():
    """The shipped twins (tests/data/gap/) must be there: without them the
    verdict tests below would have nothing to check."""
    assert len(TWINS) >= 9, TWINS


def env():
    return dict(os.environ, PYTHONPATH=str(ROOT / "tools"))


@pytest.fixture(scope="session")
def session_cache(tmp_path_factory):
    root = tmp_path_factory.mktemp("gap")
    camp = root / "CAMPAIGN.json"
    camp.write_text(json.dumps(CAMPAIGN))
    # GAP_TEST_CACHE: reuse a simulation cache folder between sessions (default: a fresh one per session)
    cache = Path(os.environ["GAP_TEST_CACHE"]) if os.environ.get("GAP_TEST_CACHE") else root / "cache"
    return dict(root=root, campaign=camp, cache=cache, memo={})


class Diagnosed(dict):
    """name -> diagnosis dict, diagnosed on first use (in process, shared memo + disk cache)."""

    def __init__(self, session_cache):
        super().__init__()
        self.sc = session_cache

    def __missing__(self, name):
        from liggghts_bpm.gap.pipeline import DiagnoseOptions, diagnose_files
        sc = self.sc
        self[name] = diagnose_files(twin_csv(name), sc["campaign"], sc["root"] / name,
                                    DiagnoseOptions(memo=sc["memo"], cache_dir=sc["cache"], bonds=False))
        return self[name]


@pytest.fixture(scope="session")
def diagnosed(session_cache):
    return Diagnosed(session_cache)


def signal(name, answer, session_cache):
    """Held-out signal of the twin's true effect over the band (the benchmark's criterion: >= 3)."""
    from liggghts_bpm.gap import benchmark, data, inference, effects, simulate
    experiment, spec, cal_rows = data.load_inputs(twin_csv(name), session_cache["campaign"])
    tables = inference.collect_tables(experiment, spec.to_simulator(), simulate.simulate, effects.INFO,
                                      inference.SimulationRuns(session_cache["memo"], session_cache["cache"]))
    return benchmark.signal_over_band(experiment, spec, tables, cal_rows, answer["effect"], answer["magnitude"])


def expected_ok(answer, d, sig):
    """The benchmark's scoring rules (one definition): a uniform effect is right only as none, an identifiable
    one as itself (or among the ambiguous candidates), a weak one as none / unexplained / itself."""
    from liggghts_bpm.gap import benchmark, effects
    effect = answer.get("effect")
    twin = dict(effect=None if effect in (None, "none") else effect, absorbed_share=None)
    return benchmark.score(twin, d, effects.INFO, sig)["ok"]


@pytest.mark.parametrize("name", TWINS)
def test_verdict_on_shipped_twin(diagnosed, session_cache, name):
    a = answers()[name]
    d = diagnosed[name]
    sig = 0.0 if a.get("effect") in (None, "none") else signal(name, a, session_cache)
    truth = {k: a.get(k) for k in ("effect", "magnitude", "identifiable_from_moduli")}
    assert expected_ok(a, d, sig), (f"{name}: truth {truth} (signal {sig:.1f} x band), verdict {d['verdict']} "
                                    f"candidates {d['candidates']}")
    for key in ("verdict", "effect", "parameter", "value", "candidates", "next_measurement", "ranking",
                "gap_before", "gap_after", "per_composition"):
        assert key in d
    if a.get("effect") not in (None, "none") and d["verdict"] == a["effect"]:
        assert d["gap_after"]["E"]["rms"] < d["gap_before"]["E"]["rms"]
        assert d["adequacy"]["adequate"]
    if d["verdict"] == "ambiguous":        # rival library effects, or one and the trend outside the library
        assert len(d["candidates"]) >= 2 or not d["outside_rival"]["separated"]
        assert d["next_measurement"]["summary"]
    assert d["verdict"] != "none" or not d["tests"]["gap"]["significant"]   # none means only "no gap"
    w = d["weights"]["weights"]
    assert abs(sum(w.values()) - 1) < 1e-9 and "none of these" in w


def test_cli_end_to_end_on_one_twin(diagnosed, session_cache, tmp_path):
    name = TWINS[0]
    out = tmp_path / "diag"
    proc = subprocess.run(CLI + ["diagnose", "--experiment", str(twin_csv(name)), "--campaign",
                                 str(session_cache["campaign"]), "--out", str(out), "--cache-dir",
                                 str(session_cache["cache"]), "--json"],
                          cwd=ROOT, env=env(), capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-2000:]
    d = json.loads(proc.stdout)
    assert d["verdict"] == diagnosed[name]["verdict"]          # deterministic, same as in process
    assert (out / "diagnosis.json").is_file() and (out / "report.md").is_file()
    report = (out / "report.md").read_text()
    assert report.index("Verdict") < report.index("## Which unmodelled effect")  # the verdict comes first
    for png in ("E_vs_cu.png", "residual_z.png", "ranking.png"):
        assert (out / png).stat().st_size > 1000 and png in report
    assert "[gap diagnose]" in proc.stderr and "ETA" in proc.stderr


def run_cli(args):
    return subprocess.run(CLI + args, cwd=ROOT, env=env(), capture_output=True, text=True, timeout=120)


GOOD = ("cu_vol_frac,porosity,E_GPa,E_std_GPa,n\n0.62,0.05,4.0,0.2,3\n0.655,0.05,5.0,0.3,4\n"
        "0.69,0.05,7.0,0.4,5\n")


@pytest.mark.parametrize("text,row,column", [
    (GOOD.replace("0.655,0.05,5.0", "0.655,0.05,five"), 3, "E_GPa"),
    (GOOD.replace("0.69,0.05", "69,0.05"), 4, "cu_vol_frac"),
    (GOOD.replace("0.62,0.05,4.0,0.2", "0.62,0.05,4.0,-0.2"), 2, "E_std_GPa"),
    (GOOD.replace(",n\n", ",count\n"), 1, "n"),
    (GOOD.replace("0.62,0.05,4.0,0.2", "0.62,0.05,4.0,0"), 2, "E_std_GPa"),
])
def test_malformed_experiment_exits_2_naming_row_and_column(tmp_path, text, row, column):
    p = tmp_path / "EXP.csv"
    p.write_text(text)
    proc = run_cli(["diagnose", "--experiment", str(p), "--out", str(tmp_path / "o")])
    assert proc.returncode == 2
    assert str(p) in proc.stderr and f"row {row}" in proc.stderr and f"'{column}'" in proc.stderr
    assert not (tmp_path / "o" / "diagnosis.json").exists()


def test_missing_curve_file_and_absent_calibration_exit_2(tmp_path):
    p = tmp_path / "EXP.csv"
    p.write_text(GOOD.replace(",n\n", ",n,curve_file\n").replace("0.2,3\n", "0.2,3,gone.csv\n"))
    proc = run_cli(["diagnose", "--experiment", str(p), "--out", str(tmp_path / "o")])
    assert proc.returncode == 2 and "row 2" in proc.stderr and "gone.csv" in proc.stderr
    p.write_text(GOOD.replace("0.655,0.05,5.0,0.3,4\n", ""))
    c = tmp_path / "CAMPAIGN.json"              # given explicitly (by default the nearest row calibrates)
    c.write_text(json.dumps({"calibrate_at": [0.655]}))
    proc = run_cli(["diagnose", "--experiment", str(p), "--campaign", str(c), "--out", str(tmp_path / "o")])
    assert proc.returncode == 2 and "0.655" in proc.stderr and "absent" in proc.stderr
    p.write_text(GOOD.splitlines()[0] + "\n" + GOOD.splitlines()[1] + "\n")
    proc = run_cli(["diagnose", "--experiment", str(p), "--out", str(tmp_path / "o")])
    assert proc.returncode == 2 and "fewer than two" in proc.stderr


def test_campaign_unknown_key_and_unknown_effect_exit_2(tmp_path):
    p = tmp_path / "EXP.csv"
    p.write_text(GOOD)
    c = tmp_path / "CAMPAIGN.json"
    c.write_text(json.dumps({"seeds": [1, 2], "calibrate_on": [0.655]}))
    proc = run_cli(["diagnose", "--experiment", str(p), "--campaign", str(c), "--out", str(tmp_path / "o")])
    assert proc.returncode == 2 and "'calibrate_on'" in proc.stderr and "unknown key" in proc.stderr
    proc = run_cli(["twin", "--effect", "gremlins", "--magnitude", "1", "--out", str(tmp_path / "t.csv")])
    assert proc.returncode == 2 and "gremlins" in proc.stderr
    proc = run_cli(["diagnose", "--experiment", str(p), "--out", str(tmp_path / "o"), "--effects", "bridges,gremlins"])
    assert proc.returncode == 2 and "unknown effect(s) gremlins" in proc.stderr and "bridges" in proc.stderr
    proc = run_cli(["diagnose", "--experiment", str(p), "--out", str(tmp_path / "o"), "--scheduler", "local:0"])
    assert proc.returncode == 2 and "local:N needs a worker count" in proc.stderr


def test_the_measurement_loop_turns_an_ambiguous_twin_into_the_right_effect(session_cache, tmp_path):
    """Moduli alone cannot tell bridges from coordination, nor from an effect outside the library that only makes E
    rise faster with Cu (the trend rival), on a bridges twin: ambiguous, with the separating measurement as EXP.csv
    rows (two porosities at the calibration composition: bridges depend on the polymer fraction, coordination and
    a tilt in Cu do not). `gap twin --rows` makes those rows with the same withheld effect and seed, `gap merge`
    adds them, and the diagnosis of the merged file names bridges alone, separated from the trend too."""
    from liggghts_bpm.gap import data, inference, twin
    from liggghts_bpm.gap.pipeline import DiagnoseOptions, diagnose_files
    camp = tmp_path / "CAMPAIGN.json"
    camp.write_text("{}\n")                                   # moduli decide: E_b calibrated only
    spec = data.read_campaign(camp)
    options = DiagnoseOptions(memo=session_cache["memo"], cache_dir=session_cache["cache"], bonds=False,
                              curves=False)
    twin.make_twin(spec.to_simulator(), "bridges", 2.0, 7, tmp_path / "EXP.csv",
                   twin.TwinOptions(cache_dir=session_cache["cache"]))
    d1 = diagnose_files(tmp_path / "EXP.csv", camp, tmp_path / "d1", options)
    assert d1["verdict"] == "ambiguous" and "bridges" in d1["candidates"]
    assert d1["outside_rival"]["separated"] is False                 # a tilt in Cu fits the moduli as well
    # each library candidate with its own interval of the gap at its true magnitude, in the report too
    library = {r["effect"]: r for r in d1["ranking"] if r["effect"] in d1["candidates"]}
    assert {"bridges", "coordination"} <= set(library)
    report_md = (tmp_path / "d1" / "report.md").read_text()
    for name, r in library.items():
        lo, hi = r["true_gap_ci68"]
        line = next(x for x in report_md.splitlines() if x.startswith(f"- {name} ("))
        assert lo < hi and f"weight {100 * d1['weights']['weights'][name]:.0f} %" in line
    rows = d1["next_measurement"]["rows"]
    assert rows and all(r["cu_vol_frac"] == 0.655 for r in rows)
    assert sorted(r["porosity"] for r in rows) == [0.02, 0.12]
    (tmp_path / "rows.csv").write_text(d1["next_measurement"]["rows_csv"])
    proc = subprocess.run(CLI + ["twin", "--effect", "bridges", "--magnitude", "2", "--seed", "7", "--rows",
                                 str(tmp_path / "rows.csv"), "--out", str(tmp_path / "EXP_rows.csv"), "--cache-dir",
                                 str(session_cache["cache"]), "--quiet"],
                          cwd=ROOT, env=env(), capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = subprocess.run(CLI + ["merge", str(tmp_path / "EXP.csv"), str(tmp_path / "EXP_rows.csv"), "--out",
                                 str(tmp_path / "EXP_all.csv")], cwd=ROOT, env=env(), capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    merged = data.read_experiment(tmp_path / "EXP_all.csv")
    assert len(merged.compositions) == 7 and sum(c.cu_vol_frac == 0.655 for c in merged.compositions) == 3
    d2 = diagnose_files(tmp_path / "EXP_all.csv", camp, tmp_path / "d2", options)
    assert d2["verdict"] == "bridges" and d2["adequacy"]["adequate"] and d2["outside_rival"]["separated"]
    w1, w2 = d1["weights"]["weights"], d2["weights"]["weights"]
    assert w2["bridges"] > max(w1["bridges"], 0.9)
    assert w2["coordination"] < w1["coordination"] and w2[inference.TREND_RIVAL] < w1[inference.TREND_RIVAL]
