"""fix bend/roller: Hertzian sphere-cylinder contact of a rigid roller.

All expected values are closed forms (Hertz with the equivalent radius
R_e = sqrt(R' R''), Hertz impact time (exact quadrature), Mindlin tangential stiffness,
Coulomb limit) or an independent ODE solve (damped restitution), never the
code's own output. Set BPM_DRIVER to run the
decks with another build of the driver (default: build/liggghts-bpm).
"""

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from conftest import copper_mass, deck_head, read_dump, run_deck
from liggghts_bpm.io import DataFile, write_data

# copper sphere, steel roller
R_P, E_P, NU_P, RHO = 15e-6, 120e9, 0.34, 8930.0
R_R, E_R, NU_R = 5e-4, 200e9, 0.3
MU = 0.3
BOX = ((-1e-3, 1e-3),) * 3
PARTICLE = f"particle_youngs {E_P!r} particle_poisson {NU_P!r}"
DIMS = "xyz"


# ---------------------------------------------------------------- closed forms
E_STAR = 1.0 / ((1 - NU_P ** 2) / E_P + (1 - NU_R ** 2) / E_R)
G_STAR = 1.0 / ((2 - NU_P) / (E_P / (2 * (1 + NU_P)))
                + (2 - NU_R) / (E_R / (2 * (1 + NU_R))))
R_E = np.sqrt(R_P * (1.0 / (1.0 / R_P + 1.0 / R_R)))
MASS = copper_mass(R_P, RHO)


def hertz(delta):
    delta = np.maximum(np.asarray(delta, dtype=float), 0.0)
    return 4.0 / 3.0 * E_STAR * np.sqrt(R_E) * delta ** 1.5


def k_t(delta):
    return 8.0 * G_STAR * np.sqrt(R_E * delta)


# ---------------------------------------------------------------- helpers
def perp_dims(axis):
    return [k for k in range(3) if k != axis]


def roller_args(axis, pos, extra=""):
    """'axis A  c1 V1  c2 V2  radius R ...' for an axis position pos (2,)."""
    p = perp_dims(axis)
    return (f"axis {DIMS[axis]} {DIMS[p[0]]} {pos[0]!r} {DIMS[p[1]]} {pos[1]!r} "
            f"radius {R_R!r} {extra}").strip()


def spheres_data(path, positions, velocities=None, omegas=None):
    positions = np.atleast_2d(positions)
    write_data(path, DataFile(positions=positions, diameters=2 * R_P, densities=RHO,
               bonds=[], box=BOX, velocities=velocities, omegas=omegas))


def deck(data, fix, body, processors="", skin=2e-5, dt=1e-9, every=1):
    return deck_head(data, skin=skin, processors=processors) + f"""
pair_style      none
fix             roll all bend/roller {fix}
timestep        {dt!r}
thermo_style    custom step f_roll[1] f_roll[2] f_roll[3] f_roll[4] f_roll[5] f_roll[6]
thermo_modify   format float %.15g
thermo          {every}
""" + body


def roller_force(th):
    return np.stack([th[f"roll[{k}]"] for k in (1, 2, 3)], axis=1)


def roller_disp(th):
    return np.stack([th[f"roll[{k}]"] for k in (4, 5, 6)], axis=1)


def place(axis, axis_pos, delta, angle, along=3e-5):
    """Sphere centre at overlap delta with the roller, at `angle` in the plane
    perpendicular to the axis; returns (centre, unit normal axis -> centre)."""
    p = perp_dims(axis)
    n = np.zeros(3)
    n[p[0]], n[p[1]] = np.cos(angle), np.sin(angle)
    c = np.zeros(3)
    c[p[0]], c[p[1]] = axis_pos
    c[axis] = along
    return c + (R_R + R_P - delta) * n, n


# ---------------------------------------------------------------- 1. static Hertz
STATIC = [(1, 0.001, 0.3), (1, 0.005, 1.1), (1, 0.01, -2.0),
          (0, 0.005, 2.5), (2, 0.005, -0.7)]


@pytest.mark.parametrize("axis,frac,angle", STATIC)
def test_static_hertz_force(exe, tmp_path, axis, frac, angle):
    axis_pos = (1.2e-4, -0.7e-4)
    delta = frac * R_P
    c, n = place(axis, axis_pos, delta, angle)
    # second sphere just out of reach: must feel nothing
    c2, _ = place(axis, axis_pos, -1e-9, angle + np.pi)
    spheres_data(tmp_path / "s.data", [c, c2])
    text = deck("s.data", roller_args(axis, axis_pos, PARTICLE), """
dump            d all custom 1 f.dump id fx fy fz tqx tqy tqz
dump_modify     d sort id format "%d %.17g %.17g %.17g %.17g %.17g %.17g"
run             0
""")
    th = run_deck(tmp_path, text, executable=exe).thermo()
    F = roller_force(th)[0]
    expected = -hertz(delta) * n          # the sphere pushes the roller away
    print(f"axis {DIMS[axis]} delta/r={frac}: |F| = {np.linalg.norm(F):.9e} N, "
          f"Hertz {hertz(delta):.9e} N")
    assert np.linalg.norm(F - expected) <= 1e-9 * hertz(delta)
    assert F @ n < 0
    _, cols, arr = read_dump(tmp_path / "f.dump")[0]
    f_atoms = arr[:, [cols.index(k) for k in ("fx", "fy", "fz")]]
    assert np.allclose(f_atoms[0], -F, rtol=0, atol=1e-12 * hertz(delta))
    assert np.all(f_atoms[1] == 0.0)
    assert np.all(arr[:, [cols.index(k) for k in ("tqx", "tqy", "tqz")]] == 0.0)
    assert np.all(roller_disp(th) == 0.0)


def test_no_force_when_not_touching(exe, tmp_path):
    c, _ = place(1, (0.0, 0.0), -1e-7, 0.4)
    spheres_data(tmp_path / "s.data", [c])
    text = deck("s.data", roller_args(1, (0.0, 0.0), PARTICLE), "run 10\n")
    th = run_deck(tmp_path, text, executable=exe).thermo()
    assert np.all(roller_force(th) == 0.0)


def test_property_global_constants(exe, tmp_path):
    """Particle constants from fix property/global (no keywords) give the same
    Hertz force; they win over the keywords (with a warning)."""
    delta = 0.005 * R_P
    c, n = place(1, (0.0, 0.0), delta, 0.9)
    spheres_data(tmp_path / "s.data", [c])
    props = f"""fix             m1 all property/global youngsModulus peratomtype {E_P!r}
fix             m2 all property/global poissonsRatio peratomtype {NU_P!r}
"""
    for extra, warn in (("", False), ("particle_youngs 1e9 particle_poisson 0.1", True)):
        text = deck("s.data", roller_args(1, (0.0, 0.0), extra), "run 0\n")
        text = text.replace("pair_style      none\n", "pair_style      none\n" + props)
        res = run_deck(tmp_path, text, executable=exe)
        F = roller_force(res.thermo())[0]
        assert np.linalg.norm(F + hertz(delta) * n) <= 1e-9 * hertz(delta)
        assert ("keyword 'particle_youngs' ignored" in res.output) == warn


# ---------------------------------------------------------------- 2. moving roller
def test_moving_roller_load_deflection(exe, tmp_path):
    gap, v, dt, nsteps = 2e-7, 1.0, 1e-9, 400
    z0 = R_R + R_P + gap
    spheres_data(tmp_path / "s.data", [(0.0, 0.0, 0.0)])
    text = deck("s.data", roller_args(1, (0.0, z0), f"velocity 0 0 {-v!r} " + PARTICLE),
                f"run {nsteps}\n", dt=dt, every=5)
    th = run_deck(tmp_path, text, executable=exe).thermo()
    F, D = roller_force(th), roller_disp(th)
    step = th["Step"]
    # the displacement is v t, only along z
    assert np.allclose(D[:, 2], -v * dt * step, rtol=1e-12, atol=1e-22)
    assert np.all(D[:, :2] == 0.0)
    assert np.all(F[:, :2] == 0.0)
    push = v * dt * step - gap                # roller travel beyond the gap
    apart = push < -1e-12
    assert np.all(F[apart, 2] == 0.0)
    assert (push > 1e-12).sum() > 30 and apart.sum() > 30
    # the roller is pushed back up (+z) by the sphere below it, with Hertz(push)
    err = np.abs(F[:, 2] - hertz(push)).max() / hertz(push).max()
    print(f"max |F - Hertz(displacement - gap)| / F_max = {err:.2e}, "
          f"F_max = {F[:, 2].max():.6e} N")
    assert err < 1e-6
    # F ~ push^1.5
    sel = push > 0.1 * push.max()
    slope = np.polyfit(np.log(push[sel]), np.log(F[sel, 2]), 1)[0]
    assert abs(slope - 1.5) < 1e-3


def test_roller_velocity_from_a_variable(exe, tmp_path):
    """velocity v_name: an equal-style variable evaluated every step, the roller moving from step n-1 to n with
    v(n). A loading plan (fast, a linear ramp down, slow) gives the displacement sum_n v(n) dt, in closed form,
    and the same Hertz force on the sphere as a constant-speed roller at the same displacement."""
    dt, v_slow, factor, n_a, n_b, nsteps = 1e-9, 0.5, 4.0, 100, 200, 400
    gap = 2e-7
    z0 = R_R + R_P + gap
    spheres_data(tmp_path / "s.data", [(0.0, 0.0, 0.0)])
    plan = (f"variable vz equal -{v_slow!r}*(1+({factor!r}-1)*((step<={n_a})+(step>{n_a})*(step<{n_b})*"
            f"({n_b}-step)/({n_b}-{n_a})))\n")
    text = deck("s.data", roller_args(1, (0.0, z0), "velocity 0 0 v_vz " + PARTICLE),
                f"run {nsteps}\n", dt=dt, every=1).replace("fix             roll", plan + "fix             roll", 1)
    th = run_deck(tmp_path, text, executable=exe).thermo()
    n = np.arange(1, nsteps + 1)
    ramp = np.where(n <= n_a, 1.0, np.where(n < n_b, (n_b - n) / (n_b - n_a), 0.0))
    v = v_slow * (1 + (factor - 1) * ramp)
    expected = -np.concatenate([[0.0], np.cumsum(v * dt)])[th["Step"].astype(int)]
    D, F = roller_disp(th), roller_force(th)
    assert np.allclose(D[:, 2], expected, rtol=1e-12, atol=1e-22)
    push = -D[:, 2] - gap
    touching = push > 1e-9
    assert touching.sum() > 50
    assert np.allclose(F[touching, 2], hertz(push[touching]), rtol=1e-6)


def test_roller_velocity_variable_errors(exe, tmp_path):
    cases = {"": "variable 'vz' of the velocity does not exist",
             "variable vz atom x\n": "variable 'vz' of the velocity must be an equal-style variable",
             "variable vz equal exp(1000)\n": "velocity is not a finite number"}
    for k, (define, message) in enumerate(cases.items()):
        text = deck("s.data", GOOD + " velocity 0 0 v_vz", "run 1\n").replace(
            "fix             roll", define + "fix             roll", 1)
        (tmp_path / str(k)).mkdir()
        spheres_data(tmp_path / str(k) / "s.data", [(0.0, 0.0, 0.0)])
        res = run_deck(tmp_path / str(k), text, check=False, executable=exe)
        assert "ERROR" in res.output and message in res.output, res.output[-2000:]


# ---------------------------------------------------------------- 3. impact
def contact_time(v0):
    """Hertz impact time t_c = 2.87 (m^2/(R_e E*^2 v0))^(1/5)."""
    return 2.87 * (MASS ** 2 / (R_E * E_STAR ** 2 * v0)) ** 0.2


def elastic_rebound_error_bound(v0, dt):
    """|v_out/v0 - 1| of velocity Verlet on a Hertz impact: the shadow energy
    is exact at delta = 0, so what is left comes from the two steps straddling
    entry and exit, where the force k (v dt)^1.5 acts for part of a step:
    (omega dt)^2 (dt/t_c)^(1/2), omega = pi/t_c (measured: ~dt^2.5)."""
    t_c = contact_time(v0)
    return (np.pi * dt / t_c) ** 2 * np.sqrt(dt / t_c)


def damped_restitution_error_bound(v0, dt, beta):
    """nve/sphere evaluates forces with the half-step velocity v(t) - a dt/2,
    so the dashpot 2 BETA sqrt(k_n m) v_n is off by ~ omega dt/2 of itself:
    relative error of e ~ BETA omega dt, omega = pi/t_c."""
    return beta * np.pi * dt / contact_time(v0)


def hertz_restitution_ode(beta, v0):
    """Restitution of the damped Hertz law of bpm_roller_contact.h by an
    independent ODE solve: m u' = -max(0, 4/3 E* sqrt(R_e) delta^1.5
    + BETA 2 sqrt(k_n m) u), k_n = 2 E* sqrt(R_e delta), u = d(delta)/dt = -v_n,
    from delta = 0, u = v0 until delta = 0 again."""
    def rhs(t, y):
        delta, u = max(y[0], 0.0), y[1]
        k_n = 2 * E_STAR * np.sqrt(R_E * delta)
        F_n = hertz(delta) + beta * 2 * np.sqrt(k_n * MASS) * u
        return [u, -max(F_n, 0.0) / MASS]

    def separated(t, y):
        return y[0]
    separated.terminal, separated.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 3 * contact_time(v0)), [0.0, v0], method="DOP853",
                    rtol=1e-10, atol=[1e-22, 1e-14], events=separated)
    assert sol.status == 1                              # ended by separation
    return -sol.y_events[0][0][1] / v0


def test_elastic_impact_rebound_and_contact_time(exe, tmp_path):
    v0, dt, nsteps = 1.0, 1e-10, 2500
    gap = 1e-9
    c = np.array([0.0, 0.0, R_R + R_P + gap])
    spheres_data(tmp_path / "s.data", [c], velocities=[(0.0, 0.0, -v0)])
    text = deck("s.data", roller_args(1, (0.0, 0.0), PARTICLE), f"""
fix             integ all nve/sphere
variable        vz equal vz[1]
variable        vx equal vx[1]
thermo_style    custom step f_roll[1] f_roll[2] f_roll[3] f_roll[4] f_roll[5] f_roll[6] v_vz v_vx
thermo_modify   format float %.17g
run             {nsteps}
""", dt=dt)
    th = run_deck(tmp_path, text, executable=exe).thermo()
    Fz = -th["roll[3]"]                       # force on the sphere, +z
    in_contact = Fz > 0
    t_c = in_contact.sum() * dt
    # peak force from energy balance: delta_max = (15 m v^2 / (16 E* sqrt(R_e)))^(2/5)
    d_max = (15 * MASS * v0 ** 2 / (16 * E_STAR * np.sqrt(R_E))) ** 0.4
    # exact Hertz impact time: t_c = 2 delta_max/v0 int_0^1 dx / sqrt(1 - x^2.5)
    t_c_theory = 2 * d_max / v0 * quad(lambda x: 1 / np.sqrt(1 - x ** 2.5), 0, 1)[0]
    v_out = th["vz"][-1]
    print(f"rebound {v_out:.12f} m/s (in {v0}); contact {t_c:.4e} s, "
          f"Hertz {t_c_theory:.4e} s ({(t_c / t_c_theory - 1) * 100:+.2f} %); "
          f"F_max {Fz.max():.9e} N, Hertz {hertz(d_max):.9e} N")
    assert not in_contact[-1] and in_contact.any()
    assert abs(v_out / v0 - 1) < elastic_rebound_error_bound(v0, dt)
    assert abs(t_c - t_c_theory) <= 2 * dt        # steps counted: one at each end
    # peak sampled within a step of it, Verlet's shadow energy: O((omega dt)^2)
    assert abs(Fz.max() / hertz(d_max) - 1) < (np.pi * dt / t_c_theory) ** 2
    assert np.all(th["vx"] == 0.0)


def rebound_speed(exe, tmp_path, v0, extra, nsteps=4000, dt=1e-10):
    c = np.array([0.0, 0.0, R_R + R_P + 1e-9])
    spheres_data(tmp_path / "s.data", [c], velocities=[(0.0, 0.0, -v0)])
    text = deck("s.data", roller_args(1, (0.0, 0.0), PARTICLE + " " + extra), f"""
fix             integ all nve/sphere
variable        vz equal vz[1]
thermo_style    custom step f_roll[3] v_vz
thermo_modify   format float %.17g
run             {nsteps}
""", dt=dt, every=nsteps)
    th = run_deck(tmp_path, text, executable=exe).thermo()
    assert th["roll[3]"][-1] == 0.0                  # contact is over
    return th["vz"][-1]


def test_elastic_rebound_at_half_time_step(exe, tmp_path):
    """The undamped rebound speed at dt and dt/2 both within the integrator's
    error bound (which shrinks ~6x from dt to dt/2)."""
    v0 = 1.0
    for dt, nsteps in ((1e-10, 2000), (5e-11, 4000)):
        d = tmp_path / f"dt{dt:g}"
        d.mkdir()
        e = rebound_speed(exe, d, v0, "", nsteps=nsteps, dt=dt) / v0
        bound = elastic_rebound_error_bound(v0, dt)
        print(f"dt {dt:g}: |e - 1| = {abs(e - 1):.2e}, bound {bound:.2e}")
        assert abs(e - 1) < bound


def test_damping_restitution_vs_ode(exe, tmp_path):
    """Restitution of the damped contact against the same damped Hertz law
    integrated by solve_ivp (rtol 1e-10), within the half-step dashpot error
    BETA omega dt. F = k delta^1.5 + c delta^0.25 d(delta)/dt is scale invariant
    (delta ~ v^0.8, t ~ v^-0.2): e does not depend on the impact speed."""
    dt = 1e-10
    e = {}
    for beta in (0.05, 0.2):
        e_ode = hertz_restitution_ode(beta, 1.0)
        for v0 in (0.5, 2.0):
            d = tmp_path / f"b{beta}_v{v0}"
            d.mkdir()
            e[beta, v0] = rebound_speed(exe, d, v0, f"damping {beta}", dt=dt) / v0
            assert abs(hertz_restitution_ode(beta, v0) / e_ode - 1) < 1e-8
            bound = damped_restitution_error_bound(v0, dt, beta)
            print(f"BETA {beta} v0 {v0}: e = {e[beta, v0]:.9f}, ODE {e_ode:.9f}, "
                  f"relative error {e[beta, v0] / e_ode - 1:+.2e} (bound {bound:.2e})")
            assert abs(e[beta, v0] / e_ode - 1) < bound
    assert 0.3 < e[0.2, 0.5] < e[0.05, 0.5] < 0.99


# ---------------------------------------------------------------- 4. MPI
def test_np1_np2_same_forces(exe, tmp_path):
    """Spheres hitting and sliding along a roller (axis x) across the processor
    boundary x = 0, with friction: some cross it during contact, so their
    tangential springs must migrate with them."""
    # fast spheres slide (and trigger the reneighborings that migrate atoms),
    # slow ones stick on a loaded spring while they cross x = 0
    angles = [0.3, 1.4, 2.2, -0.5, -1.9, 3.0, 0.8, -2.6]
    xs = [-1.5e-6, 1.2e-6, -0.8e-6, 4e-5, -6e-5, 0.5e-6, -2e-8, 1.5e-8]
    vxs = [25.0, -25.0, 20.0, 5.0, 5.0, -15.0, 0.5, -0.4]
    vns = [1.0, 0.8, 1.2, 0.6, 0.9, 1.1, 1.0, 0.7]
    pos, vel = [], []
    for a, x, vx, vn in zip(angles, xs, vxs, vns):
        c, n = place(0, (0.0, 0.0), -2e-9, a, along=x)
        pos.append(c)
        vel.append(-vn * n + np.array([vx, 0, 0]))
    out = {}
    for np_ in (1, 2):
        d = tmp_path / f"np{np_}"
        d.mkdir()
        spheres_data(d / "s.data", pos, velocities=vel)
        text = deck("s.data", roller_args(0, (0.0, 0.0), f"friction {MU} " + PARTICLE), """
fix             integ all nve/sphere
dump            d all custom 2500 x.dump id x y z vx vy vz
dump_modify     d sort id format "%d %.17g %.17g %.17g %.17g %.17g %.17g"
run             2500
""", processors="processors      2 1 1" if np_ == 2 else "", skin=1e-6,
                    dt=1e-10, every=5)
        res = run_deck(d, text, np_=np_, executable=exe)
        out[np_] = (roller_force(res.thermo()), read_dump(d / "x.dump"), res)
    Fa, Fb = out[1][0], out[2][0]
    scale = np.abs(Fa).max()
    assert scale > 1e-3 and np.abs(Fa[:, 0]).max() > 1e-4     # friction along x acted
    err = np.abs(Fa - Fb).max() / scale
    x_end = out[1][1][-1][2][:, 1]
    crossed = np.sum(np.sign(x_end) != np.sign(xs))
    print(f"np1 vs np2: max |dF| / F_max = {err:.2e}; {crossed} spheres crossed x = 0")
    assert crossed >= 5
    assert "Neighbor list builds = 0" not in out[2][2].output
    assert err < 1e-9
    assert np.abs(out[1][1][-1][2] - out[2][1][-1][2]).max() < 1e-12


@pytest.mark.parametrize("spheres", ["moving", "still", "wiggling"])
def test_candidate_list_equals_full_scan(exe, tmp_path, spheres):
    """Between reneighborings the roller visits only the atoms it listed within R + r + 1.5 skin of its axis. The
    forces, springs and trajectories must be those of a scan of every atom at every step (`check no`: no list):
    with the roller travelling many skins onto still spheres (no reneighboring: the list follows the roller), onto
    spheres that slide and rise (reneighboring), and onto spheres wiggling towards it and back by 0.45 skin (never
    reneighboring, each listed or not at any phase: an atom can come skin closer than where it was listed)."""
    skin, dt = 1e-7, 1e-10
    z0 = R_R + R_P
    if spheres == "wiggling":
        v_roll, nsteps = 0.34, 6000               # listed every 0.37 wiggle periods; 2 skins of travel
        gaps = list(np.arange(0.5, 2.6, 0.1) * skin)
    else:
        v_roll, nsteps = 2.0, 3000                # 6 skins of travel
        gaps = [-2e-9, 5e-8, 1.5e-7, 2.5e-7, 3.5e-7, 5e-7]    # beyond R + r + 1.5 skin: listed later
    pos, vel = [], []
    for k, g in enumerate(gaps):
        tilt, spacing = (0.01, 3e-5) if spheres == "wiggling" else (0.04, 4e-5)
        c, n = place(1, (0.0, z0), -g, -np.pi / 2 + tilt * (k - 2), along=(k - 2.5) * spacing)
        pos.append(c)
        vel.append((1.5 if k % 2 else -1.0, 0.0, 0.5 * (k % 3)))   # sliding, some rising (reneighboring)
    pos.append((3e-4, 0.0, 0.0))                                   # never near the roller
    vel.append((0.0, 0.0, 0.0))
    motion = {"moving": "fix             integ all nve/sphere",
              "still": "",
              "wiggling": f"fix             wig all move wiggle NULL NULL {0.45 * skin!r} {2000 * dt!r} units box"}
    out = {}
    for check in ("yes", "no"):
        d = tmp_path / check
        d.mkdir()
        spheres_data(d / "s.data", pos, velocities=vel if spheres == "moving" else None)
        text = deck("s.data", roller_args(1, (0.0, z0), f"velocity 0 0 {-v_roll!r} friction {MU} " + PARTICLE),
                    f"""
{motion[spheres]}
dump            d all custom {nsteps} x.dump id x y z vx vy vz omegax omegay omegaz
dump_modify     d sort id format "%d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g"
run             {nsteps}
""", skin=skin, dt=dt, every=10).replace("check yes", f"check {check}")
        res = run_deck(d, text, executable=exe)
        out[check] = (roller_force(res.thermo()), read_dump(d / "x.dump")[-1][2], res.output)
    F_list, F_scan = out["yes"][0], out["no"][0]
    builds = [int(line.split("=")[1]) for line in out["yes"][2].splitlines()
              if line.startswith("Neighbor list builds")]
    assert np.abs(F_scan[:, 2]).max() > 1e-3                  # contact
    if spheres == "moving":
        assert np.abs(F_scan[:, 0]).max() > 1e-5               # friction along the axis' normal plane
        # the farthest sphere (gap 5e-7 > R + r + 1.5 skin at the start) was reached: its vertical speed changed
        assert abs(out["no"][1][5, 6] - vel[5][2]) > 1e-3
        assert builds and builds[-1] >= 2
        assert np.array_equal(out["yes"][1], out["no"][1])
    else:
        assert builds == [0]                                   # only the roller's travel renews the list
    assert np.array_equal(F_list, F_scan)


# ---------------------------------------------------------------- 5. friction
@pytest.mark.parametrize("case", ["along_axis", "around_axis", "roller_moves"])
def test_friction_saturates_at_coulomb_limit(exe, tmp_path, case):
    delta, v, dt, nsteps = 0.005 * R_P, 0.1, 1e-9, 400
    c = np.array([0.0, 0.0, R_R + R_P - delta])        # on top of an axis-y roller
    vel = {"along_axis": (0.0, v, 0.0), "around_axis": (v, 0.0, 0.0),
           "roller_moves": (0.0, 0.0, 0.0)}[case]
    extra = f"friction {MU} " + PARTICLE
    if case == "roller_moves":
        extra = f"velocity 0 {v!r} 0 " + extra          # along its own axis
    spheres_data(tmp_path / "s.data", [c], velocities=[vel])
    text = deck("s.data", roller_args(1, (0.0, 0.0), extra), f"""
dump            d all custom {nsteps} t.dump id fx fy fz tqx tqy tqz
dump_modify     d sort id format "%d %.17g %.17g %.17g %.17g %.17g %.17g"
run             {nsteps}
""", dt=dt)
    th = run_deck(tmp_path, text, executable=exe).thermo()
    F = roller_force(th)
    Fn = hertz(delta)
    t_dir = {"along_axis": np.array([0, 1.0, 0]), "around_axis": np.array([1.0, 0, 0]),
             "roller_moves": np.array([0, -1.0, 0])}[case]
    # force on the roller: -Fn along z, friction along the particle's sliding
    # direction relative to the roller
    assert np.allclose(F[:, 2], -Fn, rtol=1e-9, atol=0)
    Ft = F @ t_dir
    assert np.abs(F - np.outer(Ft, t_dir) - np.outer(F[:, 2], [0, 0, 1])).max() < 1e-12 * Fn
    # spring phase: F_t = k_t v t (Mindlin), then the Coulomb limit mu Fn
    expected = np.minimum(k_t(delta) * v * dt * th["Step"], MU * Fn)
    err = np.abs(Ft - expected).max() / (MU * Fn)
    n_sat = MU * Fn / (k_t(delta) * v * dt)
    print(f"{case}: k_t = {k_t(delta):.6e} N/m, saturates after {n_sat:.1f} steps; "
          f"final F_t = {Ft[-1]:.9e} N = {Ft[-1] / Fn:.9f} Fn; max err {err:.2e}")
    assert 50 < n_sat < nsteps - 50
    assert err < 1e-9
    assert abs(Ft[-1] - MU * Fn) < 1e-9 * Fn
    # torque on the sphere: (-(r - delta/2) n) x F_t,particle, n = +z
    _, cols, arr = read_dump(tmp_path / "t.dump")[-1]
    tq = arr[0, [cols.index(k) for k in ("tqx", "tqy", "tqz")]]
    lever = R_P - delta / 2
    tq_expected = np.cross(-lever * np.array([0, 0, 1.0]), -MU * Fn * t_dir)
    assert np.abs(tq - tq_expected).max() < 1e-9 * MU * Fn * lever


# ---------------------------------------------------------------- 6. restart
def restart_deck(fix_args, body, read_restart=None, data=None, processors=""):
    if read_restart is None:
        return deck(data, fix_args, body, processors=processors)
    head = f"""units           si
read_restart    {read_restart}
atom_modify     sort 0 0.0
communicate     single cutoff 1e-4 vel yes
neighbor        2e-5 bin
neigh_modify    delay 0 every 1 check yes
pair_style      none
fix             roll all bend/roller {fix_args}
timestep        1e-9
thermo_style    custom step f_roll[1] f_roll[2] f_roll[3] f_roll[4] f_roll[5] f_roll[6]
thermo_modify   format float %.15g
thermo          1
"""
    return head + body


@pytest.mark.parametrize("np_", [1, 2])
def test_restart_keeps_displacement_and_springs(exe, tmp_path, np_):
    gap, v, n1, n2 = 5e-8, 0.5, 300, 300
    z0 = R_R + R_P + gap
    # two spheres (one per rank with np 2) sliding along the axis while the
    # roller comes down onto them: springs are loaded at the restart
    spheres_data(tmp_path / "s.data", [(-1e-6, -2e-4, 0.0), (1e-6, 2e-4, 0.0)],
                 velocities=[(0.0, 0.004, 0.0), (0.0, -0.003, 0.0)])
    fix_args = roller_args(1, (0.0, z0), f"velocity 0 0 {-v!r} friction {MU} " + PARTICLE)
    procs = "processors      2 1 1" if np_ == 2 else ""
    ref = run_deck(tmp_path, restart_deck(
        fix_args, f"run {n1}\nwrite_restart half.restart\nrun {n2}\n",
        data="s.data", processors=procs), np_=np_, executable=exe).thermo()
    rst = tmp_path / "rst"
    rst.mkdir()
    (rst / "half.restart").write_bytes((tmp_path / "half.restart").read_bytes())
    new = run_deck(rst, restart_deck(fix_args, f"run {n2}\n", read_restart="half.restart"),
                   np_=np_, executable=exe).thermo()
    assert new["Step"][0] == n1 and new["Step"][-1] == n1 + n2
    # displacement continues: -v t since the fix was first defined
    assert np.allclose(roller_disp(new)[:, 2], -v * 1e-9 * new["Step"], rtol=1e-12)
    k = list(ref["Step"]).index(n1)
    Fr, Fn_ = roller_force(ref)[k:], roller_force(new)
    assert np.abs(Fr[0, 1]) > 0                       # springs loaded at the restart
    assert np.abs(Fr[-1, 1] - Fr[0, 1]) > 0.01 * np.abs(Fr[0, 1])
    err = np.abs(Fr - Fn_).max() / np.abs(Fr).max()
    print(f"restart np{np_}: max |dF| / F_max = {err:.2e}, "
          f"final displacement {roller_disp(new)[-1, 2]:.6e} m")
    assert err < 1e-12
    assert np.array_equal(roller_disp(ref)[k:], roller_disp(new))
    # and the split run equals one uninterrupted run (setup never advances)
    one = tmp_path / "one"
    one.mkdir()
    (one / "s.data").write_text((tmp_path / "s.data").read_text())
    whole = run_deck(one, restart_deck(fix_args, f"run {n1 + n2}\n", data="s.data",
                                       processors=procs), np_=np_, executable=exe).thermo()
    assert np.abs(roller_force(whole)[-1] - Fr[-1]).max() <= 1e-12 * np.abs(Fr).max()
    assert roller_disp(whole)[-1, 2] == pytest.approx(roller_disp(ref)[-1, 2], rel=1e-12)


# ---------------------------------------------------------------- 7. bad input
GOOD = roller_args(1, (0.0, 0.0), PARTICLE)
BAD = {
    "unknown_keyword": (GOOD + " stiffness 3", "unknown keyword 'stiffness'"),
    "missing_radius_value": ("axis y x 0 z 0 radius", "missing values"),
    "missing_velocity_value": (GOOD + " velocity 1 2", "keyword 'velocity' needs 3 values"),
    "not_a_number": (GOOD + " friction high", "keyword 'friction' expects a number"),
    "bad_axis": ("axis w x 0 z 0 radius 5e-4 " + PARTICLE, "'axis' must be x, y or z"),
    "wrong_position_name": ("axis y y 0 z 0 radius 5e-4 " + PARTICLE,
                            "expected 'x' but got 'y'"),
    "radius_zero": ("axis y x 0 z 0 radius 0 " + PARTICLE, "radius must be > 0"),
    "radius_negative": ("axis z x 0 y 0 radius -1e-4 " + PARTICLE, "radius must be > 0"),
    "youngs_zero": (GOOD + " youngs 0 poisson 0.3", "youngs E must be > 0"),
    "poisson_half": (GOOD + " youngs 2e11 poisson 0.5", "poisson NU must lie in (-1, 0.5)"),
    "poisson_minus_one": (GOOD + " youngs 2e11 poisson -1", "poisson NU must lie in (-1, 0.5)"),
    "youngs_without_poisson": (GOOD + " youngs 2e11", "must be given together"),
    "particle_poisson_bad": ("axis y x 0 z 0 radius 5e-4 particle_youngs 1e11 "
                             "particle_poisson 0.7", "particle_poisson NU must lie"),
    "particle_youngs_bad": ("axis y x 0 z 0 radius 5e-4 particle_youngs -1 "
                            "particle_poisson 0.3", "particle_youngs E must be > 0"),
    "friction_negative": (GOOD + " friction -0.1", "friction MU must be >= 0"),
    "damping_negative": (GOOD + " damping -1", "damping BETA must be >= 0"),
    "no_particle_constants": ("axis y x 0 z 0 radius 5e-4",
                              "particles' elastic constants are unavailable"),
}


def test_per_type_particle_modulus_must_be_positive(exe, tmp_path):
    """Per-type constants from fix property/global: a modulus <= 0 or a
    Poisson ratio outside (-1, 0.5) is named with its atom type."""
    z = R_R + R_P + 1e-5
    write_data(tmp_path / "s.data", DataFile(positions=[(0.0, 0.0, z), (3e-5, 0.0, z)],
               diameters=2 * R_P, densities=RHO, bonds=[], box=BOX, types=[1, 2]))
    modulus = "particle Young's modulus of atom type 2 must be > 0"
    ratio = "particle Poisson's ratio of atom type 2 must lie in (-1, 0.5)"
    for E2, NU2, message in ((0.0, 0.3, modulus + " (got 0)"),
                             (-5e9, 0.3, modulus + " (got -5e+09)"),
                             (1e11, 0.5, ratio + " (got 0.5)")):
        props = f"""fix             m1 all property/global youngsModulus peratomtype {E_P!r} {E2!r}
fix             m2 all property/global poissonsRatio peratomtype {NU_P!r} {NU2!r}
"""
        text = deck("s.data", roller_args(1, (0.0, 0.0)), "run 1\n")
        text = text.replace("pair_style      none\n", "pair_style      none\n" + props)
        res = run_deck(tmp_path, text, check=False, executable=exe)
        assert "ERROR" in res.output and message in res.output, res.output[-2000:]


@pytest.mark.parametrize("np_", [1, 2])
def test_atom_on_the_roller_axis(exe, tmp_path, np_):
    """A particle centre on the axis has no contact normal: an error naming the
    atom and the step, on the rank that owns it."""
    axis_pos = (1e-4, -2e-4)
    spheres_data(tmp_path / "s.data", [(-3e-4, 0.0, 0.0), (axis_pos[0], 3e-4, axis_pos[1])])
    procs = "processors      1 2 1" if np_ == 2 else ""
    res = run_deck(tmp_path, deck("s.data", roller_args(1, axis_pos, PARTICLE), "run 1\n",
                                  processors=procs),
                   np_=np_, check=False, executable=exe)
    assert res.returncode != 0
    assert "center of atom 2 lies on the roller axis (step 0)" in res.output, res.output[-2000:]


def test_damping_needs_masses_is_unreachable_in_liggghts_38(exe, tmp_path):
    """Every LIGGGHTS 3.8 atom style with a per-atom radius also has masses:
    the ones without masses have no radius and stop at that check first, so
    the 'damping requires masses' error guards a style LIGGGHTS lacks."""
    for style in ("line", "tri", "ellipsoid", "sph"):
        text = f"""units           si
atom_style      {style}
region          box block -1e-3 1e-3 -1e-3 1e-3 -1e-3 1e-3
create_box      1 box
fix             roll all bend/roller {GOOD} damping 0.1
"""
        res = run_deck(tmp_path, text, check=False, executable=exe)
        assert "requires an atom style with a per-atom radius" in res.output, res.output[-2000:]


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input(exe, tmp_path, case):
    args, message = BAD[case]
    spheres_data(tmp_path / "s.data", [(0.0, 0.0, 0.0)])
    res = run_deck(tmp_path, deck("s.data", args, "run 1\n"), check=False,
                   executable=exe)
    assert "ERROR" in res.output, res.output[-2000:]
    assert message in res.output, res.output[-2000:]


def test_atom_style_without_radius(exe, tmp_path):
    text = f"""units           si
atom_style      atomic
boundary        f f f
region          box block -1e-3 1e-3 -1e-3 1e-3 -1e-3 1e-3
create_box      1 box
pair_style      none
fix             roll all bend/roller {GOOD}
run             1
"""
    res = run_deck(tmp_path, text, check=False, executable=exe)
    assert "ERROR" in res.output and "requires an atom style with a per-atom radius" \
        in res.output, res.output[-2000:]
