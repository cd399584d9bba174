"""The simulator's calling convention (liggghts_bpm.gap.protocol): one SimRequest per simulation, and simulators of
the first (positional) convention still accepted, with the same answers."""
import subprocess

import gap_fake as fake
import pytest
from conftest import ROOT

from liggghts_bpm.gap import data, inference, protocol
from liggghts_bpm.gap.pipeline import DiagnoseOptions, diagnose_files
from liggghts_bpm.gap.protocol import SimRequest

SPEC = data.CampaignSpec(path=None)


def test_a_request_is_one_simulation_however_it_is_written():
    a = SimRequest(0.655, 0.05, "pores", 1, 2, {"span_factor": 0.7, "rate_factor": 1})
    b = SimRequest(0.6550000000001, 0.05, "pores", 1.0, 2.0, (("rate_factor", 1.0), ("span_factor", 0.7)))
    assert a.key() == b.key() and a.measurement == b.measurement
    assert a.measurement_dict() == {"rate_factor": 1.0, "span_factor": 0.7}
    base = SimRequest(0.655, 0.05, "none", 3.0, 2)
    assert base.effect is None and base.value is None and base == SimRequest(0.655, 0.05, seed=2)
    assert a.baseline() == SimRequest(0.655, 0.05, None, None, 2, a.measurement) == a.with_effect(None, 1.0)
    assert SimRequest(0.655, 0.05, seed=2).measurement_dict() is None         # Table 1's test
    assert SimRequest(0.69, 0.05, "coordination+compliance", [3, 4e-4]).value == (3.0, 4e-4)
    assert a.key() != a.baseline().key() != SimRequest(0.655, 0.05, seed=3).key()


def test_the_first_convention_gives_the_same_diagnosis(tmp_path):
    """The analytic fake in both conventions: the same tables and the same diagnosis.json, curves included."""
    exp = fake.fake_experiment([("curve", 2.5)], 7, curves=True)
    fake.write_csv(exp, tmp_path / "EXP.csv")
    old = fake.make_positional_fake()
    assert protocol.protocol_of(old) == 1 and protocol.protocol_of(fake.make_fake()) == 2
    adapted = protocol.simulator(old)
    assert adapted.supports == old.supports and adapted.wrapped is old
    new_tables = inference.collect_tables(exp, SPEC, fake.make_fake(), fake.INFOS)
    old_tables = inference.collect_tables(exp, SPEC, adapted, fake.INFOS)
    assert (new_tables.baseline.E == old_tables.baseline.E).all()
    assert all((new_tables.effects[n].E == old_tables.effects[n].E).all() for n in fake.INFOS)
    runs = {}
    for label, sim in (("new", fake.make_fake()), ("old", old)):
        runs[label] = diagnose_files(tmp_path / "EXP.csv", None, tmp_path / label,
                                     DiagnoseOptions(simulate=sim, infos=fake.INFOS, bonds=False))
    assert runs["old"]["verdict"] == runs["new"]["verdict"] == "curve"
    assert runs["old"]["value"] == runs["new"]["value"]
    assert runs["old"]["per_composition"] == runs["new"]["per_composition"]


def test_an_unknown_convention_is_named(tmp_path):
    def simulate(request, campaign):
        return None
    simulate.protocol = 7
    with pytest.raises(ValueError, match="simulator protocol 7 is not known"):
        protocol.simulator(simulate)
    src = (ROOT / "tests" / "gap_fake.py").read_text() + "\nsimulate.protocol = 3\n"
    bad = tmp_path / "future_fake.py"
    bad.write_text(src)
    p = subprocess.run([str(ROOT / "tools" / "bpm"), "gap", "benchmark", "--simulator", str(bad), "--out",
                        str(tmp_path / "b")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "protocol 3" in p.stderr and str(bad) in p.stderr


def test_the_prefetcher_hands_each_request_once_to_the_batch():
    """The recording pass of the prediction steps speaks the current convention: every distinct SimRequest goes
    to the batch once, whatever outputs the step asked for."""
    from liggghts_bpm.gap import pipeline
    got = []

    def batch(requests, campaign, cache_dir=None, processes=2):
        got.extend(requests)
    r = SimRequest(0.62, 0.05, "pores", 1.0, 1)

    def step(simulate, diag):
        assert protocol.simulator(simulate) is simulate and "curve" in simulate.supports
        simulate(r, None, want_curve=True)
        simulate(SimRequest(0.62, 0.05, "pores", 1, 1), None)
        simulate(r.baseline(), None, want_bonds=True)
    assert pipeline.prefetch([step], {}, batch, None, None, 2, supports=("curve",)) == 2
    assert got == [r, r.baseline()]


def test_a_failed_simulation_names_its_request(tmp_path):
    """A simulation the simulator cannot complete is an error naming the composition, porosity, seed and effect
    (not a bare traceback from a worker); a twin's batch (skip_failures) gets None for it instead."""
    from liggghts_bpm.gap import simulate

    def unloadable(value, ctx):
        raise RuntimeError("the rollers carry no load")
    campaign = simulate.Campaign()
    request = SimRequest(0.64, 0.05, "starved_bridges", 0.9, 2)
    with pytest.raises(protocol.SimulationError) as info:
        simulate.simulate_batch([request], campaign, processes=1, effect_impl=unloadable, cache_dir=tmp_path)
    for words in ("64 vol.% Cu", "porosity 0.05", "packing seed 2", "starved_bridges = 0.9", "no load"):
        assert words in str(info.value)
    assert simulate.simulate_batch([request], campaign, processes=1, effect_impl=unloadable, cache_dir=tmp_path,
                                   skip_failures=True) == [None]
