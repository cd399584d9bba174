"""The main job (tools/main.sh, `tools/bpm fourpoint`): the seed paper's
four-point bending of a Cu-PVB beam, at a reduced scale, to failure.

run(FourPointOptions) -> FourPointResult:
  1. generate a Table 4 beam (liggghts_bpm.generator, flat faces: the four
     long faces pressed flat, so b, h are what a caliper measures) and bond it;
  2. the static path on the DEM's rollers (frictionless Hertz contacts):
     E by eq. (6) (liggghts_bpm.static, after the DEM, to its peak load) and the
     strength by the sequentially linear analysis (liggghts_bpm.strength);
  3. the DEM four-point bending (liggghts_bpm.bending: prepare, run, analyse on the beam and rollers
     read once for every path; deck
     examples/four_point_bending/in.4pb) with the quasi-static acceleration
     (density scaling, bench/results_bending.md; the loading plan, PLAN_SPEEDUP
     x faster until PLAN_SWITCH x the static path's first-break travel, then
     VLOAD: doc/fourpoint.md) to a roller
     travel of TRAVEL_FACTOR x the static path's travel at its peak load,
     stopped once the beam has failed (STOP_FRACTION: the load below that
     fraction of its peak after a bond broke), so the pieces stay in the box;
     the result says loudly when the load did not drop;
  4. the load-deflection plot and the Fig. 3-like bond-force side view at
     half the peak load, at the peak and after failure, with the cumulative
     broken and lost bond counts in the panel titles (liggghts_bpm.pictures).

The acceleration defaults (MASS_SCALE, VLOAD) are shown harmless on this
beam in bench/results_bending.md: E (eq. 6) and the peak load within 2 % of
the unaccelerated run.
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from . import bending, bondlaw, checkpoint, generator, params, strength
from . import static as static_solver
from .inputs import beam_inputs, nominal_of
from .loading import check_stop_fraction
from .model import Beam, Loading, Rollers, SolveOptions
from .launcher import DEFAULT_EXECUTABLE, default_log
from .params import PLAN_SPEEDUP, PLAN_SWITCH, ROOT, TABLE3, BondParams

SAMPLE = ROOT / "inputs" / "sample_65.5.json"
SCALE = (0.3, 0.45, 0.45)     # of Table 1's beam: ~970 particles, span 1.08 mm
MASS_SCALE = params.MASS_SCALE    # density scaling factor (time step x 3): bench/results_bending.md
TIMESTEP_SAFETY = params.TIMESTEP_SAFETY    # dt x omega_max, real masses (bondlaw.stable_timestep)
VLOAD = 0.01                  # upper roller speed (m/s): Table 1 (the same lever as the mass)
TRAVEL_FACTOR = 1.6           # DEM roller travel / static path's travel at its peak
STOP_FRACTION = 0.2           # stop the DEM once the load is below this fraction of its peak after a bond broke
DUMPS = 40                    # particle/bond dumps over the run (pictures)


@dataclass
class FourPointOptions:
    """What the main job needs (the `bpm fourpoint` options)."""
    params: str = str(SAMPLE)
    out: str = str(ROOT / "out" / "fourpoint")
    scale: tuple = SCALE
    seed: int | None = None            # None: the sample file's
    bond: BondParams = field(default_factory=lambda: TABLE3)
    mass_scale: float = MASS_SCALE
    vload: float = VLOAD
    travel_factor: float = TRAVEL_FACTOR
    travel: float | None = None        # roller travel (m); None: travel_factor x static peak's
    stop_fraction: float | None = STOP_FRACTION   # None: the whole travel
    dumps: int = DUMPS
    np: int = 1                        # one rank: faster than two for ~1000 particles on a shared 2-core VM
    static_strength: bool = True
    executable: str = str(DEFAULT_EXECUTABLE)
    quiet: bool = False
    timeout: float | None = None
    checkpoint_every: str | None = None   # DEM restart files (bending.BendingOptions); None: params' default
    # loading plan (liggghts_bpm.loading): the upper rollers `speedup` x faster until `plan_switch` x the
    # static path's first-break travel; 1: constant speed (needs the static strength, whose first break places it:
    # without it the run is at constant speed)
    speedup: float = PLAN_SPEEDUP
    plan_switch: float = PLAN_SWITCH   # the plan's switch to vload, x the static first-break travel
    # the DEM time step: timestep_safety / omega_max for the real masses (bondlaw.stable_timestep), x sqrt(mass_scale)
    timestep_safety: float = TIMESTEP_SAFETY
    resume: bool = False               # continue the killed run in `out` with its own options (OPTIONS_FILE)


OPTIONS_FILE = "fourpoint.json"        # the options of the run in `out`, for --resume
LEGACY_PLAN_SWITCH = 0.9               # the switch of runs whose OPTIONS_FILE has no plan_switch
LEGACY_TIMESTEP_SAFETY = 1.2           # the time step's safety of runs whose OPTIONS_FILE has none


def save_options(o: FourPointOptions, out):
    d = asdict(o)
    d["bond"] = asdict(o.bond)
    d["scale"] = list(o.scale) if hasattr(o.scale, "__len__") else o.scale
    (Path(out) / OPTIONS_FILE).write_text(json.dumps(d, indent=2) + "\n")


def resumed_options(o: FourPointOptions) -> FourPointOptions:
    """The options of the run in o.out (its OPTIONS_FILE), with this call's quiet and timeout."""
    path = Path(o.out) / OPTIONS_FILE
    if not path.exists():
        raise ValueError(f"{o.out}: no {OPTIONS_FILE}: not the --out of a `bpm fourpoint` run")
    d = json.loads(path.read_text())
    d.setdefault("plan_switch", LEGACY_PLAN_SWITCH)    # written before the switch was an option
    d.setdefault("timestep_safety", LEGACY_TIMESTEP_SAFETY)
    d.update(bond=BondParams(**d["bond"]), scale=tuple(d["scale"]) if isinstance(d["scale"], list)
             else d["scale"], resume=True, quiet=o.quiet, timeout=o.timeout, out=o.out)
    return FourPointOptions(**d)


@dataclass
class FourPointResult:
    """Figures of one main-job run (SI units)."""
    sample: str
    particles: int
    bonds: int
    copper_vol_fraction: float
    b: float
    h: float
    span: float
    section: str                       # which b, h enter eq. (6)
    mass_scale: float
    vload: float
    dt: float
    travel: float
    E_eq6: float                       # DEM, eq. (6) from the load rows' deflection
    E_zone: float                      # DEM, constant-moment zone
    E_roller: float                    # DEM, eq. (6) from the roller travel (incl. contact)
    F_max: float                       # DEM peak load (quasi-static: rollers balanced)
    d_at_peak: float                   # DEM roller travel at the peak
    strength: float | None             # DEM flexural strength 3 F_max a/(b h^2)
    failed: bool                       # the load dropped after the peak
    peak_balanced: bool                # F_max is a point where the rollers balance
    broken_bonds: int                  # cumulative, at the end of the run (compute bond/musen [2])
    lost_bonds: int | None             # partner atom gone (left the box), at the end ([4]); never in broken_bonds
    stopped_after_failure: bool        # the loading ended before `travel`: the load fell below stop_fraction
    d_end: float                       # DEM roller travel at the end of the run
    stop_fraction: float | None
    quasi_static: bool
    kinetic_fraction: float
    force_balance: float
    static_E_eq6: float                # static path, Hertz supports, travel to the DEM's peak
    static_E_zone: float
    static_F_max: float | None
    static_d_at_peak: float | None
    static_strength: float | None
    static_broken_at_peak: int | None
    panels: list                       # Fig. 3-like panels: step, F, droll, broken, title
    load_deflection_png: str
    side_view_png: str
    out: str
    seconds: dict                      # wall time per stage
    loading_plan: dict | None = None   # liggghts_bpm.loading.LoadingPlan.record (speedup 1: constant speed)
    broken_before_switch: int | None = None   # a planned run: bonds broken before the plan's switch (0: none)


def dem_travel(static_peak_travel, factor=TRAVEL_FACTOR):
    """Roller travel of the DEM run: `factor` times the static path's travel
    at its peak load (the DEM's peak lies within a few per cent of it)."""
    if not static_peak_travel or static_peak_travel <= 0:
        raise ValueError("the static path found no peak load: cannot size the DEM travel")
    return factor * static_peak_travel


def plan_speedup(speedup):
    """The loading plan's speed-up, checked (1: constant speed)."""
    if not speedup >= 1.0:
        raise ValueError(f"the loading plan's speed-up must be >= 1 (1: constant speed), not {speedup}")
    return float(speedup)


def plan_switch(fraction):
    """The loading plan's switch to Table 1's speed as a fraction of the static first-break travel, checked."""
    if not isinstance(fraction, (int, float)) or not 0.0 < fraction <= 1.0:
        raise ValueError(f"the loading plan's switch must be a fraction in (0, 1] of the static path's "
                         f"first-break travel, not {fraction}")
    return float(fraction)


def first_break_travel(sla):
    """The static path's roller travel at its first bond break (None without a static strength)."""
    breaks = sla.get("breaks") or []
    return float(breaks[0]["d"]) if breaks else None


def make_beam(params_path, seed, scale, out, log=None):
    """The main job's beam: the Table 4 sample `params_path` at `scale` (3 factors) of Table 1, flat faces,
    bonded, written as out/beam.data and out/beam.json. Returns (beam, data path, summary path)."""
    sample = generator.load_params(params_path)
    sample.setdefault("generator", {})["flat_faces"] = True
    beam = generator.generate(sample, seed=seed, scale=scale, log=log)
    data, summary = Path(out) / "beam.data", Path(out) / "beam.json"
    generator.write_outputs(beam, data, summary)
    return beam, data, summary


def static_strength(beam: Beam, rollers: Rollers, bond: BondParams):
    """The static path's strength on `beam` under the DEM's rollers: strength.bending_strength with the bond
    law `bond`."""
    return strength.bending_strength(beam, bond, rollers)


def static_modulus(beam: Beam, rollers: Rollers, bond: BondParams, options: SolveOptions, dem):
    """The static E on the DEM's rollers over the DEM's loads: the network loaded to the DEM's peak load
    (dem: bending.analyse's result), one secant correction, so the fit window (15-60 % of the peak) covers
    the DEM's (the Hertz supports stiffen with the load); options: the beam's nominal section and the DEM's
    cross-sections."""

    solver = static_solver.HertzFourPoint(beam, bond, rollers, options)    # one factorisation for both paths
    hertz = solver.curve(Loading(travel=dem["d_at_peak"]))
    return solver.curve(Loading(travel=dem["d_at_peak"] * dem["F_max"] / hertz["F"]))


def run(o: FourPointOptions, log=None) -> FourPointResult:
    if log is None:
        log = default_log(o.quiet)
    if o.resume:
        o = resumed_options(o)
    check_stop_fraction(o.stop_fraction)
    plan_speedup(o.speedup)                 # the options checked before the minutes of generation and statics
    plan_switch(o.plan_switch)
    bondlaw.timestep_safety(o.timestep_safety)
    t0 = time.perf_counter()
    seconds = {}
    out = Path(o.out)
    out.mkdir(parents=True, exist_ok=True)
    if not o.resume:
        save_options(o, out)

    # 1. beam: Table 4 sample at the reduced scale, flat faces, bonded (a resumed run's own)
    scale = tuple(o.scale) if hasattr(o.scale, "__len__") else (float(o.scale),) * 3
    data, summary = out / "beam.data", out / "beam.json"
    if o.resume and data.exists() and summary.exists():
        log(f"fourpoint: resuming {out}")
        s = json.loads(summary.read_text())
    else:
        log(f"fourpoint: generating {Path(o.params).name} at scale {' x '.join(map(str, scale))}"
            f" of Table 1, flat faces")
        generated, data, summary = make_beam(o.params, o.seed, scale, out, log=None if o.quiet else log)
        s = generated["summary"]
    seconds["generate"] = time.perf_counter() - t0

    # 2. static path: strength by the sequentially linear analysis (its
    #    travel at the peak sizes the DEM run); E after the DEM, to its peak load
    t1 = time.perf_counter()
    dem = out / "dem"
    dem_options = bending.BendingOptions(
        data=str(data), out=str(dem), summary=str(summary), bond=o.bond, vload=o.vload, mass_scale=o.mass_scale,
        dumps=o.dumps, np=o.np, stop_fraction=o.stop_fraction, checkpoint_every=o.checkpoint_every,
        speedup=float(o.speedup), plan_switch=float(o.plan_switch),
        timestep_safety=o.timestep_safety, executable=o.executable, quiet=o.quiet, timeout=o.timeout)
    beam, rollers, _ = beam_inputs(dem_options)      # the beam read once, for every path below
    span, bond, nominal = rollers.span, o.bond, nominal_of(beam.geometry)
    if o.static_strength and o.resume and (out / "static_strength.json").exists():
        sla = json.loads((out / "static_strength.json").read_text())
    elif o.static_strength:
        sla = static_strength(beam, rollers, bond)
        if "F_max" not in sla:
            raise ValueError(f"static strength: no critical state found ({sla.get('stop')})")
        (out / "static_strength.json").write_text(json.dumps(strength.break_sequence(sla)) + "\n")
    else:
        sla = dict(F_max=None, d_at_peak=None, strength=None, broken_at_peak=None)
    seconds["static_strength"] = time.perf_counter() - t1
    travel = o.travel or dem_travel(sla["d_at_peak"], o.travel_factor)
    dem_options = replace(dem_options, deflection=travel, first_break_travel=first_break_travel(sla))

    # 3. DEM to failure: prepared here (its run record kept), or a resumed run's (its run.json)
    t2 = time.perf_counter()
    if o.resume and (dem / "result.json").exists():
        res = bending.analyse_dir(dem, plot=True)            # the DEM had finished
        info = json.loads((dem / "run.json").read_text())
    elif o.resume and dem.exists() and checkpoint.complete_checkpoints(dem):
        res = bending.resume(dem, quiet=o.quiet, timeout=o.timeout, log=log)
        info = json.loads((dem / "run.json").read_text())
    else:
        setup = bending.prepare(beam, rollers, Loading(travel=travel, speed=o.vload), dem_options, log)
        # the set-up's static reference solve (the background damping's modulus, the anchor check) is not DEM
        seconds["dem_setup"] = time.perf_counter() - t2
        res = bending.analyse(setup, bending.run(setup, log))
        info = setup.info
    seconds["dem"] = time.perf_counter() - t2 - seconds.get("dem_setup", 0.0)

    # static E on the same rollers over the same loads
    t_s = time.perf_counter()
    hertz = static_modulus(beam, rollers, bond, SolveOptions(nominal=nominal, section_x=info["section_x"]), res)
    seconds["static_E"] = time.perf_counter() - t_s

    # 4. pictures (the load-deflection plot is written by bending.analyse)
    t3 = time.perf_counter()
    from .pictures import make_pictures
    pics = make_pictures(out / "dem", at_load_levels=True)
    seconds["pictures"] = time.perf_counter() - t3
    seconds["total"] = time.perf_counter() - t0

    result = FourPointResult(
        sample=s["name"], particles=s["particles"], bonds=s["bonds"],
        copper_vol_fraction=s["copper_vol_fraction"], b=res["b"], h=res["h"], span=span,
        section=f"{res['section']['section']} section",
        mass_scale=o.mass_scale, vload=res["vload"], dt=res["dt"], travel=travel,
        E_eq6=res["E_beam"], E_zone=res["E_zone"], E_roller=res["E_roller"],
        F_max=res["F_max"], d_at_peak=res["d_at_peak"], strength=res["strength"],
        failed=res["failed"], peak_balanced=res["peak_balanced"],
        broken_bonds=res["broken_bonds"], lost_bonds=res["lost_bonds"],
        stopped_after_failure=res["stopped_after_failure"], d_end=res["d_end"], stop_fraction=o.stop_fraction,
        quasi_static=res["quasi_static"],
        kinetic_fraction=res["kinetic_fraction"], force_balance=res["force_balance"],
        static_E_eq6=hertz["E_load"], static_E_zone=hertz["E_zone"],
        static_F_max=sla["F_max"], static_d_at_peak=sla["d_at_peak"],
        static_strength=sla["strength"], static_broken_at_peak=sla["broken_at_peak"],
        panels=pics["panels"], load_deflection_png=str(out / "dem" / "load_deflection.png"),
        side_view_png=pics["side_view"], out=str(out), seconds=seconds, loading_plan=info.get("loading_plan"),
        broken_before_switch=res.get("broken_before_switch"))
    (out / "result.json").write_text(json.dumps(asdict(result), indent=2) + "\n")
    return result


def report_lines(r: FourPointResult):
    """The main job's summary, one figure per line."""
    lines = [
        f"beam: {r.sample} (Table 4, {100 * r.copper_vol_fraction:.1f} vol% Cu), {r.particles} "
        f"particles, {r.bonds} bonds; span {r.span * 1e3:.3f} mm, b {r.b * 1e6:.1f} um, "
        f"h {r.h * 1e6:.1f} um ({r.section})",
        f"DEM: density (mass) scaling x{r.mass_scale:g}, time step {r.dt:.3e} s, rollers at "
        f"{r.vload * 1e3:g} mm/s to {r.travel * 1e6:.2f} um of travel"
        + (f" ({r.loading_plan['speedup']:g} x faster to {r.loading_plan['switch_travel'] * 1e6:.2f} um"
           + (f", {r.loading_plan['switch_fraction']:g} x the static path's first-break travel"
              if "switch_fraction" in r.loading_plan else "") + ")"
           if r.loading_plan and r.loading_plan.get("speedup", 1) != 1 else "")
        + (f", stopped after failure at {r.d_end * 1e6:.2f} um (load below {r.stop_fraction:g} x its peak)"
           if r.stopped_after_failure else ""),
        f"E (eq. 6)        DEM {r.E_eq6 / 1e9:.3f} GPa   static (Hertz supports) "
        f"{r.static_E_eq6 / 1e9:.3f} GPa   DEM/static {r.E_eq6 / r.static_E_eq6:.4f}",
        f"E (moment zone)  DEM {r.E_zone / 1e9:.3f} GPa   static (Hertz supports) "
        f"{r.static_E_zone / 1e9:.3f} GPa   DEM/static {r.E_zone / r.static_E_zone:.4f}",
    ]
    if r.failed and r.static_strength is not None:
        lines.append(
            f"flexural strength DEM {r.strength / 1e6:.2f} MPa (peak {r.F_max * 1e3:.2f} mN at "
            f"{r.d_at_peak * 1e6:.2f} um)   static {r.static_strength / 1e6:.2f} MPa (peak "
            f"{r.static_F_max * 1e3:.2f} mN at {r.static_d_at_peak * 1e6:.2f} um)")
    elif r.failed:
        lines.append(f"flexural strength DEM {r.strength / 1e6:.2f} MPa (peak {r.F_max * 1e3:.2f} "
                     f"mN at {r.d_at_peak * 1e6:.2f} um); static path not run")
    else:
        lines.append(f"NO FAILURE: the load did not drop within {r.travel * 1e6:.2f} um "
                     f"(peak {r.F_max * 1e3:.2f} mN); raise --travel-factor")
    lines.append(f"broken bonds: {r.broken_bonds} at the end of the run; lost bonds (partner atom gone): "
                 + ("not recorded" if r.lost_bonds is None else f"{r.lost_bonds}"))
    lines.append(f"quasi-static: {'yes' if r.quasi_static else 'NO (the figures above are not quasi-static)'} "
                 f"(kinetic energy/work of the rollers {r.kinetic_fraction:.2e}, "
                 f"|dF_lower/dF_upper - 1| {r.force_balance:.2e})")
    if r.broken_before_switch:
        lines.append(f"NO: {r.broken_before_switch} bonds broke before the loading plan's switch to "
                     f"{r.vload * 1e3:g} mm/s, while the rollers moved faster: rerun with a smaller "
                     "--plan-switch, or --speedup 1 (constant speed)")
    lines.append("side-view panels (cumulative broken / lost bonds): " + ", ".join(
        f"{p['broken']} / {'?' if p.get('lost') is None else p['lost']} at {p['F'] * 1e3:.1f} mN"
        for p in r.panels) + " (half the peak, the peak, the end)")
    lines.append(f"wrote {r.load_deflection_png}, {r.side_view_png}, {Path(r.out) / 'result.json'}")
    sec = r.seconds
    setup = f"DEM set-up with its static reference {sec['dem_setup']:.1f} s, " if "dem_setup" in sec else ""
    lines.append(f"wall time {sec['total']:.0f} s (generation {sec['generate']:.1f} s, static "
                 f"strength {sec['static_strength']:.1f} s, {setup}DEM {sec['dem']:.0f} s, static E "
                 f"{sec['static_E']:.1f} s, pictures {sec['pictures']:.1f} s)")
    return lines
