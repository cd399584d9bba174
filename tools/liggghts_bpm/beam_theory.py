"""Beam-theory reductions of four-point bending (Euler-Bernoulli): the
seed's eq. (6) and its generalisation to any load position, the midspan and
constant-moment-zone forms, the flexural strength, and the straight-line
fits of a load-deflection curve (fit_range, curve_moduli) shared by the DEM
analysis and the static solver with Hertz supports, and the choice of the
section b, h that enters them (beam_section).

Which b, h, L, a enter eq. (6): b, h are the beam's nominal section (the
walls of a flat-faced beam, the box of a generated one: what a caliper
measures on a pressed specimen, which has flat faces) whenever the beam
carries it (generator beams: the data file's bpm-geometry lines or the
summary; the paper decks: the deck's L, b, h x scale); a beam without it (a
lattice, a foreign data file) uses the section measured from its particles'
extents. Every result states which ("section": nominal or measured, with
both sets of numbers). L and a of eq. (6) at the rows are the mean x of the
particle rows the rollers touch (the load lines on the beam); E from the
roller travel uses the roller axes."""
from __future__ import annotations

import numpy as np

from .params import FIT_WINDOW


def measured_section(x, r):
    """(b, h) of a beam from its particles' extents in y and z."""
    return (float((x[:, 1] + r).max() - (x[:, 1] - r).min()),
            float((x[:, 2] + r).max() - (x[:, 2] - r).min()))


def section_record(measured, nominal=None, use=None):
    """The section of eq. (6) and of the strength, as a record: `section`
    ("nominal" or "measured"), the b, h used, and both sets of numbers.
    measured: (b, h) from the particles' extents; nominal: the beam's
    nominal (b, h), or None; use: "nominal", "measured" or None (nominal
    when known, else measured)."""
    if use not in (None, "nominal", "measured"):
        raise ValueError(f"section must be 'nominal' or 'measured', not {use!r}")
    b_m, h_m = (float(v) for v in measured)
    if nominal is not None:
        b_n, h_n = (float(v) for v in nominal)
        if not (b_n > 0 and h_n > 0):
            raise ValueError(f"nominal section needs b, h > 0, got {nominal!r}")
    if use == "nominal" and nominal is None:
        raise ValueError("section 'nominal' asked for, but the beam carries no nominal b, h "
                         "(no bpm-geometry width/height in its data file or summary)")
    which = use or ("nominal" if nominal is not None else "measured")
    rec = dict(section=which, measured=dict(b=b_m, h=h_m), nominal=None,
               ratio_measured_to_nominal=None)
    if nominal is not None:
        rec["nominal"] = dict(b=b_n, h=h_n)
        rec["ratio_measured_to_nominal"] = dict(b=b_m / b_n, h=h_m / h_n)
    rec["b"], rec["h"] = (b_n, h_n) if which == "nominal" else (b_m, h_m)
    return rec


def beam_section(x, r, nominal=None, use=None):
    """section_record of a particle beam (centres x, radii r)."""
    return section_record(measured_section(x, r), nominal, use)


def section_statement(sec, L=None, a=None, where="rows"):
    """One line stating the b, h (and L, a) that entered eq. (6)."""
    um = 1e6
    text = (f"section (eq. 6): {sec['section']} b = {sec['b'] * um:.2f} um, "
            f"h = {sec['h'] * um:.2f} um")
    if sec["nominal"] is not None:
        other = "measured (particle extents)" if sec["section"] == "nominal" else "nominal"
        o = sec["measured"] if sec["section"] == "nominal" else sec["nominal"]
        rat = sec["ratio_measured_to_nominal"]
        text += (f"; {other} b = {o['b'] * um:.2f} um, h = {o['h'] * um:.2f} um, "
                 f"measured/nominal {rat['b']:.4f}, {rat['h']:.4f}")
    else:
        text += " (the beam carries no nominal section)"
    if L is not None:
        text += f"; L = {L * 1e3:.4f} mm, a = {a * 1e3:.4f} mm ({where})"
    return text


def modulus_from_load_points(F, d, L, a, b, h):
    """Four-point bending, total load F on two load points a from each support
    (span L), load-point deflection d: E = F a^2 (3L - 4a)/(b h^3 d); with
    a = L/4 this is the seed's eq. (6), E = F L^3/(8 b h^3 d)."""
    return F * a ** 2 * (3 * L - 4 * a) / (b * h ** 3 * d)


def modulus_from_midspan(F, delta_mid, L, a, b, h):
    """Same from the midspan deflection: E = F a (3L^2 - 4a^2)/(4 b h^3 delta);
    a = L/4 gives E = 11 F L^3/(64 b h^3 delta)."""
    return F * a * (3 * L ** 2 - 4 * a ** 2) / (4 * b * h ** 3 * delta_mid)


def modulus_from_moment_zone(F, delta_rel, a, l, b, h):
    """Between the load points the moment is constant, M = F a/2; the
    midspan deflects relative to the two load-point cross-sections by
    delta_rel = M l^2/(8 E I) (l = distance of the load points), so
    E = 3 F a l^2/(4 b h^3 delta_rel). Insensitive to how the rollers
    contact the beam."""
    return 3 * F * a * l ** 2 / (4 * b * h ** 3 * delta_rel)


def flexural_strength(F_max, L, a, b, h):
    """Max bending stress 3 F a/(b h^2); a = L/4 gives 3 F L/(4 b h^2)."""
    return 3 * F_max * a / (b * h ** 2)


def fit_range(F, lo=FIT_WINDOW[0], hi=FIT_WINDOW[1], k_peak=None, k_end=None):
    """Points in the linear part: after the start-up transient (F above lo of
    the pre-failure peak) and before damage (below hi of the peak), up to the
    peak. k_peak: index of the peak (default the largest F; a DEM run passes
    its quasi-static peak, so a dynamic spike at failure does not move the
    window). k_end: the last point before the first bond break (a DEM run's
    curve), so that a break below hi of the peak does not enter the fit."""
    k_peak = int(np.argmax(F)) if k_peak is None else int(k_peak)
    sel = np.zeros(len(F), bool)
    sel[:(k_peak if k_end is None else min(k_peak, int(k_end))) + 1] = True
    peak = F[k_peak]
    return sel & (F >= lo * peak) & (F <= hi * peak)


def curve_moduli(c, x_rows, x_rollers, b, h, fit=FIT_WINDOW, k_peak=None, k_end=None):
    """Moduli from a load-deflection curve c (columns of COLS: droll, F, zl,
    zu, zm, zs1-zs3) by straight-line fits over the linear part (fit_range).
    x_rows: mean x of the particle rows under sup1, sup2, load1, load2;
    x_rollers: the roller axes (same keys); fit: (lo, hi), the fit window's fractions of the peak load.
    Shared by the DEM analysis and
    the static solver with Hertz supports (static.four_point_bending_hertz), so both curves are
    reduced in the same way."""
    xr, xl = x_rows, x_rollers
    lo, hi = fit
    L_rows = xr["sup2"] - xr["sup1"]
    a_rows = 0.5 * ((xr["load1"] - xr["sup1"]) + (xr["sup2"] - xr["load2"]))
    L_roll = xl["sup2"] - xl["sup1"]
    a_roll = 0.5 * ((xl["load1"] - xl["sup1"]) + (xl["sup2"] - xl["load2"]))
    d_beam = (c["zl"] - c["zl"][0]) - (c["zu"] - c["zu"][0])
    d_mid = (c["zl"] - c["zl"][0]) - (c["zm"] - c["zm"][0])
    F = c["F"]
    sel = fit_range(F, lo, hi, k_peak, k_end)
    fit_past_break = False
    if k_end is not None and sel.sum() < 4:      # a break before the linear rise: fit up to hi of the peak
        sel = fit_range(F, lo, hi, k_peak)
        fit_past_break = bool(np.any(np.nonzero(sel)[0] > k_end))
    linear = True
    if sel.sum() < 4:
        # no linear rise (e.g. a mechanism that carries no load): fit the second half
        linear = False
        sel = np.zeros(len(F), bool)
        sel[len(F) // 2:] = True
    slope_beam = np.polyfit(d_beam[sel], F[sel], 1)[0]
    slope_roll = np.polyfit(c["droll"][sel], F[sel], 1)[0]
    slope_mid = np.polyfit(d_mid[sel], F[sel], 1)[0]
    # constant-moment zone: midspan section relative to the load-line sections
    d_zone = 0.5 * ((c["zs1"] - c["zs1"][0]) + (c["zs3"] - c["zs3"][0])) - (c["zs2"] - c["zs2"][0])
    slope_zone = np.polyfit(d_zone[sel], F[sel], 1)[0]
    return dict(
        E_beam=modulus_from_load_points(slope_beam, 1.0, L_rows, a_rows, b, h),
        E_roller=modulus_from_load_points(slope_roll, 1.0, L_roll, a_roll, b, h),
        E_mid=modulus_from_midspan(slope_mid, 1.0, L_rows, a_rows, b, h),
        E_zone=modulus_from_moment_zone(slope_zone, 1.0, a_rows, xr["load2"] - xr["load1"], b, h),
        sel=sel, linear=linear, fit_past_break=fit_past_break, d_beam=d_beam, slope_beam=slope_beam,
        L_roll=L_roll, a_roll=a_roll)


