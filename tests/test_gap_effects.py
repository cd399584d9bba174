"""The effect library of the gap diagnosis: each effect, switched on in the simulator, changes the
apparent modulus in the physically expected direction; at its baseline value it reproduces the baseline
bit-for-bit; closed forms (series compliance, SLS hereditary integral, E(n) extrapolation, contact springs)
checked independently of the simulator's own numbers."""
import numpy as np
import pytest

from liggghts_bpm.gap import effects as fx
from liggghts_bpm.gap import common
from liggghts_bpm.gap import simulate as sim
from liggghts_bpm.gap.protocol import SimRequest

CAMPAIGN = sim.Campaign(seeds=[1])                                  # default scale (~900-1000 particles)
TINY = sim.Campaign(seeds=[1], scale=(0.2, 0.35, 0.4))              # ~450 particles


def E(cu, effect=None, value=None, porosity=0.05, campaign=CAMPAIGN, measurement=None, **kw):
    return sim.simulate(SimRequest(cu, porosity, effect, value, 1, measurement or ()), campaign, **kw)


@pytest.mark.parametrize("effect", fx.EFFECTS)
def test_baseline_value_reproduces_baseline(effect):
    base = E(0.64, campaign=TINY, want_curve=True)
    p = E(0.64, effect, fx.INFO[effect].baseline_value, campaign=TINY, want_curve=True)
    assert p.E == base.E
    assert np.array_equal(p.curve[1], base.curve[1]) and np.array_equal(p.curve[0], base.curve[0])


def test_info_consistent():
    for name, inf in fx.INFO.items():
        assert inf.name == name and inf.baseline_value in inf.grid
        assert len(inf.twin_magnitudes) == 2 and all(m != inf.baseline_value for m in inf.twin_magnitudes)
    assert set(fx.INFO) == set(fx.EFFECTS)


def test_contact_springs_rigid_motion_and_normal_stiffness():
    x = np.array([[0.0, 0.0, 0.0], [2.0e-5, 1.0e-5, -0.5e-5]])
    r = np.array([1.3e-5, 1.0e-5])
    pairs = np.array([[0, 1]])
    K = fx.contact_blocks(x, r, pairs, 0.2)[0]
    rng = np.random.default_rng(0)
    v, w = rng.normal(size=3), rng.normal(size=3)
    u = np.concatenate([v + np.cross(w, x[0]), w, v + np.cross(w, x[1]), w])
    assert np.abs(K @ u).max() < 1e-9 * np.abs(K).max() * np.abs(u).max()     # rigid motion: no force
    n = (x[0] - x[1]) / np.linalg.norm(x[0] - x[1])
    kn, kt = fx.contact_stiffness(r[0], r[1], 0.2)
    stretch = np.concatenate([n, np.zeros(3), np.zeros(6)])
    assert np.allclose(K @ stretch, kn * np.concatenate([n, 0 * n, -n, 0 * n]))
    Rstar = r[0] * r[1] / (r[0] + r[1])
    assert kn == pytest.approx(2 * 120e9 / (2 * (1 - 0.34 ** 2)) * 0.2 * Rstar)
    assert kt / kn == pytest.approx(2 * (1 - 0.34) / (2 - 0.34))          # Mindlin: 2(1 - nu)/(2 - nu)


def test_contacts_stiffen_more_where_there_are_more_contacts():
    lo, hi = E(0.62), E(0.69)
    clo, chi = E(0.62, "contacts", 0.5), E(0.69, "contacts", 0.5)
    assert clo.E > 1.2 * lo.E and chi.E > 1.2 * hi.E
    # random close packing: the contact number per particle rises with copper content
    assert chi.info["contact_Z"] > clo.info["contact_Z"] + 0.5
    assert chi.E / hi.E > clo.E / lo.E


def test_pores_soften_and_more_porosity_softens_more():
    base = E(0.655)
    few = E(0.655, "pores", 1.0, porosity=0.02)
    many = E(0.655, "pores", 1.0, porosity=0.10)
    assert many.E < few.E < base.E
    assert many.info["bonds_removed_fraction"] == pytest.approx(0.10, abs=0.04)


def test_void_placement_is_random_sequential_addition():
    """The cell-list placement accepts exactly the candidates that a check against every placed void accepts
    (the same random stream gives the same voids), and the voids fill the porosity without overlapping."""
    def every_void(lo, hi, porosity, D, rng):
        n, placed = int(round(porosity * np.prod(hi - lo) / (np.pi / 6 * D ** 3))), []
        while len(placed) < n:
            c = lo + rng.random(3) * (hi - lo)
            if all(np.linalg.norm(q - c) >= D for q in placed):
                placed.append(c)
        return np.array(placed)
    lo, hi = np.zeros(3), np.array([1.0, 0.5, 0.4])
    for D, porosity in ((0.05, 0.3), (0.02, 0.1)):
        fast = fx.place_pores(lo, hi, porosity, D, np.random.default_rng(5))
        assert np.array_equal(fast, every_void(lo, hi, porosity, D, np.random.default_rng(5)))
        gaps = np.linalg.norm(fast[:, None] - fast[None], axis=2) + np.eye(len(fast)) * D
        assert gaps.min() >= D and len(fast) * np.pi / 6 * D ** 3 == pytest.approx(porosity * 0.2, rel=1e-3)


def test_voids_much_smaller_than_the_bridges_take_their_limit():
    """Below PORE_DIAMETER_MIN x d_mean each bridge's midpoint is in a void with probability = the porosity (the
    D -> 0 limit of voids of total volume porosity): the removed fraction is binomial about the porosity, as is
    that of the smallest voids still placed one by one; both soften the beam."""
    base = E(0.655)
    for value in (0.5 * fx.PORE_DIAMETER_MIN, fx.PORE_DIAMETER_MIN):
        p = E(0.655, "pores", value, porosity=0.05)
        n = base.info["bonds"]
        assert p.info["bonds_removed_fraction"] == pytest.approx(0.05, abs=4 * np.sqrt(0.05 * 0.95 / n))
        assert p.E < base.E


def _contact_number_brute_force(x, r):
    """Touching neighbours per particle from all pair distances (no tree): surface gap <= 0.1 % of d_mean."""
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2) - r[:, None] - r[None, :]
    np.fill_diagonal(d, np.inf)
    return float(np.count_nonzero(d <= fx.CONTACT_GAP_TOL * 2 * r.mean())) / len(x)


def test_coordination_follows_the_contact_number():
    """Z = 6 (Z_c/Z_c,cal)^p with the bonds drawn by the generator's rule: the dense (69 %) packing gets more
    bonds and stiffens, the loose (62 %) one gets fewer and softens. Z_c,cal is the packing's contact number at
    the calibration composition: the least-squares line through Z_c of the beams at 65.5 +- 0.5, +- 1 vol%, at
    65.5 % (brute-force contact counts, numpy.polyfit), not the one calibration beam's own Z_c."""
    p = 2.0
    sc = sim.scale3(CAMPAIGN.scale)
    design = [round(0.655 + d, 6) for d in fx.CAL_CONTACT_OFFSETS]
    assert design == [0.645, 0.65, 0.655, 0.66, 0.665]
    zc = {cu: _contact_number_brute_force(*(lambda b: (b["x"], b["r"]))(sim.make_beam(cu, 1, sc, CAMPAIGN)))
          for cu in sorted(set(design) | {0.62, 0.69})}
    assert zc[0.62] < zc[0.655] < zc[0.69]               # random close packing: contacts rise with Cu
    z_cal = np.polyval(np.polyfit(design, [zc[c] for c in design], 1), 0.655)
    assert abs(z_cal / zc[0.655] - 1) < 0.02             # the calibration beam scatters about the line
    for cu in (0.62, 0.655, 0.69):
        base, eff = E(cu), E(cu, "coordination", p)
        z = 6 * (zc[cu] / z_cal) ** p
        n = len(sim.make_beam(cu, 1, sc, CAMPAIGN)["x"])
        assert eff.info["contact_coordination_cal"] == pytest.approx(z_cal, rel=1e-12)
        assert eff.info["target_coordination"] == pytest.approx(z, rel=1e-12)
        assert eff.info["bonds"] == max(round(z * n / 2), n - 1)
        if cu == 0.62:
            assert z < 5.9 and eff.E < 0.97 * base.E
        elif cu == 0.69:
            assert z > 6.1 and eff.E > 1.03 * base.E
        else:                                            # near Z = 6: E within its packing's 2 % of Z
            assert abs(z / 6 - 1) < 0.04 and abs(eff.E / base.E - 1) < 0.08
    with pytest.raises(ValueError, match="coordination_exponent"):
        E(0.62, "coordination", -1.0)


def test_bridges_closed_form_and_direction():
    s_len, s_vol = fx.bridge_factors(0.62, 0.05, 0.655, 0.05)
    assert s_len == pytest.approx(((1 + 0.33 / 0.62) ** (1 / 3) - 1) / ((1 + 0.295 / 0.655) ** (1 / 3) - 1))
    # gap-controlled bridge: k_n ~ V/L^2 stiffens by ~+30 % from 62 to 69 vol% (~36 % for k ~ 1/L)
    l62, v62 = fx.bridge_factors(0.62, 0.05, 0.655, 0.05)
    l69, v69 = fx.bridge_factors(0.69, 0.05, 0.655, 0.05)
    assert (l62 / l69) == pytest.approx(1.36, abs=0.02)
    # at the reference composition the bridges are the calibrated ones
    assert E(0.655, "bridges", 1.0).E == E(0.655).E
    lo, hi = E(0.62), E(0.69)
    assert E(0.62, "bridges", 1.0).E < lo.E and E(0.69, "bridges", 1.0).E > hi.E


# Table 1's beam by hand, load points at L/4 (eq. 6): k/E = b h^3 / (a^2 (3L - 4a))
#   L = 3.6 mm, a = 0.9 mm, b = 0.256 mm, h = 0.235 mm: b h^3 = 3.32233e-15 m^4, a^2 (3L - 4a) = 5.832e-9 m^3
K_OVER_E_TABLE1 = 2.56e-4 * 2.35e-4 ** 3 / (9e-4 ** 2 * (3 * 3.6e-3 - 4 * 9e-4))          # 5.6967e-7 m
#   the same specimen on a 0.7x span: L = 2.52 mm, a = 0.63 mm: a^2 (3L - 4a) = 2.000376e-9 m^3
K_OVER_E_SPAN07 = 2.56e-4 * 2.35e-4 ** 3 / (6.3e-4 ** 2 * (3 * 2.52e-3 - 4 * 6.3e-4))     # 1.66085e-6 m


def test_compliance_is_series_compliance_of_the_table1_specimen():
    """E_app = E/(1 + C k_spec), k_spec = E k/E of the row's specimen (Table 1's beam unless EXP.csv says
    otherwise) computed by hand above -- not from the code's own C_sim; a shorter span and a stiffer beam pay more."""
    assert K_OVER_E_TABLE1 == pytest.approx(5.6967e-7, rel=1e-4) and K_OVER_E_SPAN07 == pytest.approx(1.66085e-6,
                                                                                                       rel=1e-4)
    C = 4e-4
    ratios = []
    for cu in (0.62, 0.69):
        base = E(cu, want_curve=True)
        p = E(cu, "compliance", C, want_curve=True)
        assert p.E / base.E == pytest.approx(1 / (1 + C * base.E * K_OVER_E_TABLE1), rel=5e-3)
        d, F = base.curve
        assert np.allclose(p.curve[0], d + p.info["C_sim"] * (F - F[0]))   # reported travel d + C F (from preload)
        ratios.append(p.E / base.E)
    assert ratios[1] < ratios[0] < 1                       # the stiffer (69 %) beam loses more
    m = dict(span_factor=0.7)
    b07 = E(0.655, measurement=m)
    r07 = E(0.655, "compliance", C, measurement=m).E / b07.E
    assert r07 == pytest.approx(1 / (1 + C * b07.E * K_OVER_E_SPAN07), rel=5e-3)
    # Table 1's specimen scaled as a whole by 2 (k ~ b h^3/L^3: 2x stiffer): its slenderness is Table 1's, so the
    # simulated beam is bent as in Table 1's test and only C k_spec changes
    m2 = dict(span_factor=2.0, b_factor=2.0, h_factor=2.0)
    b2 = E(0.655, measurement=m2)
    assert b2.E == E(0.655).E
    r2 = E(0.655, "compliance", C, measurement=m2).E / b2.E
    assert r2 == pytest.approx(1 / (1 + C * b2.E * 2 * K_OVER_E_TABLE1), rel=5e-3)
    # twice as high and as wide at Table 1's span (16x stiffer): the simulated beam is bent at half its span, the
    # slenderness of that specimen
    m3 = dict(b_factor=2.0, h_factor=2.0)
    b3 = E(0.655, measurement=m3)
    assert b3.E == E(0.655, measurement=dict(span_factor=0.5)).E
    r3 = E(0.655, "compliance", C, measurement=m3).E / b3.E
    assert r3 == pytest.approx(1 / (1 + C * b3.E * 16 * K_OVER_E_TABLE1), rel=5e-3)


def test_sls_hereditary_integral_matches_closed_form():
    beta, tau, k = 0.8, 0.7, 3.0
    t = np.linspace(0, 2.0, 41)
    F = fx.relaxation_response(t, k * t, beta, tau)
    exact = k * (t + beta * tau * (1 - np.exp(-t / tau)))     # constant-rate loading of a SLS
    assert np.allclose(F, exact, rtol=1e-12, atol=1e-12)


def test_viscoelastic_stiffens_uniformly_within_sls_bounds_and_relaxes_at_a_slower_rate():
    beta = 0.5
    for cu in (0.62, 0.69):
        base = E(cu, want_curve=True)
        p = E(cu, "viscoelastic", beta, want_curve=True)
        f = p.E / base.E
        assert 1 < f < 1 + beta
        # the baseline curve is nearly straight: the factor is the closed-form SLS secant over the fit range
        d, F = base.curve
        t = d / d[-1]
        closed = F[-1] / t[-1] * (t + beta * fx.TAU_OVER_LOADING_TIME * (1 - np.exp(-t / fx.TAU_OVER_LOADING_TIME)))
        f_closed = common.machine_slope(d, closed) / common.machine_slope(d, F[-1] / t[-1] * t)
        assert f == pytest.approx(f_closed, rel=0.02)
        assert p.info["E_second_rate"] < p.E and p.info["curve_concavity"] > 0
    assert E(0.69, "viscoelastic", beta).E / E(0.69).E == pytest.approx(f, rel=0.02)


def test_size_constant_closed_form():
    """c of E(n) = E_inf (1 - c/n) from two sizes, its delta-method error against a finite difference, and the
    factor E(ratio n1)/E(n1)."""
    E_inf, c = 5.0e9, 1.3
    n1, n2 = 4.0, 6.0
    E1, E2 = E_inf * (1 - c / n1), E_inf * (1 - c / n2)
    got, se = fx.size_constant(E1, E2, n1, n2, 1e7, 2e7)
    assert got == pytest.approx(c)
    h = 1e3
    d1 = (fx.size_constant(E1 + h, E2, n1, n2)[0] - fx.size_constant(E1 - h, E2, n1, n2)[0]) / (2 * h)
    d2 = (fx.size_constant(E1, E2 + h, n1, n2)[0] - fx.size_constant(E1, E2 - h, n1, n2)[0]) / (2 * h)
    assert se == pytest.approx(np.hypot(d1 * 1e7, d2 * 2e7), rel=1e-5)
    assert fx.size_factor(c, n1, 10.0) * E1 == pytest.approx(E_inf * (1 - c / (10 * n1)))


def _size_data(c_of_cu, cu, n1, n2, noise, seeds, rng):
    E_inf = 5.0e9
    small = [E_inf * (1 - c_of_cu(x) / n1) * (1 + noise * rng.standard_normal(seeds)) for x in cu]
    big = [E_inf * (1 - c_of_cu(x) / n2) * (1 + noise * rng.standard_normal(seeds)) for x in cu]
    return small, big


def test_size_trend_resolved_only_beyond_its_error():
    """A trend of c in Cu far above the seeds' scatter is recovered; the same trend under a scatter that hides it
    is not put into the effect (one c, the weighted mean); without seed scatter (one seed) one plain mean."""
    rng = np.random.default_rng(5)
    cu, n1, n2 = (0.62, 0.655, 0.69), 4.5, 6.75
    line = lambda x: 1.0 - 20.0 * (x - 0.655)             # c 1.7 -> 0.3 from 62 to 69 %
    small, big = _size_data(line, cu, n1, n2, 1e-4, 6, rng)
    t = fx.size_trend(cu, small, big, n1, n2)
    assert t["resolved"] and t["c1"] == pytest.approx(-20.0, rel=0.02)
    assert fx.size_at(t, 0.62) == pytest.approx(line(0.62), abs=0.02)
    small, big = _size_data(line, cu, n1, n2, 0.08, 3, rng)
    t = fx.size_trend(cu, small, big, n1, n2)
    assert not t["resolved"] and t["c1"] == 0.0 and abs(t["c1_fitted"]) < 2 * t["c1_se"]
    assert fx.size_at(t, 0.62) == fx.size_at(t, 0.69) == t["c0"]
    t1 = fx.size_trend(cu, [s[:1] for s in small], [b[:1] for b in big], n1, n2)
    assert not t1["resolved"] and t1["c1_se"] is None


def test_size_follows_the_direct_solve_at_the_larger_beam():
    """The size effect extrapolates E(n) = E_inf (1 - c/n) through the campaign's beam and one 1.5x larger: its
    factor moves in the direction of the direct solves of the larger beams (with four walled faces a walled
    layer can make the small beam stiffer or softer), grows with the ratio, and with one seed (no scatter to
    resolve a trend) it is the same at every composition, so calibration absorbs it."""
    base_lo, base_hi = E(0.62, campaign=TINY), E(0.69, campaign=TINY)
    lo, hi = E(0.62, "size", 10.0, campaign=TINY), E(0.69, "size", 10.0, campaign=TINY)
    big = tuple(fx.SIZE_FACTOR * s for s in TINY.scale)
    direct = np.mean([sim.baseline_solve(cu, 1, TINY, scale=big)["E_app"] / sim.baseline_solve(cu, 1, TINY)["E_app"]
                      for cu in fx.SIZE_COMPOSITIONS])
    f10, f2 = lo.E / base_lo.E, E(0.62, "size", 2.0, campaign=TINY).E / base_lo.E
    assert (f10 - 1) * (direct - 1) > 0 and (f2 - 1) * (direct - 1) > 0
    assert abs(f2 - 1) < abs(f10 - 1)
    assert lo.E / base_lo.E == pytest.approx(hi.E / base_hi.E, rel=1e-12)
    assert "one c for all" in lo.info["effect_note"]


def test_bad_input():
    with pytest.raises(ValueError, match="unknown effect"):
        E(0.62, "magic", 1.0)
    with pytest.raises(ValueError, match="cu_vol_frac"):
        E(1.2)
    with pytest.raises(ValueError, match="must be >= 0"):
        E(0.62, "contacts", -1.0)


def test_second_measurement_span_and_rate():
    # a shorter span makes the specimen stiffer (k ~ 1/L^3): the same compliance costs more modulus
    r1 = E(0.655, "compliance", 4e-4).E / E(0.655).E
    m = dict(span_factor=0.7)
    r07 = E(0.655, "compliance", 4e-4, measurement=m).E / E(0.655, measurement=m).E
    assert r07 < r1 < 1
    # a 10x slower test of the viscoelastic beam is what the first test predicts for it
    v = E(0.655, "viscoelastic", 0.5)
    slow = E(0.655, "viscoelastic", 0.5, measurement=dict(rate_factor=fx.SECOND_RATE))
    assert slow.E == pytest.approx(v.info["E_second_rate"], rel=1e-12) and slow.E < v.E
    # elastic effects do not see the rate
    assert E(0.655, "contacts", 0.25, measurement=dict(rate_factor=0.1)).E == E(0.655, "contacts", 0.25).E
    with pytest.raises(ValueError, match="span_factor"):
        E(0.655, measurement=dict(span_factor=3.0))
    with pytest.raises(ValueError, match="slenderness"):        # Table 1's span on a specimen 2.5x as high
        E(0.655, measurement=dict(h_factor=2.5))


def test_bond_forces_bending_pattern():
    """Fig. 3 of the paper: in the constant-moment zone the upper bonds are compressed, the lower ones
    stretched (the axial force changes sign across the depth)."""
    p = E(0.655, want_bonds=True, want_curve=True)
    bf = p.bond_forces
    x, z, Fn = bf["x"], bf["z"], bf["F_n"]
    xc = 0.5 * (x.min() + x.max())
    zone = np.abs(x - xc) < 0.2 * p.info["span"]
    zm = 0.5 * (z.min() + z.max())
    h = p.info["h"]
    top = zone & (z > zm + 0.25 * h)
    bottom = zone & (z < zm - 0.25 * h)
    assert np.mean(Fn[top]) < 0 < np.mean(Fn[bottom])
    # the breakage stress (signed axial part + bending, seed eq. 5) is largest on the tension side
    sig = bf["sigma_max"]
    assert np.all(np.isfinite(sig)) and np.all(bf["M_b"] >= 0)
    assert np.mean(sig[bottom]) > np.mean(sig[top]) and np.mean(sig[bottom]) > 0


def test_porosity_column_enters_only_the_effects_that_use_it():
    """Voids and bridge geometry follow the reported porosity; contacts, coordination and the measurement
    effects do not (their solves are shared between experiments with different porosity columns)."""
    for effect, value in (("contacts", 0.25), ("coordination", 2.0), ("compliance", 4e-4)):
        assert E(0.64, effect, value, porosity=0.09, campaign=TINY).E == E(0.64, effect, value, campaign=TINY).E
    assert E(0.64, "pores", 1.0, porosity=0.09, campaign=TINY).E < E(0.64, "pores", 1.0, porosity=0.03,
                                                                      campaign=TINY).E
    assert E(0.64, "bridges", 1.0, porosity=0.09, campaign=TINY).E != E(0.64, "bridges", 1.0, campaign=TINY).E


def test_level_scaled_contacts_are_the_re_solved_contacts_at_a_rescaled_radius():
    """The calibration scales E by the level k. The network is homogeneous of degree one in its stiffnesses but for
    the steel rollers' Hertz contacts, so E(k E_b, a) = k E(E_b, a/k): the level-scaled contacts family is the
    re-solved one at a_true = k a (effects.INFO level_exponent 1), to within the rollers' share (< 1 %)."""
    import dataclasses
    camp = sim.Campaign()
    beam = sim.make_beam(0.655, 1, sim.DEFAULT_SCALE, camp)
    span, R = sim.geometry(sim.DEFAULT_SCALE)

    def modulus(eb_factor, a):
        net = sim.base_network(beam)
        net = dataclasses.replace(net, E=net.E * eb_factor)
        pairs = fx.touching_pairs(net.x, net.r)
        net.extra_pairs, net.extra_blocks = pairs, fx.contact_blocks(net.x, net.r, pairs, a)
        return sim.bend(net, span, R, want_bonds=False, want_strength=False)["E_app"]
    for a in (0.25, 1.0):
        assert modulus(2.0, a) == pytest.approx(2 * modulus(1.0, a / 2), rel=0.01)
    assert fx.INFO["contacts"].level_exponent == 1 and fx.INFO["compliance"].level_exponent == -1
    # compliance in series with a specimen whose E_b is k x Table 3's: the family at C k, scaled by k
    k, C = 0.36, 4e-4

    def with_compliance(eb_factor, c):
        net = sim.base_network(beam)
        base = sim.bend(dataclasses.replace(net, E=net.E * eb_factor), span, R, want_bonds=False,
                        want_strength=False)
        ctx = fx.Context(cu_vol_frac=0.655, porosity=0.05, seed=1, scale=sim.DEFAULT_SCALE, campaign=camp,
                         cache_dir=None, baseline=base, beam=None, network=None, bend=None, solve_at_scale=None)
        return fx.apply("compliance", c, ctx)["E_app"]
    assert with_compliance(k, C) == pytest.approx(k * with_compliance(1.0, C * k), rel=0.01)



# ---------------------------------------------------------------------------- twin-only effects (gap/outside.py)
def test_outside_effects_move_E_the_physical_way():
    """starved_bridges softens where bonded particles touch -- more of them at high Cu, so the 69 % beam loses
    more; plasticizer scales every bond by (V_p/V_p,cal)^-q, so E follows that factor (the network is homogeneous
    in its stiffnesses up to the rollers: within 1 %)."""
    from liggghts_bpm.gap import outside
    impl = outside.implementation
    ratio = {}
    for cu in (0.62, 0.69):
        p = E(cu, "starved_bridges", 0.9, effect_impl=impl("starved_bridges"))
        ratio[cu] = p.E / E(cu).E
        assert ratio[cu] < 1 and 0 < p.info["starved_bonds_fraction"] < 1
    assert ratio[0.69] < ratio[0.62]
    for cu in (0.62, 0.69):
        q = 2.0
        p = E(cu, "plasticizer", q, effect_impl=impl("plasticizer"))
        factor = ((1 - cu - 0.05) / (1 - 0.655 - 0.05)) ** -q
        assert p.info["polymer_modulus_factor"] == pytest.approx(factor, rel=1e-12)
        assert p.E / E(cu).E == pytest.approx(factor, rel=0.01)
    with pytest.raises(ValueError, match="starved_bridges"):
        E(0.62, "starved_bridges", 1.5, effect_impl=impl("starved_bridges"))
    with pytest.raises(ValueError, match="outside the library"):
        E(0.62, "pores", 1.0, effect_impl=impl("plasticizer"))


def test_two_library_effects_in_one_simulation():
    """A measurement effect acts on the network effect's solve (compliance on coordination's beam:
    E/(1 + C E K_spec/E) with Table 1's hand-computed K); two network effects chain their networks (bridges on the
    porous network: the pores' bond count, the bridges' stiffening)."""
    from liggghts_bpm.gap import outside
    pair = outside.implementation("coordination+compliance")
    p = E(0.69, "coordination+compliance", (3.0, 4e-4), effect_impl=pair)
    coord = E(0.69, "coordination", 3.0)
    assert p.E == pytest.approx(coord.E / (1 + 4e-4 * coord.E * K_OVER_E_TABLE1), rel=5e-3)
    both = E(0.69, "pores+bridges", (1.0, 2.0), effect_impl=outside.implementation("pores+bridges"))
    pores, bridges = E(0.69, "pores", 1.0), E(0.69, "bridges", 2.0)
    assert both.info["bonds"] == pores.info["bonds"] < E(0.69).info["bonds"]
    assert both.E > pores.E and bridges.E > E(0.69).E               # bridges stiffen the porous beam too
    with pytest.raises(ValueError, match="pair"):
        outside.implementation("pores+pores")


def test_a_pair_with_a_compliance_is_combined_by_the_series_law():
    """The diagnosis combines a pair from single-effect simulations. A compliance is in series with the specimen,
    so with coordination (which stiffens the dense rows) the one simulation with both switched on follows the
    series law from the two single-effect simulations (level-free, relative to 65.5 %), not their product."""
    from liggghts_bpm.gap import inference, outside
    impl = outside.implementation("coordination+compliance")
    cus = (0.62, 0.655, 0.69)
    base = np.log([E(cu).E for cu in cus])
    coord = np.log([E(cu, "coordination", 3.0).E for cu in cus])
    comp = np.log([E(cu, "compliance", 8e-4).E for cu in cus])
    both = np.log([E(cu, "coordination+compliance", (3.0, 8e-4), effect_impl=impl).E for cu in cus])
    assert inference.in_series(fx.INFO, "compliance") and not inference.in_series(fx.INFO, "coordination")
    series, _ = inference.combine_effects(coord, 0.0, comp, 0.0, base, 1.0, (False, True))
    product = coord + comp - base
    level_free = lambda m: m[[0, 2]] - m[1]
    assert np.abs(level_free(series) - level_free(both)).max() < 0.01
    assert np.abs(level_free(product) - level_free(both)).max() > 0.05   # the product misses by more than the band
