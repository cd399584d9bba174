"""Reliability: nothing silent. Each case is a tiny deck that went on
wrong (or stopped with the wrong reason) before the fix; np 1 and np 2 where
ranks matter."""
import math

import numpy as np
import pytest

from bonded_samples import BOND_COEFF, R, RHO, SPACING, lattice_cluster
from conftest import bonded_run_setup, deck_head, read_dump, run_deck
from liggghts_bpm.io import DataFile, write_data

DT = 1e-9
BOX = ((-1e-4, 1e-4),) * 3
PROCS = {1: "", 2: "processors      2 1 1"}


def expect_error(res, *messages):
    assert res.returncode != 0 or "ERROR" in res.output, res.output[-2000:]
    assert "ERROR" in res.output, res.output[-2000:]
    for m in messages:
        assert m in res.output, res.output[-2000:]


def thermo_last(res):
    th = res.thermo()
    return {k: v[-1] for k, v in th.items()}


def pair_data(path, distance=40e-6, radius=R, diameters=None, box=BOX):
    d = 2 * radius if diameters is None else diameters
    write_data(path, DataFile(positions=[(distance / 2, 0, 0), (-distance / 2, 0, 0)],
               diameters=d, densities=RHO, bonds=[(0, 1)], box=box))


def bonded(coeff=BOND_COEFF, dt=DT, style="musen/elastic"):
    return bonded_run_setup(coeff, dt, style)


COUNTS = """compute         b all bond/musen
thermo_style    custom step atoms c_b[1] c_b[2] c_b[3]
thermo_modify   format float %.15g lost ignore
"""
COUNTS_LOST = COUNTS.replace("c_b[3]", "c_b[3] c_b[4]")


# ---- 7: hybrid -------------------------------------------------------------

def test_hybrid_is_refused(driver, tmp_path):
    pair_data(tmp_path / "pair.data")
    deck = deck_head("pair.data") + f"""
bond_style      hybrid musen/elastic harmonic
bond_coeff      1 musen/elastic {BOND_COEFF.split(' ', 1)[1]}
pair_style      none
fix             integ all nve/sphere
timestep        {DT}
run             10
"""
    res = run_deck(tmp_path, deck, check=False)
    expect_error(res, "bond_style hybrid")
    assert "nan" not in res.output.lower().split("error")[0][-300:]


# ---- 10: a bonded atom without diameter -------------------------------------

def test_zero_diameter_named(driver, tmp_path):
    pair_data(tmp_path / "pair.data")
    deck = deck_head("pair.data") + "set atom 2 diameter 0\n" + \
        bonded().replace("nve/sphere", "nve") + "run 10\n"
    res = run_deck(tmp_path, deck, check=False)
    expect_error(res, "atom 2 of bond", "diameter")


# ---- 3: the overlap hint fits the settings -----------------------------------

def test_coincident_atoms_in_center_mode(driver, tmp_path):
    pair_data(tmp_path / "pair.data", distance=0.0)
    deck = deck_head("pair.data") + bonded(style="musen/elastic length center") + "run 10\n"
    res = run_deck(tmp_path, deck, check=False)
    expect_error(res, "coincide")
    assert "use 'length center'" not in res.output


def test_overlap_in_surface_mode_recommends_center(driver, tmp_path):
    pair_data(tmp_path / "pair.data", distance=20e-6)
    res = run_deck(tmp_path, deck_head("pair.data") + bonded() + "run 10\n", check=False)
    expect_error(res, "use 'length center'")


# ---- 9: reset_timestep ------------------------------------------------------

FINAL = """dump            fin all custom {every} final.dump id x y z
dump_modify     fin sort id format "%d %.17g %.17g %.17g"
"""


def final_positions(path):
    step, cols, arr = read_dump(path)[-1]
    return arr[:, 1:4]


@pytest.mark.parametrize("np_,reset", [(1, 0), (1, 399), (2, 399)])
def test_reset_timestep_continues_exactly(driver, tmp_path, np_, reset):
    lattice_cluster(tmp_path / "c.data", shape=(3, 2, 2))
    # reset to 399: the next step is 400 again, the step the history last held
    runs = {"split": f"run 400\nreset_timestep {reset}\n{FINAL.format(every=reset + 600)}"
                     f"run 600\n",
            "whole": f"{FINAL.format(every=1000)}run 1000\n"}
    x = {}
    for name, body in runs.items():
        d = tmp_path / name
        d.mkdir()
        (d / "c.data").write_text((tmp_path / "c.data").read_text())
        run_deck(d, deck_head("c.data", processors=PROCS[np_]) + bonded() + body, np_=np_)
        x[name] = final_positions(d / "final.dump")
    start = read_dump(tmp_path / "whole" / "final.dump")[0][2][:, 1:4]
    assert np.abs(x["whole"] - start).max() > 1e-11     # the cluster moved and deformed
    err = np.abs(x["split"] - x["whole"]).max() / SPACING
    assert err < 1e-12, err


# ---- 11: time step ----------------------------------------------------------

def critical_step(E=6e9, nu=0.3, Db=20e-6, r=R, distance=40e-6):
    """dt_crit = 2/omega_max of the pair's stiffest mode (doc formulas)."""
    m = RHO * 4 / 3 * math.pi * r ** 3
    m_red, I = m / 2, 0.4 * m * r * r
    Rb = Db / 2
    A, Ib = math.pi * Rb ** 2, math.pi * Rb ** 4 / 4
    L0 = distance - 2 * math.sqrt(r * r - Rb * Rb)
    G = E / (2 * (1 + nu))
    w2 = [E * A / L0 / m_red, G * A / L0 * (1 / m_red + distance ** 2 / 4 * 2 / I),
          E * Ib / L0 * 2 / I, G * 2 * Ib / L0 * 2 / I]
    return 2 / math.sqrt(max(w2))


def test_time_step_above_critical_is_refused(driver, tmp_path):
    pair_data(tmp_path / "pair.data")
    dt = 1.5 * critical_step()
    res = run_deck(tmp_path, deck_head("pair.data") + bonded(dt=dt) + "run 10\n",
                   check=False)
    expect_error(res, "critical step", "bond 1-2")
    # the step it names to use is 0.2 dt_crit of the closed form
    text = res.output.split("use timestep ")[1].split()[0]
    assert float(text) == pytest.approx(0.2 * critical_step(), rel=1e-4)


def test_time_step_close_to_critical_warns(driver, tmp_path):
    pair_data(tmp_path / "pair.data")
    res = run_deck(tmp_path, deck_head("pair.data") + bonded(dt=0.7 * critical_step())
                   + "run 10\n")
    assert "WARNING" in res.output and "critical step" in res.output
    quiet = run_deck(tmp_path, deck_head("pair.data") + bonded(dt=0.3 * critical_step())
                     + "run 10\n")
    assert "critical step" not in quiet.output


def test_nonfinite_bond_load_stops_the_run(driver, tmp_path):
    pair_data(tmp_path / "pair.data")
    deck = deck_head("pair.data").replace("every 1 check yes", "every 1000 check no") + \
        bonded() + """variable        big equal 1e308*10
fix             kick all addforce v_big 0 0
run             20
"""
    res = run_deck(tmp_path, deck, check=False)
    expect_error(res, "non-finite", "bond 1-2", "step")


# ---- 2: partner atom gone ---------------------------------------------------

def chain4(path, box_x=(-1e-4, 1e-4), velocities=None, bond_types=None):
    x = [(-60e-6 + 40e-6 * k, 0, 0) for k in range(4)]
    write_data(path, DataFile(positions=x, diameters=2 * R, densities=RHO,
               bonds=[(0, 1), (1, 2), (2, 3)], box=(box_x, BOX[1], BOX[2]),
               velocities=velocities, bond_types=bond_types))


@pytest.mark.parametrize("np_", [1, 2])
def test_deleted_partner_counts_lost(driver, tmp_path, np_):
    chain4(tmp_path / "c.data")
    deck = deck_head("c.data", processors=PROCS[np_]) + bonded() + COUNTS_LOST + """
thermo          10
run             10
region          gone block 50e-6 1e-4 -1e-4 1e-4 -1e-4 1e-4
delete_atoms    region gone
run             10
"""
    res = run_deck(tmp_path, deck, np_=np_)
    last = thermo_last(res)
    # atom 4 owned no bond; bond 3-4 (owner 3 survived) is the one lost
    assert last["Atoms"] == 3
    assert last["b[4]"] == 1
    assert last["b[1]"] + last["b[2]"] + last["b[4]"] == 3
    assert "bonds lost" in res.output


@pytest.mark.parametrize("np_", [1, 2])
def test_atom_lost_through_f_boundary(driver, tmp_path, np_):
    v = np.zeros((4, 3))
    v[3, 0] = 1000.0       # atom 4 leaves the box (1 um away) within a few steps
    chain4(tmp_path / "c.data", box_x=(-1e-4, 61e-6), velocities=v)
    deck = deck_head("c.data", processors=PROCS[np_]) + bonded(
        style="musen/elastic break no") + COUNTS_LOST + "thermo 10\nrun 40\n"
    res = run_deck(tmp_path, deck, np_=np_)
    last = thermo_last(res)
    assert last["Atoms"] == 3
    assert last["b[4]"] == 1 and last["b[1]"] == 2 and last["b[2]"] == 0


# ---- 5: the history follows the bond ----------------------------------------

def star_data(path):
    """atom 1 owns bond 1-2 (40 um, type 1) and bond 1-3 (60 um, type 2)."""
    write_data(path, DataFile(positions=[(0, 0, 0), (40e-6, 0, 0), (0, -60e-6, 0)],
               diameters=2 * R, densities=RHO, bonds=[(0, 1), (0, 2)],
               bond_types=[1, 2], box=BOX))


def star_deck(edit):
    coeff2 = BOND_COEFF.replace("1 ", "2 ", 1)
    return deck_head("s.data") + bonded(style="musen/elastic length center") + \
        f"bond_coeff      {coeff2}\n" + COUNTS + f"""
compute         bl all bond/musen/local
thermo          10
run             10
{edit}
run             10
"""


@pytest.mark.parametrize("edit,intact", [
    ("delete_bonds all bond 1 remove", 1),
    ("delete_bonds all bond 1", 1),
    ("group two id 2\ndelete_atoms group two", 1),
])
def test_topology_edit_keeps_history(driver, tmp_path, edit, intact):
    """Atoms at rest: every surviving bond stays at L/L0 = 1 with no energy."""
    star_data(tmp_path / "s.data")
    res = run_deck(tmp_path, star_deck(edit))
    last = thermo_last(res)
    assert last["b[1]"] == intact and last["b[2]"] == 0
    assert abs(last["b[3]"]) < 1e-30, last["b[3]"]


# ---- 8: a new D_b keeps resting bonds at rest ---------------------------------

def test_smaller_bond_diameter_keeps_rest_length(driver, tmp_path):
    x, bonds = lattice_cluster(tmp_path / "c.data", shape=(3, 2, 2), v_rms=0.0, w_rms=0.0)
    smaller = BOND_COEFF.rsplit(" ", 1)[0] + " 12e-6"
    deck = deck_head("c.data") + bonded(coeff=BOND_COEFF.replace("1e12 1e12", "1e8 1e8")) \
        + COUNTS + f"""thermo 50
run             100
bond_coeff      {smaller.replace("1e12 1e12", "1e8 1e8")}
run             100
"""
    res = run_deck(tmp_path, deck)
    last = thermo_last(res)
    assert last["b[1]"] == len(bonds) and last["b[2]"] == 0
    assert abs(last["b[3]"]) < 1e-30, last["b[3]"]


# ---- 6: a periodic bond whose length is ambiguous in the box ------------------

@pytest.mark.parametrize("np_", [1, 2])
def test_bond_near_half_periodic_box_refused(driver, tmp_path, np_):
    """x periodic, L = 100 um: a bond of 49.7 um along x is within 1 % of L/2
    (limit 49.5 um) and refused at its first use; 49 um runs."""
    box = ((-50e-6, 50e-6), BOX[1], BOX[2])
    for distance, ok in ((49.7e-6, False), (49.0e-6, True)):
        d = tmp_path / f"{distance:.3g}"
        d.mkdir()
        pair_data(d / "pair.data", distance=distance, box=box)
        deck = deck_head("pair.data", boundary="p f f", cutoff=8e-5,
                         processors=PROCS[np_]) + bonded() + "run 10\n"
        res = run_deck(d, deck, np_=np_, check=ok)
        if not ok:
            expect_error(res, "bond 1-2 at its first use", "along x",
                         "within 1 % of half the periodic box length 0.0001",
                         "enlarge the box along x")


def test_image_flags_off_the_nearest_image_warned(driver, tmp_path):
    """atoms 70 um apart along x in a 100 um periodic box, image flags 0: the
    bond is the nearest image (30 um), as stock bond styles take it; one
    warning names it"""
    pair_data(tmp_path / "pair.data", distance=70e-6,
              box=((-50e-6, 50e-6), BOX[1], BOX[2]))
    deck = deck_head("pair.data", boundary="p f f", cutoff=8e-5) + bonded() + "run 10\n"
    res = run_deck(tmp_path, deck)
    warn = [l for l in res.output.splitlines() if "WARNING" in l and "image flags" in l]
    assert len(warn) == 1 and "bond 1-2" in warn[0] and "-3e-05 along x" in warn[0], warn


# ---- 4: write_data -> read_data ---------------------------------------------

def test_write_data_round_trip(driver, tmp_path):
    x, bonds = lattice_cluster(tmp_path / "c.data", shape=(3, 3, 2), v_rms=0.8, w_rms=0.0)
    weak = BOND_COEFF.replace("1e12 1e12", "2e7 2e7")
    deck = deck_head("c.data").replace("every 1 check yes", "every 10000 check no") + \
        bonded(coeff=weak) + COUNTS + "thermo 200\nrun 1000\nwrite_data out.data\n"
    res = run_deck(tmp_path, deck)
    before = thermo_last(res)
    assert before["b[2]"] > 0 and before["b[1]"] > 0   # some bonds broke in the run
    assert "carry load" in res.output and "stress-free" in res.output
    d = tmp_path / "read"
    d.mkdir()
    (d / "out.data").write_text((tmp_path / "out.data").read_text())
    head = deck_head("out.data").replace("read_data", "bond_style      musen/elastic\n"
                                         "read_data")
    res2 = run_deck(d, head + bonded(coeff=weak) + COUNTS + "thermo 1\nrun 0\n")
    after = thermo_last(res2)
    assert after["b[1]"] == before["b[1]"] and after["b[2]"] == 0
    assert after["Atoms"] == len(x)


def test_bond_create_keeps_history(driver, tmp_path):
    """fix bond/create/musen adds bond 1-2 beside the used bond 1-3: both at rest."""
    write_data(tmp_path / "s.data", DataFile(positions=[(0, 0, 0), (40e-6, 0, 0), (0, -60e-6, 0)],
               diameters=2 * R, densities=RHO, bonds=[(0, 2)], box=BOX,
               extra_bonds_per_atom=2))
    deck = deck_head("s.data") + bonded(style="musen/elastic length center") + COUNTS + """
thermo          10
run             10
fix             bc all bond/create/musen btype 1 gap 5e-6 15e-6
run             10
"""
    res = run_deck(tmp_path, deck)
    last = thermo_last(res)
    assert last["b[1]"] == 2 and last["b[2]"] == 0
    assert abs(last["b[3]"]) < 1e-30, last["b[3]"]


def test_lost_count_survives_restart(driver, tmp_path):
    chain4(tmp_path / "c.data")
    deck = deck_head("c.data") + bonded() + COUNTS_LOST + """
run             10
group           four id 4
delete_atoms    group four
run             10
write_restart   lost.restart
"""
    run_deck(tmp_path, deck)
    again = f"""units           si
read_restart    lost.restart
atom_modify     sort 0 0.0
communicate     single cutoff 1e-4 vel yes
neighbor        2e-5 bin
neigh_modify    delay 0 every 1 check yes
pair_style      none
fix             integ all nve/sphere
timestep        {DT}
""" + COUNTS_LOST + "thermo 10\nrun 10\n"
    last = thermo_last(run_deck(tmp_path, again))
    assert last["b[4]"] == 1 and last["b[1]"] == 2
