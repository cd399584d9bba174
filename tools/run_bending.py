#!/usr/bin/env python3
"""Run a four-point bending test of a bonded beam with LIGGGHTS and analyse it.

From a data file (tools/generate_beam.py or any bonded packing): places the
four rollers (support span L, load points L/4 from each support, rollers just
touching the beam), marks the particles under the rollers and at midspan by
atom type, picks a stable time step, runs examples/four_point_bending/in.4pb
with mpirun (progress and ETA on screen), then calls analyse_bending.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from liggghts_data import read_data, write_data  # noqa: E402
import static_beam  # noqa: E402

DECK_DIR = ROOT / "examples" / "four_point_bending"


def setup_geometry(dat, span, roller_radius, load_offset=None):
    """Roller axes (x, z) and the rows they touch first (static_beam.roller_geometry)."""
    return static_beam.roller_geometry(dat["positions"], dat["radii"], span, roller_radius,
                                       load_offset)


def stable_timestep(dat, E_b, D_b, length_mode="surface", safety=0.3):
    x, r, bonds = dat["positions"], dat["radii"], dat["bonds"]
    m = dat["densities"] * 4 / 3 * np.pi * r ** 3
    d, Rb, L0 = static_beam.bond_geometry(x, r, bonds, D_b, length_mode)
    kn = E_b * np.pi * Rb ** 2 / L0
    i, j = bonds[:, 0], bonds[:, 1]
    # the stiffest mode of a bond: ~3 k_n (1/m_i + 1/m_j) (shear-rotation coupling)
    w2 = 3 * kn * (1 / m[i] + 1 / m[j])
    # a particle's bonds act together: sum k_n per particle
    ksum = np.bincount(i, kn, len(r)) + np.bincount(j, kn, len(r))
    w2 = max(w2.max(), (3 * ksum / m).max())
    return safety / math.sqrt(w2), float(d.__len__() and np.linalg.norm(d, axis=1).max())


def section_vars(dat, xs):
    out = {}
    for k, X in enumerate(xs, start=1):
        w = static_beam.section_halfwidth(dat["positions"], dat["radii"], X)
        out[f"xs{k}lo"], out[f"xs{k}hi"] = X - w, X + w
    return out


def harmonic_types(dat, E_b, D_b, ntypes):
    """Stock bond_style harmonic, E = K (r - r0)^2: bonds grouped into length
    classes (quantiles of the center distance), K = k_n/2 with the class's mean
    k_n = E_b A/L0 of musen/elastic, r0 = the class's mean bonded distance (the
    residual pre-stress is the spread within a class)."""
    x, r, bonds = dat["positions"], dat["radii"], dat["bonds"]
    d, Rb, L0 = static_beam.bond_geometry(x, r, bonds, D_b, "surface")
    Lc = np.linalg.norm(d, axis=1)
    kn = E_b * np.pi * Rb ** 2 / L0
    edges = np.quantile(Lc, np.linspace(0, 1, ntypes + 1))
    cls = np.clip(np.searchsorted(edges, Lc, side="right") - 1, 0, ntypes - 1)
    used = np.unique(cls)
    remap = {c: k for k, c in enumerate(used)}
    btypes = np.array([remap[c] + 1 for c in cls])
    coeffs = [(0.5 * kn[cls == c].mean(), Lc[cls == c].mean()) for c in used]
    return btypes, coeffs


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--data", required=True)
    p.add_argument("--out", default="out/bending")
    p.add_argument("--span", type=float, default=3.6e-3)
    p.add_argument("--roller-radius", type=float, default=0.25e-3)
    p.add_argument("--bond", nargs=4, type=float, default=(6e9, 0.3, 150e6, 20e-6),
                   metavar=("E_b", "nu_b", "sigma", "D_b"))
    p.add_argument("--vload", type=float, default=0.01, help="upper roller speed (m/s)")
    p.add_argument("--deflection", type=float, default=None,
                   help="roller travel to simulate (m); default 0.5 %% of the span")
    p.add_argument("--damping", type=float, default=0.05, help="bond damping BETA")
    p.add_argument("--roller-damping", type=float, default=0.3,
                   help="roller contact damping BETA (fix bend/roller damping)")
    p.add_argument("--model", choices=("musen", "harmonic", "cohesion"), default="musen",
                   help="musen/elastic bonds, or the stock alternatives: bond_style "
                        "harmonic (central force), or no bonds with pair cohesion")
    p.add_argument("--pair", choices=("none", "gran", "gran_cohesion"), default=None,
                   help="default: none for musen, gran for harmonic, gran_cohesion for cohesion")
    p.add_argument("--cohesion-energy-density", type=float, default=1e6)
    p.add_argument("--harmonic-types", type=int, default=64,
                   help="bond types (length classes) for the harmonic model")
    p.add_argument("--viscous", type=float, default=0.5,
                   help="background damping ratio of the first bending mode (fix viscous); 0: off")
    p.add_argument("--anchor", action="store_true",
                   help="hold the static solver's anchor particles (x, y of one near the "
                        "centre, y of one near an end) in the DEM too: the frictionless "
                        "rollers leave x, y sliding and turning about z free (in.anchor_xy)")
    p.add_argument("--steps", type=int, default=None,
                   help="run exactly this many steps (benchmarks; default: from --deflection)")
    p.add_argument("--no-static", action="store_true",
                   help="skip the static reference solutions (benchmarks): background "
                        "damping from --E-estimate, no static_E_* in the result")
    p.add_argument("--E-estimate", type=float, default=5e9,
                   help="beam modulus for the background damping with --no-static (Pa)")
    p.add_argument("--prepare-only", action="store_true",
                   help="write the run directory (data, decks, run.json with the "
                        "mpirun command) and stop")
    p.add_argument("--np", type=int, default=2)
    p.add_argument("--dt", type=float, default=None)
    p.add_argument("--points", type=int, default=400, help="curve points")
    p.add_argument("--dumps", type=int, default=0,
                   help="particle/bond dumps at this many load levels (pictures, VTK)")
    p.add_argument("--executable", default=str(ROOT / "build" / "liggghts-bpm"))
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    dat = read_data(a.data)
    E_b, nu_b, sigma, D_b = a.bond
    geo = setup_geometry(dat, a.span, a.roller_radius)
    types = np.ones(len(dat["radii"]), dtype=int)
    types[geo["mid"]] = 4
    for name, t in (("sup1", 2), ("sup2", 2), ("load1", 3), ("load2", 3)):
        types[geo[name]["rows"]] = t
    pair = a.pair or {"musen": "none", "harmonic": "gran", "cohesion": "gran_cohesion"}[a.model]
    bonds, btypes, nbt = dat["bonds"], None, None
    if a.model == "harmonic":
        btypes, coeffs = harmonic_types(dat, E_b, D_b, a.harmonic_types)
        nbt = len(coeffs)
        (out / "harmonic_coeffs.in").write_text(
            "".join(f"bond_coeff {k + 1} {K!r} {r0!r}\n" for k, (K, r0) in enumerate(coeffs)))
    elif a.model == "cohesion":
        bonds = np.zeros((0, 2), dtype=int)
    write_data(out / "beam.data", dat["positions"], 2 * dat["radii"], dat["densities"],
               bonds, dat["box"], types=types, n_atom_types=4, bond_types=btypes,
               n_bond_types=nbt,
               title="beam for four-point bending: types 2 lower rows, 3 upper rows, 4 midspan")
    # reference: the quasi-static linear solution with one rigid row per
    # roller (also sets the background damping and the section slabs)
    if a.no_static:
        xs = [geo["xc"] - a.span / 4, geo["xc"], geo["xc"] + a.span / 4]   # as four_point_bending
        static = dict(E_load=a.E_estimate, E_mid=None, E_zone=None, b=geo["b"], h=geo["h"],
                      section_x=xs)
    else:
        static = static_beam.four_point_bending(dat["positions"], dat["radii"], dat["bonds"],
                                                E_b, nu_b, D_b, a.span,
                                                roller_radius=a.roller_radius)
    mass = dat["densities"] * 4 / 3 * np.pi * dat["radii"] ** 3
    length = (dat["positions"][:, 0] + dat["radii"]).max() - \
        (dat["positions"][:, 0] - dat["radii"]).min()
    EI = static["E_load"] * static["b"] * static["h"] ** 3 / 12
    omega1 = (math.pi / a.span) ** 2 * math.sqrt(EI / (mass.sum() / length))
    gamma = 2 * a.viscous * omega1 * mass.mean()      # fix viscous: F = -gamma v
    dt, longest = stable_timestep(dat, E_b, D_b)
    dt = a.dt or dt
    deflection = a.deflection or 0.005 * a.span
    nsteps = a.steps or int(math.ceil(deflection / (a.vload * dt)))
    every = max(1, nsteps // a.points)
    # reference with the DEM's own supports: the same rollers, frictionless
    # Hertz contacts with every particle, the same roller travel (up to the
    # last curve point) and the same fit (static_beam.four_point_bending_hertz)
    if a.no_static:
        if a.anchor:
            raise SystemExit("--anchor needs the static solution (drop --no-static)")
        hertz = dict(E_load=None, E_mid=None, E_zone=None, E_roller=None,
                     anchor_reaction_rel=0.0, anchors=[0, 0])
    else:
        hertz = static_beam.four_point_bending(
            dat["positions"], dat["radii"], dat["bonds"], E_b, nu_b, D_b, a.span,
            roller_radius=a.roller_radius, supports="hertz",
            travel=(nsteps // every) * every * a.vload * dt, section_x=static["section_x"])
    if hertz["anchor_reaction_rel"] > 0.02 and not a.anchor and not a.quiet:
        print(f"note: the static solution needs an x/y anchor force of "
              f"{100 * hertz['anchor_reaction_rel']:.1f} % of the load (contact normals "
              f"tilted by the rough faces); without --anchor the DEM beam slides, held "
              f"back only by fix viscous", flush=True)
    for f in DECK_DIR.glob("in.*"):
        shutil.copy(f, out / f.name)
    var = dict(data="beam.data", Eb=E_b, nub=nu_b, sigma=sigma, Db=D_b, damping=a.damping,
               rdamping=a.roller_damping, gamma=gamma,
               cutoff=max(1.2 * longest, 4 * np.mean(dat["radii"])), dt=dt, nsteps=nsteps,
               every=every, vload=a.vload, rroller=a.roller_radius,
               xl1=geo["sup1"]["x"], xl2=geo["sup2"]["x"], xu1=geo["load1"]["x"],
               xu2=geo["load2"]["x"], zl1=geo["sup1"]["z"], zl2=geo["sup2"]["z"],
               zu1=geo["load1"]["z"], zu2=geo["load2"]["z"],
               **section_vars(dat, static["section_x"]),
               model=a.model, pairstyle=pair, ced=a.cohesion_energy_density,
               output="dumps" if a.dumps else "none",
               dumpevery=max(1, nsteps // max(a.dumps, 1)),
               anchor="xy" if a.anchor else "none",
               anc1=hertz["anchors"][0] + 1, anc2=hertz["anchors"][1] + 1)
    run_info = dict(vars={k: (float(v) if isinstance(v, (int, float, np.floating)) else v)
                          for k, v in var.items()},
                    span=a.span, b=geo["b"], h=geo["h"], particles=len(types),
                    bonds=len(dat["bonds"]), np=a.np, model=a.model,
                    static_E_load=hertz["E_load"], static_E_mid=hertz["E_mid"],
                    static_E_zone=hertz["E_zone"], static_E_roller=hertz["E_roller"],
                    static_supports="hertz", anchor=bool(a.anchor),
                    static_hertz=None if a.no_static else {k: hertz[k] for k in (
                        "F", "travel", "steps", "active_contacts", "contact_set", "solves",
                        "newton_iterations", "anchors", "anchor_reaction_rel", "seconds",
                        "linear_range_found", "fit_points")},
                    static_rows_E_load=static["E_load"], static_rows_E_mid=static["E_mid"],
                    static_rows_E_zone=static["E_zone"], section_x=static["section_x"],
                    omega1_estimate=omega1, viscous_zeta=a.viscous,
                    rows={k: int(len(geo[k]["rows"])) for k in ("sup1", "sup2", "load1", "load2")},
                    x_rows={k: float(np.mean(dat["positions"][geo[k]["rows"], 0]))
                            for k in ("sup1", "sup2", "load1", "load2")})
    (out / "run.json").write_text(json.dumps(run_info, indent=2))
    cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(a.np),
           a.executable, "-in", "in.4pb", "-log", "log.liggghts"]
    for k, v in var.items():
        cmd += ["-var", k, repr(v) if isinstance(v, float) else str(v)]
    if a.prepare_only:
        run_info["command"] = cmd[cmd.index(a.executable):]
        run_info["nsteps"], run_info["dt"] = nsteps, dt
        (out / "run.json").write_text(json.dumps(run_info, indent=2))
        return run_info
    if not a.quiet:
        print(f"four-point bending: {len(types)} particles, {len(dat['bonds'])} bonds, "
              f"dt = {dt:.3e} s, {nsteps} steps to {deflection * 1e6:.2f} um at "
              f"{a.vload * 1e3:g} mm/s on {a.np} ranks", flush=True)
    t0 = time.time()
    proc = subprocess.Popen(cmd, cwd=out, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, errors="replace")
    tail = []
    for line in proc.stdout:
        tail = (tail + [line])[-60:]
        parts = line.split()
        if a.quiet or len(parts) != 8 or not parts[0].isdigit():
            continue
        try:
            step, eta = int(parts[0]), float(parts[1])
            droll, F, nbroken = float(parts[2]), float(parts[3]), int(float(parts[6]))
        except ValueError:
            continue
        print(f"\r  step {step}/{nsteps} ({100 * step / nsteps:5.1f} %), ETA "
              f"{time.strftime('%H:%M:%S', time.gmtime(eta))}, roller {droll * 1e6:7.3f} um, "
              f"F {F * 1e3:8.4f} mN, broken {nbroken}   ", end="", flush=True)
    proc.wait()
    if not a.quiet:
        print()
    if proc.returncode != 0 or any("ERROR" in l for l in tail):
        sys.stderr.write("".join(tail))
        raise SystemExit(f"LIGGGHTS failed in {out}")
    run_info["wall_seconds"] = time.time() - t0
    (out / "run.json").write_text(json.dumps(run_info, indent=2))
    import analyse_bending
    res = analyse_bending.analyse(out, plot=True)
    if not a.quiet:
        analyse_bending.report(res)
    return res


if __name__ == "__main__":
    main()
