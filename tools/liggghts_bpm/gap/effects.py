"""The effect library of the gap diagnosis: seven switchable extensions of the static simulator,
each with ONE physical parameter. At the parameter's baseline value every effect is off and simulate()
returns the baseline solve itself (bit-for-bit).

Network effects (re-solve the changed bond network): contacts, pores, coordination, bridges.
Measurement effects (post-processing of the baseline curve): viscoelastic, compliance.
Extrapolation effect (solves at a second, larger beam size): size.

Physics, parameters and their limits are in the docstrings below and in /work/notes/gap_effects.md.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from . import backend
from .common import base_path, modulus_from_curve

EFFECTS = ("contacts", "pores", "coordination", "bridges", "viscoelastic", "compliance", "size")


@dataclass(frozen=True)
class EffectInfo:
    name: str
    parameter: str
    unit: str
    baseline_value: float
    grid: tuple
    twin_magnitudes: tuple
    scales_uniformly: bool
    separating_measurement: str
    description: str
    separating_rows: tuple = ()   # the separating measurement as EXP.csv rows (effects.separating_rows)
    level_exponent: int = 0       # the physical value at the calibrated level k: value x k^level_exponent


@dataclass
class Context:
    """What an effect may use: the composition, the baseline solve and callables of the simulator."""
    cu_vol_frac: float
    porosity: float
    seed: int
    scale: tuple
    campaign: object
    cache_dir: object
    baseline: dict
    beam: Callable
    network: Callable
    bend: Callable
    solve_at_scale: Callable
    beam_at: Callable = None          # (cu_vol_frac, seed) -> the generated beam of another composition
    span_factor: float = 1.0          # the row's test: support span x this (relative to Table 1)
    rate_factor: float = 1.0          # crosshead speed x this
    b_factor: float = 1.0             # specimen width x this
    h_factor: float = 1.0             # specimen height x this


# material constants (Table 2); the specimen of an EXP.csv row is Table 1's beam unless the row says otherwise
E_CU, NU_CU = 1.2e11, 0.34
TABLE1 = dict(span=backend.TABLE1.support_span, width=backend.TABLE1.width, height=backend.TABLE1.height)
CONTACT_GAP_TOL = 0.001          # touching: surface gap below 0.1 % of the mean diameter
TAU_OVER_LOADING_TIME = 1.0      # viscoelastic: relaxation time = the test's time to the end of the curve
SIZE_FACTOR = 1.5                # size: second beam, every side x 1.5
SIZE_COMPOSITIONS = (0.62, 0.655, 0.69)   # size: both ends of the paper's range and its calibration composition
SIZE_TREND_Z = 2.0               # size: c's slope in Cu used only where it exceeds 2 standard errors
PORE_DIAMETER_MIN = 0.1          # pores: below 0.1 d_mean (>10^5 voids) the D -> 0 limit is used
SECOND_RATE = 0.1                # viscoelastic: the separating test at a 10x slower crosshead


# =========================================================================== contacts

def touching_pairs(x, r, tol_rel=CONTACT_GAP_TOL):
    """Pairs (i<j) whose surface gap |x_i - x_j| - r_i - r_j is below tol_rel x mean diameter."""
    tol = tol_rel * 2 * np.mean(r)
    p = cKDTree(x).query_pairs(2 * r.max() + tol, output_type="ndarray")
    gap = np.linalg.norm(x[p[:, 0]] - x[p[:, 1]], axis=1) - r[p[:, 0]] - r[p[:, 1]]
    return p[gap <= tol]


def contact_stiffness(r_i, r_j, a_over_R, E=E_CU, nu=NU_CU):
    """Linearised Hertz-Mindlin stiffness of a flattened Cu-Cu contact of radius a = (a/R*) R*:
    k_n = 2 E* a, k_t = 8 G* a, with E* = E/(2(1 - nu^2)), G* = G/(2(2 - nu)) for two equal
    materials, R* = r_i r_j/(r_i + r_j)."""
    Rstar = r_i * r_j / (r_i + r_j)
    a = a_over_R * Rstar
    Estar = E / (2 * (1 - nu ** 2))
    Gstar = E / (2 * (1 + nu)) / (2 * (2 - nu))
    return 2 * Estar * a, 8 * Gstar * a


def contact_blocks(x, r, pairs, a_over_R):
    """12x12 stiffness (DOF u_i, th_i, u_j, th_j) of linear contact springs acting at the contact point
    c = x_i - a_i n = x_j + a_j n (n = (x_i - x_j)/|x_i - x_j|, a_i = |d| r_i/(r_i + r_j)): relative
    displacement Delta = u_i - u_j + a_i [n]x th_i + a_j [n]x th_j, K = B^T (k_n n n^T + k_t (I - n n^T)) B.
    No rolling or twisting stiffness; rigid motions give Delta = 0."""
    i, j = pairs[:, 0], pairs[:, 1]
    d = x[i] - x[j]
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    ai = dist * r[i] / (r[i] + r[j])
    aj = dist * r[j] / (r[i] + r[j])
    kn, kt = contact_stiffness(r[i], r[j], a_over_R)
    N = n[:, :, None] * n[:, None, :]
    Kl = kn[:, None, None] * N + kt[:, None, None] * (np.eye(3)[None] - N)
    nx = backend.skew(n)
    B = np.zeros((len(pairs), 3, 12))
    B[:, :, 0:3] = np.eye(3)
    B[:, :, 3:6] = ai[:, None, None] * nx
    B[:, :, 6:9] = -np.eye(3)
    B[:, :, 9:12] = aj[:, None, None] * nx
    return np.einsum("mki,mkl,mlj->mij", B, Kl, B)


def apply_contacts(value, ctx):
    net = ctx.network()
    pairs = touching_pairs(net.x, net.r)
    net.extra_pairs, net.extra_blocks = pairs, contact_blocks(net.x, net.r, pairs, value)
    res = ctx.bend(net)
    kn, _ = contact_stiffness(net.r[pairs[:, 0]], net.r[pairs[:, 1]], value)
    res["effect_info"] = dict(contacts=len(pairs), contact_Z=2 * len(pairs) / len(net.x),
                              contact_kn_mean=float(np.mean(kn)))
    return res


# =========================================================================== pores

def place_pores(box_lo, box_hi, porosity, diameter, rng, max_tries=None):
    """Non-overlapping spherical voids of one diameter, centres uniform in the box (random sequential
    addition), their total volume porosity x box volume (the last one's count rounded). A candidate is checked
    against the voids of its own and the 26 neighbouring cells of side `diameter`, which hold every void
    nearer than one diameter. max_tries: candidates drawn before giving up (default 20 per void, at least
    200,000)."""
    vol = float(np.prod(box_hi - box_lo))
    v1 = np.pi / 6 * diameter ** 3
    n = int(round(porosity * vol / v1))
    max_tries = max(200000, 20 * n) if max_tries is None else max_tries
    centres, cells = [], {}
    tries = 0
    offsets = [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)]
    while len(centres) < n and tries < max_tries:
        c = box_lo + rng.random(3) * (box_hi - box_lo)
        tries += 1
        cell = tuple(int(v) for v in np.floor((c - box_lo) / diameter))
        near = [centres[m] for o in offsets for m in cells.get((cell[0] + o[0], cell[1] + o[1], cell[2] + o[2]), ())]
        if not near or np.min(np.linalg.norm(np.array(near) - c, axis=1)) >= diameter:
            cells.setdefault(cell, []).append(len(centres))
            centres.append(c)
    if len(centres) < n:
        raise RuntimeError(f"pores: could place only {len(centres)} of {n} voids of {diameter:.3g} m")
    return np.array(centres).reshape(-1, 3)


def largest_component(n, bonds):
    ncomp, lab = connected_components(
        coo_matrix((np.ones(len(bonds)), (bonds[:, 0], bonds[:, 1])), shape=(n, n)), directed=False)
    sizes = np.bincount(lab, minlength=ncomp)
    return lab == np.argmax(sizes)


def subnetwork(net, keep_bond):
    """The network with only the kept bonds, reduced to its largest connected part (particles cut off
    by the voids carry no load and are dropped, as are their bonds)."""
    bonds = net.bonds[keep_bond]
    keep_p = largest_component(len(net.x), bonds)
    new_index = -np.ones(len(net.x), int)
    new_index[keep_p] = np.arange(keep_p.sum())
    kb = keep_p[bonds[:, 0]] & keep_p[bonds[:, 1]]
    return dataclasses.replace(net, x=net.x[keep_p], r=net.r[keep_p], bonds=new_index[bonds[kb]],
                               E=net.E[keep_bond][kb], D=net.D[keep_bond][kb]), int((~keep_p).sum())


def apply_pores(value, ctx):
    """Voids of diameter value x mean particle diameter, total volume = the composition's porosity (the
    EXP.csv column): a polymer bridge whose midpoint lies in a void does not exist. Voids below
    PORE_DIAMETER_MIN x d_mean are not placed: their limit removes each bridge with probability = the porosity."""
    net = ctx.network()
    d_mean = 2 * np.mean(net.r)
    rng = np.random.default_rng([int(ctx.seed), 104729, int(round(ctx.cu_vol_frac * 1e6)),
                                 int(round(ctx.porosity * 1e6)), int(round(value * 1e6))])
    mid = 0.5 * (net.x[net.bonds[:, 0]] + net.x[net.bonds[:, 1]])
    if value < PORE_DIAMETER_MIN:
        # voids far smaller than the bridges' spacing: the limit D -> 0, where a bridge's midpoint lies in a
        # void with probability = the voids' volume fraction, independently of every other bridge
        centres = np.zeros((0, 3))
        inside = rng.random(len(mid)) < ctx.porosity
    else:
        lo, hi = net.x.min(axis=0), net.x.max(axis=0)
        centres = place_pores(lo, hi, ctx.porosity, value * d_mean, rng)
        inside = np.zeros(len(mid), bool)
        if len(centres):
            dist, _ = cKDTree(centres).query(mid)
            inside = dist < 0.5 * value * d_mean
    sub, dropped = subnetwork(net, ~inside)
    res = ctx.bend(sub)
    res["effect_info"] = dict(pores=len(centres), bonds_removed=int(inside.sum()),
                              bonds_removed_fraction=float(inside.mean()), particles_dropped=dropped)
    return res


# =========================================================================== coordination

def contact_coordination(x, r):
    """The packing's contact number: touching neighbours (touching_pairs) per particle, over the whole
    beam (the looser layers at the walls included: they are part of the specimen's packing)."""
    return 2 * len(touching_pairs(x, r)) / len(x)


def coordination_target(z_fixed, z_contact, z_contact_cal, exponent):
    """Bond coordination that follows the packing: Z = Z_fixed (Z_c / Z_c,cal)^p, so d ln Z / d ln Z_c = p,
    Z = Z_fixed at the calibration composition's contact number Z_c,cal and at p = 0 (the fixed-Z model)."""
    return z_fixed * (z_contact / z_contact_cal) ** exponent


def gap_ranked_bonds(x, r, z, candidate_gap=0.1):
    """The generator's bond rule at mean coordination z (generator.candidate_pairs, select_bonds, with the
    beam's generator.candidate_gap): a spanning tree on the pairs ranked by surface gap plus the smallest
    remaining gaps, round(z n/2) bonds."""
    n, um = len(x), 1e6                      # the generator ranks in micrometres
    ci, cj, *_ = backend.candidate_pairs(x * um, r * um, need=int(round(z * n / 2)) + n,
                                         gap0=candidate_gap * 2 * float(np.mean(r)) * um)
    sel, _ = backend.select_bonds(n, ci, cj, z)
    return np.stack([ci[sel], cj[sel]], axis=1)


CAL_CONTACT_OFFSETS = (-0.01, -0.005, 0.0, 0.005, 0.01)   # Z_c,cal design: copper fractions about the calibration


def calibration_contact_coordination(ctx):
    """Z_c,cal: the contact number of the calibration composition's packing, a property of the packing rather than
    of its few beams: the mean of Z_c over the campaign's seeds at the five copper fractions cu_cal + (-1, -0.5, 0,
    +0.5, +1) vol%. The design is symmetric, so this mean is the least-squares line's value at cu_cal (Z_c is
    near-linear there: 5.52 / 5.65 / 5.87 at 64 / 65.5 / 67 %). The calibration beams alone (3 seeds) were
    0.6 % below it, and every other composition's Z then carried that offset as one step against the calibration
    composition: E x 1.03 at p = 2 at every held-out composition, which biased the fitted p (bench/results_gap.md)."""
    cu_ref = float(list(ctx.campaign.calibrate_at)[0])
    return float(np.mean([contact_coordination(b["x"], b["r"])
                          for b in (ctx.beam_at(cu_ref + d, int(s)) for d in CAL_CONTACT_OFFSETS
                                    for s in ctx.campaign.seeds)]))


def apply_coordination(value, ctx):
    """Coordination that follows the packing: the bond network is re-drawn by the generator's rule (smallest
    surface gaps, connected) at Z = Z_fixed (Z_c/Z_c,cal)^value instead of the fixed Z_fixed = 6, Z_c the beam's
    contact number (5.3 / 5.7 / 6.1 at 62 / 65.5 / 69 % Cu on the default beams). Every bond keeps the
    calibrated E_b and D_b; value 0: the fixed-Z network."""
    beam = ctx.beam()
    net = ctx.network()
    z_fixed = float(beam["params"]["bonds"]["target_coordination"])
    z_c, z_cal = contact_coordination(net.x, net.r), calibration_contact_coordination(ctx)
    z = coordination_target(z_fixed, z_c, z_cal, value)
    bonds = gap_ranked_bonds(net.x, net.r, z, float(beam["params"].get("generator", {}).get("candidate_gap", 0.1)))
    net = dataclasses.replace(net, bonds=bonds, E=np.full(len(bonds), net.E[0]),
                              D=np.full(len(bonds), net.D[0]))
    res = ctx.bend(net)
    res["effect_info"] = dict(contact_coordination=z_c, contact_coordination_cal=z_cal, target_coordination=z,
                              bonds_added=int(len(bonds) - len(beam["bonds"])))
    return res


# =========================================================================== bridges

def coating_thickness(cu, porosity):
    """Uniform polymer coating of copper spheres, relative to the radius: (r + t)^3 - r^3 = r^3 V_p/V_Cu,
    t/r = (1 + (1 - cu - porosity)/cu)^(1/3) - 1 (0.153 at 62 %, 0.113 at 69 % Cu with 5 % pores)."""
    return (1 + (1 - cu - porosity) / cu) ** (1.0 / 3.0) - 1


def bridge_factors(cu, porosity, cu_ref, porosity_ref):
    """(length factor, volume factor) of a gap-controlled polymer bridge relative to the reference
    composition: length ~ coating thickness, volume ~ polymer per copper volume (fixed Z)."""
    s_len = coating_thickness(cu, porosity) / coating_thickness(cu_ref, porosity_ref)
    s_vol = ((1 - cu - porosity) / cu) / ((1 - cu_ref - porosity_ref) / cu_ref)
    return s_len, s_vol


def apply_bridges(value, ctx):
    """Bridge geometry from the local polymer volume, with exponent beta = value: bond length L x
    s_len^beta (done as E/s_len^beta: every bond stiffness is E x geometry/L) and diameter from the
    conserved bridge volume V = pi D^2 L/4, D x (s_vol/s_len)^(beta/2). beta = 0: the calibrated
    bonds; beta = 1: fully gap-controlled bridges (k_n ~ s_vol/s_len^2: about +30 % from 62 to 69 %)."""
    net = ctx.network()
    bp = ctx.beam()["params"]
    ref = backend.load_params(base_path(ctx.campaign))      # the calibration sample (Table 4: 65.5 %, 5 %)
    ref_cu, ref_po = float(ref["copper_vol_fraction"]), float(ref.get("porosity", 0.05))
    s_len, s_vol = bridge_factors(ctx.cu_vol_frac, ctx.porosity, ref_cu, ref_po)
    net.E = net.E / s_len ** value
    net.D = net.D * (s_vol / s_len) ** (value / 2)
    res = ctx.bend(net)
    res["effect_info"] = dict(bridge_length_factor=float(s_len ** value),
                              bridge_diameter_factor=float((s_vol / s_len) ** (value / 2)),
                              D_b=float(bp["bonds"]["D_b"]))
    return res


# =========================================================================== viscoelastic

def relaxation_response(t, F_el, beta, tau):
    """Hereditary integral F(t) = int_0^t R(t - s) dF_el(s) of a standard linear solid, relaxation
    modulus R(t)/E_inf = 1 + beta exp(-t/tau), for the elastic (relaxed) response F_el(t) taken piecewise
    linear in t: on step m the rate is constant and the integral is exact,
    dF_m [1 + beta tau/dt_m (exp(-(t - t_m)/tau) - exp(-(t - t_{m-1})/tau))]."""
    t, F_el = np.asarray(t, float), np.asarray(F_el, float)
    dF, dt = np.diff(F_el), np.diff(t)
    out = np.full(len(t), F_el[0])
    for k in range(1, len(t)):
        tm, tm1 = t[1:k + 1], t[:k]
        kern = 1 + beta * tau / dt[:k] * (np.exp(-(t[k] - tm) / tau) - np.exp(-(t[k] - tm1) / tau))
        out[k] = F_el[0] + np.sum(dF[:k] * kern)
    return out


def viscoelastic_curve(t_travel, F, beta, loading_time_factor=1.0):
    """Machine curve of the viscoelastic beam at constant crosshead speed: every bond relaxes with the
    same SLS law, so (the rollers' small Hertz part aside) the beam's response is the hereditary integral
    of its relaxed (baseline) curve; time in units of the loading time to the curve's end, tau =
    TAU_OVER_LOADING_TIME x loading time; a slower test is loading_time_factor > 1."""
    t = np.asarray(t_travel) / np.asarray(t_travel)[-1] * loading_time_factor
    return relaxation_response(t, F, beta, TAU_OVER_LOADING_TIME)


def apply_viscoelastic(value, ctx):
    """Rate-dependent PVB bonds, standard linear solid E(t) = E_inf (1 + beta exp(-t/tau)), E_inf the
    calibrated bond modulus, tau the test's loading time; parameter beta = E_1/E_inf."""
    b = ctx.baseline
    # time runs with the crosshead travel t (constant speed); the reported deflection d is unchanged
    Fv = viscoelastic_curve(b["t"], b["F"], value, 1.0 / ctx.rate_factor)
    res = dict(b, F=Fv, E_app=modulus_from_curve(b["d"], Fv, b["L"], b["a"], b["b"], b["h"]),
               E_crosshead=b["E_crosshead"] * modulus_from_curve(b["t"], Fv, 1, 1, 1, 1)
               / modulus_from_curve(b["t"], b["F"], 1, 1, 1, 1))
    Fs = viscoelastic_curve(b["t"], b["F"], value, 1.0 / (SECOND_RATE * ctx.rate_factor))
    E_slow = modulus_from_curve(b["d"], Fs, b["L"], b["a"], b["b"], b["h"])
    res["effect_info"] = dict(E_second_rate=E_slow, second_rate_factor=SECOND_RATE,
                              second_rate_difference_rel=E_slow / res["E_app"] - 1,
                              curve_concavity=curve_concavity(b["d"], Fv))
    res["bond_forces"] = scaled_forces(b.get("bond_forces"), Fv[-1] / b["F"][-1])
    return res


def scaled_forces(bf, factor):
    """Bond forces of a response proportional to the baseline's (same deformation pattern)."""
    if bf is None:
        return None
    return {k: (np.asarray(v) * factor if k in ("F_n", "F_t", "M_b", "sigma_max") else v)
            for k, v in bf.items()}


def curve_concavity(d, F):
    """Relative drop of the tangent slope from the first to the second half of the fit range."""
    sel = np.flatnonzero(backend.fit_range(np.asarray(F)))
    h = len(sel) // 2
    s1 = np.polyfit(np.asarray(d)[sel[:h + 1]], np.asarray(F)[sel[:h + 1]], 1)[0]
    s2 = np.polyfit(np.asarray(d)[sel[h:]], np.asarray(F)[sel[h:]], 1)[0]
    return float(1 - s2 / s1)


# =========================================================================== compliance

def beam_geometry_stiffness(L, a, b, h):
    """k/E of a four-point beam from eq. (6)'s general form: F/d = E b h^3/(a^2 (3L - 4a))."""
    return b * h ** 3 / (a ** 2 * (3 * L - 4 * a))


def specimen_stiffness_over_E(span_factor=1.0, b_factor=1.0, h_factor=1.0):
    """k/E of the row's specimen: Table 1's beam with its span, width and height scaled, load points at L/4."""
    L = TABLE1["span"] * span_factor
    return beam_geometry_stiffness(L, L / 4, TABLE1["width"] * b_factor, TABLE1["height"] * h_factor)


def apply_compliance(value, ctx):
    """Machine + roller-indentation compliance C [m/N] in series with the row's specimen (EXP.csv span_mm, b_mm,
    h_mm; default Table 1's beam): the reported travel is d + C F, so E_app = E/(1 + C k_specimen) (k = F/d of
    the specimen, larger for stiffer and shorter beams). On the simulated beam (stiffness k_sim) the same
    relative compliance is C k_spec/k_sim."""
    b = ctx.baseline
    k_spec_over_E = specimen_stiffness_over_E(ctx.span_factor, ctx.b_factor, ctx.h_factor)
    c_sim = value * k_spec_over_E / beam_geometry_stiffness(b["L"], b["a"], b["b"], b["h"])
    F = np.asarray(b["F"])
    d_meas = np.asarray(b["d"]) + c_sim * (F - F[0])        # the curve is zeroed at its preload
    res = dict(b, d=d_meas, E_app=modulus_from_curve(d_meas, b["F"], b["L"], b["a"], b["b"], b["h"]))
    res["effect_info"] = dict(C_sim=c_sim, C_times_k_specimen=value * b["E_app"] * k_spec_over_E)
    return res


# =========================================================================== size

def size_constant(E1, E2, n1, n2, se1=None, se2=None):
    """c of E(n) = E_inf (1 - c/n) through the seed means E1 (n1 diameters deep) and E2 (n2), and its standard
    error from theirs (delta method; None without them). With k = n2/n1, E_inf = (k E2 - E1)/(k - 1) and
    c = n1 (1 - g), g = E1/E_inf = (k - 1) E1/(k E2 - E1)."""
    k = n2 / n1
    den = k * E2 - E1
    c = n1 * (1.0 - (k - 1.0) * E1 / den)
    if se1 is None or se2 is None:
        return c, None
    dc_dE1 = -n1 * (k - 1.0) * k * E2 / den ** 2
    dc_dE2 = n1 * (k - 1.0) * k * E1 / den ** 2
    return c, float(np.hypot(dc_dE1 * se1, dc_dE2 * se2))


def size_trend(cu, small, big, n1, n2, z=None):
    """The size constant as a line in the copper content, c(Cu) = c0 + c1 (Cu - cu0), from per-composition seed
    values at two sizes (small[j], big[j]: one value per packing seed at composition cu[j]). Each composition's c
    from its seed means, weighted by 1/SE^2 (SE from the seeds' scatter); the slope is kept only where it exceeds
    z standard errors (default SIZE_TREND_Z), else c is one constant (the weighted mean) -- a trend the seeds do
    not resolve is not put into the verdict. With one seed there is no scatter: one constant, the plain mean."""
    z = SIZE_TREND_Z if z is None else z
    cu = np.asarray(cu, dtype=float)
    per = []
    for s, b in zip(small, big):
        s, b = np.asarray(s, dtype=float), np.asarray(b, dtype=float)
        if len(s) >= 2 and len(b) >= 2:
            se_s, se_b = s.std(ddof=1) / np.sqrt(len(s)), b.std(ddof=1) / np.sqrt(len(b))
            per.append(size_constant(s.mean(), b.mean(), n1, n2, se_s, se_b))
        else:
            per.append(size_constant(s.mean(), b.mean(), n1, n2))
    c = np.array([v for v, _ in per])
    se = [e for _, e in per]
    if any(e is None or not e > 0 for e in se):
        return dict(c0=float(c.mean()), c1=0.0, c1_se=None, cu0=float(cu.mean()), resolved=False,
                    c=c.tolist(), c_se=None, cu=cu.tolist())
    w = 1.0 / np.asarray(se) ** 2
    cu0 = float((w * cu).sum() / w.sum())
    x = cu - cu0
    c0 = float((w * c).sum() / w.sum())
    c1 = float((w * x * c).sum() / (w * x * x).sum())
    c1_se = float(1.0 / np.sqrt((w * x * x).sum()))
    resolved = bool(abs(c1) >= z * c1_se)
    return dict(c0=c0, c1=c1 if resolved else 0.0, c1_fitted=c1, c1_se=c1_se, cu0=cu0, resolved=resolved,
                c=c.tolist(), c_se=[float(e) for e in se], cu=cu.tolist())


def size_at(trend, cu):
    """c(Cu) of a size_trend."""
    return trend["c0"] + trend["c1"] * (cu - trend["cu0"])


def size_factor(c, n1, ratio):
    """E(ratio n1)/E(n1) of E(n) = E_inf (1 - c/n)."""
    return (1.0 - c / (ratio * n1)) / (1.0 - c / n1)


def size_note(trend, n_seeds):
    """One sentence on what the seeds resolve of the size constant's trend in Cu."""
    cu = ", ".join(f"{100 * x:g}" for x in trend["cu"])
    if trend["c1_se"] is None:
        return (f"size constant c = {trend['c0']:.2f} from beams at {cu} vol.% and {SIZE_FACTOR:g}x their size, "
                f"{n_seeds} seed: no seed scatter to resolve a trend in Cu, one c for all")
    slope = 0.01 * trend["c1_fitted"]
    se = 0.01 * trend["c1_se"]
    return (f"size constant c of E(n) = E_inf (1 - c/n) from beams at {cu} vol.% and {SIZE_FACTOR:g}x their "
            f"size, {n_seeds} seeds: slope {slope:+.3f} +- {se:.3f} per vol.% Cu, "
            + ("resolved: c follows Cu" if trend["resolved"] else
               f"not resolved (below {SIZE_TREND_Z:g} standard errors): one c = {trend['c0']:.2f} for all"))


def apply_size(value, ctx):
    """A specimen `value` x the simulated beam (all sides). E(n) = E_inf (1 - c/n), n the mean diameters
    through the depth, from the beam at the campaign's scale and at SIZE_FACTOR x it, on the campaign's packing
    seeds, at SIZE_COMPOSITIONS (the paper's range ends and its middle). c may depend on the copper content
    (the surface layer of a loose packing is not that of a dense one): a line c(Cu) through the three, its slope
    kept only where the seeds resolve it (size_trend; at 3 seeds of the default beam one composition's c carries
    ~+-0.5, so the slope is not resolved and the effect is uniform: calibration absorbs it). The strength
    through the same two sizes, S(n) = S_inf (1 - c_s/n) (c_s < 0: weaker when larger), with its own line."""
    seeds = list(getattr(ctx.campaign, "seeds", [ctx.seed]))
    sc2 = tuple(SIZE_FACTOR * s for s in ctx.scale)
    small = [[ctx.solve_at_scale(cu, ctx.scale, s) for s in seeds] for cu in SIZE_COMPOSITIONS]
    big = [[ctx.solve_at_scale(cu, sc2, s) for s in seeds] for cu in SIZE_COMPOSITIONS]
    d_mean = 2 * np.mean(ctx.beam()["r"])
    n1 = float(np.mean([s["h"] for s in small[0]]) / d_mean)
    n2 = SIZE_FACTOR * n1
    ratio = value * ctx.h_factor                                    # the row's specimen height
    trend = size_trend(SIZE_COMPOSITIONS, [[s["E_app"] for s in row] for row in small],
                       [[s["E_app"] for s in row] for row in big], n1, n2)
    c = size_at(trend, ctx.cu_vol_frac)
    f = size_factor(c, n1, ratio)
    b = ctx.baseline
    res = dict(b, F=np.asarray(b["F"]) * f, E_app=b["E_app"] * f, E_crosshead=b["E_crosshead"] * f,
               bond_forces=scaled_forces(b.get("bond_forces"), f))
    res["effect_info"] = dict(size_c=c, size_n1=n1, size_factor=f, size_seeds=seeds,
                              size_compositions=list(SIZE_COMPOSITIONS), size_trend=trend,
                              effect_note=size_note(trend, len(seeds)))
    if b.get("strength") is not None:
        trend_s = size_trend(SIZE_COMPOSITIONS, [[s["strength"] for s in row] for row in small],
                             [[s["strength"] for s in row] for row in big], n1, n2)
        fs = size_factor(size_at(trend_s, ctx.cu_vol_frac), n1, ratio)
        res["strength"] = b["strength"] * fs
        res["effect_info"].update(size_strength_factor=fs, size_strength_trend=trend_s)
    return res


# =========================================================================== registry

_APPLY = dict(contacts=apply_contacts, pores=apply_pores, coordination=apply_coordination,
              bridges=apply_bridges, viscoelastic=apply_viscoelastic, compliance=apply_compliance,
              size=apply_size)


def apply(effect, value, ctx):
    if value < 0 or (effect == "size" and value <= 0) or not np.isfinite(value):
        raise ValueError(f"effect {effect}: parameter {INFO[effect].parameter} must be >= 0 "
                         f"(size: > 0), not {value}")
    return _APPLY[effect](value, ctx)


INFO = {
    "contacts": EffectInfo(
        "contacts", "contact_radius_over_Rstar", "-", 0.0, (0.0, 0.1, 0.25, 0.5, 1.0), (0.25, 1.0),
        False, "curves (contacts do not relax: a second loading rate) and strength",
        "Cu-Cu contacts between touching neighbours (gap < 0.1 % of d), bonded or not, as linearised "
        "Hertz-Mindlin springs k_n = 2E*a, k_t = 8G*a, a = value x R*; their number rises with Cu content "
        "(random close packing)."),
    "pores": EffectInfo(
        "pores", "pore_diameter_over_d_mean", "-", 0.0, (0.0, 0.5, 1.0, 2.0), (0.5, 1.0),
        False, "specimens of one composition at two porosities (density), strength",
        "Spherical voids of diameter value x d_mean, total volume = the porosity of each composition "
        "(EXP.csv); bonds whose midpoint lies in a void are removed (below 0.1 d_mean: each with probability = "
        "the porosity, the small-void limit). Nearly uniform when the porosity is "
        "the same at every composition: its signal comes from the porosity column. Twins use pores of at most "
        "one particle diameter: on the simulated beam (~6 particles deep) pores of 2 d_mean are a handful "
        "per beam and their placement dominates the scatter (seed CV of E up to 18 %)."),
    "coordination": EffectInfo(
        "coordination", "coordination_exponent", "-", 0.0, (0.0, 0.5, 1.0, 2.0, 3.0, 4.0), (2.0, 3.0),
        False, "strength (more bonds carry the load where the packing is dense) and the bond-force map",
        "The bond coordination follows the packing's contact number Z_c instead of a fixed 6: "
        "Z = 6 (Z_c/Z_c,cal)^p, bonds drawn by the generator's smallest-gap rule; Z_c rises with Cu content "
        "(5.3 to 6.1 from 62 to 69 %), so high-Cu beams get more bonds and low-Cu beams fewer."),
    "bridges": EffectInfo(
        "bridges", "bridge_gap_exponent", "-", 0.0, (0.0, 0.5, 1.0, 1.5, 2.0), (1.0, 2.0),
        False, "strength (bridge cross-section) and a second porosity at one Cu content",
        "Bridge length ~ polymer coating thickness^beta and diameter from the conserved bridge volume: "
        "bridges shorten as PVB falls, so high-Cu beams stiffen relative to low-Cu ones."),
    "viscoelastic": EffectInfo(
        "viscoelastic", "relaxation_strength_E1_over_Einf", "-", 0.0, (0.0, 0.25, 0.5, 1.0), (0.5, 1.0),
        True, "a second loading rate (10x slower: E falls) and the curve's concavity",
        "Standard-linear-solid PVB bonds, E(t) = E_inf (1 + beta exp(-t/tau)), tau = the loading time: "
        "a uniform stiffening that calibration absorbs in E_b; seen in curve shape and rate."),
    "compliance": EffectInfo(
        "compliance", "machine_compliance", "m/N", 0.0, (0.0, 2e-4, 4e-4, 8e-4, 1.6e-3), (8e-4, 1.6e-3),
        False, "a deflectometer (midspan deflection) or a second span",
        "Machine and roller-indentation compliance C in the reported crosshead travel of the row's "
        "specimen (EXP.csv span_mm, b_mm, h_mm; Table 1's beam by default): E_app = E/(1 + C k_specimen), more "
        "for stiffer and shorter beams. Weak in moduli: its "
        "composition signal is bounded by the baseline's own rise of E with Cu (~10 %)."),
    "size": EffectInfo(
        "size", "specimen_size_ratio", "-", 1.0, (1.0, 2.0, 5.0, 10.0), (5.0, 10.0),
        False, "a second specimen size (scaled as a whole)",
        "A specimen value x the simulated beam: E(n) = E_inf (1 - c/n) from solves at two beam sizes at 62, "
        "65.5 and 69 vol.%; the surface layer matters less in a larger beam. c follows the copper content where "
        "the campaign's seeds resolve its slope, else it is one constant (uniform: calibration absorbs it)."),
}


# The separating measurement of each effect as rows a researcher can add to EXP.csv: "at" the calibration
# composition or at every composition of the experiment, with the row's porosity or test changed. Effects whose
# separating measurement is a strength or a curve (columns of the existing rows) have none.
SEPARATING_ROWS = {
    "pores": (dict(at="calibration", porosity=0.02), dict(at="calibration", porosity=0.12)),
    "bridges": (dict(at="calibration", porosity=0.02), dict(at="calibration", porosity=0.12)),
    "compliance": (dict(at="all", span_factor=0.7),),
    "viscoelastic": (dict(at="all", rate_factor=0.1),),
    "size": (dict(at="all", span_factor=2.0, b_factor=2.0, h_factor=2.0),),   # scaled as a whole: same slenderness
}
# The calibration scales the simulated E by the level k (E_b x k). The static network is homogeneous of degree one in
# its stiffnesses (but for the steel rollers' Hertz contacts: 0.2-0.6 %, tests/test_gap_effects.py), so a family
# scaled by k is the family re-solved at E_b x k with its parameter rescaled: contact springs (k_n ~ a) at
# a_true = k a, a machine compliance in series (E/(1 + C k_spec), k_spec ~ E) at C_true = C/k. The other
# parameters are geometric (exponent 0).
LEVEL_EXPONENT = {"contacts": 1, "compliance": -1}
INFO = {name: dataclasses.replace(info, separating_rows=SEPARATING_ROWS.get(name, ()),
                                  level_exponent=LEVEL_EXPONENT.get(name, 0)) for name, info in INFO.items()}

