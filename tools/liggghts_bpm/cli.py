"""`tools/bpm`: the one command of liggghts-bpm's Python tools.

    bpm generate | static | bend | analyse | pictures | study | predict |
        collect | lattice | tension | tension-analyse  [--help]

Every subcommand parses its options into the package's data (dataclasses,
dicts), calls one function of the package and prints. Progress and ETA of
long work go to stderr; the human summary to stdout. Common options:
--quiet (no progress, no summary) and --json FILE (the result as JSON; '-'
prints it on stdout instead of the summary). Defaults come from inputs/*.json
(Table 1 set-up, Table 2 materials, Table 3 bonds); a beam's span and
rollers from the beam itself (generator geometry in the data file or its
summary), never silently from Table 1.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .model import Beam, Loading, Rollers, SolveOptions, StrengthOptions
from .params import (FIT_WINDOW, MASS_SCALE, PLAN_SPEEDUP, PLAN_SWITCH, ROOT, SLA_DROP_FRACTION, STATIC_STEPS,
                     TABLE1, TABLE3, TRAVEL_OVER_SPAN, BondParams)


# --------------------------------------------------------------------------
# shared options and output

class BondAction(argparse.Action):
    """--bond E_b nu_b sigma_n sigma_t D_b (bond_coeff order) -> BondParams."""

    def __call__(self, parser, ns, values, option_string=None):
        try:
            setattr(ns, self.dest, BondParams.from_coeff(values))
        except ValueError as e:
            parser.error(f"{option_string}: {e}")


def add_bond(p, help_extra=""):
    p.add_argument("--bond", "--bond-coeff", dest="bond", nargs=5, action=BondAction,
                   default=TABLE3, metavar=("E_b", "nu_b", "sigma_n", "sigma_t", "D_b"),
                   help="bond coefficients in bond_coeff order (Pa, -, Pa, Pa, m); default: "
                        "inputs/table3_bonds.json (Table 3)" + help_extra)


def add_output(p):
    p.add_argument("--quiet", action="store_true", help="no progress and no summary")
    p.add_argument("--json", metavar="FILE",
                   help="write the result as JSON to FILE ('-': stdout, instead of the summary)")


def log_for(a):
    from .launcher import default_log
    return default_log(a.quiet)


def _plain(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if hasattr(obj, "__dataclass_fields__"):
        from dataclasses import asdict
        return asdict(obj)
    return str(obj)


def emit(a, result, lines):
    """The result: JSON (--json FILE or -) and/or the summary lines."""
    if a.json:
        text = json.dumps(result, indent=2, default=_plain)
        if a.json == "-":
            print(text)
        else:
            Path(a.json).write_text(text + "\n")
    if not a.quiet and a.json != "-":
        for ln in lines:
            print(ln)
    return 0


def step_printer(what, every=1.0):
    """A progress(k, n, elapsed) callback: 'what k/n, ETA' on stderr, at
    most once per `every` seconds and at the end."""
    from .launcher import format_eta
    last = [-1e9]

    def show(k, n, el):
        if k < n and el - last[0] < every:
            return
        last[0] = el
        eta = el * (n - k) / k if k else None
        end = f"({el:.1f} s)\n" if k == n else ""
        sys.stderr.write(f"\r  {what} {k}/{n}, ETA {format_eta(eta)}   {end}")
        sys.stderr.flush()
    return show


def scale_arg(values):
    return values if len(values) == 3 else values[0]


# --------------------------------------------------------------------------
# subcommands

def section_line(sec):
    nom, mea, rat = sec["nominal"], sec["measured"], sec["ratio_measured_to_nominal"]
    return (f"section: nominal b {nom['b'] * 1e6:.2f} um, h {nom['h'] * 1e6:.2f} um (walls: "
            f"{sec['walls']}); measured (particle extents) b {mea['b'] * 1e6:.2f} um, "
            f"h {mea['h'] * 1e6:.2f} um; measured/nominal b {rat['b']:.4f}, h {rat['h']:.4f}")


def cmd_generate(a):
    from . import generator
    params = generator.load_params(a.params)
    if a.flat_faces:
        params.setdefault("generator", {})["flat_faces"] = True
    t0 = time.perf_counter()
    res = generator.generate(params, seed=a.seed, scale=scale_arg(a.scale), log=log_for(a))
    generator.write_outputs(res, a.out, None, a.extra_bonds_per_atom)
    s = res["summary"]
    s["timing_s"]["total"] = time.perf_counter() - t0
    generator.write_outputs(res, None, a.summary)
    ov = s["overlaps"]
    g = s.get("bending_geometry") or {}
    return emit(a, s, [
        f"{s['name']}: {s['particles']} particles (Table 4 scaled: "
        f"{s['table4_particles_scaled']}), phi_Cu {s['copper_vol_fraction']:.4f} "
        f"(target {s['copper_vol_fraction_target']}, inside box "
        f"{s['copper_vol_fraction_inside_box']:.4f}), {s['bonds']} bonds, "
        f"Z = {s['mean_coordination']:.3f}, components {s['connectivity']['components']}, "
        f"max overlap {100 * ov['max_rel']:.2f} % (mean {100 * ov['mean_rel_overlapping_pairs']:.3f} %), "
        f"{s['timing_s']['total']:.1f} s",
        section_line(s["section"]),
        (f"bending set-up of this beam: span {g['support_span'] * 1e3:.4g} mm, supports at "
         f"x = {g['support_x'][0] * 1e3:.4g}, {g['support_x'][1] * 1e3:.4g} mm, load rollers at "
         f"{g['load_x'][0] * 1e3:.4g}, {g['load_x'][1] * 1e3:.4g} mm (in the data file and the summary)")
        if g else "no bending set-up in the parameters (no 'bending' block)"])


def cmd_static(a):
    from . import static
    from .beam_theory import section_statement
    from .inputs import resolve_setup
    from .io import read_data
    dat = read_data(a.data)
    span, center, load_offset, geo = resolve_setup(dat, a.span, None, a.summary, a.data)
    bond = a.bond
    rr = a.roller_radius or (geo.roller_radius if geo else TABLE1.roller_radius)
    if a.strength:
        return static_strength(a, dat, span, center, load_offset, geo, rr)
    nominal = tuple(a.nominal) if a.nominal else nominal_section_of(dat, a)
    hertz = a.supports == "hertz"
    options = SolveOptions(length_mode=a.length, nominal=nominal, section=a.section,
                           progress=step_printer("load step") if hertz and not a.quiet else None)
    res = static.four_point_bending(Beam.from_data(dat), bond, Rollers(span, center, load_offset, rr),
                                    Loading(travel=a.travel, steps=a.steps) if hertz else None, options,
                                    supports=a.supports)
    res["geometry_source"] = geo.source if geo else "explicit span"
    at = f"roller travel {res['travel']:.2e} m, {sum(res['active_contacts'])} contacts"
    return emit(a, res, [
        f"static 4PB ({a.supports}, span {span * 1e3:.4g} mm from {res['geometry_source']}): "
        f"E (eq. 6, load points) = {res['E_load'] / 1e9:.3f} GPa, "
        f"E (midspan) = {res['E_mid'] / 1e9:.3f} GPa, E (moment zone) = "
        f"{res['E_zone'] / 1e9:.3f} GPa; F = {res['F']:.4e} N at "
        f"{at}; {res['dofs']} DOF, {res['seconds']:.1f} s",
        section_statement(res["section"], res["L_eff"], res["a_eff"], "rows under the rollers")])


def nominal_section_of(dat, a):
    from .bending import BendingOptions, nominal_section
    return nominal_section(dat, BendingOptions(data=a.data, summary=a.summary))


def static_strength(a, dat, span, center, load_offset, geo, rr):
    """bpm static --strength: the sequentially linear analysis (strength)."""
    from . import strength
    if a.supports != "hertz":
        raise SystemExit("bpm static --strength: the analysis uses the DEM's Hertz rollers "
                         "(--supports hertz, the default with --strength)")
    bond = a.bond
    res = strength.bending_strength(
        Beam.from_data(dat), bond, Rollers(span, center, load_offset, rr), StrengthOptions(
            drop_fraction=a.drop_fraction, max_breaks=a.max_breaks, length_mode=a.length,
            progress=None if a.quiet else lambda k, n, el: sys.stderr.write(
                f"\r  sequentially linear: {k} bonds broken ({el:.1f} s)   ")))
    if not a.quiet:
        sys.stderr.write("\n")
    res["geometry_source"] = geo.source if geo else "explicit span"
    if "F_max" not in res:
        return emit(a, res, [f"static strength: no critical state found ({res['stop']})"])
    fc = res["first_cracks"]
    return emit(a, res, [
        f"static strength (sequentially linear, Hertz rollers, span {span * 1e3:.4g} mm from "
        f"{res['geometry_source']}; bond sigma_n {bond.sigma_n / 1e6:g} MPa, sigma_t "
        f"{bond.sigma_t / 1e6:g} MPa):",
        f"  peak load F_max = {res['F_max'] * 1e3:.4f} mN after {res['broken_at_peak']} broken bonds; "
        f"deflection at peak: roller travel {res['d_at_peak'] * 1e6:.3f} um, load rows relative "
        f"to the support rows {res['d_rows_at_peak'] * 1e6:.3f} um",
        f"  flexural strength 3 F_max a/(b h^2) = {res['strength'] / 1e6:.2f} MPa "
        f"(L {res['L'] * 1e3:.4g} mm, a {res['a'] * 1e3:.4g} mm, b {res['b'] * 1e6:.1f} um, "
        f"h {res['h'] * 1e6:.1f} um)",
        f"  first break at F = {res['steps'][0]['F'] * 1e3:.4f} mN; {len(res['breaks'])} bonds broken "
        f"of {res['breakable']} when it stopped ({res['stop']})",
        f"  first {fc['count']} cracks: {100 * fc['moment_zone']:.0f} % in the constant-moment zone, "
        f"{100 * fc['lower_third']:.0f} % in the lower (tension) third, "
        f"{100 * fc['normal_mode']:.0f} % in normal mode (sigma), mean x {fc['mean_x'] * 1e3:.4g} mm "
        f"(midspan {0.5 * sum(res['support_x']) * 1e3:.4g} mm)",
        f"  {res['particles']} particles, {res['solves']} solves, {res['seconds']:.2f} s"])


def add_checkpoint_arguments(p, name):
    from .params import CHECKPOINT_EVERY
    p.add_argument("--checkpoint-every", default=None, metavar="INTERVAL",
                   help="restart files during the loading: wall time ('5min', '300s', '2h'; steps from the "
                        "cost per particle-step of the project's 2-core VM), steps ('20000steps') or 'off' "
                        f"(default {CHECKPOINT_EVERY}; the musen bonds without contacts)")
    p.add_argument("--resume", metavar="DIR", default=None,
                   help=f"continue the killed `bpm {name}` run in DIR from its newest complete checkpoint "
                        "(the other options are the run's own)" + (
                            "; DIR is its --out" if name == "fourpoint" else ""))


def bending_options(a):
    from .bending import BendingOptions
    keys = BendingOptions.__dataclass_fields__
    o = BendingOptions(**{k: getattr(a, k) for k in keys if hasattr(a, k) and k != "relax"})
    o.relax = {"auto": None, "yes": True, "no": False}[getattr(a, "relax", "auto")]
    o.stop_fraction = o.stop_fraction or None        # 0: the whole travel
    o.np = o.np or 2
    o.executable = o.executable or str(ROOT / "build" / "liggghts-bpm")
    return o


def cmd_bend(a):
    from . import bending
    if a.resume:
        res = bending.resume(a.resume, quiet=a.quiet, timeout=a.timeout, log=log_for(a),
                             np_=a.np, launcher=a.mpirun, executable=a.executable)
        return emit(a, res, report_lines(res))
    if not a.data:
        raise SystemExit("bpm bend: give --data (a bonded beam), or --resume DIR to continue a killed run")
    res = bending.bend(bending_options(a), log=log_for(a))
    if a.prepare_only:
        return emit(a, res, [f"prepared {a.out}: {res['nsteps']} steps, dt {res['dt']:.3e} s; "
                             f"command in {Path(a.out) / 'run.json'}"])
    return emit(a, res, report_lines(res))


def report_lines(res):
    import contextlib
    import io as _io
    from .bending import report
    buf = _io.StringIO()
    with contextlib.redirect_stdout(buf):
        report(res)
    return buf.getvalue().splitlines()


def cmd_analyse(a):
    from .bending import analyse_dir
    res = analyse_dir(a.run_dir, plot=not a.no_plot, lo=a.fit[0], hi=a.fit[1])
    return emit(a, res, report_lines(res))


def cmd_pictures(a):
    from .pictures import make_pictures
    res = make_pictures(a.run_dir, levels=a.levels, at_load_levels=a.at_load_levels)
    return emit(a, res, [f"wrote {res['snapshots']} VTK files and "
                         f"{Path(res['side_view']).name} in {a.run_dir}"]
                + [f"  panel: {p['title']}" for p in res["panels"]])


def cmd_fourpoint(a):
    from dataclasses import asdict
    from . import mainjob
    o = mainjob.FourPointOptions(
        params=a.params, out=a.resume or a.out, scale=scale_arg(a.scale), seed=a.seed, bond=a.bond,
        mass_scale=a.mass_scale, vload=a.vload, travel_factor=a.travel_factor,
        travel=a.travel, stop_fraction=a.stop_fraction or None, dumps=a.dumps, np=a.np,
        checkpoint_every=a.checkpoint_every, resume=bool(a.resume), speedup=a.speedup,
        plan_switch=a.plan_switch, timestep_safety=a.timestep_safety,
        static_strength=not a.no_static_strength,
        executable=a.executable, quiet=a.quiet, timeout=a.timeout)
    r = mainjob.run(o, log=log_for(a))
    return emit(a, asdict(r), mainjob.report_lines(r))


def cmd_study(a):
    from . import study
    o = study.StudyOptions(out=a.out, scale=a.scale, seed=a.seed, bond=a.bond,
                           deflection=a.deflection, failure_deflection=a.failure_deflection,
                           check_strength=a.check_strength, fail_all=a.fail_all,
                           target_E=a.target_E, target_strength=a.target_strength,
                           predict=a.predict, samples=a.samples, experiment=a.experiment,
                           anchor=a.anchor, np=a.np, quiet=a.quiet, executable=a.executable)
    s = study.paper_study(o, log=log_for(a))
    return emit(a, s, study.study_table(s) + [f"wrote {', '.join(s['files'])} "
                                              f"({s['seconds']:.0f} s)"])


def cmd_predict(a):
    from . import study
    o = study.PredictOptions(out=a.out, scale=a.scale, seed=a.seed, bond=a.bond,
                             calibrate_to=a.calibrate_to, supports=a.supports,
                             experiment=a.experiment, samples=a.samples, quiet=a.quiet)
    s = study.predict_compositions(o, log=log_for(a))
    return emit(a, s, study.predict_table(s) + [f"plot: {s['plot']}"])


def cmd_collect(a):
    from . import study
    s = study.collect_runs(a.root, a.out, study.CollectOptions(
        a.target_E, a.target_strength, a.experiment, with_static=a.static,
        quasi_static_only=a.quasi_static_only), log=log_for(a))
    return emit(a, s, study.campaign_table(s) + [f"wrote {', '.join(s['files'])}"])


def lattice_options(a):
    from .lattice import LatticeBar
    return LatticeBar(shape=tuple(a.shape), spacing=a.spacing, radius=a.radius,
                      density=a.density, E_b=a.E_b, D_b=a.D_b)


def cmd_lattice(a):
    from .lattice import make_bar
    s = make_bar(lattice_options(a), a.out, a.bar_summary)
    return emit(a, s, [f"wrote {a.out}: {s['particles']} particles, {s['bonds']} bonds; "
                       f"closed-form lattice modulus {s['E_lattice_closed_form'] / 1e9:.4f} GPa"])


def tension_lines(r, plot):
    return ["=== liggghts-bpm tension-bar example ===",
            f"lattice modulus: DEM {r['E_measured'] / 1e9:.4f} GPa, closed form "
            f"{r['E_closed_form'] / 1e9:.4f} GPa ({100 * r['E_rel_diff']:+.2f} %)",
            f"peak load: {r['F_peak'] * 1e3:.3f} mN, chains x sigma_n x A_b = "
            f"{r['F_peak_expected'] * 1e3:.3f} mN ({100 * r['F_peak_rel_diff']:+.2f} %)",
            f"bonds broken at the end: {r['broken_final']} of {r['bonds']}",
            f"plot: {plot}"]


def cmd_tension_analyse(a):
    from .lattice import analyse
    r = analyse(a.curve, a.bar_summary, sigma_n=a.sigma_n, plot=a.plot)
    return emit(a, r, tension_lines(r, a.plot))


def cmd_tension(a):
    """The main job: lattice bar, examples/tension_bar/in.tension_bar under
    mpirun (launcher, progress from the thermo CPULeft column), analysis."""
    from . import launcher
    from .lattice import analyse, make_bar
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    make_bar(lattice_options(a), out / "bar.data", out / "bar.json")
    deck = ROOT / "examples" / "tension_bar" / "in.tension_bar"
    # the bond the closed forms assume (--E-b, --D-b, --sigma-n), not the deck's defaults
    variables = {"data": "bar.data", "Eb": float(a.E_b), "Db": float(a.D_b), "sigma": float(a.sigma_n)}
    if a.nsteps:
        variables["nsteps"] = a.nsteps
    cmd = launcher.mpirun_command(a.np, launcher.liggghts_command(a.executable, deck, variables))
    log_for(a)(f"running {deck.relative_to(ROOT)} on {a.np} MPI ranks in {out}")
    show = None if a.quiet else launcher.progress_printer(
        lambda ev: f"elongation {ev.row[4] * 1e6:.3f} um, force {ev.row[5] * 1e3:.3f} mN, "
                   f"broken {int(ev.row[3])}")
    try:
        launcher.run(cmd, out, timeout=a.timeout, watch=launcher.ThermoWatch(
            6, nsteps=a.nsteps or 100000, eta_column=1, on_progress=show))
    finally:
        if show:
            show.finish()
    plot = out / "tension_bar.png"
    r = analyse(out / "curve.txt", out / "bar.json", sigma_n=a.sigma_n, plot=plot)
    return emit(a, r, tension_lines(r, plot))


# --------------------------------------------------------------------------
# the parser

def add_lattice_args(p):
    from .lattice import LatticeBar
    d = LatticeBar()
    p.add_argument("--shape", type=int, nargs=3, default=d.shape, metavar=("NX", "NY", "NZ"))
    p.add_argument("--spacing", type=float, default=d.spacing, help="lattice spacing (m)")
    p.add_argument("--radius", type=float, default=d.radius, help="particle radius (m)")
    p.add_argument("--density", type=float, default=d.density,
                   help="particle density (kg/m^3), default copper, Table 2")
    p.add_argument("--E-b", type=float, default=d.E_b, help="bond modulus (Pa), default Table 3")
    p.add_argument("--D-b", type=float, default=d.D_b, help="bond diameter (m), default Table 3")


def command(sub, name, func, help, description):
    """A subcommand running func(args), with the common --quiet and --json."""
    p = sub.add_parser(name, help=help, description=description,
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.set_defaults(func=func)
    add_output(p)
    return p


def add_samples_args(p, out, bond_note):
    """Options of the sample studies: output folder, samples, seed, bond,
    measured points."""
    from .study import SAMPLES
    p.add_argument("--out", default=out)
    p.add_argument("--samples", nargs="+", default=SAMPLES,
                   help="sample files (inputs/ names or paths)")
    p.add_argument("--seed", type=int, default=1, help="generator seed")
    add_bond(p, bond_note)
    p.add_argument("--experiment", default=None, help="CSV: vol_percent,E_Pa[,error_Pa]")


def add_section_arguments(p):
    """--nominal B H and --section: which b, h enter eq. (6) (bpm static, bpm bend)."""
    p.add_argument("--nominal", type=float, nargs=2, metavar=("B", "H"), default=None,
                   help="the beam's nominal section b h (m), e.g. an in-deck beam's walls "
                        "(in.generate_beam: b h x scale); default the beam's geometry")
    p.add_argument("--section", choices=("nominal", "measured"), default=None,
                   help="b, h of eq. (6): the beam's nominal section (the walls; what a caliper "
                        "measures) or the particles' extents; default nominal when the beam "
                        "carries it (generator beams), else measured")


def build_parser():
    ap = argparse.ArgumentParser(prog="bpm", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = command(sub, "generate", cmd_generate,
                    help="bonded polydisperse copper beam (data file + summary)",
                    description="Generate a bonded copper beam from a sample file of inputs/ "
                                "(liggghts_bpm.generator); its bending set-up (Table 1 scaled "
                                "with the beam) goes into the data file and the summary.")
    p.add_argument("--params", required=True, help="JSON parameter file (inputs/)")
    p.add_argument("--out", help="LIGGGHTS data file to write")
    p.add_argument("--summary", help="JSON summary to write")
    p.add_argument("--seed", type=int, help="random seed (default: the file's, else 0)")
    p.add_argument("--scale", type=float, nargs="+", default=[1.0],
                   help="shrink length, width, height by S (one value or three); "
                        "particle sizes are kept")
    p.add_argument("--extra-bonds-per-atom", type=int, default=0,
                   help="'extra bond per atom' header entry of the data file")
    p.add_argument("--flat-faces", action="store_true",
                   help="flat faces on the four long faces (walls at y = 0, b and z = 0, h "
                        "in the packing; x stays periodic)")

    p = command(sub, "static", cmd_static,
                    help="quasi-static linear four-point bending of a bonded beam",
                    description="Quasi-static four-point bending of a data file's bonded "
                                "network (liggghts_bpm.static) on the DEM's rollers "
                                "(frictionless Hertz contacts). Span and rollers: --span, else the beam's own "
                                "geometry (data file or --summary), else an error.")
    p.add_argument("--data", required=True, help="LIGGGHTS data file")
    p.add_argument("--summary", help="generator summary JSON (bending_geometry) of the beam")
    add_bond(p)
    p.add_argument("--length", choices=("surface", "center"), default="surface")
    p.add_argument("--span", type=float, default=None,
                   help="support span (m); rollers then centred on the particles, load points "
                        "at L/4 (default: the beam's own geometry)")
    p.add_argument("--roller-radius", type=float, default=None,
                   help=f"roller radius (m), default the beam's or {TABLE1.roller_radius:g}")
    p.add_argument("--supports", choices=("hertz",), default="hertz",
                   help="the DEM's rollers as frictionless Hertz contacts (the only choice: "
                        "rigid rows clamp a packed beam, doc/bending_analysis.md)")
    p.add_argument("--strength", action="store_true",
                   help="strength by the sequentially linear analysis (liggghts_bpm.strength): "
                        "break the most critical bond (the DEM's criterion, --bond's sigma_n, "
                        "sigma_t) at its critical load, re-solve, until the load carried at the largest "
                        "travel so far drops below --drop-fraction of the peak")
    p.add_argument("--drop-fraction", type=float, default=SLA_DROP_FRACTION,
                   help="--strength: stop when the load carried at the largest travel so far falls "
                        "below this fraction of the peak")
    p.add_argument("--max-breaks", type=int, default=None,
                   help="--strength: stop after this many broken bonds (default: no limit)")
    p.add_argument("--travel", type=float, default=None,
                   help="hertz: upper roller travel (m), default 0.5 %% of the span")
    p.add_argument("--steps", type=int, default=STATIC_STEPS, help="hertz: load steps")
    add_section_arguments(p)

    p = command(sub, "bend", cmd_bend,
                    help="DEM four-point bending run (LIGGGHTS under mpirun) and its analysis",
                    description="Run examples/four_point_bending/in.4pb on a bonded beam "
                                "(liggghts_bpm.bending.bend: prepare, run, analyse): rollers placed on the beam, static "
                                "references, mpirun with progress/ETA, analysis.")
    p.add_argument("--data", help="the bonded beam (LIGGGHTS data file); required unless --resume")
    p.add_argument("--out", default="out/bending")
    add_checkpoint_arguments(p, "bend")
    p.add_argument("--summary", help="generator summary JSON (bending_geometry) of the beam")
    p.add_argument("--span", type=float, default=None,
                   help="support span (m); default the beam's own geometry")
    p.add_argument("--roller-radius", type=float, default=None,
                   help=f"default {TABLE1.roller_radius:g} m (inputs/table1_beam.json)")
    add_bond(p)
    p.add_argument("--vload", type=float, default=None,
                   help=f"upper roller speed (m/s), default Table 1: {TABLE1.upper_roller_velocity:g}")
    p.add_argument("--deflection", type=float, default=None,
                   help="roller travel to simulate (m); default 0.5 %% of the span")
    p.add_argument("--damping", type=float, default=0.05, help="bond damping BETA")
    p.add_argument("--roller-damping", type=float, default=0.3,
                   help="roller contact damping BETA (fix bend/roller damping)")
    p.add_argument("--model", choices=("musen", "harmonic", "cohesion"), default="musen",
                   help="musen/elastic bonds, or the stock alternatives: bond_style "
                        "harmonic (central force), or no bonds with pair cohesion")
    p.add_argument("--pair", choices=("none", "gran", "gran_cohesion"), default=None,
                   help="default: none for musen and harmonic (no contacts: the same for both bond "
                        "models), gran_cohesion for cohesion; gran: Hertz contacts between every "
                        "touching pair, bonded pairs included (LIGGGHTS's granular neighbour lists "
                        "ignore special_bonds)")
    p.add_argument("--cohesion-energy-density", type=float, default=1e6)
    p.add_argument("--harmonic-types", type=int, default=None,
                   help="bond types of the harmonic model; default: the fewest classes of "
                        "rest length and stiffness with every bond within 1e-4 of its rest "
                        "length and K within 1e-3 of k_n/2 (a number N: N length quantiles, "
                        "pre-strain reported, not bounded)")
    p.add_argument("--relax", choices=("auto", "yes", "no"), default="auto",
                   help="damped relaxation on still rollers before loading (in.relax_damped); "
                        "auto: for the stock models and with contacts (pair gran)")
    p.add_argument("--viscous", type=float, default=0.5,
                   help="background damping ratio of the first bending mode (fix viscous); 0: off")
    p.add_argument("--anchor", action="store_true",
                   help="hold the static solver's anchor particles (x, y of one near the "
                        "centre, y of one near an end) in the DEM too (in.anchor_xy)")
    p.add_argument("--steps", type=int, default=None,
                   help="run exactly this many steps (benchmarks; default: from --deflection)")
    p.add_argument("--no-static", action="store_true",
                   help="skip the static reference solutions (benchmarks)")
    p.add_argument("--E-estimate", type=float, default=5e9,
                   help="beam modulus for the background damping with --no-static (Pa)")
    p.add_argument("--prepare-only", action="store_true",
                   help="write the run directory (data, decks, run.json with the "
                        "LIGGGHTS command) and stop")
    add_section_arguments(p)
    p.add_argument("--np", type=int, default=None, help="MPI ranks (default 2; with --resume: the run's own)")
    p.add_argument("--dt", type=float, default=None,
                   help="time step for the real masses (default: stable estimate); the run "
                        "uses dt x sqrt(--mass-scale)")
    p.add_argument("--mass-scale", type=float, default=1.0,
                   help="density (mass) scaling factor, deck variable massscale "
                        "(examples/four_point_bending/in.mass_scale): masses x S, time step "
                        "and fix viscous x sqrt(S); default 1 (none); %g for runs to failure "
                        "(bpm fourpoint's default, shown harmless there)" % MASS_SCALE)
    p.add_argument("--points", type=int, default=400, help="curve points")
    p.add_argument("--stop-fraction", type=float, default=None, metavar="F",
                   help="stop the loading at the first curve point where a bond has broken and the load is "
                        "below F x its peak (in.runto_failure); default: the whole --deflection")
    p.add_argument("--dumps", type=int, default=0,
                   help="particle/bond dumps at this many load levels (pictures, VTK)")
    p.add_argument("--executable", default=None,
                   help="LIGGGHTS executable (default build/liggghts-bpm; with --resume: the run's own)")
    p.add_argument("--mpirun", default=None, metavar="COMMAND",
                   help="with --resume: the MPI launcher instead of mpirun -np N, e.g. 'srun' in a batch job")
    p.add_argument("--timeout", type=float, default=None, help="stop LIGGGHTS after this many s")

    p = command(sub, "analyse", cmd_analyse,
                    help="modulus, strength and quasi-static checks of a bending run",
                    description="Analyse a run directory of `bpm bend` (curve.txt, run.json): "
                                "writes result.json and load_deflection.png.")
    p.add_argument("run_dir")
    p.add_argument("--fit", type=float, nargs=2, default=FIT_WINDOW, metavar=("LO", "HI"),
                   help="fit window as fractions of the pre-failure peak load")
    p.add_argument("--no-plot", action="store_true")

    p = command(sub, "pictures", cmd_pictures,
                    help="VTK files and the Fig. 3-like side view of a run with dumps",
                    description="VTK files of every dump and the side view with bonds "
                                "coloured by normal force (run `bpm bend --dumps N` first).")
    p.add_argument("run_dir")
    p.add_argument("--levels", type=int, default=3, help="panels, evenly spaced snapshots")
    p.add_argument("--at-load-levels", action="store_true",
                   help="three panels: half the peak load, the peak, the last snapshot")

    from . import mainjob
    p = command(sub, "fourpoint", cmd_fourpoint,
                    help="the main job: a Table 4 beam bent to failure by DEM, with the static path",
                    description="Generate a reduced Table 4 beam (flat faces), bond it, bend it "
                                "by DEM to failure with the quasi-static acceleration (density "
                                "scaling, the loading plan), and print E (eq. 6, moment zone), the "
                                "flexural strength and the quasi-static report beside the static "
                                "path's E and strength (Hertz supports); writes the "
                                "load-deflection plot and the Fig. 3-like bond-force side view "
                                "(liggghts_bpm.mainjob).")
    p.add_argument("--params", default=str(mainjob.SAMPLE), help="sample file (inputs/)")
    p.add_argument("--out", default=str(ROOT / "out" / "fourpoint"))
    p.add_argument("--scale", type=float, nargs="+", default=list(mainjob.SCALE),
                   help="beam scale of Table 1 (one value or x y z)")
    p.add_argument("--seed", type=int, default=None, help="packing seed (default: the sample's)")
    add_bond(p)
    p.add_argument("--mass-scale", type=float, default=mainjob.MASS_SCALE,
                   help="density (mass) scaling factor; time step x sqrt(S) "
                        f"(default {mainjob.MASS_SCALE:g}; 1: none)")
    p.add_argument("--vload", type=float, default=mainjob.VLOAD,
                   help=f"upper roller speed (m/s), default {mainjob.VLOAD:g} "
                        f"(Table 1: {TABLE1.upper_roller_velocity:g})")
    p.add_argument("--travel-factor", type=float, default=mainjob.TRAVEL_FACTOR,
                   help="DEM roller travel as a multiple of the static path's travel at its peak")
    p.add_argument("--travel", type=float, default=None,
                   help="DEM roller travel (m), overrides --travel-factor")
    p.add_argument("--stop-fraction", type=float, default=mainjob.STOP_FRACTION, metavar="F",
                   help="stop the DEM once a bond has broken and the load is below F x its peak, so the "
                        f"pieces of the failed beam stay in the box (default {mainjob.STOP_FRACTION:g}; "
                        "0: the whole travel)")
    p.add_argument("--dumps", type=int, default=mainjob.DUMPS,
                   help="particle/bond dumps over the run (the side-view panels are chosen among them)")
    p.add_argument("--no-static-strength", action="store_true",
                   help="skip the static strength (then give --travel)")
    p.add_argument("--speedup", type=float, default=PLAN_SPEEDUP, metavar="S",
                   help="loading plan: the upper rollers at S x --vload until "
                        "--plan-switch x the static path's travel at its first bond break, then "
                        f"--vload through every break (liggghts_bpm.loading; default {PLAN_SPEEDUP:g}, checked "
                        "at full scale in doc/fourpoint.md; 1: constant speed, as without the static strength)")
    p.add_argument("--plan-switch", type=float, default=PLAN_SWITCH, metavar="F",
                   help="loading plan: back to --vload at F x the static path's first-break travel "
                        "(0 < F <= 1)")
    p.add_argument("--timestep-safety", type=float, default=mainjob.TIMESTEP_SAFETY, metavar="C",
                   help="the DEM time step: C / omega_max for the real masses, omega_max^2 the largest "
                        "3 sum(k_n)/m (x sqrt(--mass-scale)); 0 < C < 2")
    add_checkpoint_arguments(p, "fourpoint")
    p.add_argument("--np", type=int, default=1, help="MPI ranks")
    p.add_argument("--executable", default=str(ROOT / "build" / "liggghts-bpm"))
    p.add_argument("--timeout", type=float, default=None, help="stop LIGGGHTS after this many s")

    p = command(sub, "study", cmd_study,
                    help="the paper's DEM study: five samples, calibration, prediction",
                    description="Generate the five samples of inputs/ at a beam scale, bend "
                                "each with the DEM, calibrate at 65.5 vol% and predict "
                                "(liggghts_bpm.study.paper_study).")
    add_samples_args(p, "out/paper_study", " (uncalibrated)")
    p.add_argument("--scale", type=float, nargs="+", default=[0.35, 0.5, 0.5],
                   help="beam scale (one value or x y z); the span scales with x")
    p.add_argument("--deflection", type=float, default=TRAVEL_OVER_SPAN,
                   help="roller travel as a fraction of the span (elastic runs)")
    p.add_argument("--failure-deflection", type=float, default=0.02,
                   help="roller travel of the calibration sample's run to failure, as a "
                        "fraction of the span (0: none)")
    p.add_argument("--check-strength", action="store_true",
                   help="run the calibrated check at 65.5 %% to failure too")
    p.add_argument("--fail-all", action="store_true", help="run every sample to failure")
    p.add_argument("--target-E", type=float, default=None, help="modulus at 65.5 vol%% (Pa)")
    p.add_argument("--target-strength", type=float, default=None,
                   help="flexural strength at 65.5 vol%% (Pa)")
    p.add_argument("--predict", choices=("dem", "scaled"), default="dem",
                   help="calibrated predictions by new DEM runs, or scaled from the "
                        "uncalibrated runs")
    p.add_argument("--anchor", action="store_true", help="bend --anchor for every run")
    p.add_argument("--np", type=int, default=2)
    p.add_argument("--executable", default=str(ROOT / "build" / "liggghts-bpm"),
                   help="the LIGGGHTS driver of every run")

    p = command(sub, "predict", cmd_predict,
                    help="static fast-path modulus at the paper's compositions",
                    description="Generate each sample and solve its static four-point "
                                "bending (Hertz rollers by default); optionally calibrate E_b "
                                "(liggghts_bpm.study.predict_compositions).")
    add_samples_args(p, "out/compositions", " (the strengths are not used)")
    p.add_argument("--scale", type=float, default=1.0, help="beam scale")
    p.add_argument("--calibrate-to", type=float, default=None,
                   help="target modulus (Pa) at 65.5 vol%%: E_b is scaled to hit it")
    p.add_argument("--supports", choices=("hertz",), default="hertz",
                   help="the DEM's rollers as frictionless Hertz contacts (rigid rows clamp "
                        "a packed beam: not offered)")

    p = command(sub, "collect", cmd_collect,
                    help="analyse a campaign of finished runs (composition x seed): "
                         "mean +- std, calibration, Fig. 4 plot",
                    description="Analyse every run directory (run.json + curve.txt) under ROOT "
                                "(the paper decks' or bpm bend's; examples/cluster writes "
                                "ROOT/sample_X/seedK), group by copper fraction, give E (eq. 6), "
                                "moment-zone E and strength as mean +- standard deviation over "
                                "the seeds, optionally calibrate at 65.5 vol%% by linear scaling, "
                                "and plot them (liggghts_bpm.study.collect_runs).")
    p.add_argument("root", help="folder holding the run directories")
    p.add_argument("--out", default=None, help="output folder (default ROOT/study)")
    p.add_argument("--target-E", type=float, default=None, help="modulus at 65.5 vol%% (Pa)")
    p.add_argument("--target-strength", type=float, default=None,
                   help="flexural strength at 65.5 vol%% (Pa)")
    p.add_argument("--experiment", default=None, help="CSV: vol_percent,E_Pa[,error_Pa]")
    p.add_argument("--static", action="store_true",
                   help="also solve the static fast path (Hertz rollers) on every run's beam "
                        "(bpm fourpoint runs bring their own static E and strength)")
    p.add_argument("--quasi-static-only", action="store_true",
                   help="leave runs that fail the quasi-static check out of the means "
                        "(they are named in the table either way)")

    p = command(sub, "lattice", cmd_lattice,
                    help="simple-cubic bonded lattice bar (tension example) and its closed form",
                    description="Write the tension example's lattice bar and its summary "
                                "(closed-form modulus; liggghts_bpm.lattice).")
    add_lattice_args(p)
    p.add_argument("--out", default="bar.data")
    p.add_argument("--summary", dest="bar_summary", default="bar.json")

    p = command(sub, "tension", cmd_tension,
                    help="the main job: lattice bar in tension under mpirun, analysed",
                    description="Lattice bar, examples/tension_bar/in.tension_bar on --np "
                                "ranks, modulus and peak load against the closed forms.")
    add_lattice_args(p)
    p.add_argument("--out", default=str(ROOT / "out" / "tension_bar"))
    p.add_argument("--np", type=int, default=2)
    p.add_argument("--nsteps", type=int, default=None, help="deck steps (default: the deck's)")
    p.add_argument("--sigma-n", type=float, default=TABLE3.sigma_n,
                   help="bond normal (and shear) strength (Pa) of the run and of the expected peak load, "
                        "default Table 3; --E-b and --D-b are the run's bond too")
    p.add_argument("--executable", default=str(ROOT / "build" / "liggghts-bpm"))
    p.add_argument("--timeout", type=float, default=None)

    p = command(sub, "tension-analyse", cmd_tension_analyse,
                    help="summary of a tension-bar run (curve.txt + bar.json)",
                    description="Modulus vs the closed form, peak load vs the bond strength, "
                                "bonds broken; force-elongation plot.")
    p.add_argument("--curve", default="curve.txt")
    p.add_argument("--summary", dest="bar_summary", default="bar.json")
    p.add_argument("--plot", default="tension_bar.png")
    p.add_argument("--sigma-n", type=float, default=TABLE3.sigma_n,
                   help="bond normal strength (Pa), default Table 3")

    try:        # the gap diagnosis' commands, when that sub-package is there
        from .gap import cli as gap_cli
    except ModuleNotFoundError as e:
        if e.name not in (f"{__package__}.gap", f"{__package__}.gap.cli"):
            raise                   # a broken gap module is an error, not a missing one
        gap_cli = None
    if gap_cli is not None:
        gap_cli.register(sub)
    return ap


def main(argv=None):
    """Parse argv (default sys.argv[1:]), run the subcommand; returns the exit
    status. Expected failures (bad input, missing geometry, LIGGGHTS errors)
    end with a one-line message, not a traceback."""
    from .launcher import LaunchError
    ap = build_parser()
    a = ap.parse_args(argv)
    try:
        return a.func(a) or 0
    except (ValueError, FileNotFoundError, LaunchError) as e:
        print(f"bpm {a.command}: error: {e}", file=sys.stderr)
        return 2
