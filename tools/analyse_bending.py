#!/usr/bin/env python3
"""Modulus, strength and quasi-static checks of a four-point bending run
(curve.txt + run.json written by tools/run_bending.py); load-deflection plot."""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import static_beam as sb  # noqa: E402

COLS = ["step", "droll", "F", "Fsup", "zl", "zu", "zm", "kin", "ebond", "broken",
        "zs1", "zs2", "zs3"]


def load(run_dir):
    run_dir = Path(run_dir)
    info = json.loads((run_dir / "run.json").read_text())
    data = np.loadtxt(run_dir / "curve.txt", comments="#", ndmin=2)
    return info, {c: data[:, k] for k, c in enumerate(COLS)}


def fit_range(F, lo=0.15, hi=0.6):
    """Points in the linear part: after the start-up transient (F above lo of
    the pre-failure peak) and before damage (below hi of the peak), up to the
    peak."""
    k_peak = int(np.argmax(F))
    sel = np.zeros(len(F), bool)
    sel[:k_peak + 1] = True
    peak = F[k_peak]
    return sel & (F >= lo * peak) & (F <= hi * peak)


def curve_moduli(c, x_rows, x_rollers, b, h, lo=0.15, hi=0.6):
    """Moduli from a load-deflection curve c (columns of COLS: droll, F, zl,
    zu, zm, zs1-zs3) by straight-line fits over the linear part (fit_range).
    x_rows: mean x of the particle rows under sup1, sup2, load1, load2;
    x_rollers: the roller axes (same keys). Shared by the DEM analysis and
    the static solver with Hertz supports (static_beam), so both curves are
    reduced in the same way."""
    xr, xl = x_rows, x_rollers
    L_rows = xr["sup2"] - xr["sup1"]
    a_rows = 0.5 * ((xr["load1"] - xr["sup1"]) + (xr["sup2"] - xr["load2"]))
    L_roll = xl["sup2"] - xl["sup1"]
    a_roll = 0.5 * ((xl["load1"] - xl["sup1"]) + (xl["sup2"] - xl["load2"]))
    d_beam = (c["zl"] - c["zl"][0]) - (c["zu"] - c["zu"][0])
    d_mid = (c["zl"] - c["zl"][0]) - (c["zm"] - c["zm"][0])
    F = c["F"]
    sel = fit_range(F, lo, hi)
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
        E_beam=sb.modulus_from_load_points(slope_beam, 1.0, L_rows, a_rows, b, h),
        E_roller=sb.modulus_from_load_points(slope_roll, 1.0, L_roll, a_roll, b, h),
        E_mid=sb.modulus_from_midspan(slope_mid, 1.0, L_rows, a_rows, b, h),
        E_zone=sb.modulus_from_moment_zone(slope_zone, 1.0, a_rows, xr["load2"] - xr["load1"], b, h),
        sel=sel, linear=linear, d_beam=d_beam, slope_beam=slope_beam,
        L_roll=L_roll, a_roll=a_roll)


def analyse(run_dir, plot=False, lo=0.15, hi=0.6):
    info, c = load(run_dir)
    xr = info["x_rows"]
    v = info["vars"]
    b, h = info["b"], info["h"]
    m = curve_moduli(c, xr, dict(sup1=v["xl1"], sup2=v["xl2"], load1=v["xu1"], load2=v["xu2"]),
                     b, h, lo, hi)
    sel, linear, d_beam, slope_beam = m["sel"], m["linear"], m["d_beam"], m["slope_beam"]
    L_roll, a_roll = m["L_roll"], m["a_roll"]
    F = c["F"]
    xs = info["section_x"]
    k_end = np.where(sel)[0][-1]
    F_max = F.max()
    broke = c["broken"][-1] > 0 and F[-1] < 0.7 * F_max
    res = dict(
        E_beam=m["E_beam"], E_roller=m["E_roller"], E_mid=m["E_mid"], E_zone=m["E_zone"],
        F_max=F_max, failed=bool(broke),
        strength=sb.flexural_strength(F_max, L_roll, a_roll, b, h) if broke else None,
        broken_bonds=int(c["broken"][-1]), bonds=info["bonds"],
        # kinetic energy against the work the upper rollers have done so far
        kinetic_fraction=float(c["kin"][k_end] / max(np.trapz(F[:k_end + 1], c["droll"][:k_end + 1]), 1e-300)),
        # lower vs upper rollers: their load slopes agree when the beam is
        # quasi-static (a constant offset is the background drag of fix viscous)
        force_balance=float(abs(np.polyfit(d_beam[sel], c["Fsup"][sel], 1)[0] / slope_beam - 1)),
        fit_points=int(sel.sum()), linear_range_found=linear, fit_F=(float(F[sel].min()), float(F[sel].max())),
        L=L_roll, a=a_roll, b=b, h=h, particles=info["particles"],
        vload=v["vload"], wall_seconds=info.get("wall_seconds"),
        static_E_load=info.get("static_E_load"), static_E_mid=info.get("static_E_mid"),
        static_E_zone=info.get("static_E_zone"), static_E_roller=info.get("static_E_roller"),
        static_supports=info.get("static_supports", "rows"),
        static_rows_E_load=info.get("static_rows_E_load", info.get("static_E_load")),
        static_rows_E_mid=info.get("static_rows_E_mid", info.get("static_E_mid")),
        static_rows_E_zone=info.get("static_rows_E_zone", info.get("static_E_zone")),
        static_anchor_reaction_rel=(info.get("static_hertz") or {}).get("anchor_reaction_rel"),
        anchor=info.get("anchor", False))
    res["quasi_static"] = bool(linear and res["kinetic_fraction"] < 0.01
                               and res["force_balance"] < 0.02)
    (Path(run_dir) / "result.json").write_text(json.dumps(res, indent=2))
    if plot:
        plot_curve(Path(run_dir) / "load_deflection.png", c, d_beam, sel, res)
    return res


def plot_curve(path, c, d_beam, sel, res):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=130)
    ax.plot(c["droll"] * 1e6, c["F"] * 1e3, color="0.55", lw=1.2,
            label="vs roller displacement")
    ax.plot(d_beam * 1e6, c["F"] * 1e3, color="C0", lw=1.8,
            label="vs beam deflection at load rows")
    ax.plot(d_beam[sel] * 1e6, c["F"][sel] * 1e3, color="C1", lw=4, alpha=0.5,
            label=f"fit range: E = {res['E_beam'] / 1e9:.2f} GPa")
    if res["failed"]:
        ax.axhline(res["F_max"] * 1e3, color="C3", ls=":", lw=1,
                   label=f"F_max: strength {res['strength'] / 1e6:.1f} MPa")
    ax.set_xlabel("deflection (µm)")
    ax.set_ylabel("total load on the upper rollers (mN)")
    ax.set_title(f"Four-point bending, {res['particles']} particles, "
                 f"{res['vload'] * 1e3:g} mm/s")
    ax.legend(frameon=False, fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def report(res):
    print(f"E (eq. 6, beam deflection at the load rows) = {res['E_beam'] / 1e9:.3f} GPa")
    print(f"E (eq. 6, roller displacement, incl. contact) = {res['E_roller'] / 1e9:.3f} GPa")
    print(f"E (midspan deflection)                      = {res['E_mid'] / 1e9:.3f} GPa")
    print(f"E (constant-moment zone, sections)           = {res['E_zone'] / 1e9:.3f} GPa")
    if res.get("static_E_load"):
        what = {"hertz": "Hertz roller contacts", "rows": "one rigid row per roller"}.get(
            res.get("static_supports", "rows"), res.get("static_supports"))
        print(f"quasi-static solver ({what}): E (eq. 6 at the rows) = {res['static_E_load'] / 1e9:.3f} GPa "
              f"(DEM/static {res['E_beam'] / res['static_E_load']:.4f}), E (moment zone) = "
              f"{res['static_E_zone'] / 1e9:.3f} GPa (DEM/static {res['E_zone'] / res['static_E_zone']:.4f})")
    if res.get("static_supports") == "hertz" and res.get("static_rows_E_load"):
        print(f"  (one rigid row per roller: E (eq. 6) = {res['static_rows_E_load'] / 1e9:.3f} GPa, "
              f"E (moment zone) = {res['static_rows_E_zone'] / 1e9:.3f} GPa; static anchor force "
              f"{100 * (res.get('static_anchor_reaction_rel') or 0):.2f} % of the load"
              f"{', held in the DEM too' if res.get('anchor') else ''})")
    if res["failed"]:
        print(f"flexural strength 3 F_max L/(4 b h^2) = {res['strength'] / 1e6:.2f} MPa "
              f"(F_max {res['F_max'] * 1e3:.3f} mN, {res['broken_bonds']} bonds broken)")
    else:
        print(f"no failure in this run (F_max {res['F_max'] * 1e3:.3f} mN, "
              f"{res['broken_bonds']} bonds broken)")
    print(f"quasi-static: {'yes' if res['quasi_static'] else 'NO'} (kinetic energy/work of the rollers "
          f"{res['kinetic_fraction']:.2e}, |dF_lower/dF_upper - 1| {res['force_balance']:.2e})")


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("run_dir")
    a = p.parse_args()
    report(analyse(a.run_dir, plot=True))


if __name__ == "__main__":
    main()
