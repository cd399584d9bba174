"""Two bonded spheres oscillating in one mode: the period must match the
eigenfrequencies of the 12-DOF linearised bond stiffness (seed eqs. 1-4)."""
import numpy as np
import pytest

from conftest import bonded_run_setup, copper_mass, deck_head, read_dump, run_deck
from liggghts_bpm.io import DataFile, write_data

R = 15e-6          # particle radius
LC = 40e-6         # center distance
DB = 20e-6         # bond diameter
E, NU = 6e9, 0.3
G = E / (2 * (1 + NU))
RHO = 8930.0
DT = 2e-10
NSTEPS = 12000


def section():
    rb = DB / 2
    return np.pi * rb ** 2, np.pi * rb ** 4 / 4, np.pi * rb ** 4 / 2, rb


def surface_length():
    _, _, _, rb = section()
    return LC - 2 * np.sqrt(R ** 2 - rb ** 2)


def linearised_stiffness():
    """12x12 stiffness of one bond along x from the linear bond law:
    F_n = -k_n du_n, F_t = -k_t [du - (th_i + th_j) x d/2]_t,
    M_t = -k_b (th_i - th_j)_t, M_n = -k_tor (th_i - th_j)_n,
    F_i = F_n + F_t, F_j = -F_i, T_i = M + (-d/2) x F_t, T_j = -M - (d/2) x F_t."""
    A, I, J, _ = section()
    L0 = surface_length()
    kn, kt, kb, ktor = E * A / L0, G * A / L0, E * I / L0, G * J / L0
    n = np.array([1.0, 0, 0])
    d = LC * n
    Pt = np.eye(3) - np.outer(n, n)

    def gen_forces(q):
        ui, ti, uj, tj = q[0:3], q[3:6], q[6:9], q[9:12]
        du = ui - uj
        Fn = -kn * np.dot(du, n) * n
        Ft = -kt * Pt @ (du - np.cross(ti + tj, d / 2))
        dth = ti - tj
        M = -kb * Pt @ dth - ktor * np.dot(dth, n) * n
        Fi = Fn + Ft
        Ti = M - np.cross(d / 2, Ft)
        Tj = -M - np.cross(d / 2, Ft)
        return np.concatenate([Fi, Ti, -Fi, Tj])

    K = np.zeros((12, 12))
    for k in range(12):
        e = np.zeros(12)
        e[k] = 1.0
        K[:, k] = -gen_forces(e)
    return K


def expected_omegas():
    m = copper_mass(R, RHO)
    ip = 0.4 * m * R ** 2
    M = np.diag([m, m, m, ip, ip, ip] * 2)
    w2 = np.linalg.eigvals(np.linalg.solve(M, linearised_stiffness())).real
    return np.sqrt(np.sort(w2[w2 > 1e-6 * w2.max()])), m, ip


def closed_form(mode):
    A, I, J, _ = section()
    L0 = surface_length()
    m = copper_mass(R, RHO)
    ip = 0.4 * m * R ** 2
    return {"axial": np.sqrt(2 * E * A / L0 / m),
            "torsion": np.sqrt(2 * G * J / L0 / ip),
            "bending": np.sqrt(2 * E * I / L0 / ip),
            "shear": np.sqrt(G * A / L0 * (2 / m + LC ** 2 / (2 * ip)))}[mode]


def test_eigenvalues_match_closed_forms():
    """The 12-DOF eigenfrequencies are the closed forms (sanity of the model)."""
    w, _, _ = expected_omegas()
    for mode in ("axial", "torsion", "bending", "shear"):
        assert np.min(np.abs(w - closed_form(mode))) / closed_form(mode) < 1e-9


def measured_period(t, s):
    s = s - s.mean()
    idx = np.where((s[:-1] < 0) & (s[1:] >= 0))[0]
    assert len(idx) >= 4, "too few oscillations to measure a period"
    tc = t[idx] - s[idx] * (t[idx + 1] - t[idx]) / (s[idx + 1] - s[idx])
    return (tc[-1] - tc[0]) / (len(tc) - 1)


MODES = {
    # mode: (v1, w1, v2, w2, signal column)
    "axial": lambda m, ip: ((1e-3, 0, 0), (0, 0, 0), (-1e-3, 0, 0), (0, 0, 0), "vx"),
    "torsion": lambda m, ip: ((0, 0, 0), (10, 0, 0), (0, 0, 0), (-10, 0, 0), "omegax"),
    "bending": lambda m, ip: ((0, 0, 0), (0, 0, 10), (0, 0, 0), (0, 0, -10), "omegaz"),
    # shear mode without the rigid-rotation zero mode: total angular momentum 0
    "shear": lambda m, ip: ((0, 1e-3, 0), (0, 0, -LC * m * 1e-3 / (2 * ip)),
                            (0, -1e-3, 0), (0, 0, -LC * m * 1e-3 / (2 * ip)), "vy"),
}


@pytest.mark.parametrize("mode", list(MODES))
def test_two_particle_period(driver, tmp_path, mode):
    m = copper_mass(R, RHO)
    ip = 0.4 * m * R ** 2
    v1, w1, v2, w2, col = MODES[mode](m, ip)
    write_data(tmp_path / "pair.data",DataFile(
               positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)],
               diameters=2 * R, densities=RHO, bonds=[(0, 1)],
               box=((-1e-4, 1e-4),) * 3, velocities=[v1, v2], omegas=[w1, w2]))
    deck = deck_head("pair.data") + f"""
{bonded_run_setup(f"1 {E} {NU} 1e12 1e12 {DB}", DT)}dump            d all custom 1 traj.dump id vx vy omegax omegaz
dump_modify     d sort id
run             {NSTEPS}
"""
    run_deck(tmp_path, deck)
    snaps = read_dump(tmp_path / "traj.dump")
    cols = snaps[0][1]
    t = np.array([s[0] for s in snaps]) * DT
    sig = np.array([s[2][0, cols.index(col)] for s in snaps])
    T = measured_period(t, sig)
    w_all, _, _ = expected_omegas()
    w_expect = closed_form(mode)
    assert np.min(np.abs(w_all - w_expect)) / w_expect < 1e-9
    T_expect = 2 * np.pi / w_expect
    print(f"{mode}: period {T:.6e} s, closed form {T_expect:.6e} s, "
          f"rel. diff {(T - T_expect) / T_expect:+.2e}")
    assert abs(T - T_expect) / T_expect < 0.005, (mode, T, T_expect)


def log_decrement_ratio(t, v):
    """Damping ratio zeta from the successive maxima of a decaying oscillation:
    delta = ln(v_k/v_k+1) = 2 pi zeta / sqrt(1 - zeta^2)."""
    k = np.where((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:]) & (v[1:-1] > 0))[0] + 1
    assert len(k) >= 3, "too few maxima to measure the decay"
    delta = np.mean(np.log(v[k[:-1]] / v[k[1:]]))
    return delta / np.sqrt(4 * np.pi ** 2 + delta ** 2)


def test_bond_damping_is_a_fraction_of_critical_before_and_after_a_mass_change(driver, tmp_path):
    """Bond damping BETA x critical (2 BETA sqrt(k_n m_red)) gives the axial mode the damping ratio BETA.
    The bond style keeps each bond's damping coefficients during a run; a `set density` between two runs
    (as in.mass_scale does) must give coefficients of the new masses: the ratio stays BETA (stale ones
    from the old masses would give BETA/2 at four times the density) and the period doubles."""
    beta = 0.05
    write_data(tmp_path / "pair.data", DataFile(positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)],
               diameters=2 * R, densities=RHO, bonds=[(0, 1)], box=((-1e-4, 1e-4),) * 3,
               velocities=[(1e-3, 0, 0), (-1e-3, 0, 0)], omegas=[(0, 0, 0), (0, 0, 0)]))
    w = closed_form("axial")
    steps = int(round(6 * 2 * np.pi / w / DT))
    deck = deck_head("pair.data") + f"""
bond_style      musen/elastic damping {beta}
bond_coeff      1 {E} {NU} 1e12 1e12 {DB}
pair_style      none
fix             integ all nve/sphere
timestep        {DT}
dump            d all custom 1 traj1.dump id vx
dump_modify     d sort id
run             {steps}
undump          d
set             group all density {4 * RHO}
velocity        all set 0 0 0
set             atom 1 vx 1e-3
set             atom 2 vx -1e-3
dump            d2 all custom 1 traj2.dump id vx
dump_modify     d2 sort id
run             {2 * steps}
"""
    run_deck(tmp_path, deck)
    out = []
    for name, n in (("traj1.dump", steps), ("traj2.dump", 2 * steps)):
        snaps = read_dump(tmp_path / name)
        cols = snaps[0][1]
        t = np.array([s[0] for s in snaps]) * DT
        v = np.array([s[2][0, cols.index("vx")] for s in snaps])
        out.append((log_decrement_ratio(t, v), measured_period(t, v)))
    (z1, T1), (z2, T2) = out
    print(f"zeta {z1:.4f} then {z2:.4f} (BETA {beta}); period {T1:.4e} then {T2:.4e} s")
    assert z1 == pytest.approx(beta, rel=0.05)
    assert z2 == pytest.approx(beta, rel=0.05)
    assert T2 / T1 == pytest.approx(2.0, rel=0.01)
