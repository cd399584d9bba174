#!/usr/bin/env python3
"""The paper's four-point bending study with the DEM: generate the five
samples of inputs/ (62, 64, 65.5, 67, 69 vol% Cu) at a beam scale, bend each
to failure with tools/run_bending.py (musen/elastic bonds, rollers at
10 mm/s), calibrate the bond parameters at the calibration sample (65.5 %)
to a target modulus and flexural strength, and predict the other samples with
the calibrated values, as the paper did.

Calibration uses the model's scaling: the bond network is linear elastic up
to breakage and the bonds break at a stress, so at a fixed geometry the
modulus is proportional to E_b and the failure load to the strength sigma_b
(exact for the bonds; the Hertz roller contacts and inertia make it
approximate). The calibrated pair (E_b*, sigma_b*) follows in one step from
an uncalibrated run; a DEM run with the calibrated values then checks the
residual at the calibration sample, and the other samples are re-run with
the calibrated values (or, with --predict scaled, scaled from their
uncalibrated runs, which the check run justifies).

    tools/paper_study.py --out out/paper_study --scale 0.35 0.5 0.5 \\
        --target-E 5e9 [--target-strength 60e6] [--experiment exp.csv]

Every sample gets an elastic run (modulus, fitted as in analyse_bending over
the same load window); the calibration sample also a run to failure
(strength), every sample with --fail-all (a run to failure takes about four
times as long).
Without targets the study stops after the uncalibrated runs. exp.csv: lines
'vol_percent,E_Pa[,error_Pa]' (plotted in Fig. 4 next to the simulation).
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
import generate_beam  # noqa: E402
import run_bending  # noqa: E402

SAMPLES = ["sample_62.json", "sample_64.json", "sample_65.5.json", "sample_67.json",
           "sample_69.json"]
CALIBRATION = "sample_65.5.json"


def make_beam(sample, scale, seed, out):
    """Generator beam (flat faces) written to out/beam_<sample>.data."""
    params = generate_beam.load_params(ROOT / "inputs" / sample)
    params.setdefault("generator", {})["flat_faces"] = True
    path = out / f"beam_{Path(sample).stem}_s{seed}.data"
    summ = out / f"beam_{Path(sample).stem}_s{seed}.json"
    if not path.exists():
        res = generate_beam.generate(params, seed=seed, scale=scale)
        generate_beam.write_outputs(res, path, summ)
    return path, json.loads(summ.read_text())


ANCHOR = False   # --anchor: hold the static solver's two anchor particles in x, y


def bend(data, out, bond, span, deflection, np_, dumps=0, quiet=True):
    E_b, nu_b, sigma, D_b = bond
    args = ["--data", str(data), "--out", str(out), "--span", repr(span),
            "--bond", repr(E_b), repr(nu_b), repr(sigma), repr(D_b),
            "--deflection", repr(deflection), "--np", str(np_)]
    if ANCHOR:
        args.append("--anchor")
    sig = Path(out) / "study_args.json"
    if (Path(out) / "result.json").exists() and sig.exists() and \
            json.loads(sig.read_text()) == args + [f"dumps={dumps}"]:
        return json.loads((Path(out) / "result.json").read_text())     # done before
    if dumps:
        args += ["--dumps", str(dumps)]
    if quiet:
        args.append("--quiet")
    t0 = time.time()
    res = run_bending.main(args)
    res["wall_seconds"] = time.time() - t0
    if dumps:
        pictures(out)
    (Path(out) / "result.json").write_text(json.dumps(res, indent=2))
    sig.write_text(json.dumps(args + [f"dumps={dumps}"]))
    return res


def pictures(run_dir):
    """Fig. 3-like side view (bonds coloured by normal force) and VTK files."""
    import bending_pictures as bp
    snaps = bp.snapshots(run_dir)
    for s, pp, bb in snaps:
        bp.write_vtk(Path(run_dir) / f"beam_{s:09d}.vtk", bp.read_particle_dump(pp)[1],
                     bp.read_bond_dump(bb)[1])
    info = json.loads((Path(run_dir) / "run.json").read_text())
    info["dir"] = str(run_dir)
    if snaps:
        bp.side_view(Path(run_dir) / "side_view_bond_forces.png", snaps, run_info=info)


def calibrated_bond(bond, res, target_E, target_strength):
    """E_b* = E_b E_target/E_sim, sigma* = sigma S_target/S_sim (linear scaling)."""
    E_b, nu_b, sigma, D_b = bond
    E_new = E_b * target_E / res["E_beam"]
    s_new = sigma
    if target_strength is not None:
        if not res.get("strength"):
            raise SystemExit("calibration: the uncalibrated run did not fail, so the "
                             "strength cannot be calibrated (raise --deflection)")
        # the failure load at fixed sigma barely depends on E_b; at fixed E_b
        # it is proportional to sigma
        s_new = sigma * target_strength / res["strength"]
    return (E_new, nu_b, s_new, D_b)


def plot_study(path, rows, experiment, title, targets=None):
    targets = targets or {}
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for key, label, marker in (("uncalibrated", "DEM, Table 3 bonds (uncalibrated)", "o"),
                               ("calibrated", "DEM, calibrated at 65.5 vol%", "s")):
        pts = [(r["copper_vol_percent"], r[key]) for r in rows if r.get(key)]
        if not pts:
            continue
        x = [p[0] for p in pts]
        ax1.plot(x, [p[1]["E_beam"] / 1e9 for p in pts], marker + "-", label=label)
        st = [(p[0], p[1].get("strength")) for p in pts if p[1].get("strength")]
        if st:
            ax2.plot([s[0] for s in st], [s[1] / 1e6 for s in st], marker + "-", label=label)
    st_pts = [(r["copper_vol_percent"], r["uncalibrated"].get("static_E_load")) for r in rows
              if r["uncalibrated"].get("static_E_load")]
    if st_pts:
        ax1.plot([p[0] for p in st_pts], [p[1] / 1e9 for p in st_pts], "o", mfc="none",
                 color="gray", label="static solver, same rollers (uncalibrated)")
    for key, ax, unit in (("target_E", ax1, 1e9), ("target_strength", ax2, 1e6)):
        if targets.get(key):
            ax.plot([65.5], [targets[key] / unit], "k*", ms=11, label="calibration target")
    if experiment is not None:
        e = np.atleast_2d(experiment)
        yerr = e[:, 2] / 1e9 if e.shape[1] > 2 else None
        ax1.errorbar(e[:, 0], e[:, 1] / 1e9, yerr=yerr, fmt="k^", capsize=3,
                     label="experiment")
    ax1.set_xlabel("copper content (vol%)")
    ax1.set_ylabel("flexural modulus E (GPa), eq. (6)")
    ax2.set_xlabel("copper content (vol%)")
    ax2.set_ylabel("flexural strength (MPa)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.set_ylim(0, 1.12 * ax.get_ylim()[1])
        ax.set_xlim(61, 70)
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/paper_study")
    p.add_argument("--scale", type=float, nargs="+", default=[0.35, 0.5, 0.5],
                   help="beam scale (one value or x y z); the span scales with x")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--bond", nargs=4, type=float, default=(6e9, 0.3, 150e6, 20e-6),
                   metavar=("E_b", "nu_b", "sigma_b", "D_b"),
                   help="uncalibrated bond parameters (default: inputs/table3_bonds.json)")
    p.add_argument("--deflection", type=float, default=0.005,
                   help="roller travel as a fraction of the span (elastic runs)")
    p.add_argument("--failure-deflection", type=float, default=0.02,
                   help="roller travel of the calibration sample's second run, to failure "
                        "(strength), as a fraction of the span (0: none)")
    p.add_argument("--check-strength", action="store_true",
                   help="run the calibrated check at 65.5 %% to failure too (else only its "
                        "modulus is checked and the strength follows by the scaling)")
    p.add_argument("--fail-all", action="store_true",
                   help="run every sample to failure (strength at every composition)")
    p.add_argument("--target-E", type=float, default=None, help="modulus at 65.5 vol%% (Pa)")
    p.add_argument("--target-strength", type=float, default=None,
                   help="flexural strength at 65.5 vol%% (Pa)")
    p.add_argument("--predict", choices=("dem", "scaled"), default="dem",
                   help="calibrated predictions by new DEM runs, or scaled from the "
                        "uncalibrated runs")
    p.add_argument("--samples", nargs="+", default=SAMPLES)
    p.add_argument("--experiment", default=None)
    p.add_argument("--anchor", action="store_true",
                   help="run_bending --anchor: the frictionless rollers leave the beam free "
                        "to slide in x, y; hold the static solver's anchor particles")
    p.add_argument("--np", type=int, default=2)
    a = p.parse_args(argv)
    global ANCHOR
    ANCHOR = a.anchor
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    scale = a.scale if len(a.scale) == 3 else a.scale[0]
    sx = a.scale[0]
    span = 3.6e-3 * sx
    bond = tuple(a.bond)
    t_start = time.time()
    rows = []
    for s in a.samples:
        data, summ = make_beam(s, scale, a.seed, out)
        name = Path(s).stem
        print(f"[{time.time() - t_start:6.0f} s] {name}: {summ['particles']} particles, "
              f"{summ['bonds']} bonds, phi {summ['copper_vol_fraction']:.4f}: bending "
              f"(uncalibrated) to {a.deflection * span * 1e6:.1f} um ...", flush=True)
        res = bend(data, out / f"{name}_uncal", bond, span, a.deflection * span, a.np)
        row = dict(sample=s, copper_vol_percent=100 * summ["copper_vol_fraction"],
                   particles=summ["particles"], bonds=summ["bonds"], data=str(data),
                   uncalibrated=res)
        print(f"    E = {res['E_beam'] / 1e9:.3f} GPa (static Hertz {res['static_E_load'] / 1e9:.3f}),"
              f" quasi-static {res['quasi_static']}, {res['wall_seconds']:.0f} s", flush=True)
        if a.failure_deflection > 0 and (s == CALIBRATION or a.fail_all):
            print(f"    ... and to failure ({a.failure_deflection * span * 1e6:.1f} um)", flush=True)
            f = bend(data, out / f"{name}_fail", bond, span, a.failure_deflection * span, a.np,
                     dumps=3)
            row["failure"] = f
            res["strength"] = f.get("strength")
            res["F_max"] = f.get("F_max")
            print(f"    strength {f['strength'] / 1e6 if f.get('strength') else float('nan'):.1f} MPa"
                  f" (F_max {f['F_max'] * 1e3:.2f} mN), {f['wall_seconds']:.0f} s", flush=True)
        rows.append(row)
    summary = dict(scale=a.scale, seed=a.seed, span=span, vload=0.01, bond=bond,
                   deflection_fraction=a.deflection, rows=rows)
    cal = next((r for r in rows if r["sample"] == CALIBRATION), None)
    if a.target_E and cal:
        bond_cal = calibrated_bond(bond, cal["uncalibrated"], a.target_E, a.target_strength)
        summary["calibrated_bond"] = bond_cal
        print(f"calibrated: E_b {bond_cal[0] / 1e9:.3f} GPa, sigma_b {bond_cal[2] / 1e6:.1f} MPa;"
              f" checking at 65.5 % ...", flush=True)
        chk = bend(cal["data"], out / "sample_65.5_cal", bond_cal, span, a.deflection * span,
                   a.np)
        if a.check_strength:
            f = bend(cal["data"], out / "sample_65.5_cal_fail", bond_cal, span,
                     a.failure_deflection * span, a.np, dumps=3)
            chk["strength"] = f.get("strength")
        cal["calibrated"] = chk
        summary["calibration_residual"] = dict(
            E=chk["E_beam"] / a.target_E - 1,
            strength=(chk["strength"] / a.target_strength - 1)
            if a.target_strength and chk.get("strength") else None)
        if not chk.get("strength") and a.target_strength:
            chk["strength"] = cal["uncalibrated"]["strength"] * bond_cal[2] / bond[2]
            chk["strength_scaled_from_uncalibrated"] = True
        print(f"    E = {chk['E_beam'] / 1e9:.3f} GPa (target {a.target_E / 1e9:.3f}), strength "
              f"{chk['strength'] / 1e6 if chk.get('strength') else float('nan'):.1f} MPa", flush=True)
        for r in rows:
            if r is cal:
                continue
            if a.predict == "dem":
                r["calibrated"] = bend(r["data"], out / f"{Path(r['sample']).stem}_cal", bond_cal,
                                       span, (a.failure_deflection if a.fail_all else
                                              a.deflection) * span, a.np)
            else:
                u = r["uncalibrated"]
                r["calibrated"] = dict(
                    E_beam=u["E_beam"] * bond_cal[0] / bond[0],
                    strength=u["strength"] * bond_cal[2] / bond[2] if u.get("strength") else None,
                    scaled_from_uncalibrated=True)
    (out / "study.json").write_text(json.dumps(summary, indent=2, default=float))
    exp = np.loadtxt(a.experiment, delimiter=",", ndmin=2) if a.experiment else None
    title = (f"four-point bending, beam scale {a.scale}, span {span * 1e3:.2f} mm, 10 mm/s, "
             f"seed {a.seed}")
    plot_study(out / "modulus_strength_vs_copper.png", rows, exp, title,
               dict(target_E=a.target_E, target_strength=a.target_strength))
    print(" vol% Cu  particles  E uncal (GPa)  E static  strength (MPa)  E cal (GPa)  strength cal")
    for r in rows:
        u, c = r["uncalibrated"], r.get("calibrated") or {}
        fmt = lambda v, k: f"{v / k:.3f}" if v else "  -  "  # noqa: E731
        print(f"  {r['copper_vol_percent']:6.2f}  {r['particles']:9d}  {fmt(u['E_beam'], 1e9):>12}"
              f"  {fmt(u.get('static_E_load'), 1e9):>8}  {fmt(u.get('strength'), 1e6):>13}"
              f"  {fmt(c.get('E_beam'), 1e9):>11}  {fmt(c.get('strength'), 1e6):>12}")
    print(f"wrote {out / 'study.json'}, {out / 'modulus_strength_vs_copper.png'} "
          f"({time.time() - t_start:.0f} s)")
    return summary


if __name__ == "__main__":
    main()
