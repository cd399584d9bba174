"""Serial vs MPI agreement with migrating atoms, restart continuity, and a
second run command that must not increment the bond history twice."""
import numpy as np
import pytest

from bonded_samples import BOND_COEFF, SPACING, chain, lattice_cluster
from conftest import bonded_run_setup, deck_head, read_dump, run_deck

DT = 1e-9


def final_positions(path):
    step, cols, arr = read_dump(path)[-1]
    order = np.argsort(arr[:, cols.index("id")])
    arr = arr[order]
    return arr[:, [cols.index(c) for c in ("x", "y", "z")]]


DUMP = """dump            fin all custom {every} final.dump id x y z vx vy vz
dump_modify     fin sort id format "%d %.17g %.17g %.17g %.17g %.17g %.17g"
"""


def chain_deck(data, nsteps, processors=""):
    return deck_head(data, boundary="p f f", processors=processors) + f"""
{bonded_run_setup(BOND_COEFF, DT)}compute         b all bond/musen
thermo_style    custom step atoms c_b[1] c_b[2]
thermo          1000
""" + DUMP.format(every=nsteps) + f"run {nsteps}\n"


def test_np1_np2_same_trajectory(driver, tmp_path):
    n, nsteps = 10, 10000
    x0, bonds = chain(tmp_path / "chain.data", n=n, x_start=-2.4e-4)
    runs = {}
    for np_ in (1, 2):
        d = tmp_path / f"np{np_}"
        d.mkdir()
        (d / "chain.data").write_text((tmp_path / "chain.data").read_text())
        procs = "processors      2 1 1" if np_ == 2 else ""
        res = run_deck(d, chain_deck("chain.data", nsteps, procs), np_=np_)
        th = res.thermo()
        assert np.all(th["b[1]"] == len(bonds)) and np.all(th["b[2]"] == 0)
        runs[np_] = (final_positions(d / "final.dump"), res)
    xa, xb = runs[1][0], runs[2][0]
    # the chain really crossed the processor boundary at x = 0 and migrated
    assert np.sum(x0[:, 0] < 0) - np.sum(xa[:, 0] < 0) >= 2
    assert "Neighbor list builds = 0" not in runs[2][1].output
    # and was deformed (the comparison is not of a rigid translation)
    disp = xa - x0 - np.array([10.0 * nsteps * DT, 0, 0])
    assert np.abs(disp).max() > 1e-9
    err = np.abs(xa - xb).max() / SPACING
    print(f"np1 vs np2: max |dx| / bond length = {err:.2e}")
    assert err < 1e-8


def cluster_deck(data, runs, restart_file=None, read_restart=None):
    """Deck running `runs` (list of step counts), optionally writing a
    restart file after the first run or starting from one."""
    if read_restart:
        head = f"""units           si
read_restart    {read_restart}
atom_modify     sort 0 0.0
communicate     single cutoff 1e-4 vel yes
neighbor        2e-5 bin
neigh_modify    delay 0 every 1 check yes
"""
    else:
        head = deck_head(data) + f"""
bond_style      musen/elastic
bond_coeff      {BOND_COEFF}
"""
    body = head + f"""pair_style      none
fix             integ all nve/sphere
timestep        {DT}
compute         b all bond/musen
thermo_style    custom step c_b[1] c_b[3]
thermo_modify   format float %.15g
thermo          500
"""
    total = sum(runs)
    for k, n in enumerate(runs):
        if k == len(runs) - 1:
            body += DUMP.format(every=n)
        body += f"run {n}\n"
        if k == 0 and restart_file:
            body += f"write_restart {restart_file}\n"
    return body


@pytest.fixture
def cluster(tmp_path):
    lattice_cluster(tmp_path / "cluster.data", v_rms=5e-2, w_rms=500.0)
    return tmp_path


def test_second_run_does_not_increment_twice(driver, cluster):
    one = cluster / "one"
    two = cluster / "two"
    for d in (one, two):
        d.mkdir()
        (d / "cluster.data").write_text((cluster / "cluster.data").read_text())
    run_deck(one, cluster_deck("cluster.data", [4000]))
    run_deck(two, cluster_deck("cluster.data", [2000, 2000]))
    xa, xb = final_positions(one / "final.dump"), final_positions(two / "final.dump")
    err = np.abs(xa - xb).max() / SPACING
    print(f"run 4000 vs run 2000 + run 2000: {err:.2e}")
    assert err < 1e-8


@pytest.mark.parametrize("np_", [1, 2])
def test_restart_continues_identically(driver, cluster, np_):
    ref, rst = cluster / "ref", cluster / "rst"
    for d in (ref, rst):
        d.mkdir()
        (d / "cluster.data").write_text((cluster / "cluster.data").read_text())
    # reference: uninterrupted, but also writes the restart file at step 2000
    res = run_deck(ref, cluster_deck("cluster.data", [2000, 2000],
                                     restart_file="half.restart"), np_=np_)
    th_ref = res.thermo()
    assert th_ref["b[3]"].max() > 0
    (rst / "half.restart").write_bytes((ref / "half.restart").read_bytes())
    res2 = run_deck(rst, cluster_deck(None, [2000], read_restart="half.restart"),
                    np_=np_)
    # the restarted run must carry the history: the bond energy at its first
    # thermo output equals the reference's at step 2000
    th_rst = res2.thermo()
    assert th_rst["Step"][0] == 2000
    k = list(th_ref["Step"]).index(2000)
    assert abs(th_rst["b[3]"][0] - th_ref["b[3]"][k]) <= 1e-10 * th_ref["b[3]"][k]
    xa, xb = final_positions(ref / "final.dump"), final_positions(rst / "final.dump")
    err = np.abs(xa - xb).max() / SPACING
    print(f"restart np{np_}: max |dx| / bond length = {err:.2e}")
    assert err < 1e-8


def test_cluster_np1_np2(driver, cluster):
    """A 3-D cluster cut by the processor boundary (atoms with up to 6 bonds,
    forces summed in a different order): same trajectory to 1e-8."""
    out = {}
    for np_ in (1, 2):
        d = cluster / f"np{np_}"
        d.mkdir()
        (d / "cluster.data").write_text((cluster / "cluster.data").read_text())
        text = cluster_deck("cluster.data", [10000])
        if np_ == 2:
            text = text.replace("read_data", "processors      2 1 1\nread_data", 1)
        run_deck(d, text, np_=np_)
        out[np_] = final_positions(d / "final.dump")
    err = np.abs(out[1] - out[2]).max() / SPACING
    print(f"cluster np1 vs np2: max |dx| / bond length = {err:.2e}")
    assert err < 1e-8
