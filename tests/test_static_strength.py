"""Strength from the static fast path (liggghts_bpm.strength, the sequentially
linear analysis) against closed forms: single bonds and chains in tension,
shear, bending and torsion; a simple-cubic lattice beam in four-point
bending against the lattice's beam theory; the low-rank (Woodbury) bond
removal against a fresh factorisation; the breakage stresses against the
C++ kernel (compute bond/musen/local of a LIGGGHTS run)."""
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import deck_head, read_dump, run_deck
from liggghts_bpm import lattice, strength
from liggghts_bpm.model import Beam, BreakableNetwork, Rollers, StrengthOptions
from liggghts_bpm.params import BondParams
from liggghts_bpm.io import DataFile, write_data

R, LC, DB = 15e-6, 40e-6, 20e-6
E, NU = 6e9, 0.3
G = E / (2 * (1 + NU))
SN, ST = 150e6, 120e6
HUGE = 1e15
RB = DB / 2
A, I, J = math.pi * RB ** 2, math.pi * RB ** 4 / 4, math.pi * RB ** 4 / 2
L0 = LC - 2 * math.sqrt(R ** 2 - RB ** 2)     # 'length surface'


def chain(n):
    x = np.zeros((n, 3))
    x[:, 0] = LC * np.arange(n)
    bonds = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)
    return x, np.full(n, R), bonds


def sla_prescribed(x, r, bonds, driven, pattern, held, sn=SN, st=ST, **kw):
    blocks, Rb = strength.bond_network(x, r, bonds, E, NU, DB)
    load = strength.PrescribedDisplacement(len(x), bonds, blocks, driven, pattern, held)
    return strength.sequentially_linear(load, BreakableNetwork(x, bonds, blocks, Rb, sn, st, True),
                                        d_start=1e-9, options=StrengthOptions(**kw))


def all_dofs(p):
    return list(6 * p + np.arange(6))


def test_chain_in_tension_breaks_at_sigma_n_A():
    """A straight chain of 6 bonds pulled at one end: every bond carries F;
    all break together (ties) at F = sigma_n A, end travel 6 sigma_n L0/E."""
    x, r, bonds = chain(7)
    held = all_dofs(0) + [6 * 6 + k for k in range(1, 6)]
    res = sla_prescribed(x, r, bonds, [6 * 6], 1.0, held, sn=SN, st=HUGE)
    first = res["steps"][0]
    assert first["F"] == pytest.approx(SN * A, rel=1e-8)
    assert first["d"] == pytest.approx(6 * SN * L0 / E, rel=1e-8)
    assert sorted(first["breaking"]) == list(range(6))
    assert all(b["mode"] == "normal" for b in res["breaks"])


def test_pair_in_shear_breaks_at_sigma_t_A():
    """One bond, particle i moved across the bond with its rotation held:
    F_t = k_t u, no moment in the springs (phi = 0), tau = F_t/A; breaks at
    F = sigma_t A, u = sigma_t L0/G, in shear mode."""
    x, r, bonds = chain(2)
    held = all_dofs(1) + [0, 2, 3, 4, 5]
    res = sla_prescribed(x, r, bonds, [1], 1.0, held, sn=HUGE, st=ST)
    first = res["steps"][0]
    assert first["F"] == pytest.approx(ST * A, rel=1e-8)
    assert first["d"] == pytest.approx(ST * L0 / G, rel=1e-8)
    assert res["breaks"][0]["mode"] == "shear"


@pytest.mark.parametrize("mode", ["bending", "torsion"])
def test_pair_in_pure_bending_and_torsion(mode):
    """Opposite rotations +-theta of the two particles (translations held,
    so no slip): bending M = k_b 2 theta breaks at M = sigma_n I/R_b,
    torsion M = k_tor 2 theta at M = sigma_t J/R_b. F = M_i - M_j = 2 M."""
    x, r, bonds = chain(2)
    comp = 5 if mode == "bending" else 3          # theta_z or theta_x
    held = [0, 1, 2, 6, 7, 8] + [k for k in (3, 4, 5) if k != comp] + \
        [6 + k for k in (3, 4, 5) if k != comp]
    sn, st = (SN, HUGE) if mode == "bending" else (HUGE, ST)
    res = sla_prescribed(x, r, bonds, [comp, 6 + comp], [1.0, -1.0], held, sn=sn, st=st)
    first = res["steps"][0]
    if mode == "bending":
        M, theta = SN * I / RB, SN * L0 / (2 * E * RB)
    else:
        M, theta = ST * J / RB, ST * L0 / (2 * G * RB)
    assert first["F"] == pytest.approx(2 * M, rel=1e-8)
    assert first["d"] == pytest.approx(theta, rel=1e-8)
    assert res["breaks"][0]["mode"] == ("normal" if mode == "bending" else "shear")


def test_compression_counts_negative():
    """The kernel's sign: sigma = s|F_n|/A + |M_t| R/I with s = -1 in
    compression. A bond shortened by e and bent by phi has sigma =
    -k_n e/A + k_b phi R/I, stretched by e: +k_n e/A + k_b phi R/I."""
    x, r, bonds = chain(2)
    blocks, Rb = strength.bond_network(x, r, bonds, E, NU, DB)
    kn, kb = E * A / L0, E * I / L0
    e, phi = 1e-9, 2e-5
    for s in (-1.0, 1.0):
        u = np.zeros(12)
        u[0] = -s * e                # particle i (at x = 0): d = x_i - x_j points along -x
        u[5], u[11] = phi / 2, -phi / 2
        ld = strength.bond_loads(x, bonds, blocks, u)
        sig, tau = strength.breakage_stresses(ld["N"], ld["Ft"], ld["Mt"], ld["Mn"], Rb)
        assert sig[0] == pytest.approx(s * kn * e / A + kb * phi * RB / I, rel=1e-9)
        assert tau[0] == pytest.approx(0.0, abs=1e-9 * abs(sig[0]))


# --------------------------------------------------------------------------- the lattice beam

NX, NY, NZ = 61, 2, 5
A_LAT = LC


def lattice_beam():
    idx, x, bonds = lattice.lattice_bar(NX, NY, NZ, A_LAT)
    return idx, x, np.full(len(x), R), bonds


def test_lattice_beam_first_break_matches_beam_theory():
    """Simple-cubic lattice beam (61 x 2 x 5 particles) on Hertz rollers
    over columns 6 and 54 (span 48 a), loads over columns 18 and 42. In the
    constant-moment zone (plane sections, no Poisson coupling) each x-chain
    at height z carries N = k_n a kappa z and bends by M_b = k_b a kappa, so
    the bottom chain's sigma = E a kappa (z_b + R_b)/L0 and the section's
    moment M = kappa a sum (k_n z^2 + k_b): the first bond breaks at
    M = sigma_n sum_chains (A z^2 + I)/(z_b + R_b), F = 2 M/a_s (a_s = 12 a
    from support to load). It must lie on the bottom (tension) face inside
    the moment zone. sigma_n is low (15 MPa) so that the beam breaks at a
    small deflection (the rollers' contact normals tilt with the beam's
    slope: at 2 % of the span that alone lowers the load by a few %); the
    concentrated loads raise the bottom stress near the load points by ~2 %
    above the zone's interior, so the first break is there and slightly
    below beam theory."""
    idx, x, r, bonds = lattice_beam()
    span = 48 * A_LAT
    sn = 0.1 * SN
    res = strength.bending_strength(Beam(x, r, bonds), BondParams(E, NU, sn, HUGE, DB),
                                    Rollers(span, radius=60e-6), StrengthOptions(max_breaks=3))
    z = (np.arange(NZ) - (NZ - 1) / 2) * A_LAT
    zb = z.max()
    M = sn * NY * np.sum(A * z ** 2 + I) / (zb + RB)
    F_theory = 2 * M / (12 * A_LAT)
    first = res["breaks"][0]
    F1 = res["steps"][0]["F"]
    print(f"lattice beam: first break at F = {F1 * 1e3:.4f} mN, beam theory "
          f"{F_theory * 1e3:.4f} mN ({F1 / F_theory - 1:+.2%}); at x = {first['x'] / A_LAT:.1f} a, "
          f"z = {first['z'] / A_LAT:.1f} a")
    assert 0.97 < F1 / F_theory < 1.003
    assert first["zone"] == "moment zone"
    assert 18 * A_LAT < first["x"] < 42 * A_LAT
    assert first["z"] == pytest.approx(0.0, abs=1e-12)        # the bottom chain
    assert first["mode"] == "normal"
    # the x-bonds of the bottom chain all reach the same stress in the zone:
    # the next breaks are there too
    assert all(b["z"] == pytest.approx(0.0, abs=1e-12) for b in res["breaks"])
    # supports and load agree (frictionless rollers, statics)
    assert res["steps"][0]["F_support"] == pytest.approx(F1, rel=1e-6)
    # the path as plain data (the main job's static_strength.json): the same states, breaks and peak
    seq = json.loads(json.dumps(strength.break_sequence(res)))
    assert seq["states"]["F"][0] == pytest.approx(F1) and seq["breaks"][0]["bond"] == first["bond"]
    assert max(seq["states"]["F"]) == pytest.approx(seq["F_max"]) and len(seq["breaks"]) == len(res["breaks"])
    assert seq["states"]["broken_before"] == [s["broken_before"] for s in res["steps"]]
    assert seq["states"]["displacement_controlled"][0]


def perturbed_lattice(seed=3):
    idx, x, bonds = lattice.lattice_bar(30, 2, 4, A_LAT)
    rng = np.random.default_rng(seed)
    x = x + rng.uniform(-1.5e-6, 1.5e-6, x.shape)
    r = rng.uniform(14e-6, 16e-6, len(x))
    return x, r, bonds


def test_removing_bonds_never_stiffens_and_matches_a_fresh_solve():
    """At a fixed roller travel, the load never rises as bonds are removed
    one by one (K loses a positive semi-definite block); after the removals
    the low-rank-updated solution equals a fresh factorisation of the
    reduced network (the removed blocks scaled by the residual)."""
    x, r, bonds = perturbed_lattice()
    blocks, Rb = strength.bond_network(x, r, bonds, E, NU, DB)
    span = 24 * A_LAT
    load = strength.HertzBending(x, r, bonds, blocks, span, 60e-6)
    d = 2e-6
    F = [load.solve(d)["F"]]
    rng = np.random.default_rng(1)
    removed = rng.choice(len(bonds), 25, replace=False)
    for k in removed:
        load.remove(k)
        F.append(load.solve(d)["F"])
    F = np.array(F)
    print(f"load at fixed travel after 0..25 removals: {F[0]:.4e} -> {F[-1]:.4e} N")
    assert np.all(np.diff(F) <= 1e-9 * F[0])
    assert F[-1] < 0.999 * F[0]
    reduced = blocks.copy()
    reduced[removed] *= load.model.residual
    fresh = strength.HertzBending(x, r, bonds, reduced, span, 60e-6)
    a, b = load.solve(d), fresh.solve(d)
    assert a["F"] == pytest.approx(b["F"], rel=1e-7)
    assert np.allclose(a["u"], b["u"], rtol=0, atol=1e-7 * np.abs(b["u"]).max())


def test_non_breakable_blocks_carry_load_but_never_break():
    """Extra non-breakable blocks (the gap simulator's contacts) stiffen the
    beam and are never in the break sequence."""
    x, r, bonds = perturbed_lattice(4)
    blocks, Rb = strength.bond_network(x, r, bonds, E, NU, DB)
    span = 24 * A_LAT
    extra = np.stack([np.arange(0, len(x) - 9, 9), np.arange(9, len(x), 9)], axis=1)
    extra = extra[np.linalg.norm(x[extra[:, 0]] - x[extra[:, 1]], axis=1) < 3 * A_LAT]
    eb, _ = strength.bond_network(x, r, extra, E, NU, DB)
    pairs = np.concatenate([bonds, extra])
    allb = np.concatenate([blocks, eb])
    brk = np.r_[np.ones(len(bonds), bool), np.zeros(len(extra), bool)]
    R_all = np.r_[Rb, np.full(len(extra), RB)]
    res = strength.sequentially_linear_bending(BreakableNetwork(x, pairs, allb, R_all, SN, ST, brk, r),
                                               Rollers(span, radius=60e-6), StrengthOptions(max_breaks=15))
    plain = strength.sequentially_linear_bending(BreakableNetwork(x, bonds, blocks, Rb, SN, ST, True, r),
                                                 Rollers(span, radius=60e-6), StrengthOptions(max_breaks=1))
    assert all(b["bond"] < len(bonds) for b in res["breaks"])
    # stiffer network: more load at the same travel
    k_with = res["steps"][0]["F"] / res["steps"][0]["d"]
    k_plain = plain["steps"][0]["F"] / plain["steps"][0]["d"]
    assert k_with > k_plain


def test_per_bond_strengths():
    """Per-bond sigma_n: a chain whose third bond is weaker by 20 % breaks
    there first, at 0.8 sigma_n A."""
    x, r, bonds = chain(6)
    held = all_dofs(0) + [6 * 5 + k for k in range(1, 6)]
    sn = np.full(len(bonds), SN)
    sn[2] = 0.8 * SN
    res = sla_prescribed(x, r, bonds, [6 * 5], 1.0, held, sn=sn, st=HUGE, max_breaks=1)
    assert res["breaks"][0]["bond"] == 2
    assert res["steps"][0]["F"] == pytest.approx(0.8 * SN * A, rel=1e-8)


def test_bad_input_is_named():
    x, r, bonds = chain(3)
    blocks, Rb = strength.bond_network(x, r, bonds, E, NU, DB)
    load = strength.PrescribedDisplacement(3, bonds, blocks, [12], 1.0, all_dofs(0))
    with pytest.raises(ValueError, match="sigma_n"):
        strength.sequentially_linear(load, BreakableNetwork(x, bonds, blocks, Rb, -1.0, ST, True), 1e-9)
    with pytest.raises(ValueError, match="no breakable"):
        strength.sequentially_linear(load, BreakableNetwork(x, bonds, blocks, Rb, SN, ST, False), 1e-9)


# --------------------------------------------------------------------------- the C++ kernel

def kernel_stresses(tmp_path, driver, v, w, nsteps, dt, move):
    """sigma, tau of one bond reported by compute bond/musen/local after
    nsteps: particle 1 (at +LC/2) moves with velocity v (fix move linear) or,
    without `move`, keeps velocity v and spin w with no integrator (the
    positions stay, the bond's increments use v and w)."""
    write_data(tmp_path / "pair.data", DataFile(positions=[(LC / 2, 0, 0), (-LC / 2, 0, 0)],
               diameters=2 * R, densities=8930.0, bonds=[(0, 1)],
               box=((-2e-4, 2e-4),) * 3, velocities=None if move else [v, (0, 0, 0)],
               omegas=[w, (0, 0, 0)]))
    mv = (f"group a1 id 1\nfix m1 a1 move linear {v[0]!r} {v[1]!r} {v[2]!r}\n") if move else ""
    deck = deck_head("pair.data") + f"""
bond_style      musen/elastic
bond_coeff      1 {E} {NU} {HUGE} {HUGE} {DB}
pair_style      none
{mv}
timestep        {dt}
compute         bl all bond/musen/local
dump            dl all local {nsteps} bonds.dump c_bl[9] c_bl[10]
dump_modify     dl format "%.15e %.15e"
run             {nsteps}
"""
    run_deck(tmp_path, deck)
    from liggghts_bpm.io import read_dump_snapshots
    snaps = read_dump_snapshots(tmp_path / "bonds.dump", item="ITEM: ENTRIES",
                                columns=["sigma", "tau"])
    return snaps[-1][2][0]


@pytest.mark.parametrize("case", ["spin", "compression"])
def test_stresses_match_the_cpp_kernel(driver, tmp_path, case):
    """The SLA's breakage stresses from the linear solution equal the C++
    kernel's (batch_stresses), with every load at once: 'spin' (positions
    fixed, the increments of F_t, M_t, M_n from a constant v and w: exact in
    the linear model) and 'compression' (particle 1 moving in and across:
    the signed axial stress; small rotation, within 1e-3)."""
    x = np.array([[LC / 2, 0, 0], [-LC / 2, 0, 0]])
    r = np.full(2, R)
    bonds = np.array([[0, 1]])
    dt, nsteps = 1e-9, 100
    if case == "spin":
        v, w, move = (0.0, 0.3, -0.2), (2e3, 3e3, -4e3), False
    else:
        v, w, move = (-0.4, 0.05, 0.0), (0.0, 0.0, 0.0), True
    t = dt * nsteps
    sig_k, tau_k = kernel_stresses(tmp_path, driver, v, w, nsteps, dt, move)
    u = np.zeros(12)
    u[0:3], u[3:6] = np.array(v) * t, np.array(w) * t
    blocks, Rb = strength.bond_network(x, r, bonds, E, NU, DB)
    ld = strength.bond_loads(x, bonds, blocks, u)
    sig, tau = strength.breakage_stresses(ld["N"], ld["Ft"], ld["Mt"], ld["Mn"], Rb)
    print(f"{case}: kernel sigma {sig_k:.6e} tau {tau_k:.6e}; SLA {sig[0]:.6e} {tau[0]:.6e}")
    rel = 1e-6 if case == "spin" else 1e-3
    assert sig[0] == pytest.approx(sig_k, rel=rel)
    assert tau[0] == pytest.approx(tau_k, rel=rel)
    if case == "compression":
        assert sig_k < 0


def test_cli_static_strength(tmp_path):
    """`bpm static --strength` on the lattice beam (explicit span: rollers centred,
    loads at L/4): the JSON's first break is the beam-theory load of the library test
    (within 3 %), its strength is 3 F_max a/(b h^2) with a = L/4 and the particles'
    b, h; the summary names the constant-moment zone; --quiet prints nothing."""
    import json
    import subprocess
    from conftest import ROOT
    idx, x, r, bonds = lattice_beam()
    write_data(tmp_path / "beam.data", DataFile(x, 2 * r, np.full(len(x), 8930.0), bonds,
               ((-1e-4, NX * A_LAT), (-1e-4, NY * A_LAT), (-1e-4, NZ * A_LAT))))
    span = 48 * A_LAT
    sn = 0.1 * SN
    args = [str(ROOT / "tools" / "bpm"), "static", "--data", str(tmp_path / "beam.data"),
            "--strength", "--span", repr(span), "--roller-radius", "60e-6",
            "--bond", repr(E), repr(NU), repr(sn), repr(HUGE), repr(DB), "--max-breaks", "4"]
    p = subprocess.run(args + ["--json", "-"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    z = (np.arange(NZ) - (NZ - 1) / 2) * A_LAT
    F_theory = 2 * sn * NY * np.sum(A * z ** 2 + I) / (z.max() + RB) / (12 * A_LAT)
    assert 0.97 < res["steps"][0]["F"] / F_theory < 1.003
    b, h = (NY - 1) * A_LAT + 2 * R, (NZ - 1) * A_LAT + 2 * R
    assert res["b"] == pytest.approx(b, rel=1e-12) and res["h"] == pytest.approx(h, rel=1e-12)
    assert res["strength"] == pytest.approx(3 * res["F_max"] * (span / 4) / (b * h ** 2), rel=1e-9)
    assert len(res["breaks"]) == 4
    p = subprocess.run(args, capture_output=True, text=True)
    assert p.returncode == 0 and "100 % in the constant-moment zone" in p.stdout, p.stdout
    p = subprocess.run(args + ["--quiet"], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout == "" and p.stderr == ""


def test_stop_rules_displacement_control_and_critical_load():
    """The SLA stops when the load the beam carries under displacement control falls below drop_fraction of
    the peak: a state whose critical travel d lies below the largest one so far breaks at once there, carrying
    F d_record/d. A low critical load alone (one stressed bond) is not failure: on this perturbed lattice the
    critical-load rule (the gap simulator's) stops at the second state, at 0.47 of the peak, while the beam
    still carries more than 0.6 of it; the displacement rule goes on, through the same states, until it does
    not."""
    x, r, bonds = perturbed_lattice()
    runs = {rule: strength.bending_strength(Beam(x, r, bonds), BondParams(E, NU, 0.1 * SN, 0.1 * SN, DB),
                                            Rollers(24 * A_LAT, radius=60e-6), StrengthOptions(stop_rule=rule))
            for rule in strength.STOP_RULES}
    crit, disp = runs["critical"]["steps"], runs["displacement"]["steps"]
    assert len(disp) > len(crit) >= 2
    assert [s["F"] for s in disp[:len(crit)]] == pytest.approx([s["F"] for s in crit], rel=1e-12)
    for steps, load in ((crit, lambda F, d, rec: F), (disp, lambda F, d, rec: F * rec / d)):
        F, d = np.array([s["F"] for s in steps]), np.array([s["d"] for s in steps])
        peak, rec = np.maximum.accumulate(F), np.maximum.accumulate(d)
        carried = load(F, d, rec)
        assert np.all(carried[:-1] >= 0.6 * peak[:-1]) and carried[-1] < 0.6 * peak[-1]
    with pytest.raises(ValueError, match="stop_rule"):
        strength.bending_strength(Beam(x, r, bonds), BondParams(E, NU, SN, SN, DB), Rollers(24 * A_LAT),
                                  StrengthOptions(stop_rule="load"))


def _sla_path(res):
    return ([b["bond"] for b in res["breaks"]], [(b["sigma"], b["tau"], b["load"], b["d"]) for b in res["breaks"]],
            [(s["d"], s["F"], s["d_rows"], s["d_mid"]) for s in res["steps"]])


@pytest.mark.parametrize("squeeze", [None, "bonds", "travel"])
def test_subset_search_gives_the_full_search_states(monkeypatch, squeeze):
    """The critical-state search on the most stressed bonds (strength.focused_critical_state) takes the full
    search's trials (the same products row by row): on a perturbed lattice beam the same broken bonds in the same
    order, with the same stresses, loads and travels to round-off, as the full search (subset_search off). Squeezed, its subset
    (the least stressed bonds) or its travel range (none) cannot hold the next state: it must
    notice and do the full search there, with the same result."""
    idx, x, bonds = lattice.lattice_bar(40, 2, 8, A_LAT)
    rng = np.random.default_rng(5)
    x = x + rng.uniform(-1.5e-6, 1.5e-6, x.shape)
    r = rng.uniform(14e-6, 16e-6, len(x))
    bond = BondParams(E, NU, 0.1 * SN, 0.1 * SN, DB)
    rollers = Rollers(32 * A_LAT, radius=60e-6)
    options = StrengthOptions(drop_fraction=0.1, max_breaks=40)
    full = strength.bending_strength(Beam(x, r, bonds), bond, rollers, replace(options, subset_search=False))
    if squeeze == "bonds":       # the least stressed half
        monkeypatch.setattr(strength, "search_bonds",
                            lambda rat, intact, near: np.where(intact & (rat < 0.5 * rat.max()))[0])
    if squeeze == "travel":
        focus = strength.HertzBending.focus

        def no_travel(self, *a):
            self.focus_travel = 0.0
            return focus(self, *a)
        monkeypatch.setattr(strength.HertzBending, "focus", no_travel)
    sub = strength.bending_strength(Beam(x, r, bonds), bond, rollers, options)
    assert len(full["breaks"]) >= 10
    bonds_sub, breaks_sub, steps_sub = _sla_path(sub)
    bonds_full, breaks_full, steps_full = _sla_path(full)
    assert bonds_sub == bonds_full
    # the same products row by row: with the reference BLAS the same numbers; an optimised BLAS sums a row in
    # other blocks than the full product, so the travels found agree to the search's tolerance (1e-9)
    np.testing.assert_allclose(breaks_sub, breaks_full, rtol=1e-9, atol=0)
    np.testing.assert_allclose(steps_sub, steps_full, rtol=1e-9, atol=0)
    assert sub["strength"] == pytest.approx(full["strength"], rel=1e-9)
    assert full["searches"] == dict(focused=0, full=len(full["steps"]))
    n = len(sub["steps"])
    if squeeze is None:
        assert sub["searches"] == dict(focused=n - 1, full=1)      # the first state's search is the full one
    else:
        assert sub["searches"]["full"] > n // 2


def test_a_focused_step_sees_the_contacts_it_does_not_watch():
    """A focused load step watches only the particles near the rollers for new contacts; its expansion to
    the whole network must notice a particle it did not watch that touches a roller (the full step would
    have taken it in). Here nothing is watched and the travel grows until the contact set does."""
    x, r, bonds = perturbed_lattice()
    blocks, _ = strength.bond_network(x, r, bonds, E, NU, DB)
    span = 24 * A_LAT

    def loading():
        return strength.HertzBending(x, r, bonds, blocks, span, 60e-6)
    d1 = 1e-4 * span
    probe = loading()
    probe.solve(d1)
    pairs1 = len(probe.model.pairs)
    d2 = d1
    while len(probe.model.pairs) == pairs1:
        d2 *= 2
        probe.solve(d2)
    focused = loading()
    sol = focused.solve(d1)
    focused.focus_gap, focused.focus_travel = -np.inf, np.inf      # watch no particle, at any travel
    focused.focus(focused.dofs[:5], sol["u"], d1)
    step = focused.solve_focused(d2)
    assert len(focused.model.pairs) == pairs1
    with pytest.raises(strength.OutOfFocus, match="outside the watched"):
        focused.expand(step)
