"""The paper's four-point bending study with the DEM: generate the five
samples of inputs/ (62, 64, 65.5, 67, 69 vol% Cu) at a beam scale, bend each
to failure with `bpm bend` (liggghts_bpm.bending) (musen/elastic bonds, rollers at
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

    tools/bpm study --out out/paper_study --scale 0.35 0.5 0.5 \\
        --target-E 5e9 [--target-strength 60e6] [--experiment exp.csv]

Every sample gets an elastic run (modulus, fitted as in tools/bpm analyse over
the same load window); the calibration sample also a run to failure
(strength), every sample with --fail-all (a run to failure takes about four
times as long).
Without targets the study stops after the uncalibrated runs. exp.csv: lines
'vol_percent,E_Pa[,error_Pa]' (plotted in Fig. 4 next to the simulation).

Prediction (predict_compositions): Fast-path prediction of the flexural modulus at the paper's compositions:
generate each sample of inputs/ (liggghts_bpm.generator, flat faces), solve the
quasi-static four-point bending of its bonded network (liggghts_bpm.static
with the DEM's supports: frictionless Hertz rollers; rigid rows clamp a packed
beam and are not offered), optionally calibrate E_b to a target modulus at
the calibration sample (E is nearly proportional to E_b with Hertz rollers:
the calibration is iterated), and plot E versus copper content.

    tools/bpm predict --out out/compositions [--scale S] \
        [--calibrate-to E_target] [--experiment exp.csv]

exp.csv: lines 'vol_percent,E_Pa[,error_Pa]'.

Both take their beam's span and roller positions from the generated beam
(its bending_geometry: Table 1 scaled with the beam) and their defaults from
inputs/ (Table 3 bonds).
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import generator, static
from .bending import BendingOptions
from .inputs import MissingGeometry
from .bending import bend as bend_dem
from .launcher import DEFAULT_EXECUTABLE, default_log, format_eta, no_log
from .model import Beam, Rollers, SolveOptions
from .params import TABLE1, TABLE3, TRAVEL_OVER_SPAN, BeamGeometry, BondParams, load_params, sample_path
from .pictures import make_pictures, snapshots

SAMPLES = ["sample_62.json", "sample_64.json", "sample_65.5.json", "sample_67.json",
           "sample_69.json"]
CALIBRATION = "sample_65.5.json"


def geometry_of(summary, where):
    """The generated beam's bending set-up (its summary's bending_geometry)."""
    g = summary.get("bending_geometry")
    if not g:
        raise MissingGeometry(f"{where}: the beam summary has no bending_geometry "
                              f"(regenerate the beam)")
    return BeamGeometry.from_dict(g, source=where)


class Eta:
    """Elapsed time and ETA over `total` items of work."""

    def __init__(self, total):
        self.total, self.done, self.t0 = total, 0, time.time()

    def step(self, n=1):
        self.done += n

    def __str__(self):
        el = time.time() - self.t0
        eta = el * (self.total - self.done) / self.done if self.done else None
        return f"[{el:6.0f} s, {self.done}/{self.total} done, ETA {format_eta(eta)}]"


# --------------------------------------------------------------------------
# the DEM study

def make_beam(sample, scale, seed, out):
    """Generator beam (flat faces) written to out/beam_<sample>_s<seed>.data
    (+ .json summary); reused when it exists with its bending geometry."""
    params = load_params(sample_path(sample))
    params.setdefault("generator", {})["flat_faces"] = True
    path = out / f"beam_{Path(sample).stem}_s{seed}.data"
    summ = out / f"beam_{Path(sample).stem}_s{seed}.json"
    if not (path.exists() and summ.exists()
            and json.loads(summ.read_text()).get("bending_geometry")):
        res = generator.generate(params, seed=seed, scale=scale)
        generator.write_outputs(res, path, summ)
    return path, json.loads(summ.read_text())


@dataclass
class StudyOptions:
    """The `bpm study` options (see the module doc)."""
    out: str = "out/paper_study"
    scale: list = field(default_factory=lambda: [0.35, 0.5, 0.5])
    seed: int = 1
    bond: BondParams = field(default_factory=lambda: TABLE3)
    deflection: float = TRAVEL_OVER_SPAN
    failure_deflection: float = 0.02
    check_strength: bool = False
    fail_all: bool = False
    target_E: float | None = None
    target_strength: float | None = None
    predict: str = "dem"
    samples: list = field(default_factory=lambda: list(SAMPLES))
    experiment: str | None = None
    anchor: bool = False
    np: int = 2
    quiet: bool = False
    executable: str = str(DEFAULT_EXECUTABLE)     # the LIGGGHTS driver of every run


def bend(data, out, bond, geometry, deflection, o: StudyOptions, dumps=0):
    """One DEM bending run of `data` with the study o's ranks, anchor and driver (reused when done before
    with the same options, whichever driver ran it); returns its analysis."""
    opts = BendingOptions(data=str(data), out=str(out), geometry=geometry, bond=bond,
                          deflection=deflection, np=o.np, dumps=dumps, anchor=o.anchor,
                          quiet=True, executable=str(o.executable))
    key = {k: v for k, v in asdict(opts).items() if k not in ("quiet", "executable")}
    key = json.loads(json.dumps(key, default=str))
    sig = Path(out) / "study_args.json"
    if (Path(out) / "result.json").exists() and sig.exists() and \
            json.loads(sig.read_text()) == key:
        return json.loads((Path(out) / "result.json").read_text())     # done before
    t0 = time.time()
    res = bend_dem(opts)
    res["wall_seconds"] = time.time() - t0
    if dumps:
        pictures(out)
    (Path(out) / "result.json").write_text(json.dumps(res, indent=2))
    sig.write_text(json.dumps(key))
    return res


def pictures(run_dir):
    """Fig. 3-like side view (bonds coloured by normal force) and VTK files."""
    if snapshots(run_dir):
        make_pictures(run_dir)


def calibrated_bond(bond, res, target_E, target_strength):
    """E_b* = E_b E_target/E_sim, sigma* = sigma S_target/S_sim (linear
    scaling; sigma_n and sigma_t scale together)."""
    E_new = bond.E_b * target_E / res["E_beam"]
    factor = 1.0
    if target_strength is not None:
        if not res.get("strength"):
            raise ValueError("calibration: the uncalibrated run did not fail, so the "
                             "strength cannot be calibrated (raise --deflection)")
        # the failure load at fixed sigma barely depends on E_b; at fixed E_b
        # it is proportional to sigma
        factor = target_strength / res["strength"]
    return bond.replace(E_b=E_new, sigma_n=bond.sigma_n * factor, sigma_t=bond.sigma_t * factor)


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


def paper_study(o: StudyOptions, log=None):
    """Generate, bend, calibrate and predict (module doc); writes
    study.json and modulus_strength_vs_copper.png in o.out and returns the
    summary. log: progress messages (default: stderr unless o.quiet)."""
    log = log or default_log(o.quiet)
    out = Path(o.out)
    out.mkdir(parents=True, exist_ok=True)
    scale = o.scale if len(o.scale) == 3 else o.scale[0]
    bond = o.bond
    rows = []
    runs = len(o.samples) + (1 if o.failure_deflection > 0 else 0) \
        + (len(o.samples) - 1) * (o.fail_all and o.failure_deflection > 0)
    eta = Eta(runs + (len(o.samples) + (o.check_strength) if o.target_E else 0))
    span = None
    for s in o.samples:
        data, summ = make_beam(s, scale, o.seed, out)
        geo = geometry_of(summ, str(data))
        span = geo.support_span
        name = Path(s).stem
        log(f"{eta} {name}: {summ['particles']} particles, "
            f"{summ['bonds']} bonds, phi {summ['copper_vol_fraction']:.4f}: bending "
            f"(uncalibrated) to {o.deflection * span * 1e6:.1f} um ...")
        res = bend(data, out / f"{name}_uncal", bond, geo, o.deflection * span, o)
        eta.step()
        row = dict(sample=s, copper_vol_percent=100 * summ["copper_vol_fraction"],
                   particles=summ["particles"], bonds=summ["bonds"], data=str(data),
                   span=span, uncalibrated=res)
        log(f"    E = {res['E_beam'] / 1e9:.3f} GPa (static Hertz {res['static_E_load'] / 1e9:.3f}),"
            f" quasi-static {res['quasi_static']}, {res['wall_seconds']:.0f} s")
        if o.failure_deflection > 0 and (s == CALIBRATION or o.fail_all):
            log(f"{eta}     ... and to failure ({o.failure_deflection * span * 1e6:.1f} um)")
            f = bend(data, out / f"{name}_fail", bond, geo, o.failure_deflection * span, o,
                     dumps=3)
            eta.step()
            row["failure"] = f
            res["strength"] = f.get("strength")
            res["F_max"] = f.get("F_max")
            log(f"    strength {f['strength'] / 1e6 if f.get('strength') else float('nan'):.1f} MPa"
                f" (F_max {f['F_max'] * 1e3:.2f} mN), {f['wall_seconds']:.0f} s")
        rows.append(row)
    summary = dict(scale=o.scale, seed=o.seed, span=span, vload=TABLE1.upper_roller_velocity,
                   bond=list(bond.coeff()),
                   deflection_fraction=o.deflection, rows=rows)
    cal = next((r for r in rows if r["sample"] == CALIBRATION), None)
    if o.target_E and cal:
        bond_cal = calibrated_bond(bond, cal["uncalibrated"], o.target_E, o.target_strength)
        cal_geo = geometry_of(json.loads(Path(cal["data"]).with_suffix(".json").read_text()),
                              cal["data"])
        summary["calibrated_bond"] = list(bond_cal.coeff())
        log(f"{eta} calibrated: E_b {bond_cal.E_b / 1e9:.3f} GPa, sigma_n {bond_cal.sigma_n / 1e6:.1f} "
            f"MPa, sigma_t {bond_cal.sigma_t / 1e6:.1f} MPa; checking at 65.5 % ...")
        chk = bend(cal["data"], out / "sample_65.5_cal", bond_cal, cal_geo,
                   o.deflection * cal["span"], o)
        eta.step()
        if o.check_strength:
            f = bend(cal["data"], out / "sample_65.5_cal_fail", bond_cal, cal_geo,
                     o.failure_deflection * cal["span"], o, dumps=3)
            eta.step()
            chk["strength"] = f.get("strength")
        cal["calibrated"] = chk
        summary["calibration_residual"] = dict(
            E=chk["E_beam"] / o.target_E - 1,
            strength=(chk["strength"] / o.target_strength - 1)
            if o.target_strength and chk.get("strength") else None)
        if not chk.get("strength") and o.target_strength:
            chk["strength"] = cal["uncalibrated"]["strength"] * bond_cal.sigma_n / bond.sigma_n
            chk["strength_scaled_from_uncalibrated"] = True
        log(f"    E = {chk['E_beam'] / 1e9:.3f} GPa (target {o.target_E / 1e9:.3f}), strength "
            f"{chk['strength'] / 1e6 if chk.get('strength') else float('nan'):.1f} MPa")
        for r in rows:
            if r is cal:
                continue
            if o.predict == "dem":
                geo = geometry_of(json.loads(Path(r["data"]).with_suffix(".json").read_text()),
                                  r["data"])
                log(f"{eta} {Path(r['sample']).stem}: calibrated run ...")
                r["calibrated"] = bend(r["data"], out / f"{Path(r['sample']).stem}_cal", bond_cal,
                                       geo, (o.failure_deflection if o.fail_all else
                                             o.deflection) * r["span"], o)
                eta.step()
            else:
                u = r["uncalibrated"]
                r["calibrated"] = dict(
                    E_beam=u["E_beam"] * bond_cal.E_b / bond.E_b,
                    strength=u["strength"] * bond_cal.sigma_n / bond.sigma_n
                    if u.get("strength") else None,
                    scaled_from_uncalibrated=True)
    (out / "study.json").write_text(json.dumps(summary, indent=2, default=float))
    exp = np.loadtxt(o.experiment, delimiter=",", ndmin=2) if o.experiment else None
    title = (f"four-point bending, beam scale {o.scale}, span {span * 1e3:.2f} mm, 10 mm/s, "
             f"seed {o.seed}")
    plot_study(out / "modulus_strength_vs_copper.png", rows, exp, title,
               dict(target_E=o.target_E, target_strength=o.target_strength))
    summary["files"] = [str(out / "study.json"), str(out / "modulus_strength_vs_copper.png")]
    summary["seconds"] = time.time() - eta.t0
    return summary


def study_table(summary):
    """The study's table (text lines)."""
    lines = [" vol% Cu  particles  E uncal (GPa)  E static  strength (MPa)  E cal (GPa)  strength cal"]
    fmt = lambda v, k: f"{v / k:.3f}" if v else "  -  "  # noqa: E731
    for r in summary["rows"]:
        u, c = r["uncalibrated"], r.get("calibrated") or {}
        lines.append(f"  {r['copper_vol_percent']:6.2f}  {r['particles']:9d}  {fmt(u['E_beam'], 1e9):>12}"
                     f"  {fmt(u.get('static_E_load'), 1e9):>8}  {fmt(u.get('strength'), 1e6):>13}"
                     f"  {fmt(c.get('E_beam'), 1e9):>11}  {fmt(c.get('strength'), 1e6):>12}")
    return lines


# --------------------------------------------------------------------------
# the static fast-path prediction

def beam(sample, scale, seed, flat=True):
    params = load_params(sample_path(sample))
    if flat:
        params.setdefault("generator", {})["flat_faces"] = True
    t0 = time.time()
    g = generator.generate(params, seed, scale)
    g["seconds"] = time.time() - t0
    return g


def solve(g, bond: BondParams, span=None, supports="hertz"):
    """Static 4PB of a generated beam g with the bond law `bond`; span, roller centre and load points
    from its bending_geometry unless span is given."""
    center = load_offset = None
    if span is None:
        geo = geometry_of(g["summary"], g["summary"].get("name") or "beam")
        span, center, load_offset = geo.support_span, geo.center, geo.load_offset
    return static.four_point_bending(Beam(g["positions"], g["radii"], g["bonds"]), bond,
                                     Rollers(span, center, load_offset), supports=supports)


def predict(sample, scale, seed, bond: BondParams, span=None, supports="hertz", g=None):
    """The static E of `sample` generated at `scale` with `seed` (or the beam g), as one row of a study."""
    g = g or beam(sample, scale, seed)
    res = solve(g, bond, span, supports)
    return dict(sample=sample, copper_vol_percent=100 * g["summary"]["copper_vol_fraction"],
                particles=len(g["radii"]), bonds=len(g["bonds"]), E_load=res["E_load"],
                E_mid=res["E_mid"], E_zone=res["E_zone"], span=res["span"],
                seconds_generate=g["seconds"], seconds_solve=res["seconds"], supports=supports)


@dataclass
class PredictOptions:
    """The `bpm predict` options."""
    out: str = "out/compositions"
    scale: float = 1.0
    seed: int = 1
    bond: BondParams = field(default_factory=lambda: TABLE3)
    calibrate_to: float | None = None
    supports: str = "hertz"
    experiment: str | None = None
    samples: list = field(default_factory=lambda: list(SAMPLES))
    quiet: bool = False


def predict_compositions(o: PredictOptions, log=None):
    """Generate every sample, optionally calibrate E_b at the calibration
    sample, solve each; writes compositions.json and modulus_vs_copper.png."""
    from .pictures import modulus_vs_copper
    log = log or default_log(o.quiet)
    out = Path(o.out)
    out.mkdir(parents=True, exist_ok=True)
    bond = o.bond
    eta = Eta(2 * len(o.samples))
    beams = {}
    for s in o.samples:
        log(f"{eta} generating {s} at scale {o.scale} ...")
        beams[s] = beam(s, o.scale, o.seed)
        eta.step()
    if o.calibrate_to:
        if CALIBRATION not in beams:
            raise ValueError(f"--calibrate-to needs the calibration sample {CALIBRATION}")
        # secant on E(E_b) at the calibration sample (exactly linear with rigid
        # rows; the Hertz rollers' compliance does not scale with E_b)
        g = beams[CALIBRATION]
        E_sim = solve(g, bond, None, o.supports)["E_load"]
        for _ in range(6):
            if abs(E_sim / o.calibrate_to - 1) < 1e-3:
                break
            bond = bond.replace(E_b=bond.E_b * o.calibrate_to / E_sim)
            E_sim = solve(g, bond, None, o.supports)["E_load"]
            log(f"    calibration: E_b {bond.E_b / 1e9:.4f} GPa -> E {E_sim / 1e9:.4f} GPa")
    rows = []
    for s in o.samples:
        log(f"{eta} solving {s} ({o.supports} supports) ...")
        rows.append(predict(s, o.scale, o.seed, bond, None, o.supports, beams[s]))
        eta.step()
    summary = dict(E_b=bond.E_b, nu_b=bond.nu_b, D_b=bond.D_b, scale=o.scale, seed=o.seed,
                   span=rows[0]["span"] if rows else None,
                   calibrated_to=o.calibrate_to, samples=rows)
    (out / "compositions.json").write_text(json.dumps(summary, indent=2))
    exp = np.loadtxt(o.experiment, delimiter=",", ndmin=2) if o.experiment else None
    modulus_vs_copper(out / "modulus_vs_copper.png",
                      [(r["copper_vol_percent"], r["E_load"]) for r in rows], exp,
                      label=f"static solver ({o.supports} supports), musen/elastic bonds "
                            f"(E_b {bond.E_b / 1e9:.2f} GPa)")
    summary["plot"] = str(out / "modulus_vs_copper.png")
    return summary


def predict_table(summary):
    lines = [f"E_b = {summary['E_b'] / 1e9:.3f} GPa"
             f"{' (calibrated)' if summary['calibrated_to'] else ''}, scale {summary['scale']}",
             " vol% Cu  particles   bonds   E eq.6 (GPa)  E midspan  E moment zone   gen s  solve s"]
    for r in summary["samples"]:
        lines.append(f"  {r['copper_vol_percent']:6.2f}  {r['particles']:9d} {r['bonds']:7d}"
                     f"   {r['E_load'] / 1e9:11.3f}  {r['E_mid'] / 1e9:9.3f}  {r['E_zone'] / 1e9:13.3f}"
                     f"  {r['seconds_generate']:6.1f}  {r['seconds_solve']:7.1f}")
    return lines


# --------------------------------------------------------------------------
# collecting a campaign of finished runs (examples/cluster: composition x seed)

def find_runs(root):
    """Run directories under root holding a run.json (paper decks and
    `bpm bend`), sorted; e.g. root/sample_65.5/seed2/."""
    return sorted(p.parent for p in Path(root).glob("**/run.json"))


def static_of_run(run_dir, info):
    """The static fast path (Hertz rollers) on a run's beam with the run's own
    rollers and bond coefficients: E by eq. (6), midspan, moment zone."""
    from .io import read_data
    v = info["vars"]
    data = Path(v["data"])
    dat = read_data(data if data.is_absolute() else Path(run_dir) / data)
    span = v["xl2"] - v["xl1"]
    center = 0.5 * (v["xl1"] + v["xl2"])
    nominal = ((info["b_nominal"], info["h_nominal"])
               if info.get("b_nominal") and info.get("h_nominal") else None)
    bond = TABLE3.replace(E_b=v["Eb"], nu_b=v["nub"], D_b=v["Db"])
    res = static.four_point_bending(Beam.from_data(dat), bond,
                                    Rollers(span, center, 0.5 * (v["xu2"] - v["xu1"]), v["rroller"]),
                                    options=SolveOptions(nominal=nominal))
    return dict(E_load=res["E_load"], E_mid=res["E_mid"], E_zone=res["E_zone"], source="static path re-solved")


def static_of_fourpoint(run_dir, particles=None):
    """The static path's figures that `bpm fourpoint` solved on the same beam (OUT/result.json beside its DEM run
    OUT/dem): E by eq. (6), moment zone, and the strength of the sequentially linear analysis, taken from the
    analysis' own record OUT/static_strength.json where there is one (a re-solve replaces it there); None
    elsewhere."""
    res = Path(run_dir).parent / "result.json"
    if not res.exists():
        return None
    try:
        r = json.loads(res.read_text())
    except (OSError, ValueError):       # unreadable or half written: no static figures from it
        return None
    if r.get("static_E_eq6") is None or (particles is not None and r.get("particles") != particles):
        return None
    out = dict(E_load=r["static_E_eq6"], E_zone=r.get("static_E_zone"), strength=r.get("static_strength"),
               F_max=r.get("static_F_max"), source="bpm fourpoint result.json", file=str(res))
    seq = res.parent / "static_strength.json"      # the static path's own record (strength.break_sequence)
    if seq.exists():
        try:
            s = json.loads(seq.read_text())
            out.update(strength=s["strength"], F_max=s["F_max"], strength_file=str(seq))
        except (OSError, ValueError, KeyError):
            pass
    return out


def mean_std(values):
    """Mean and sample standard deviation (ddof 1; 0 for one value), or None."""
    v = np.asarray([x for x in values if x is not None], float)
    if len(v) == 0:
        return None
    return dict(mean=float(v.mean()), std=float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                n=int(len(v)))


def run_composition(run_dir):
    """The composition of a `bpm bend` run whose run.json does not give it: the beam summary beside the run
    (`bpm fourpoint` writes OUT/beam.json and runs in OUT/dem) or the generator's data file there."""
    from .bending import beam_composition
    d = Path(run_dir)
    for summary, data in ((d / "beam.json", d / "beam.data"), (d.parent / "beam.json", d.parent / "beam.data")):
        c = beam_composition(data, summary)
        if c:
            return c
    return {}


@dataclass(frozen=True)
class CollectOptions:
    """What collect_runs does with the runs: the calibration targets (E, strength; None: none), the
    experiment's CSV for the plot, re-solving the static E of the runs without one (with_static), only
    quasi-static runs in the means, the plot title's description of the runs (label)."""
    target_E: float | None = None
    target_strength: float | None = None
    experiment: str | None = None
    with_static: bool = False
    quasi_static_only: bool = False
    label: str | None = None


def collect_runs(root, out=None, options: CollectOptions | None = None, log=None):
    """Analyse every finished run under root (liggghts_bpm.bending.analyse),
    group them by copper fraction and give E (eq. 6), the moment-zone E and
    the flexural strength as mean +- standard deviation over the seeds; with
    targets, calibrate at the calibration composition (65.5 vol%) as the
    paper did, by the model's linear scaling (E proportional to E_b,
    strength to sigma at fixed geometry: calibrated_bond) applied to every
    composition's runs. A run directory without a curve (a failed or
    unfinished task) is listed under 'incomplete'; a run that fails the
    quasi-static check is named in the table, and with quasi_static_only left
    out of the means. A `bpm fourpoint` run (OUT/result.json beside OUT/dem)
    brings its static path's E and strength (static_of_fourpoint); with_static
    re-solves the static E of the other runs (static_of_run: its own travel and
    fit, so a figure of another definition: each run's static 'source' says
    which). label: the plot title's description of the runs (default "N runs
    under ROOT"). Writes campaign.json and
    the Fig. 4-like modulus_strength_vs_copper.png (error bars) in out."""
    o = options or CollectOptions()
    target_E, target_strength, experiment, label = o.target_E, o.target_strength, o.experiment, o.label
    with_static, quasi_static_only = o.with_static, o.quasi_static_only
    from .bending import analyse_dir
    log = log or no_log
    out = Path(out or Path(root) / "study")
    out.mkdir(parents=True, exist_ok=True)
    runs, incomplete = [], []
    for d in find_runs(root):
        if d.resolve() == out.resolve():
            continue
        info = json.loads((d / "run.json").read_text())
        if not (d / "curve.txt").exists():
            incomplete.append(dict(dir=str(d), reason="no curve.txt"))
            continue
        try:
            res = analyse_dir(d, plot=True)
        except Exception as e:      # a run stopped early: too few curve points to fit
            incomplete.append(dict(dir=str(d), reason=f"analysis failed: {e}"))
            continue
        if "copper_vol_fraction" not in info:      # a bpm bend run made before run.json carried it
            info.update(run_composition(d))
        if "copper_vol_fraction" not in info:
            incomplete.append(dict(dir=str(d), reason="no copper fraction: run.json has none and no beam summary "
                                                      "(beam.json) or generator data file says it"))
            continue
        row = dict(dir=str(d), name=info.get("name"),
                   # to 0.1 vol%: a generated beam's own fraction (65.498 % of a 65.5 % sample) groups with
                   # its sample's other seeds and is found as the calibration composition
                   copper_vol_percent=round(100 * float(info["copper_vol_fraction"]), 1),
                   particles=res["particles"], E_beam=res["E_beam"], E_zone=res["E_zone"],
                   strength=res["strength"], failed=res["failed"], F_max=res["F_max"],
                   quasi_static=res["quasi_static"], broken_bonds=res["broken_bonds"],
                   lost_bonds=res.get("lost_bonds"),
                   linear_range_found=bool(res.get("linear_range_found", True)),
                   E_b=info["vars"]["Eb"], sigma=info["vars"]["sigma"])
        if not row["linear_range_found"]:     # no modulus at all: never in the E means
            row["E_beam"] = row["E_zone"] = None
        row["static"] = static_of_fourpoint(d, res["particles"])
        if with_static and row["static"] is None:
            log(f"  static path on {d} ...")
            row["static"] = static_of_run(d, info)
        runs.append(row)
        log(f"  {d}: E {res['E_beam'] / 1e9:.3f} GPa, strength "
            f"{res['strength'] / 1e6 if res['strength'] else float('nan'):.1f} MPa")
    if not runs:
        raise ValueError(f"no finished run (run.json + curve.txt) under {root}")
    used = [r for r in runs if r["quasi_static"] or not quasi_static_only]
    if not used:
        raise ValueError(f"no quasi-static run under {root} (of {len(runs)} finished)")
    rows = composition_rows(used)
    summary = dict(root=str(root), runs=runs, incomplete=incomplete, compositions=rows,
                   quasi_static_only=quasi_static_only)
    cal = next((r for r in rows if abs(r["copper_vol_percent"] - 65.5) < 1e-6), None)
    if target_E:
        if cal is None:
            raise ValueError("calibration needs runs at 65.5 vol% Cu (found: "
                             + ", ".join(f"{r['copper_vol_percent']:g}" for r in rows) + " vol%)")
        if not cal["E_beam"]:
            raise ValueError("no run at 65.5 vol% determined a modulus (no linear range): E_b cannot be "
                             "calibrated")
        fE = target_E / cal["E_beam"]["mean"]
        fS = 1.0
        if target_strength:
            if not cal["strength"]:
                raise ValueError("no run at 65.5 vol% failed, so the strength "
                                 "cannot be calibrated (run the tasks further)")
            fS = target_strength / cal["strength"]["mean"]
        E_b, sigma = runs[0]["E_b"], runs[0]["sigma"]
        summary["calibration"] = dict(
            target_E=target_E, target_strength=target_strength, E_b=E_b * fE,
            sigma=sigma * fS, factor_E=fE, factor_strength=fS,
            method="linear scaling of the uncalibrated runs (E ~ E_b, strength ~ sigma)")
        for r in rows:
            r["calibrated"] = dict(
                E_beam={k: (v * fE if k != "n" else v) for k, v in r["E_beam"].items()},
                strength=({k: (v * fS if k != "n" else v) for k, v in r["strength"].items()}
                          if r["strength"] else None))
    exp = np.loadtxt(experiment, delimiter=",", ndmin=2) if experiment else None
    plot_campaign(out / "modulus_strength_vs_copper.png", rows, exp,
                  label or f"{len(runs)} runs under {root}", dict(target_E=target_E,
                                                          target_strength=target_strength))
    (out / "campaign.json").write_text(json.dumps(summary, indent=2, default=float))
    summary["files"] = [str(out / "campaign.json"), str(out / "modulus_strength_vs_copper.png")]
    return summary


def composition_rows(runs):
    """The runs (collect_runs' per-run records) grouped by composition: counts, and mean +- sample standard
    deviation of particles, E (eq. 6, moment zone), strength and the static path's E and strength."""
    rows = []
    for c in sorted({r["copper_vol_percent"] for r in runs}):
        mine = [r for r in runs if r["copper_vol_percent"] == c]
        rows.append(dict(copper_vol_percent=c, runs=len(mine),
                         quasi_static=sum(r["quasi_static"] for r in mine),
                         failed=sum(r["failed"] for r in mine),
                         particles=mean_std([r["particles"] for r in mine]),
                         E_beam=mean_std([r["E_beam"] for r in mine]),
                         E_zone=mean_std([r["E_zone"] for r in mine]),
                         strength=mean_std([r["strength"] for r in mine]),
                         static_E_load=mean_std([r["static"]["E_load"] for r in mine
                                                 if r.get("static")]),
                         static_strength=mean_std([r["static"].get("strength") for r in mine
                                                   if r.get("static")]),
                         static_sources=sorted({r["static"]["source"] for r in mine if r.get("static")})))
    return rows


def plot_campaign(path, rows, experiment, title, targets=None):
    """Fig. 4-like: E and strength vs copper content, mean +- std over seeds."""
    targets = targets or {}
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    x = [r["copper_vol_percent"] for r in rows]
    series = [(lambda r: r, "DEM, Table 3 bonds (uncalibrated)", "o", 0.0)]
    if rows and rows[0].get("calibrated"):
        series.append((lambda r: r["calibrated"], "DEM, calibrated at 65.5 vol% (scaled)", "s",
                       0.12))
    for get, label, marker, dx in series:
        for ax, key, unit in ((ax1, "E_beam", 1e9), (ax2, "strength", 1e6)):
            pts = [(xi + dx, get(r)[key]) for xi, r in zip(x, rows) if get(r).get(key)]
            if pts:
                ax.errorbar([p[0] for p in pts], [p[1]["mean"] / unit for p in pts],
                            yerr=[p[1]["std"] / unit for p in pts], fmt=marker + "-",
                            capsize=3, label=label)
    for ax, key, unit, label in ((ax1, "static_E_load", 1e9, "static path, same beams and rollers (uncalibrated)"),
                                 (ax2, "static_strength", 1e6,
                                  "static path (sequentially linear), same beams (uncalibrated)")):
        st = [(xi - 0.12, r[key]) for xi, r in zip(x, rows) if r.get(key)]
        if st:
            ax.errorbar([p[0] for p in st], [p[1]["mean"] / unit for p in st],
                        yerr=[p[1]["std"] / unit for p in st], fmt="o", mfc="none", color="gray",
                        capsize=3, label=label)
    for key, ax, unit in (("target_E", ax1, 1e9), ("target_strength", ax2, 1e6)):
        if targets.get(key):
            ax.plot([65.5], [targets[key] / unit], "k*", ms=11, label="calibration target")
    if experiment is not None:
        e = np.atleast_2d(experiment)
        ax1.errorbar(e[:, 0], e[:, 1] / 1e9, yerr=e[:, 2] / 1e9 if e.shape[1] > 2 else None,
                     fmt="k^", capsize=3, label="experiment")
    ax1.set_ylabel("flexural modulus E (GPa), eq. (6)")
    ax2.set_ylabel("flexural strength (MPa)")
    for ax in (ax1, ax2):
        ax.set_xlabel("copper content (vol%)")
        ax.grid(alpha=0.3)
        ax.set_ylim(0, 1.12 * ax.get_ylim()[1])
        ax.set_xlim(61, 70)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(f"four-point bending, mean ± standard deviation over seeds; {title}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def campaign_table(summary):
    """The collected campaign's table (text lines)."""
    def ms(s, unit, nd=3):
        return f"{s['mean'] / unit:.{nd}f} ± {s['std'] / unit:.{nd}f}" if s else "-"
    lines = [" vol% Cu  runs  quasi-static  failed   E eq.6 (GPa)     E zone (GPa)     "
             "strength (MPa)   static E (GPa)   static strength (MPa)"]
    for r in summary["compositions"]:
        lines.append(f"  {r['copper_vol_percent']:6.2f}  {r['runs']:4d}  {r['quasi_static']:12d}  "
                     f"{r['failed']:6d}  {ms(r['E_beam'], 1e9):>15}  {ms(r['E_zone'], 1e9):>15}  "
                     f"{ms(r['strength'], 1e6, 1):>15}  {ms(r['static_E_load'], 1e9):>15}  "
                     f"{ms(r.get('static_strength'), 1e6, 1):>15}")
    cal = summary.get("calibration")
    if cal:
        lines.append(f"calibrated at 65.5 vol% ({cal['method']}): E_b {cal['E_b'] / 1e9:.3f} GPa, "
                     f"sigma {cal['sigma'] / 1e6:.1f} MPa")
        for r in summary["compositions"]:
            c = r["calibrated"]
            lines.append(f"  {r['copper_vol_percent']:6.2f}  E {ms(c['E_beam'], 1e9)} GPa, "
                         f"strength {ms(c['strength'], 1e6, 1)} MPa")
    for r in summary["runs"]:
        if not r.get("linear_range_found", True):
            lines.append(f"E NOT DETERMINED {r['dir']}: no linear range in its load-deflection curve "
                         "(left out of the E means)")
        elif not r["quasi_static"]:
            lines.append(f"NOT QUASI-STATIC {r['dir']}: E {r['E_beam'] / 1e9:.3f} GPa is no modulus "
                         + ("(left out of the means)" if summary.get("quasi_static_only")
                            else "(in the means; --quasi-static-only leaves it out)"))
    for i in summary["incomplete"]:
        lines.append(f"INCOMPLETE {i['dir']}: {i['reason']}")
    return lines
