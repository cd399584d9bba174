"""Breakage happens at the load predicted by sigma = s|F_n|/A + |M_t| R_b/I and
tau = |F_t|/A + |M_n| R_b/J, for tension, shear, bending and torsion separately.
The particles' motion is prescribed (fix move linear, or constant spins with no
integrator), so the load at step n is known in closed form."""
import math

import numpy as np
import pytest

from conftest import bonded_run_setup, deck_head, read_dump, run_deck
from liggghts_bpm.io import DataFile, write_data

R, LC, DB = 15e-6, 40e-6, 20e-6
E, NU = 6e9, 0.3
G = E / (2 * (1 + NU))
SN, ST = 150e6, 120e6   # normal and shear strength
HUGE = 1e15
DT = 1e-9
RB = DB / 2
A, I, J = math.pi * RB ** 2, math.pi * RB ** 4 / 4, math.pi * RB ** 4 / 2
L0 = LC - 2 * math.sqrt(R ** 2 - RB ** 2)     # 'length surface'
TARGET = 1000.4                                 # predicted break step (non-integer)


def cases():
    # rate such that the failure criterion is met at step TARGET
    v_tension = SN * L0 / E / (2 * DT * TARGET)          # each particle moves +-v along x
    v_shear = ST * A / (G * A / L0) / (2 * DT * TARGET)  # +-v along y
    w_bend = SN * I / RB / (E * I / L0) / (2 * DT * TARGET)   # +-w about z
    w_twist = ST * J / RB / (G * J / L0) / (2 * DT * TARGET)  # +-w about x
    return {
        "tension": dict(sn=SN, st=HUGE, move=(v_tension, 0, 0), spin=(0, 0, 0)),
        "shear": dict(sn=HUGE, st=ST, move=(0, v_shear, 0), spin=(0, 0, 0)),
        "bending": dict(sn=SN, st=HUGE, move=None, spin=(0, 0, w_bend)),
        "torsion": dict(sn=HUGE, st=ST, move=None, spin=(w_twist, 0, 0)),
    }


@pytest.mark.parametrize("mode", ["tension", "shear", "bending", "torsion"])
def test_break_at_predicted_load(driver, tmp_path, mode):
    c = cases()[mode]
    w = np.array(c["spin"])
    write_data(tmp_path / "pair.data", DataFile(positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)],
               diameters=2 * R, densities=8930.0, bonds=[(0, 1)],
               box=((-2e-4, 2e-4),) * 3, omegas=[w, -w]))
    move = ""
    if c["move"] is not None:
        vx, vy, vz = c["move"]
        move = f"""group           a1 id 1
group           a2 id 2
fix             m1 a1 move linear {vx!r} {vy!r} {vz!r}
fix             m2 a2 move linear {-vx!r} {-vy!r} {-vz!r}
"""
    deck = deck_head("pair.data") + f"""
bond_style      musen/elastic
bond_coeff      1 {E} {NU} {c['sn']} {c['st']} {DB}
pair_style      none
{move}
timestep        {DT}
compute         b all bond/musen
compute         bl all bond/musen/local
thermo_style    custom step c_b[1] c_b[2] c_b[3]
thermo          1
run             {int(TARGET) + 20}
"""
    res = run_deck(tmp_path, deck)
    th = res.thermo()
    broken = th["b[2]"]
    assert broken[0] == 0 and broken[-1] == 1, "bond did not break"
    first = int(th["Step"][np.argmax(broken > 0.5)])
    print(f"{mode}: broke at step {first}, predicted {math.ceil(TARGET)}")
    # the stored load grows linearly; criterion first met at ceil(TARGET)
    assert abs(first - math.ceil(TARGET)) <= 1, (mode, first, TARGET)
    # a broken bond transmits nothing and stays broken
    after = th["Step"] >= first
    assert np.all(th["b[1]"][after] == 0)
    assert np.all(th["b[3]"][after] == 0)
    assert np.all(th["b[3]"][~after][1:] > 0)


def test_compression_does_not_break_in_tension_criterion(driver, tmp_path):
    """s = -1 in compression: pushing the pair together by the tensile
    breaking strain must not break the bond."""
    v = SN * L0 / E / (2 * DT * TARGET)
    write_data(tmp_path / "pair.data", DataFile(positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)],
               diameters=2 * R, densities=8930.0, bonds=[(0, 1)],
               box=((-2e-4, 2e-4),) * 3))
    deck = deck_head("pair.data") + f"""
bond_style      musen/elastic
bond_coeff      1 {E} {NU} {SN} {HUGE} {DB}
pair_style      none
group           a1 id 1
group           a2 id 2
fix             m1 a1 move linear {-v!r} 0 0
fix             m2 a2 move linear {v!r} 0 0
timestep        {DT}
compute         b all bond/musen
thermo_style    custom step c_b[1] c_b[2]
thermo          100
run             {int(1.5 * TARGET)}
"""
    th = run_deck(tmp_path, deck).thermo()
    assert np.all(th["b[2]"] == 0) and np.all(th["b[1]"] == 1)


def test_local_compute_reports_the_stretched_bond(driver, tmp_path):
    """compute bond/musen/local (dump local): at step n of a prescribed
    stretch, L/L0 = 1 + 2 v n dt/L0, Fn = E A (L-L0)/L0, sigma = Fn/A."""
    v = 0.05
    write_data(tmp_path / "pair.data", DataFile(positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)],
               diameters=2 * R, densities=8930.0, bonds=[(0, 1)],
               box=((-2e-4, 2e-4),) * 3))
    deck = deck_head("pair.data") + f"""
bond_style      musen/elastic
bond_coeff      1 {E} {NU} {SN} {ST} {DB}
pair_style      none
group           a1 id 1
group           a2 id 2
fix             m1 a1 move linear {v} 0 0
fix             m2 a2 move linear {-v} 0 0
timestep        {DT}
compute         bl all bond/musen/local
dump            dl all local 500 bonds.dump c_bl[1] c_bl[2] c_bl[3] c_bl[4] c_bl[5] c_bl[6] c_bl[7] c_bl[8] c_bl[9] c_bl[10] c_bl[11]
dump_modify     dl format "%g %g %g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %g"
run             1000
"""
    run_deck(tmp_path, deck)
    lines = (tmp_path / "bonds.dump").read_text().splitlines()
    k = max(i for i, l in enumerate(lines) if l.startswith("ITEM: TIMESTEP"))
    assert int(lines[k + 1]) == 1000
    row = [float(t) for t in lines[k + 9].split()]
    strain = 2 * v * 1000 * DT / L0
    assert row[0:3] == [1, 2, 1]
    assert abs(row[3] - (1 + strain)) < 1e-9
    assert abs(row[4] - E * A * strain) < 1e-9 * E * A * strain
    assert abs(row[5]) < 1e-12 and abs(row[6]) < 1e-20 and abs(row[7]) < 1e-20
    assert abs(row[8] - E * strain) < 1e-9 * E * strain
    assert row[9] < 1e-6 * E * strain and row[10] == 0


def fixed_geometry_loading(mode):
    """Kinematics whose load grows exactly linearly (d stays along x), reaching
    the strength at step TARGET: (fix move velocity of atom 1, spins of atoms
    1 and 2, local-compute column of the load, its rate per step, stress
    column, strength, atom force per load, atom torque per load)."""
    t_break = DT * TARGET
    if mode == "tension":      # F_n = E A (2 v t)/L0
        v = SN * L0 / E / (2 * t_break)
        return (v, 0, 0), (0, 0, 0), (0, 0, 0), 4, E * A / L0 * 2 * v * DT, 8, SN, 1.0, 0.0
    if mode == "shear":        # equal spins w z: slip w Lc, F_t = G A/L0 w Lc t
        w = ST * L0 / (G * LC * t_break)
        return None, (0, 0, w), (0, 0, w), 5, G * A / L0 * w * LC * DT, 9, ST, 1.0, LC / 2
    if mode == "bending":      # +-w about z: M_t = E I/L0 2 w t
        w = SN * I / RB * L0 / (E * I * 2 * t_break)
        return None, (0, 0, w), (0, 0, -w), 7, E * I / L0 * 2 * w * DT, 8, SN, 0.0, 1.0
    # torsion: +-w about x: M_n = G J/L0 2 w t
    w = ST * J / RB * L0 / (G * J * 2 * t_break)
    return None, (w, 0, 0), (-w, 0, 0), 6, G * J / L0 * 2 * w * DT, 9, ST, 0.0, 1.0


@pytest.mark.parametrize("mode", ["tension", "shear", "bending", "torsion"])
def test_break_no_keeps_carrying_load(driver, tmp_path, mode):
    """'break no' with finite strengths: loaded to twice its strength the bond
    is never counted broken and its load (local compute and the atoms' force
    and torque) keeps growing linearly; the same deck with 'break yes' breaks
    at the predicted step."""
    move, w1, w2, col, rate, stress_col, strength, f_per_load, t_per_load = \
        fixed_geometry_loading(mode)
    nsteps, every = 2 * int(TARGET), 100
    first_broken = {}
    for breakable in ("no", "yes"):
        d = tmp_path / breakable
        d.mkdir()
        write_data(d / "pair.data", DataFile(positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)],
                   diameters=2 * R, densities=8930.0, bonds=[(0, 1)],
                   box=((-2e-4, 2e-4),) * 3, omegas=[w1, w2]))
        fix = ""
        if move is not None:
            vx, vy, vz = move
            fix = f"""group           a1 id 1
group           a2 id 2
fix             m1 a1 move linear {vx!r} {vy!r} {vz!r}
fix             m2 a2 move linear {-vx!r} {-vy!r} {-vz!r}
"""
        deck = deck_head("pair.data") + f"""
bond_style      musen/elastic break {breakable}
bond_coeff      1 {E} {NU} {SN} {ST} {DB}
pair_style      none
{fix}timestep        {DT}
compute         b all bond/musen
compute         bl all bond/musen/local
thermo_style    custom step c_b[1] c_b[2]
thermo          1
dump            dl all local {every} bonds.dump c_bl[1] c_bl[2] c_bl[3] c_bl[4] c_bl[5] c_bl[6] c_bl[7] c_bl[8] c_bl[9] c_bl[10] c_bl[11]
dump_modify     dl format "%g %g %g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %g"
dump            da all custom {every} atoms.dump id fx fy fz tqx tqy tqz
dump_modify     da sort id format "%d %.17g %.17g %.17g %.17g %.17g %.17g"
run             {nsteps}
"""
        th = run_deck(d, deck).thermo()
        broken = th["b[2]"]
        first_broken[breakable] = (int(th["Step"][np.argmax(broken > 0.5)])
                                   if broken.max() > 0 else None)
        if breakable == "yes":
            continue
        assert np.all(th["b[1]"] == 1) and np.all(broken == 0)
        lines = (d / "bonds.dump").read_text().splitlines()
        rows = {int(lines[k + 1]): [float(t) for t in lines[k + 9].split()]
                for k, l in enumerate(lines) if l.startswith("ITEM: TIMESTEP")}
        atoms = {step: arr for step, _, arr in read_dump(d / "atoms.dump")}
        assert sorted(rows) == list(range(0, nsteps + 1, every))
        tol = 1e-11 * rate * nsteps          # round-off of the summed increments
        for step, row in rows.items():
            load = rate * step
            assert row[10] == 0
            assert abs(row[col] - load) <= tol, (step, row[col], load)
            f, tq = atoms[step][0, 1:4], atoms[step][0, 4:7]
            assert abs(np.linalg.norm(f) - f_per_load * load) <= tol * max(f_per_load, 1 / LC)
            assert abs(np.linalg.norm(tq) - t_per_load * load) <= tol * max(t_per_load, LC)
        stress_end = rows[nsteps][stress_col]
        assert stress_end > 1.9 * strength
    print(f"{mode}: break no: stress {stress_end / strength:.4f} x strength at step "
          f"{nsteps}, never broken; break yes: broken at step {first_broken['yes']}")
    assert first_broken["no"] is None
    assert abs(first_broken["yes"] - math.ceil(TARGET)) <= 1


@pytest.mark.parametrize("rotation", ["objective", "musen"])
def test_local_compute_reports_shear_bending_torsion(driver, tmp_path, rotation):
    """compute bond/musen/local columns 6-10 on a pair with fixed centres and
    constant spins (no integrator), d = Lc x: omega_i = (w_tor, 0, w_bend + w_sh),
    omega_j = (-w_tor, 0, -w_bend + w_sh). After n steps (eq. 4):
      slip (w_i + w_j) x d/2 = w_sh Lc per unit time -> |F_t| = G A/L0 w_sh Lc n dt
      bending  2 w_bend n dt about z                 -> |M_t| = E I/L0 2 w_bend n dt
      torsion  2 w_tor n dt about x (the axis)       -> |M_n| = G J/L0 2 w_tor n dt
    sigma = |M_t| R_b/I (F_n = 0), tau = |F_t|/A + |M_n| R_b/J."""
    w_tor, w_bend, w_sh, nsteps = 250.0, 100.0, 40.0, 1000
    write_data(tmp_path / "pair.data", DataFile(positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)],
               diameters=2 * R, densities=8930.0, bonds=[(0, 1)],
               box=((-2e-4, 2e-4),) * 3,
               omegas=[(w_tor, 0, w_bend + w_sh), (-w_tor, 0, -w_bend + w_sh)]))
    deck = deck_head("pair.data") + f"""
bond_style      musen/elastic rotation {rotation}
bond_coeff      1 {E} {NU} {HUGE} {HUGE} {DB}
pair_style      none
timestep        {DT}
compute         bl all bond/musen/local
dump            dl all local {nsteps} bonds.dump c_bl[1] c_bl[2] c_bl[3] c_bl[4] c_bl[5] c_bl[6] c_bl[7] c_bl[8] c_bl[9] c_bl[10] c_bl[11]
dump_modify     dl format "%g %g %g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %g"
run             {nsteps}
"""
    run_deck(tmp_path, deck)
    lines = (tmp_path / "bonds.dump").read_text().splitlines()
    k = max(i for i, l in enumerate(lines) if l.startswith("ITEM: TIMESTEP"))
    assert int(lines[k + 1]) == nsteps
    row = [float(t) for t in lines[k + 9].split()]
    t = nsteps * DT
    Ft = G * A / L0 * w_sh * LC * t
    Mt = E * I / L0 * 2 * w_bend * t
    Mn = G * J / L0 * 2 * w_tor * t
    print(f"{rotation}: |F_t| {row[5]:.12e} ({Ft:.12e}), |M_n| {row[6]:.12e} ({Mn:.12e}), "
          f"|M_t| {row[7]:.12e} ({Mt:.12e})")
    assert row[0:3] == [1, 2, 1] and row[10] == 0
    assert row[3] == pytest.approx(1.0, abs=1e-14) and abs(row[4]) < 1e-12 * Ft
    assert row[5] == pytest.approx(Ft, rel=1e-11)
    assert row[6] == pytest.approx(Mn, rel=1e-11)
    assert row[7] == pytest.approx(Mt, rel=1e-11)
    assert row[8] == pytest.approx(Mt * RB / I, rel=1e-11)
    assert row[9] == pytest.approx(Ft / A + Mn * RB / J, rel=1e-11)


@pytest.mark.parametrize("np_", [1, 2])
def test_broken_bond_leaves_topology(driver, tmp_path, np_):
    """After breaking, the pair flies apart far beyond the ghost cutoff: the
    run (and a second run) goes on, the broken bond is counted once and is
    gone from the topology (write_data has no bonds)."""
    write_data(tmp_path / "pair.data", DataFile(positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)],
               diameters=2 * R, densities=8930.0, bonds=[(0, 1)],
               box=((-2e-3, 2e-3), (-2e-4, 2e-4), (-2e-4, 2e-4)),
               velocities=[(20.0, 0, 0), (-20.0, 0, 0)]))
    procs = "processors      2 1 1" if np_ == 2 else ""
    deck = deck_head("pair.data", processors=procs) + f"""
{bonded_run_setup(f"1 {E} {NU} {SN} {ST} {DB}", DT)}compute         b all bond/musen
thermo_style    custom step atoms c_b[1] c_b[2]
thermo          1000
run             20000
run             5000
write_data      after.data
"""
    res = run_deck(tmp_path, deck, np_=np_)
    th = res.thermo()
    assert th["b[1]"][-1] == 0 and np.all(th["b[2]"] == 1)
    header = (tmp_path / "after.data").read_text().split("Atoms")[0]
    assert "0 bonds" in header
    # the two particles really left each other's ghost range (1e-4 m)
    assert 20.0 * 20000 * DT > 1e-4
