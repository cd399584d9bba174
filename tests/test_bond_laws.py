"""Deck tests of the further bond laws, bond_style musen/viscoelastic (a
standard linear solid per mode, doc/bond_musen_viscoelastic.txt) and
musen/kelvin (Kelvin-Voigt, doc/bond_musen_kelvin.txt), run through
LIGGGHTS: their elastic limits equal musen/elastic bit for bit, a stretched
pair relaxes as the closed-form SLS (np 1 = np 2), a restart carries the
wider history row (and refuses a row of another law), and a Kelvin-Voigt
pair stretched at a constant rate carries the dashpot force."""
import numpy as np
import pytest

from bonded_samples import BOND_COEFF, lattice_cluster
from conftest import bonded_run_setup, deck_head, read_dump, run_deck
from liggghts_bpm.io import DataFile, write_data

R, LC, DB = 15e-6, 32e-6, 20e-6
E, NU = 6e9, 0.3
DT = 1e-9
A = np.pi * (DB / 2) ** 2
L0 = LC - 2 * np.sqrt(R ** 2 - (DB / 2) ** 2)     # 'length surface'
V = 0.05                 # each particle moves apart at V during the ramp
N_RAMP, N_HOLD = 100, 400
TAU, RATIO = 50 * DT, 0.6


def final_state(path):
    step, cols, arr = read_dump(path)[-1]
    arr = arr[np.argsort(arr[:, cols.index("id")])]
    return arr[:, 1:]


@pytest.mark.parametrize("law, extra", [("musen/viscoelastic", " 1e-7 0"),
                                        ("musen/kelvin", " 0")])
def test_elastic_limit_is_musen_elastic_bit_for_bit(driver, tmp_path, law, extra):
    """A spinning, vibrating cluster: musen/viscoelastic with ratio 0 (no
    Maxwell arm) and musen/kelvin with t_d = 0 (no dashpot) give the
    trajectory of musen/elastic to the last bit."""
    lattice_cluster(tmp_path / "cluster.data", v_rms=5e-2, w_rms=500.0)
    out = {}
    for style, coeff in (("musen/elastic", BOND_COEFF), (law, BOND_COEFF + extra)):
        d = tmp_path / style.replace("/", "_")
        d.mkdir()
        (d / "cluster.data").write_text((tmp_path / "cluster.data").read_text())
        deck = deck_head("cluster.data") + bonded_run_setup(coeff, DT, style=style) + """
dump            fin all custom 2000 final.dump id x y z vx vy vz omegax omegay omegaz
dump_modify     fin sort id format "%d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g"
run             2000
"""
        run_deck(d, deck)
        out[style] = final_state(d / "final.dump")
    assert np.array_equal(out["musen/elastic"], out[law])


def pair_data(path):
    write_data(path, DataFile(positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)], diameters=2 * R,
               densities=8930.0, bonds=[(0, 1)], box=((-2e-4, 2e-4),) * 3))


STRETCH = f"""group           a1 id 1
group           a2 id 2
timestep        {DT}
compute         bl all bond/musen/local
compute         b all bond/musen
thermo_style    custom step c_b[1] c_b[2]
thermo          100
"""

HOLD = f"""fix             m1 a1 move linear 0 0 0
fix             m2 a2 move linear 0 0 0
dump            dl all local 50 bonds.dump c_bl[1] c_bl[2] c_bl[5] c_bl[9]
dump_modify     dl format "%g %g %.17g %.17g"
run             {N_HOLD}
"""


def relaxation_deck(processors="", restart_file=None):
    """Stretch the pair at a constant rate for N_RAMP steps, then hold it."""
    return deck_head("pair.data", processors=processors) + f"""
bond_style      musen/viscoelastic
bond_coeff      1 {E} {NU} 1e12 1e12 {DB} {TAU} {RATIO}
pair_style      none
{STRETCH}fix             m1 a1 move linear {V} 0 0
fix             m2 a2 move linear {-V} 0 0
run             {N_RAMP}
unfix           m1
unfix           m2
""" + (f"write_restart   {restart_file}\n" if restart_file else "") + HOLD


def restarted_deck(restart_file, extra=""):
    return f"""units           si
read_restart    {restart_file}
atom_modify     sort 0 0.0
communicate     single cutoff 1e-4 vel yes
neighbor        2e-5 bin
neigh_modify    delay 0 every 1 check yes
{extra}pair_style      none
{STRETCH}""" + HOLD


def bond_normal_forces(path):
    """(step, normal force) of the one bond in each dump-local snapshot."""
    lines = path.read_text().splitlines()
    out = []
    for k, line in enumerate(lines):
        if line.startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            row = [float(t) for t in lines[k + 9].split()]
            assert row[0:2] == [1, 2]
            out.append((step, row[2]))
    return np.array(out)


def closed_form_tension(step):
    """SLS after a strain ramp (rate r over t_r) held since: elastic arm
    E_inf eps0 plus the Maxwell stress E_1 r tau (1 - e^{-t_r/tau}) decaying
    as e^{-(t - t_r)/tau}."""
    eps0 = 2 * V * N_RAMP * DT / L0
    t_r, t = N_RAMP * DT, step * DT
    E_inf, E_1 = (1 - RATIO) * E, RATIO * E
    s_m = E_1 * (eps0 / t_r) * TAU * (1 - np.exp(-t_r / TAU)) * np.exp(-(t - t_r) / TAU)
    return A * (E_inf * eps0 + s_m)


@pytest.mark.parametrize("np_", [1, 2])
def test_stretched_pair_relaxes_as_the_standard_linear_solid(driver, tmp_path, np_):
    pair_data(tmp_path / "pair.data")
    procs = "processors      2 1 1" if np_ == 2 else ""
    res = run_deck(tmp_path, relaxation_deck(procs), np_=np_)
    th = res.thermo()
    assert np.all(th["b[1]"] == 1) and np.all(th["b[2]"] == 0)
    f = bond_normal_forces(tmp_path / "bonds.dump")
    assert f[0, 0] == N_RAMP and f[-1, 0] == N_RAMP + N_HOLD
    expected = closed_form_tension(f[:, 0])
    print(np.column_stack([f, expected]))
    assert np.all(np.abs(f[:, 1] - expected) < 1e-8 * expected[0])
    # it really relaxed (from ~E_b eps0 towards E_inf eps0)
    assert f[0, 1] > 1.5 * f[-1, 1]


def test_restart_carries_the_maxwell_arms(driver, tmp_path):
    """Restarted after the ramp, the hold gives the same forces as the
    uninterrupted run: the Maxwell loads (columns 14..23 of the 24-double
    row) travel with the restart file."""
    ref, rst = tmp_path / "ref", tmp_path / "rst"
    for d in (ref, rst):
        d.mkdir()
        pair_data(d / "pair.data")
    run_deck(ref, relaxation_deck(restart_file="ramp.restart"))
    (rst / "ramp.restart").write_bytes((ref / "ramp.restart").read_bytes())
    run_deck(rst, restarted_deck("ramp.restart"))
    fa, fb = bond_normal_forces(ref / "bonds.dump"), bond_normal_forces(rst / "bonds.dump")
    assert np.array_equal(fa[:, 0], fb[:, 0])
    assert np.all(np.abs(fa[:, 1] - fb[:, 1]) <= 1e-12 * fa[0, 1])
    assert np.all(np.abs(fb[:, 1] - closed_form_tension(fb[:, 0])) < 1e-8 * fb[0, 1])


def test_restart_of_another_law_is_refused(driver, tmp_path):
    """A restart with musen/elastic's 16-double rows (14 + partner tag, L_c0), continued as
    musen/viscoelastic: a clear error names both widths."""
    pair_data(tmp_path / "pair.data")
    deck = deck_head("pair.data") + bonded_run_setup(BOND_COEFF, DT) + \
        "run 10\nwrite_restart   el.restart\n"
    run_deck(tmp_path, deck)
    extra = f"bond_style      musen/viscoelastic\nbond_coeff      {BOND_COEFF} 1e-7 0.5\n"
    res = run_deck(tmp_path, restarted_deck("el.restart", extra), check=False)
    assert res.returncode != 0
    assert "rows of 16 doubles" in res.output and "expects 26" in res.output, res.output[-2000:]


@pytest.mark.parametrize("coeff, message", [
    (f"1 {E} {NU} 1e12 1e12 {DB} 0 0.5", "relaxation time tau must be > 0"),
    (f"1 {E} {NU} 1e12 1e12 {DB} 1e-7 1", "modulus ratio E_1/E_b must lie in [0, 1)"),
    (f"1 {E} {NU} 1e12 1e12 {DB} 1e-7", "needs 8 values"),
])
def test_bad_viscoelastic_coefficients(driver, tmp_path, coeff, message):
    pair_data(tmp_path / "pair.data")
    deck = deck_head("pair.data") + bonded_run_setup(coeff, DT, style="musen/viscoelastic") + \
        "run 1\n"
    res = run_deck(tmp_path, deck, check=False)
    assert res.returncode != 0 and message in res.output, res.output[-2000:]


def test_kelvin_pair_at_constant_rate_carries_the_dashpot_force(driver, tmp_path):
    """musen/kelvin: stretched at the constant rate 2V/L0, the tension is
    E A (eps + t_d d eps/dt) (thermo-free: compute bond/musen/local)."""
    t_d = 30 * DT
    pair_data(tmp_path / "pair.data")
    deck = deck_head("pair.data") + f"""
bond_style      musen/kelvin
bond_coeff      1 {E} {NU} 1e12 1e12 {DB} {t_d}
pair_style      none
{STRETCH}fix             m1 a1 move linear {V} 0 0
fix             m2 a2 move linear {-V} 0 0
dump            dl all local 50 bonds.dump c_bl[1] c_bl[2] c_bl[5] c_bl[9]
dump_modify     dl format "%g %g %.17g %.17g"
run             {N_RAMP}
"""
    run_deck(tmp_path, deck)
    f = bond_normal_forces(tmp_path / "bonds.dump")
    rate = 2 * V / L0
    expected = E * A * (rate * f[:, 0] * DT + t_d * rate)
    assert f[0, 0] == 0 and f[-1, 0] == N_RAMP
    # from step 1 on (at the setup of step 0 the velocities are not set yet)
    assert np.all(np.abs(f[1:, 1] - expected[1:]) < 1e-8 * expected[-1])
    assert f[1, 1] > 1.5 * E * A * rate * f[1, 0] * DT      # the dashpot is there
