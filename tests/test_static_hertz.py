"""The static solver's elastic roller supports (liggghts_bpm.static: Hertz contacts
of rigid rollers with every particle, as fix bend/roller) against finite
differences, closed-form Hertz and the rigid-row supports."""
from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp

from liggghts_bpm import static
from liggghts_bpm.lattice import lattice_bar
from liggghts_bpm.model import Beam, Loading, Rollers, SolveOptions
from liggghts_bpm.params import COPPER, STEEL, TABLE3

R_ROLL = 0.25e-3
E_P, NU_P, E_R, NU_R = 1.2e11, 0.34, 200e9, 0.3       # the deck's copper and steel


def closed_form_c(r):
    """4/3 E* sqrt(R_e) of doc/fix_bend_roller.txt, written out again."""
    Estar = 1.0 / ((1 - NU_P ** 2) / E_P + (1 - NU_R ** 2) / E_R)
    Re = np.sqrt(r * (1.0 / (1.0 / r + 1.0 / R_ROLL)))
    return 4.0 / 3.0 * Estar * np.sqrt(Re)


def test_hertz_coefficient_is_the_fix_law():
    r = np.array([10e-6, 13e-6, 20e-6])
    assert np.allclose(static.hertz_coefficient(r, R_ROLL, E_P, NU_P, E_R, NU_R),
                       closed_form_c(r), rtol=1e-14)


def test_contact_tangent_is_the_force_derivative():
    """K = -df/du (central differences) and f = -dU/du, for particles at
    several angles around the roller, overlaps 1e-4..1e-2 r; also the
    energy's Hessian."""
    rng = np.random.default_rng(7)
    M = 12
    r = rng.uniform(10e-6, 20e-6, M)
    ang = rng.uniform(-0.6, 0.6, M) + np.where(np.arange(M) % 2, 0.5 * np.pi, -0.5 * np.pi)
    delta = r * 10 ** rng.uniform(-4, -2, M)
    axis = np.array([1e-3, 2e-4])
    dist = R_ROLL + r - delta
    p = axis + dist[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    c = static.hertz_coefficient(r, R_ROLL)
    ct = static.roller_contact(p, r, axis, R_ROLL, c)
    assert np.allclose(ct["delta"], delta, rtol=1e-6)
    assert np.allclose(ct["Fn"], c * delta ** 1.5, rtol=1e-6)
    h = 1e-3 * delta.min()
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        cp = static.roller_contact(p + e, r, axis, R_ROLL, c)
        cm = static.roller_contact(p - e, r, axis, R_ROLL, c)
        dfdu = (cp["f"] - cm["f"]) / (2 * h)
        assert np.allclose(ct["K"][:, :, k], -dfdu, rtol=1e-5, atol=1e-7 * np.abs(ct["K"]).max())
        dUdu = (cp["energy"] - cm["energy"]) / (2 * h)
        assert np.allclose(ct["f"][:, k], -dUdu, rtol=1e-5, atol=1e-9 * np.abs(ct["f"]).max())
    # symmetric (a conservative contact) with the normal stiffness 3/2 c sqrt(delta)
    assert np.allclose(ct["K"], np.transpose(ct["K"], (0, 2, 1)), rtol=1e-12, atol=0)
    n = ct["n"]
    kn = np.einsum("mi,mij,mj->m", n, ct["K"], n)
    assert np.allclose(kn, 1.5 * c * np.sqrt(delta), rtol=1e-6)
    # no force, no stiffness once the particle leaves the roller
    off = static.roller_contact(axis + (R_ROLL + r + 1e-9)[:, None] * n, r, axis, R_ROLL, c)
    assert np.all(off["Fn"] == 0) and np.all(off["K"] == 0) and np.all(off["energy"] == 0)


def test_sphere_between_two_rollers_is_closed_form_hertz():
    """One free sphere (x, z) between a fixed roller below and one above that
    moves down by d: both overlaps d/2, the load c (d/2)^1.5 of closed-form
    Hertz, the sphere moves by d/2. (A soft spring holds x: squeezed between two
    frictionless cylinders the sphere would escape sideways.)"""
    r = 13e-6
    x = np.array([[0.0, 0.0, 0.0]])
    K = sp.csr_matrix(([1e3], ([0], [0])), shape=(6, 6))
    rollers = [dict(x=0.0, z=-(R_ROLL + r), dir=(0.0, 0.0)),
               dict(x=0.0, z=R_ROLL + r, dir=(0.0, -1.0))]
    c = static.hertz_coefficient(np.array([r]), R_ROLL)
    model = static.HertzSupports(K, x, np.array([r]), rollers, R_ROLL, c,
                                      fixed=[1, 3, 4, 5], base=[0],
                                      outputs=[(np.array([0]), 2)], k0=1e5)
    for d in (1e-9, 1e-8, 1e-7, 4e-7):
        sol = model.solve(d)
        F = sol["contacts"]["Fn"]
        assert np.allclose(F, closed_form_c(r) * (d / 2) ** 1.5, rtol=1e-8)
        assert abs(sol["outputs"][0] + d / 2) < 1e-9 * d
        assert abs(sol["v"][0]) < 1e-12 * d


@pytest.fixture(scope="module")
def lattice():
    # 41 columns: the centre and the four rollers (span 32 a) lie over columns
    a = 40e-6
    idx, x, bonds = lattice_bar(41, 3, 4, a)
    return x, np.full(len(x), 15e-6), bonds, 32 * a


def test_lattice_hertz_supports_approach_rigid_rows(lattice):
    """On a lattice beam each roller touches one row; as the contact modulus
    grows, the Hertz supports become the rigid-row supports: E from the row
    deflections and (contact compliance included) from the roller travel
    converge to the rigid-row E."""
    x, r, bonds, span = lattice
    E, NU, DB = 6e9, 0.3, 20e-6
    beam, bond = Beam(x, r, bonds), TABLE3.replace(E_b=E, nu_b=NU, D_b=DB)
    rows = static.four_point_bending(beam, bond, Rollers(span), supports="rows")
    errs_roll, errs_load = [], []
    for scale in (1, 1e2, 1e4):
        rollers = Rollers(span, particle=replace(COPPER, youngs_modulus=E_P * scale),
                          roller=replace(STEEL, youngs_modulus=E_R * scale))
        hz = static.four_point_bending(beam, bond, rollers, Loading(travel=2e-7, steps=30), supports="hertz")
        assert hz["rollers_rows"] == rows["rollers_rows"] == [3] * 4
        assert hz["active_contacts"] == [3] * 4            # the rows, nothing else
        assert hz["contact_set"] == 12
        assert abs(hz["F_lower"] / hz["F"] - 1) < 1e-6
        assert hz["anchor_reaction_rel"] < 1e-6             # symmetric: anchors carry nothing
        errs_roll.append(abs(hz["E_roller"] / rows["E_load"] - 1))
        errs_load.append(abs(hz["E_load"] / rows["E_load"] - 1))
        print(f"contact modulus x{scale:g}: E_roller/E_rows = {hz['E_roller'] / rows['E_load']:.5f}, "
              f"E_load/E_rows = {hz['E_load'] / rows['E_load']:.5f}, "
              f"E_zone/E_rows,zone = {hz['E_zone'] / rows['E_zone']:.5f}")
    assert errs_roll[0] > 0.03                              # real copper on steel: soft contact
    assert errs_roll[0] > errs_roll[1] > errs_roll[2]
    assert errs_roll[2] < 2e-3 and errs_load[2] < 2e-3
    assert errs_load[0] < 0.03                              # row deflection: hardly any contact effect


def test_hertz_is_the_default_and_rows_reject_hertz_arguments(lattice):
    """supports='hertz' is the default; 'rows' rejects Hertz-only arguments
    and an unknown support model is an error."""
    x, r, bonds, span = lattice
    beam, bond = Beam(x, r, bonds), TABLE3.replace(E_b=6e9, nu_b=0.3, D_b=20e-6)
    a = static.four_point_bending(beam, bond, Rollers(span), Loading(steps=10))
    b = static.four_point_bending(beam, bond, Rollers(span), Loading(steps=10), supports="hertz")
    assert a["E_load"] == b["E_load"] and "active_contacts" in a
    with pytest.raises(ValueError):
        static.four_point_bending(beam, bond, Rollers(span), Loading(travel=1e-7), supports="rows")
    with pytest.raises(ValueError, match="rows | hertz"):
        static.four_point_bending(beam, bond, Rollers(span), supports="knife")


def test_rigid_rows_hold_the_particles_within_contact_distance(lattice):
    """A rigid roller holds the particles whose surface lies within the
    contact reach of its surface: on the lattice the column under it (3
    particles, its neighbours are (a^2/2(R+r)) ~ 3 um > 0.1 r away), the
    set recomputed here from the geometry; a roller that touches nothing is
    an error."""
    x, r, bonds, span = lattice
    R = 250e-6
    res = static.four_point_bending(Beam(x, r, bonds), TABLE3.replace(E_b=6e9, nu_b=0.3, D_b=20e-6),
                                    Rollers(span, radius=R), supports="rows")
    assert res["rollers_rows"] == [3] * 4 and res["contact_reach"] == pytest.approx(0.1 * 15e-6)
    xc = 0.5 * (x[:, 0].min() + x[:, 0].max())
    X0, Z0 = xc - span / 2, (x[:, 2] - r).min() - R
    held = static.roller_contacts(x, r, X0, Z0, R, 0.1 * 15e-6)
    assert np.allclose(x[held, 0], X0) and np.allclose(x[held, 2], x[:, 2].min())
    assert len(held) == 3
    # a wider reach takes the neighbouring columns: gap = sqrt(a^2 + (R+r)^2) - R - r
    a = 40e-6
    gap1 = np.hypot(a, R + 15e-6) - R - 15e-6
    assert len(static.roller_contacts(x, r, X0, Z0, R, 1.01 * gap1)) == 9
    assert len(static.roller_contacts(x, r, X0, Z0, R, 0.99 * gap1)) == 3
    with pytest.raises(ValueError, match="touches no particle"):
        static.roller_contacts(x, r, X0, Z0 - 2e-6, R, 0.1 * 15e-6)   # 2 um away


def test_rigid_rows_are_not_offered_by_the_command_line(tmp_path):
    """Rigid rows clamp a packed beam (their E depends on the contact reach
    by an order of magnitude), so tools/bpm offers only the Hertz supports."""
    import subprocess
    from conftest import ROOT
    p = subprocess.run([str(ROOT / "tools" / "bpm"), "static", "--data", str(tmp_path / "x.data"),
                        "--supports", "rows"], capture_output=True, text=True)
    assert p.returncode != 0 and "invalid choice: 'rows'" in p.stderr


@pytest.fixture(scope="module")
def packed():
    """A small generator beam (flat faces) and its rollers: contacts grow along the load path."""
    from liggghts_bpm import generator
    from liggghts_bpm.params import ROOT
    prm = generator.load_params(ROOT / "inputs" / "sample_65.5.json")
    prm.setdefault("generator", {})["flat_faces"] = True
    g = generator.generate(prm, seed=2, scale=[0.3, 0.45, 0.45])
    geo = g["summary"]["bending_geometry"]
    center = 0.5 * (geo["support_x"][0] + geo["support_x"][1])
    rollers = Rollers(geo["support_span"], center, center - geo["load_x"][0], geo["roller_radius"])
    return Beam(g["positions"], g["radii"], g["bonds"]), rollers, (geo["width"], geo["height"])


def test_a_second_load_path_reuses_the_factorisation(packed):
    """HertzFourPoint.curve twice on one network (the main job's static E: to the DEM's peak travel, then a
    secant-corrected one) gives what two independent solves give, without factorising again or solving the
    known contact particles' columns again."""
    beam, rollers, nominal = packed
    options = SolveOptions(nominal=nominal)
    travels = (0.012 * rollers.span, 0.0131 * rollers.span)
    solver = static.HertzFourPoint(beam, TABLE3, rollers, options)
    shared = [solver.curve(Loading(travel=t, steps=30)) for t in travels]
    fresh = [static.four_point_bending_hertz(beam, TABLE3, rollers, Loading(travel=t, steps=30), options)
             for t in travels]
    assert shared[0]["anchors"] == shared[1]["anchors"] and fresh[1]["contact_set"] > fresh[1]["active_contacts"][0]
    for s, f in zip(shared, fresh):
        for key in ("E_load", "E_zone", "E_mid", "E_roller", "F", "F_lower"):
            assert s[key] == pytest.approx(f[key], rel=1e-9), key
        dF = np.abs(np.array(s["curve"]["F"]) - f["curve"]["F"]).max() / max(f["curve"]["F"])
        print(f"largest load difference along the path: {dF:.1e} of the last load")
        assert dF < 1e-8           # the Newton tolerance (1e-10 of the load) and round-off
    assert shared[0]["solves"] == fresh[0]["solves"]
    # the second path solves only for contact particles the first did not meet
    assert shared[1]["solves"] < fresh[1]["solves"] / 2


def test_first_touch_does_not_float_the_beam():
    """A packing that the rollers first touch at near-zero Hertz stiffness (the gap simulator's 66 % beam, seed 2,
    default scale): the first load step's Newton solve, its step unbounded, took a rigid turn that no closed contact
    held yet (2 rad: linearised, a turn dilates the body) and floated clear of every roller, so the rollers carried
    no load at any travel. With the step bounded by the travel, the load at the end of 30 steps is the one reached
    in 10 steps, positive, and the displacements stay of the order of the travel."""
    from liggghts_bpm.gap import simulate
    campaign = simulate.Campaign(calibrate_at=[0.66])
    net = simulate.base_network(simulate.make_beam(0.66, 2, simulate.DEFAULT_SCALE, campaign))
    span, R = simulate.geometry(simulate.DEFAULT_SCALE)
    fine = simulate.bend(net, span, R, want_bonds=False, want_strength=False)
    coarse = simulate.bend(net, span, R, steps=10, want_bonds=False, want_strength=False)
    assert fine["travel"] == coarse["travel"] == pytest.approx(simulate.backend.TRAVEL_OVER_SPAN * span)
    assert fine["F"][-1] > 0
    assert fine["F"][-1] == pytest.approx(coarse["F"][-1], rel=1e-6)
    assert np.abs(fine["d"]).max() < 2 * fine["travel"]
