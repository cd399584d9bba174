"""Four-point bending of a bonded beam with LIGGGHTS, and its analysis.

bend(BendingOptions): from a data file (liggghts_bpm.generator or any bonded
packing) places the four rollers (support span L, load points L/4 from each
support unless the beam's geometry says otherwise, rollers just touching the
beam), marks the particles under the rollers and at midspan by atom type,
picks a stable time step, computes the static reference (the DEM's rollers
as frictionless Hertz contacts; it also sets the background damping), runs examples/four_point_bending/in.4pb with mpirun
(launcher: progress and ETA on stderr) and analyses the curve: three steps with one RunSetup passed
between them, prepare(beam, rollers, loading, options) -> RunSetup, run(setup) -> RunResult (the
launch), analyse(setup, result).

The span and roller positions come from BendingOptions.span (explicit), else
from the beam itself: the data file's bpm-geometry header lines (generator), else
BendingOptions.geometry / the generator's summary JSON; without any of them
bend() stops with a clear error (no silent fallback to Table 1).

analyse_dir(run_dir): modulus, strength and quasi-static checks of a run
(curve.txt + run.json); load-deflection plot; report(res) prints them.
"""
from __future__ import annotations

import json
import math
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import checkpoint, loading
from . import static as static_solver
from .beam_theory import (beam_section, curve_moduli, flexural_strength, section_record,
                          section_statement)
from .bondlaw import stable_timestep
from .io import DataFile, read_curve, write_data
from .launcher import DEFAULT_EXECUTABLE, default_log, liggghts_command, mpirun_command, progress_printer
from .launcher import ThermoWatch
from .launcher import run as launch
from .inputs import beam_inputs, nominal_of, own_geometry
from .loading import check_stop_fraction
from .model import Beam, Loading, Rollers, SolveOptions
from .params import (FIT_WINDOW, PLAN_SWITCH, ROOT, TABLE1, TABLE3, TIMESTEP_SAFETY, TRAVEL_OVER_SPAN, BeamGeometry,
                     BondParams)
from . import stock

DECK_DIR = ROOT / "examples" / "four_point_bending"
PAPER_DIR = ROOT / "examples" / "paper"
DECK_SKIN = 5e-6   # in.4pb: neighbor 5e-6 bin


def deck_cutoff(positions, radii, bonds, skin=DECK_SKIN):
    """Ghost cutoff of in.4pb (comm_modify cutoff): above the longest bond (bond increments need both atoms), and
    LIGGGHTS 3.8 takes a granular atom j as a ghost only within cut/2 + skin/2 + r_j of a subdomain, so a bond of
    length l whose owner sits on a boundary reaches its partner only if cut >= 2 (l - min(r_i, r_j)) - skin
    (bench/results_scaling.md)."""
    x, r, b = np.asarray(positions, float), np.asarray(radii, float), np.asarray(bonds, int).reshape(-1, 2)
    if len(b) == 0:
        return 4 * float(np.mean(r))
    length = np.linalg.norm(x[b[:, 0]] - x[b[:, 1]], axis=1)
    reach = 2 * (length - np.minimum(r[b[:, 0]], r[b[:, 1]])) - skin
    return max(1.2 * float(length.max()), 4 * float(np.mean(r)), 1.05 * float(reach.max()))


# curve.txt columns (in.loading); "broken" and "lost" are compute bond/musen's [2] and [4]: bonds that broke,
# and bonds whose partner atom is gone (left the box), never one count for both
COLS = ["step", "droll", "F", "Fsup", "zl", "zu", "zm", "kin", "ebond", "broken",
        "zs1", "zs2", "zs3", "lost"]


@dataclass
class BendingOptions:
    """What a DEM four-point bending run needs (the `bpm bend` options)."""
    data: str
    out: str = "out/bending"
    span: float | None = None          # None: the beam's own geometry (see module doc)
    geometry: BeamGeometry | None = None
    summary: str | None = None         # generator summary JSON with bending_geometry
    roller_radius: float | None = None  # None: inputs/table1_beam.json
    bond: BondParams = field(default_factory=lambda: TABLE3)
    vload: float | None = None          # None: Table 1's upper roller velocity
    deflection: float | None = None     # None: 0.5 % of the span
    damping: float = 0.05
    roller_damping: float = 0.3
    model: str = "musen"
    pair: str | None = None
    cohesion_energy_density: float = 1e6
    harmonic_types: int | None = None   # None: the fewest types with pre-strain <= 1e-4 (stock.py)
    relax: bool | None = None           # damped relaxation before loading; None: for the stock models
    viscous: float = 0.5
    anchor: bool = False
    steps: int | None = None
    no_static: bool = False
    E_estimate: float = 5e9
    prepare_only: bool = False
    np: int = 2
    dt: float | None = None             # time step for the real masses; None: stable estimate
    # dt = timestep_safety / omega_max when dt is None (bondlaw.stable_timestep; params.TIMESTEP_SAFETY)
    timestep_safety: float = TIMESTEP_SAFETY
    # density (mass) scaling; the run's step is dt sqrt(mass_scale). 1 here: a short (elastic) run's start
    # transient lasts sqrt(S) times longer (tests/test_bending_dem.py at 1 um of travel: not quasi-static,
    # E 0.70 x static at S = 9); runs to failure take params.MASS_SCALE (bpm fourpoint, the paper decks)
    mass_scale: float = 1.0
    points: int = 400
    dumps: int = 0
    # stop the loading at the first curve point where a bond has broken and the load is below this fraction of
    # its peak so far (in.runto_failure); None: the whole travel
    stop_fraction: float | None = None
    executable: str = str(DEFAULT_EXECUTABLE)
    quiet: bool = False
    timeout: float | None = None
    section: str | None = None          # b, h of eq. (6): None = nominal when the beam carries it
    nominal: tuple | None = None        # the beam's nominal (b, h); None: from its geometry
    # restart files during the loading (liggghts_bpm.checkpoint): wall time ('5min'), steps ('20000steps')
    # or 'off'; None: params.CHECKPOINT_EVERY (musen bonds without contacts; other models: off)
    checkpoint_every: str | None = None
    # the loading plan (liggghts_bpm.loading): speedup x vload until plan_switch x first_break_travel
    # (the static path's travel at its first bond break), then vload; 1 or no first_break_travel: constant speed
    speedup: float = 1.0
    first_break_travel: float | None = None
    plan_switch: float = PLAN_SWITCH   # the switch to vload, as a fraction of first_break_travel


def nominal_section(dat, o):
    """The beam's nominal (b, h): width and height of its bending geometry
    (data file bpm-geometry lines, BendingOptions.geometry or the summary),
    or None when it carries none; BendingOptions.nominal overrides it."""
    return nominal_of(None if o.nominal else own_geometry(dat, o), o.nominal)


def section_vars(beam, xs):
    out = {}
    for k, X in enumerate(xs, start=1):
        w = static_solver.section_halfwidth(beam.positions, beam.radii, X)
        out[f"xs{k}lo"], out[f"xs{k}hi"] = X - w, X + w
    return out


@dataclass(frozen=True, eq=False)
class RunSetup:
    """A DEM four-point bending run set up in `out`: the beam and its rollers, the loading (plan, steps,
    time step), the static reference on the DEM's rollers (static.four_point_bending_hertz; None without
    one), the deck's command and the run record (run.json's content, `info`)."""
    options: BendingOptions
    out: Path
    beam: Beam
    rollers: Rollers
    plan: loading.LoadingPlan
    nsteps: int
    dt: float                    # for the real masses
    dt_run: float                # with the density scaling
    deflection: float
    static: dict | None
    command: list
    info: dict


def bend(o: BendingOptions, log=None):
    """One DEM four-point bending test: prepare, run, analyse; returns analyse()'s
    result (or, with prepare_only, the run information). log: a callable
    for messages (default: stderr unless o.quiet)."""
    check_options(o)
    beam, rollers, load = beam_inputs(o)
    setup = prepare(beam, rollers, load, o, log)
    if o.prepare_only:
        return setup.info
    return analyse(setup, run(setup, log))


def write_beam_data(out, beam: Beam, geo, o: BendingOptions, log):
    """out/beam.data of run o: atom types 2 under the lower rollers, 3 under the upper ones, 4 at midspan
    (geo: static.roller_geometry), the bonds of its model (stock harmonic: one bond type per rest length,
    their coefficients in out/harmonic_coeffs.in; cohesion: none). Returns (pair style, harmonic record or
    None, atom types)."""
    dat, bond = beam.as_data(), o.bond
    types = np.ones(len(beam.radii), dtype=int)
    types[geo["mid"]] = 4
    for name, t in (("sup1", 2), ("sup2", 2), ("load1", 3), ("load2", 3)):
        types[geo[name]["rows"]] = t
    # contacts as in the musen run: none (LIGGGHTS's pair gran would also push
    # the overlapping bonded pairs apart: its granular lists ignore special_bonds)
    pair = o.pair or {"musen": "none", "harmonic": "none", "cohesion": "gran_cohesion"}[o.model]
    bonds, btypes, nbt, harmonic = beam.bonds, None, None, None
    if o.model == "harmonic":
        # stock bond_style harmonic, every bond at its own rest length (stock.py)
        ht = stock.harmonic_bond_types(dat, bond.E_b, bond.D_b, ntypes=o.harmonic_types)
        btypes, nbt = ht["types"], ht["ntypes"]
        harmonic = {k: ht[k] for k in ("ntypes", "max_prestrain", "max_stiffness_dev")}
        (out / "harmonic_coeffs.in").write_text(stock.harmonic_coeff_lines(ht["coeffs"]))
        log(f"harmonic bonds: {nbt} bond types, max pre-strain {ht['max_prestrain']:.2e}, "
            f"K within {ht['max_stiffness_dev']:.1e} of k_n/2")
    elif o.model == "cohesion":
        bonds = np.zeros((0, 2), dtype=int)
    write_data(out / "beam.data", DataFile(beam.positions, 2 * beam.radii, beam.densities,
               bonds, beam.box, types=types, n_atom_types=4, bond_types=btypes,
               n_bond_types=nbt,
               title="beam for four-point bending: types 2 lower rows, 3 upper rows, 4 midspan"))
    return pair, harmonic, types


def background_damping(beam: Beam, span, sec, E, zeta):
    """(omega1, gamma) of fix viscous (F = -gamma v, real masses; in.mass_scale scales it with the masses):
    the first bending mode's angular frequency of the beam with modulus E and section sec over the span, and
    the damping `zeta` of it on the mean particle mass."""
    mass = beam.densities * 4 / 3 * np.pi * beam.radii ** 3
    length = (beam.positions[:, 0] + beam.radii).max() - \
        (beam.positions[:, 0] - beam.radii).min()
    EI = E * sec["b"] * sec["h"] ** 3 / 12
    omega1 = (math.pi / span) ** 2 * math.sqrt(EI / (mass.sum() / length))
    return omega1, 2 * zeta * omega1 * mass.mean()


def check_options(o: BendingOptions):
    """ValueError for a mass scale or stop fraction out of range."""
    if not (o.mass_scale > 0 and math.isfinite(o.mass_scale)):
        raise ValueError(f"mass_scale (density scaling factor) must be positive, got {o.mass_scale}")
    check_stop_fraction(o.stop_fraction)


def prepare(beam: Beam, rollers: Rollers, load: Loading, o: BendingOptions, log=None) -> RunSetup:
    """Set up the run in o.out: its data file (atom types under the rollers and at midspan), a stable time
    step, the static reference (it also sets the background damping), the deck variables and the deck files;
    writes run.json."""
    if log is None:
        log = default_log(o.quiet)
    check_options(o)
    out = Path(o.out)
    out.mkdir(parents=True, exist_ok=True)
    for stale in checkpoint.leftovers(out) + [out / "result.json"]:   # a former run's, not this one's
        stale.unlink(missing_ok=True)
    dat = beam.as_data()
    bond = o.bond
    span, center, load_offset, roller_radius = rollers.span, rollers.center, rollers.load_offset, rollers.radius
    vload = load.speed or TABLE1.upper_roller_velocity
    geo = static_solver.roller_geometry(beam.positions, beam.radii, span, roller_radius, load_offset, center)
    nominal = nominal_of(beam.geometry, o.nominal)
    sec = beam_section(beam.positions, beam.radii, nominal, o.section)
    load_x = load_offset if load_offset is not None else span / 4
    pair, harmonic, types = write_beam_data(out, beam, geo, o, log)
    # cross-section slabs at the load lines and at midspan (as the static solver's)
    xcc = 0.5 * (beam.positions[:, 0].min() + beam.positions[:, 0].max()) \
        if center is None else center
    section_x = [xcc - load_x, xcc, xcc + load_x]
    dt, longest = stable_timestep(dat, bond.E_b, bond.D_b, safety=o.timestep_safety)
    dt = o.dt or dt                      # for the real masses: the deck's dt variable
    dt_run = scaled_timestep(dt, o.mass_scale)
    deflection = load.travel or TRAVEL_OVER_SPAN * span
    plan, nsteps, every = loading_steps(load, o, vload, dt_run, deflection)
    hertz = static_reference(beam, rollers, o, nominal, plan.travel((nsteps // every) * every, dt_run),
                             section_x)
    mass = beam.densities * 4 / 3 * np.pi * beam.radii ** 3
    omega1, gamma = background_damping(beam, span, sec, o.E_estimate if o.no_static else hertz["E_load"],
                                       o.viscous)
    relax = o.relax if o.relax is not None else (o.model != "musen" or pair != "none")
    relax_gamma, relax_steps = stock.relaxation(omega1, mass.mean(), dt)
    if hertz["anchor_reaction_rel"] > 0.02 and not o.anchor and not o.quiet:
        log(f"note: the static solution needs an x/y anchor force of "
              f"{100 * hertz['anchor_reaction_rel']:.1f} % of the load (contact normals "
              f"tilted by the rough faces); without --anchor the DEM beam slides, held "
              f"back only by fix viscous")
    for f in DECK_DIR.glob("in.*"):
        shutil.copy(f, out / f.name)
    var = dict(data="beam.data", Eb=bond.E_b, nub=bond.nu_b, sigma=bond.sigma_n, sigmat=bond.sigma_t,
               Db=bond.D_b, damping=o.damping,
               rdamping=o.roller_damping, gamma=gamma,
               cutoff=deck_cutoff(beam.positions, beam.radii, beam.bonds), dt=dt,
               massscale=o.mass_scale, nsteps=nsteps,
               every=every, vload=vload, rroller=roller_radius,
               xl1=geo["sup1"]["x"], xl2=geo["sup2"]["x"], xu1=geo["load1"]["x"],
               xu2=geo["load2"]["x"], zl1=geo["sup1"]["z"], zl2=geo["sup2"]["z"],
               zu1=geo["load1"]["z"], zu2=geo["load2"]["z"],
               **section_vars(beam, section_x),
               model=o.model, pairstyle=pair, ced=o.cohesion_energy_density,
               output="dumps" if o.dumps else "none",
               # dumps on curve points, so each snapshot has its curve row
               dumpevery=every * max(1, nsteps // max(o.dumps, 1) // every),
               anchor="xy" if o.anchor else "none",
               anc1=hertz["anchors"][0] + 1, anc2=hertz["anchors"][1] + 1,
               relax="damped" if relax else "none", relaxsteps=relax_steps,
               relaxgamma=relax_gamma, relaxevery=max(1, relax_steps // 200),
               runto="failure" if o.stop_fraction else "travel")
    if o.stop_fraction:
        var["stopfraction"] = o.stop_fraction
    var["checkpoint"] = checkpoint_steps(o, pair, len(types), every)
    if not plan.constant:
        var.update(plan.deck_vars())
    run_info = dict(vars={k: plain_number(v) for k, v in var.items()},
                    **beam_composition(o.data, o.summary),
                    span=span, geometry_source=geometry_source(beam, o), b=sec["b"], h=sec["h"], section=sec,
                    particles=len(types),
                    bonds=len(beam.bonds), np=o.np, model=o.model, pair=pair,
                    harmonic=harmonic, relax_steps=relax_steps if relax else 0,
                    static_E_load=hertz["E_load"], static_E_mid=hertz["E_mid"],
                    static_E_zone=hertz["E_zone"], static_E_roller=hertz["E_roller"],
                    static_supports="hertz", anchor=bool(o.anchor),
                    static_hertz=None if o.no_static else {k: hertz[k] for k in (
                        "F", "travel", "steps", "active_contacts", "contact_set", "solves",
                        "newton_iterations", "anchors", "anchor_reaction_rel", "seconds",
                        "linear_range_found", "fit_points")},
                    section_x=section_x,
                    omega1_estimate=omega1, viscous_zeta=o.viscous,
                    mass_scale=o.mass_scale, dt_real=dt, dt_run=dt_run, nsteps=nsteps,
                    stop_fraction=o.stop_fraction, loading_plan=plan.record(dt_run),
                    rows={k: int(len(geo[k]["rows"])) for k in ("sup1", "sup2", "load1", "load2")},
                    x_rows={k: float(np.mean(beam.positions[geo[k]["rows"], 0]))
                            for k in ("sup1", "sup2", "load1", "load2")})
    command = liggghts_command(o.executable, "in.4pb", var)
    run_info["executable"] = str(o.executable)
    if o.prepare_only:
        run_info["command"] = command
        run_info["nsteps"], run_info["dt"] = nsteps, dt_run
    (out / "run.json").write_text(json.dumps(run_info, indent=2))
    return RunSetup(o, out, beam, rollers, plan, nsteps, dt, dt_run, deflection,
                    None if o.no_static else hertz, command, run_info)


def geometry_source(beam, o):
    """Where run o's rollers come from: its explicit span or the beam's own geometry."""
    if o.span is not None or beam.geometry is None:
        return "explicit span"
    return beam.geometry.source


def static_reference(beam, rollers, o, nominal, travel, section_x):
    """The static reference of run o with the DEM's own supports: the same rollers, frictionless Hertz
    contacts with every particle, the same roller travel (up to the last curve point) and the same fit
    (static.four_point_bending_hertz); placeholders with o.no_static."""
    if o.no_static:
        if o.anchor:
            raise ValueError("--anchor needs the static solution (drop --no-static)")
        return dict(E_load=None, E_mid=None, E_zone=None, E_roller=None,
                    anchor_reaction_rel=0.0, anchors=[0, 0])
    return static_solver.four_point_bending(
        beam, o.bond, rollers, Loading(travel=travel),
        SolveOptions(nominal=nominal, section=o.section, section_x=section_x), supports="hertz")


def run(setup: RunSetup, log=None):
    """Launch the prepared run (mpirun, progress lines); the launcher's RunResult. The run's checkpoints are
    removed once it is complete and run.json gets its wall time."""
    o, out, info = setup.options, setup.out, setup.info
    if log is None:
        log = default_log(o.quiet)
    plan, dt_run, nsteps, checkpoint_every = setup.plan, setup.dt_run, setup.nsteps, info["vars"]["checkpoint"]
    log(f"four-point bending: {info['particles']} particles, {info['bonds']} bonds, "
        f"dt = {dt_run:.3e} s, {nsteps} steps to {setup.deflection * 1e6:.2f} um at "
        f"{info['vars']['vload'] * 1e3:g} mm/s on {o.np} ranks"
        + ("" if plan.constant else f" ({plan.describe(dt_run)})")
        + (f", density (mass) scaling x{o.mass_scale:g} (dt {setup.dt:.3e} s at the real density)"
           if o.mass_scale != 1 else "")
        + (f"; stops once the load has fallen below {o.stop_fraction:g} of its peak after a bond broke"
           if o.stop_fraction else "")
        + (f"; a checkpoint every {checkpoint_every} steps" if checkpoint_every else ""))
    done = launch_dem(mpirun_command(o.np, setup.command), out, nsteps, o.stop_fraction, o.quiet, o.timeout)
    checkpoint.remove_files(out)                  # the run is complete: its checkpoints are not needed
    info["wall_seconds"] = done.wall_seconds
    (out / "run.json").write_text(json.dumps(info, indent=2))
    return done


def loading_steps(load, o, vload, dt_run, deflection):
    """(plan, nsteps, curve interval) of a run: at constant speed, or the loading plan to the static path's
    first break (liggghts_bpm.loading), its switch on a curve point of the plan's own interval."""
    plan = loading.constant_speed(vload)
    nsteps = load.steps or plan.steps_to(deflection, dt_run)
    every = max(1, nsteps // o.points)
    if o.speedup > 1 and o.first_break_travel:
        # the interval from the plan's (fewer) steps, then the plan again with its switch on that interval
        first = loading.plan_to_first_break(vload, dt_run, every, o.first_break_travel, o.speedup,
                                            switch=o.plan_switch)
        every = max(1, (load.steps or first.steps_to(deflection, dt_run)) // o.points)
        plan = loading.plan_to_first_break(vload, dt_run, every, o.first_break_travel, o.speedup,
                                           switch=o.plan_switch)
        nsteps = load.steps or plan.steps_to(deflection, dt_run)
    return plan, nsteps, every


def plain_number(v):
    """A deck variable as run.json keeps it: ints stay ints (LIGGGHTS reads `thermo 500.0` as an error)."""
    if isinstance(v, (bool, str)) or v is None:
        return v
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    return v


def checkpoint_steps(o, pair, particles, every):
    """Loading steps between the run's restart files (0: none). Continuing a run needs every style's state
    in the restart file: musen bonds without contacts; asked for elsewhere, ValueError."""
    interval = checkpoint.parse_interval(o.checkpoint_every)
    if interval.off:
        return 0
    if o.model != "musen" or pair != "none":
        if o.checkpoint_every is None:
            return 0
        raise ValueError(f"checkpoints (--checkpoint-every {o.checkpoint_every}) are supported for the musen "
                         f"bond model without contacts (--pair none), not for model {o.model} with pair "
                         f"{pair}: give --checkpoint-every off")
    return checkpoint.interval_steps(interval, particles, o.np, every)


def launch_dem(cmd, out, nsteps, stop_fraction, quiet, timeout, first_step=0):
    """Run the bending deck (mpirun command `cmd`) in `out` with progress lines; the RunResult."""
    show = None if quiet else progress_printer(
        lambda ev: f"roller {ev.row[2] * 1e6:7.3f} um, F {ev.row[3] * 1e3:8.4f} mN, "
                   f"broken {int(ev.row[6])}")
    try:
        # in chunks (stop_fraction) LIGGGHTS's CPULeft is the chunk's: the ETA from the rate instead
        return launch(cmd, out, timeout=timeout, watch=ThermoWatch(
            checkpoint.THERMO_COLUMNS, nsteps, None if stop_fraction else 1, show, first_step))
    finally:
        if show:
            show.finish()


def resume(run_dir, quiet=False, timeout=None, log=None, np_=None, launcher=None, executable=None):
    """Continue the killed run in run_dir (`bpm bend --resume`: a `bpm bend` run, or a paper deck's,
    examples/paper/in.paper) from its newest complete checkpoint to the end of its loading; returns
    analyse()'s result, as run() does. np_, launcher (an MPI launcher command, e.g. "srun"), executable:
    instead of the run's own (a paper deck's run.json has none of them: default 1 rank, build/liggghts-bpm)."""
    if log is None:
        log = default_log(quiet)
    out = Path(run_dir)
    if not (out / "run.json").exists():
        raise ValueError(f"{out}: no run.json: not the directory of a `bpm bend` run or a paper deck's")
    info = json.loads((out / "run.json").read_text())
    steps = info["vars"].get("checkpoint", 0)
    if not steps:
        raise ValueError(f"{out}: the run wrote no checkpoints (checkpoint 0): run it again")
    variables = dict(info["vars"])
    stop = info.get("stop_fraction")
    if str(info.get("deck", "")).endswith("in.paper"):
        # the paper deck's loading stage (in.loading) under in.4pb: the run's dt and gamma are scaled already
        variables.update(decks=str(DECK_DIR), pairdecks=str(PAPER_DIR), massscale=1, dumpdir=str(out))
        stop = variables["stopfraction"] if variables.get("runto") == "failure" else None
    cont = checkpoint.continuation(out, info, stop)
    if cont is None:
        raise ValueError(f"{out}: no complete checkpoint yet (checkpoint.<step> with its thermo line in the "
                         f"log; one every {steps} steps): run it again")
    log(f"four-point bending: continuing {out} from checkpoint step {cont.step} of {cont.end_step}")
    kept = checkpoint.dump_files_at(out, cont.step)
    deck = "in.4pb" if (out / "in.4pb").exists() else str(DECK_DIR / "in.4pb")
    command = liggghts_command(executable or info.get("executable", DEFAULT_EXECUTABLE), deck,
                               dict(variables, **cont.variables), log=f"log.resume.{cont.step}.liggghts")
    cmd = (launcher.split() + command if launcher
           else mpirun_command(np_ or info.get("np", 1), command))
    done = launch_dem(cmd, out, cont.end_step, stop, quiet, timeout, first_step=cont.step)
    for path, content in kept.items():
        path.write_bytes(content)
    checkpoint.merge_curves(out)
    checkpoint.remove_files(out)
    info.setdefault("continued", []).append(dict(step=cont.step, wall_seconds=done.wall_seconds))
    info["wall_seconds"] = info.get("wall_seconds", 0.0) + done.wall_seconds
    (out / "run.json").write_text(json.dumps(info, indent=2))
    return analyse_dir(out, plot=True)



def beam_composition(data, summary=None):
    """{name, copper_vol_fraction, summary} of a generated beam from its summary (JSON) or, without one, from the
    generator's title line of its data file ("copper beam NAME: ..., phi_Cu X, ..."); {} when neither says."""
    if summary and Path(summary).is_file():
        s = json.loads(Path(summary).read_text())
        if "copper_vol_fraction" in s:
            return dict(name=s.get("name"), copper_vol_fraction=float(s["copper_vol_fraction"]),
                        summary=str(Path(summary).resolve()))
    try:
        with open(data) as fh:
            title = fh.readline()
    except OSError:
        return {}
    m = re.search(r"copper beam (\S+?):.*phi_Cu ([0-9.]+)", title)
    return dict(name=m.group(1), copper_vol_fraction=float(m.group(2))) if m else {}


def scaled_timestep(dt_real, mass_scale):
    """Time step with every mass multiplied by mass_scale: the critical step
    2/omega of every bond and contact mode scales with sqrt(m)."""
    return dt_real * math.sqrt(mass_scale)


def quasi_static_peak(c, tol=0.01):
    """(index, load) of the peak load on the upper rollers, the largest F at
    an output point where the lower rollers carry it too: |F - F_lower -
    drag| <= tol F (1 %: the instant of a bond break, when the upper load
    runs ahead of the supports by more, is not a peak), drag the median F - F_lower of the loading branch (the
    background drag of fix viscous on the moving beam). The plain maximum
    when it balances (every run without a spike); else the largest balanced
    point, not a dynamic spike at the instant of failure; (None, None) when
    no point balances or the supports carry less than half the load."""
    F, Fs = np.asarray(c["F"]), np.asarray(c["Fsup"])
    k_raw = int(np.argmax(F))
    loading = (np.arange(len(F)) <= k_raw) & (F >= 0.15 * F[k_raw])
    drag = float(np.median((F - Fs)[loading])) if loading.any() else 0.0
    # balanced, and carried by the supports (not a start transient that the
    # lower rollers do not feel yet, whose "drag" would be the whole load)
    ok = (F > 0) & (np.abs(F - Fs - drag) <= tol * np.abs(F)) & (Fs >= 0.5 * F)
    if ok[k_raw]:
        return k_raw, float(F[k_raw])
    if not ok.any():
        return None, None
    k = int(np.where(ok)[0][np.argmax(F[ok])])
    return k, float(F[k])


def load(run_dir):
    """(run.json, curve.txt as a dict of COLS); a curve written before the "lost" column has no "lost" key."""
    run_dir = Path(run_dir)
    info = json.loads((run_dir / "run.json").read_text())
    return info, read_curve_columns(run_dir / "curve.txt")


def read_curve_columns(path):
    """curve.txt of in.loading as a dict of COLS; without "lost" when the file predates that column."""
    data = read_curve(path)
    if data.shape[1] not in (len(COLS), len(COLS) - 1):
        raise ValueError(f"{path}: {data.shape[1]} columns, expected {len(COLS)} ({' '.join(COLS)}) or "
                         f"{len(COLS) - 1} (a curve written before the lost column)")
    return {c: data[:, k] for k, c in enumerate(COLS[:data.shape[1]])}


STOP_LINE = re.compile(r"^in\.runto_failure: loading stopped at step (\d+): the load \S+ N is below (\S+) x", re.M)


def stop_record(run_dir, info, c):
    """(stopped_after_failure, stop_fraction) of a run: in.runto_failure's line in the log (also for the paper
    decks, whose run.json does not know the stop), else, with no log kept, run.json's stop_fraction and the
    curve ending a curve point or more before its nsteps (the loading starts at step 0)."""
    fraction = info.get("stop_fraction")
    logs = checkpoint.logs(run_dir)            # the first run's log and its continuations'
    if logs:
        m = STOP_LINE.search("".join(p.read_text(errors="replace") for p in logs))
        return (True, fraction or float(m.group(2))) if m else (False, fraction)
    if not fraction:
        return False, fraction
    return int(c["step"][-1]) <= int(info["nsteps"]) - int(info["vars"]["every"]), fraction


def run_section(info):
    """The section record of a run (run.json): its "section" (tools/bpm bend,
    and the paper decks, which give the nominal b_nominal, h_nominal beside
    the measured b, h), else the b, h it has, as measured."""
    if info.get("section"):
        return info["section"]
    nominal = None
    if info.get("b_nominal") and info.get("h_nominal"):
        nominal = (info["b_nominal"], info["h_nominal"])
    return section_record((info["b"], info["h"]), nominal)


def last_intact_row(broken):
    """The last curve row before the broken-bond count first rises (None: no bond breaks): the elastic fit
    ends there, since a break below 60 % of the peak load would otherwise lower the modulus."""
    broken = np.asarray(broken)
    rise = np.nonzero(broken > broken[0])[0]
    return int(rise[0]) - 1 if len(rise) else None


def analyse(setup: RunSetup, result=None, plot=True):
    """The analysis of a run this process prepared (setup: its record, without reading run.json back) and
    ran (result: the launcher's RunResult, its wall time already in the record); see reduce_run."""
    info = setup.info
    if result is not None:
        info["wall_seconds"] = result.wall_seconds
    return reduce_run(setup.out, info, read_curve_columns(setup.out / "curve.txt"), plot)


def analyse_dir(run_dir, plot=False, lo=FIT_WINDOW[0], hi=FIT_WINDOW[1]):
    """The analysis of the finished run in run_dir (its run.json and curve.txt); see reduce_run."""
    info, c = load(run_dir)
    return reduce_run(Path(run_dir), info, c, plot, lo, hi)


def reduce_run(run_dir, info, c, plot=False, lo=FIT_WINDOW[0], hi=FIT_WINDOW[1]):
    """Modulus, strength and quasi-static checks of a run (its record `info` and curve `c`, fitted between
    lo and hi of the peak load); writes result.json (and with plot, load_deflection.png) in run_dir."""
    xr = info["x_rows"]
    v = info["vars"]
    sec = run_section(info)
    b, h = sec["b"], sec["h"]
    # the quasi-static peak (rollers balanced), not a dynamic spike at failure
    k_qs, F_qs = quasi_static_peak(c)
    k_intact = last_intact_row(c["broken"])
    planned = v.get("vfactor", 1) != 1 and v.get("planswitch", 0) > 0
    c_fit = c
    if planned:
        # a loading plan: the fit ends where the speed starts to fall (a speed change is not elasticity), and it
        # is on the supports' reaction, which does not carry fix viscous's drag (the upper rollers' load does,
        # and the drag follows the speed and the speed-up's transient)
        slow = v["planswitch"] - v.get("plandecel", 1) + 1
        before = np.nonzero(c["step"] < slow)[0]
        k_slow = int(before[-1]) if len(before) else 0
        k_intact = k_slow if k_intact is None else min(k_intact, k_slow)
        c_fit = dict(c, F=c["Fsup"])
    m = curve_moduli(c_fit, xr, dict(sup1=v["xl1"], sup2=v["xl2"], load1=v["xu1"], load2=v["xu2"]),
                     b, h, (lo, hi), k_peak=k_qs, k_end=k_intact)
    sel, linear, d_beam, slope_beam = m["sel"], m["linear"], m["d_beam"], m["slope_beam"]
    L_roll, a_roll = m["L_roll"], m["a_roll"]
    F = c["F"]
    # the kinetic check at the end of the fit window, but before the first bond break in it: a break's burst of
    # kinetic energy is failure, not loading-rate inertia (the same point as k_end when nothing breaks there)
    fit_idx = np.where(sel)[0]
    unbroken = fit_idx[c["broken"][fit_idx] == c["broken"][fit_idx[0]]]
    k_kin = int(unbroken[-1])
    # peak load: the quasi-static one (rollers balanced within 2 %), else F.max()
    k_peak = k_qs if k_qs is not None else int(np.argmax(F))
    F_max = float(F[k_peak])
    broke = c["broken"][-1] > 0 and F[-1] < 0.7 * F_max
    stopped, stop_fraction = stop_record(run_dir, info, c)
    res = dict(
        E_beam=m["E_beam"], E_roller=m["E_roller"], E_mid=m["E_mid"], E_zone=m["E_zone"],
        fit_past_first_break=m["fit_past_break"],
        F_max=F_max, F_max_raw=float(F.max()), d_at_peak=float(c["droll"][k_peak]),
        d_end=float(c["droll"][-1]),
        peak_balanced=k_qs is not None, failed=bool(broke),
        strength=flexural_strength(F_max, L_roll, a_roll, b, h) if broke else None,
        broken_bonds=int(c["broken"][-1]), bonds=info["bonds"],
        # partner atom gone (left the box): counted apart from the broken ones; None for a curve without the column
        lost_bonds=int(c["lost"][-1]) if "lost" in c else None,
        stopped_after_failure=stopped, stop_fraction=stop_fraction,
        # kinetic energy against the work the upper rollers have done so far
        kinetic_fraction=float(c["kin"][k_kin] / max(np.trapz(F[:k_kin + 1], c["droll"][:k_kin + 1]), 1e-300)),
        # lower vs upper rollers: their load slopes agree when the beam is
        # quasi-static (a constant offset is the background drag of fix viscous)
        force_balance=float(abs(np.polyfit(d_beam[sel], c["Fsup"][sel], 1)[0]
                                / (np.polyfit(d_beam[sel], F[sel], 1)[0] if planned else slope_beam) - 1)),
        fit_points=int(sel.sum()), linear_range_found=linear, fit_F=(float(F[sel].min()), float(F[sel].max())),
        L=L_roll, a=a_roll, b=b, h=h, section=sec,
        L_rows=xr["sup2"] - xr["sup1"],
        a_rows=0.5 * ((xr["load1"] - xr["sup1"]) + (xr["sup2"] - xr["load2"])),
        particles=info["particles"],
        vload=v["vload"], wall_seconds=info.get("wall_seconds"),
        static_E_load=info.get("static_E_load"), static_E_mid=info.get("static_E_mid"),
        static_E_zone=info.get("static_E_zone"), static_E_roller=info.get("static_E_roller"),
        static_supports=info.get("static_supports", "rows"),
        static_anchor_reaction_rel=(info.get("static_hertz") or {}).get("anchor_reaction_rel"),
        anchor=info.get("anchor", False),
        mass_scale=info.get("mass_scale", 1.0), dt=info.get("dt_run", v.get("dt")))
    # a loading plan keeps Table 1's speed wherever bonds break: a bond broken before the switch broke fast
    res["broken_before_switch"] = broken_before_switch(c, v) if planned else None
    res["quasi_static"] = bool(linear and res["kinetic_fraction"] < 0.01
                               and res["force_balance"] < 0.02 and not res["broken_before_switch"])
    stock_record(res, info, Path(run_dir))
    (Path(run_dir) / "result.json").write_text(json.dumps(res, indent=2))
    if plot:
        plot_curve(Path(run_dir) / "load_deflection.png", c, d_beam, sel, res)
    return res


def broken_before_switch(c, v):
    """Bonds broken at the last curve point before the loading plan's switch (deck variable planswitch), while the
    rollers still moved faster than vload; 0 when the first break came at Table 1's speed."""
    before = np.nonzero(c["step"] < v["planswitch"])[0]
    return int(c["broken"][before[-1]]) if len(before) else 0


def stock_record(res, info, run_dir):
    """Model, harmonic bond types, relaxation and the modulus verdict
    (stock.modulus_verdict) into the result."""
    res["model"], res["pair"] = info.get("model", "musen"), info.get("pair")
    res["harmonic"] = info.get("harmonic")
    relax = run_dir / "relax.txt"
    res["relaxation"] = stock.relax_summary(relax) if info.get("relax_steps") and relax.exists() else None
    res["E_determined"], res["E_status"] = stock.modulus_verdict(res)


def modulus_lines(res):
    """The E lines of the summary: the four reductions when a modulus was
    determined, else a loud refusal with the fits marked as no modulus."""
    fits = (f"E_beam {res['E_beam'] / 1e9:.3f}, E_roller {res['E_roller'] / 1e9:.3f}, "
            f"E_mid {res['E_mid'] / 1e9:.3f}, E_zone {res['E_zone'] / 1e9:.3f} GPa")
    ok, why = stock.modulus_verdict(res)
    if not ok:
        return [f"!!! E: NOT DETERMINED ({why})",
                f"!!! the straight-line fits give {fits}: these are NOT moduli"]
    return [f"E (eq. 6, beam deflection at the load rows) = {res['E_beam'] / 1e9:.3f} GPa",
            f"E (eq. 6, roller displacement, incl. contact) = {res['E_roller'] / 1e9:.3f} GPa",
            f"E (midspan deflection)                      = {res['E_mid'] / 1e9:.3f} GPa",
            f"E (constant-moment zone, sections)           = {res['E_zone'] / 1e9:.3f} GPa"]


def stock_lines(res):
    """Summary lines of the stock models: bond types and pre-strain,
    breakage, relaxation."""
    out = []
    h = res.get("harmonic")
    if h:
        out.append(f"stock bond_style harmonic: {h['ntypes']} bond types, max pre-strain "
                   f"{h['max_prestrain']:.2e}, K within {h['max_stiffness_dev']:.1e} of k_n/2 "
                   f"(E_b A_b/(2 L0)); stock harmonic bonds never break")
    if res.get("model") == "cohesion":
        out.append("stock pair gran + sJKR cohesion, no bonds")
    r = res.get("relaxation")
    if r:
        out.append(f"relaxed before loading: {r['steps']} damped steps on still rollers, kinetic "
                   f"energy end/max {r['kinetic_end_rel']:.1e}, roller loads at the end "
                   f"{r['F_upper_end'] * 1e3:.4f} / {r['F_lower_end'] * 1e3:.4f} mN (upper/lower)")
    return out


def bond_count_line(res):
    """Broken and lost bonds at the end of a run, each from its own count (compute bond/musen [2], [4])."""
    lost = res.get("lost_bonds")
    line = (f"broken bonds: {res['broken_bonds']} at the end of the run; lost bonds (partner atom gone): "
            + ("not recorded (curve without the lost column)" if lost is None else str(lost)))
    if res.get("stopped_after_failure"):
        line += f" (loading stopped once the load fell below {res['stop_fraction']:g} of its peak)"
    return line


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
            label=f"fit range: E = {res['E_beam'] / 1e9:.2f} GPa" if res.get("E_determined", True)
            else f"fit range: {res['E_beam'] / 1e9:.2f} GPa, NOT a modulus ({res['E_status'].split(':')[0]})")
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
    if res.get("section"):
        print(section_statement(res["section"], res.get("L_rows"), res.get("a_rows"),
                                "rows under the rollers; roller axes: L = "
                                f"{res['L'] * 1e3:.4f} mm, a = {res['a'] * 1e3:.4f} mm"))
    for line in stock_lines(res) + modulus_lines(res):
        print(line)
    if res.get("static_E_load") and not stock.modulus_verdict(res)[0]:
        print(f"quasi-static solver (musen/elastic bonds, Hertz roller contacts): E (eq. 6 at the rows) = "
              f"{res['static_E_load'] / 1e9:.3f} GPa, E (moment zone) = {res['static_E_zone'] / 1e9:.3f} GPa")
    elif res.get("static_E_load"):
        what = {"hertz": "Hertz roller contacts", "rows": "one rigid row per roller"}.get(
            res.get("static_supports", "rows"), res.get("static_supports"))
        print(f"quasi-static solver ({what}): E (eq. 6 at the rows) = {res['static_E_load'] / 1e9:.3f} GPa "
              f"(DEM/static {res['E_beam'] / res['static_E_load']:.4f}), E (moment zone) = "
              f"{res['static_E_zone'] / 1e9:.3f} GPa (DEM/static {res['E_zone'] / res['static_E_zone']:.4f})")
    if res.get("static_supports") == "hertz" and res.get("static_anchor_reaction_rel") is not None:
        print(f"  (static anchor force {100 * res['static_anchor_reaction_rel']:.2f} % of the load"
              f"{', held in the DEM too' if res.get('anchor') else ''})")
    if res["failed"]:
        print(f"flexural strength 3 F_max L/(4 b h^2) = {res['strength'] / 1e6:.2f} MPa "
              f"(F_max {res['F_max'] * 1e3:.3f} mN)")
    else:
        print(f"no failure in this run (F_max {res['F_max'] * 1e3:.3f} mN)")
    print(bond_count_line(res))
    if res.get("mass_scale", 1.0) != 1.0:
        print(f"density (mass) scaling x{res['mass_scale']:g} (time step {res['dt']:.3e} s), "
              f"roller speed {res['vload'] * 1e3:g} mm/s")
    print(f"quasi-static: {'yes' if res['quasi_static'] else 'NO'} (kinetic energy/work of the rollers "
          f"{res['kinetic_fraction']:.2e}, |dF_lower/dF_upper - 1| {res['force_balance']:.2e})")
    if not res.get("linear_range_found", True):
        print("!!! NO LINEAR RANGE FOUND in the load-deflection curve")
    if not res["quasi_static"]:
        print("!!! NOT QUASI-STATIC: no modulus or strength of this run is a material property")
