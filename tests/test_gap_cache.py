"""The gap simulator's on-disk cache cannot go stale: its key hashes every module a simulation runs through (found
by reading the imports, so bondlaw.py's bond blocks and params.py's defaults are in it) and the input tables; a
cache hit is the fresh solve."""
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from liggghts_bpm.gap import simulate as sim
from liggghts_bpm.gap.protocol import SimRequest

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable if "python3" in Path(sys.executable).name else "/usr/bin/python3"
POROUS = SimRequest(0.655, 0.05, "pores", 1.0, 2)


def code_version(tools):
    out = subprocess.run([PY, "-c", "from liggghts_bpm.gap import simulate as s; print(s.CODE_VERSION, "
                                    "s.BEAM_VERSION)"], cwd=tools, capture_output=True, text=True,
                         env={"PYTHONPATH": str(tools), "PATH": "/usr/bin:/bin"}, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


@pytest.fixture(scope="module")
def copy(tmp_path_factory):
    root = tmp_path_factory.mktemp("pkg")
    shutil.copytree(ROOT / "tools" / "liggghts_bpm", root / "tools" / "liggghts_bpm",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "inputs", root / "inputs")
    return root / "tools"


def test_the_key_follows_every_dependency_and_nothing_else(copy):
    names = {p.name for p in sim.SIMULATION_SOURCES}
    assert {"bondlaw.py", "params.py", "static.py", "strength.py", "generator.py", "effects.py"} <= names
    assert not {"inference.py", "report.py", "cli.py", "pipeline.py"} & names
    before = code_version(copy)
    for rel, changes_beam in (("liggghts_bpm/bondlaw.py", True), ("liggghts_bpm/params.py", True),
                              ("liggghts_bpm/gap/effects.py", False), ("../inputs/table3_bonds.json", True)):
        f = copy / rel
        text = f.read_text()
        f.write_text(text + ("\n# edited\n" if f.suffix == ".py" else "\n"))
        after = code_version(copy)
        f.write_text(text)
        assert after[0] != before[0], rel                      # simulations miss the cache
        assert (after[1] != before[1]) is changes_beam, rel   # beams only when the generator's imports change
    f = copy / "liggghts_bpm" / "gap" / "report.py"            # not a dependency of a simulation
    f.write_text(f.read_text() + "\n# edited\n")
    assert code_version(copy) == before


def test_a_cache_hit_is_the_fresh_solve(tmp_path):
    camp = sim.Campaign()
    sim._MEMO.clear()
    fresh = sim.simulate(POROUS, camp)                  # no disk cache
    sim._MEMO.clear()
    first = sim.simulate(POROUS, camp, cache_dir=tmp_path)
    files = sorted(tmp_path.glob("solve_*.pkl"))
    assert files and not list(tmp_path.glob("*.tmp*"))                          # written whole, then renamed
    sim._MEMO.clear()
    hit = sim.simulate(POROUS, camp, cache_dir=tmp_path)   # read back from disk
    assert hit.E == first.E == fresh.E and hit.strength == fresh.strength
    assert np.array_equal(hit.info["beam"]["particles"], fresh.info["beam"]["particles"])


def test_groups_are_cut_for_many_workers():
    groups = [[(k, ("a", k)) for k in range(10)], [(k, ("b", k)) for k in range(10, 13)]]
    tasks, cut = sim.split_groups(groups, 6)
    assert sorted(t for task in tasks for t in task) == sorted(t for g in groups for t in g)   # nothing lost
    assert len(tasks) >= 5 and max(len(t) for t in tasks) <= 3 and cut == [("a", 0)]   # b fits in one task
    assert sim.split_groups(groups, 2) == (groups, [])            # as many groups as tasks: none cut


def test_a_cut_group_gives_the_serial_results(tmp_path):
    """One (composition, seed) group of six requests on two processes is cut into four tasks, which share the
    beam through the cache: the same SimPoints as one after the other in this process."""
    camp = sim.Campaign()
    reqs = [SimRequest(0.655, 0.05, None, None, 1)] + [SimRequest(0.655, 0.05, "pores", v, 1) for v in (0.5, 1.0, 1.5)] \
        + [SimRequest(0.655, 0.05, "bridges", v, 1) for v in (0.9, 1.2)]
    sim._MEMO.clear()
    serial = sim.simulate_batch(reqs, camp, processes=1)
    sim._MEMO.clear()
    cut = sim.simulate_batch(reqs, camp, cache_dir=tmp_path, processes=2)
    assert [p.E for p in cut] == [p.E for p in serial] and [p.strength for p in cut] == [p.strength for p in serial]
    assert len({p.E for p in serial}) >= 3                         # not one point six times
