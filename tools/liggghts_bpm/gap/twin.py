"""Pseudo-experiments ("twins") for the blind proof of the gap diagnosis.

make_twin runs the full simulator with one effect switched on at a magnitude at the five Table 4 compositions,
on packings the diagnosis never sees (seeds 1000 + 10 seed + j), adds realistic specimen scatter and an arbitrary
overall level, and writes EXP.csv (columns cu_vol_frac,porosity,E_GPa,E_std_GPa,n,curve_file) with one
representative force-deflection curve per composition beside it (deflection_m,force_N: the load-point travel
relative to the supports from a 1 % preload, simulate.bend; compliance included). The files name neither the effect nor the
magnitude; the answers are returned (and written to answers_json when given), never put beside the CSV.

Scatter model (n = 3-5 specimens, CV 3-8 %): each composition has n = 3..5 specimens; specimen j is its
own packing (seed 1000 + 10 seed + j, the same j-th seed at every composition, as the diagnosis's seeds) times a
lognormal specimen factor exp(s z) (machining, density). The twin draws its total CV target c in [0.03, 0.08] and
per composition s = sqrt(max(c^2 - cv_pack^2, 0.01^2)), cv_pack the CV of that composition's packings, so
E_std of a composition is the packing scatter plus the specimen factor, about c in total; the twin's means carry
no deviation outside their E_std. Overall level: every E and force multiplied by a factor drawn log-uniformly in
[0.3, 3] (a real experiment is not on the model's scale).
Porosity: 0.05 at every composition, except for the `pores` effect, where the compositions get the evenly
spaced porosities of [0.02, 0.12] in a random order (pressed composites: 2-12 %; the pores' signal is the porosity
column, ~2.6 x the porosity in E: evenly spaced values keep it above the band whatever the order, where independent
draws could all fall close together).
Strengths (when the simulator gives them: the static sequentially linear path): strength_MPa, strength_std_MPa
from the same specimens (their packings' strengths), a strength specimen factor of log-std in [0.04, 0.10] (a
strength scatters more than a modulus) and a strength level of its own, log-uniform in [0.3, 3].
"""
from __future__ import annotations

import csv
import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import effects as fx
from . import outside
from .data import SETUP_COLUMNS, Setup
from .protocol import SimRequest
from .simulate import simulate_batch

TWIN_COMPOSITIONS = (0.62, 0.64, 0.655, 0.67, 0.69)
PACKINGS = 3
LEVEL_RANGE = (0.3, 3.0)
TOTAL_CV_RANGE = (0.03, 0.08)          # realistic specimen scatter
STRENGTH_SIGMA_RANGE = (0.04, 0.10)
MAX_SPECIMENS = 5
SPARE_PACKINGS = 2
PORE_POROSITY_RANGE = (0.02, 0.12)


def twin_seeds(seed, packings=MAX_SPECIMENS):
    """Packing seeds of a twin's specimens: disjoint from a campaign's small seeds (1, 2, 3 by default)."""
    return [1000 + 10 * int(seed) + k for k in range(packings)]


ROW_PACKING_OFFSET = 500000   # packings of added rows (--rows): other beams than the twin's own rows


@dataclass(frozen=True)
class TwinOptions:
    """How a twin is made: where its answers go besides the return value (answers_json, None: nowhere), its
    compositions, the simulations' cache folder, worker processes or a Dask scheduler, the packings' seed
    (None: the twin's own), and rows (dicts cu_vol_frac, porosity, n, set-up) instead of the compositions."""
    answers_json: str | None = None
    compositions: tuple = TWIN_COMPOSITIONS
    cache_dir: object = None
    processes: int = 2
    packing_seed: int | None = None
    rows: list | None = None
    scheduler: str | None = None


def make_twin(campaign, effect, magnitude, seed, out_csv, options: TwinOptions | None = None):
    """Write a twin EXP.csv (+ curve files) for `effect` (None/"none": no effect) at `magnitude`; returns
    the answers dict (effect, magnitude, level, porosity, noise-free E per composition). seed: the twin's
    scatter, level and porosity draws, and its packings unless options.packing_seed is given (the benchmark
    lets effect twins share packings: the beams are then generated once)."""
    o = options or TwinOptions()
    answers_json, compositions, cache_dir, processes = o.answers_json, o.compositions, o.cache_dir, o.processes
    packing_seed, rows, scheduler = o.packing_seed, o.rows, o.scheduler
    impl = None
    if effect in (None, "none"):
        effect, magnitude = None, None
    elif effect in fx.EFFECTS:
        magnitude = float(magnitude)
    else:
        impl = outside.implementation(effect)
        if impl is None:
            raise ValueError(f"unknown effect {effect!r}; known: {', '.join(fx.EFFECTS)}, the twin-only "
                             f"{', '.join(outside.IMPLEMENTATIONS)}, a pair 'a+b' of library effects, or none")
        magnitude = tuple(float(m) for m in magnitude) if "+" in effect else float(magnitude)
    rng = np.random.default_rng([int(seed), 271828])
    level = float(np.exp(rng.uniform(*np.log(LEVEL_RANGE))))
    cv_target = float(rng.uniform(*TOTAL_CV_RANGE))
    level_s = float(np.exp(rng.uniform(*np.log(LEVEL_RANGE))))
    sigma_s = float(rng.uniform(*STRENGTH_SIGMA_RANGE))
    pseed = seed if packing_seed is None else packing_seed
    if rows is not None:          # more rows of the same twin (same level and scatter), on packings of their own
        pseed = ROW_PACKING_OFFSET + int(pseed)
    seeds = twin_seeds(pseed)
    # the size effect's constant comes from the campaign's seeds: the twin's first PACKINGS ones
    twin_campaign = dataclasses.replace(campaign, seeds=seeds[:PACKINGS])
    out_csv = Path(out_csv)
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    if rows is not None:
        plan = [(float(r["cu_vol_frac"]), float(r["porosity"]), int(r.get("n", 5)), _row_setup(r)) for r in rows]
        if any(not 2 <= n <= MAX_SPECIMENS for *_, n, _ in plan):
            raise ValueError(f"twin rows: n must be 2..{MAX_SPECIMENS} specimens")
    else:
        if effect is not None and "pores" in effect.split("+"):      # the pores' signal is the porosity column
            porosities = rng.permutation(np.round(np.linspace(*PORE_POROSITY_RANGE, len(compositions)), 4))
        else:
            porosities = np.full(len(compositions), 0.05)
        plan = [(cu, float(porosity), int(rng.integers(3, 6)), Setup()) for cu, porosity in zip(compositions,
                                                                                                porosities)]
    # n specimens per composition from the packings in turn; where a packing cannot be loaded by the rollers
    # (simulate raises), the next of SPARE_PACKINGS spare packings takes its place
    spare = twin_seeds(pseed, MAX_SPECIMENS + SPARE_PACKINGS)

    def run(requests, want_curve=False, effect_impl=None):      # simulate_batch runs serially for processes <= 1
        return simulate_batch(requests, twin_campaign, cache_dir=cache_dir, processes=processes, scheduler=scheduler,
                              skip_failures=True, want_curve=want_curve, effect_impl=effect_impl)
    got = [[] for _ in plan]
    tried = [0] * len(plan)
    for _ in range(SPARE_PACKINGS + 1):
        want = [(ci, spare[tried[ci] + k]) for ci, (cu, po, n, _) in enumerate(plan)
                for k in range(n - len(got[ci])) if tried[ci] + k < len(spare)]
        if not want:
            break
        pts = run([SimRequest(plan[ci][0], plan[ci][1], effect, magnitude, sd, plan[ci][3].measurement() or ())
                   for ci, sd in want], want_curve=True, effect_impl=impl)
        for (ci, sd), p in zip(want, pts):
            tried[ci] += 1
            if p is not None:
                got[ci].append(p)
    all_points = []
    for ci, (cu, po, n, _) in enumerate(plan):
        if len(got[ci]) < n:
            raise RuntimeError(f"twin: fewer than {n} packings the rollers can load at {cu:g}")
        all_points += got[ci][:n]
    # the same specimens without the effect: the effect's noise-free change of ln E per row (the benchmark's
    # signal of an effect it cannot simulate on the campaign's packings)
    base_points = all_points if effect is None else run(
        [SimRequest(p.cu_vol_frac, p.porosity, None, None, p.seed, pl[3].measurement() or ())
         for pl, k in zip(plan, np.cumsum([0] + [n for *_, n, _ in plan])[:-1])
         for p in all_points[k:k + pl[2]]])
    rows_out, truth, k0 = [], [], 0
    log_change = []
    for ci, (cu, porosity, n, setup) in enumerate(plan):
        points, k0 = all_points[k0:k0 + n], k0 + n
        log_change.append(float(np.log(np.mean([p.E for p in points]))
                                - np.log(np.mean([p.E for p in base_points[k0 - n:k0]]))))
        # the specimen factor tops the packings' own scatter up to the twin's CV target (a measurement
        # effect such as compliance can hide the packing scatter: its factor is then the whole CV)
        cv_pack = float(np.std([p.E for p in points], ddof=1) / np.mean([p.E for p in points]))
        s_spec = float(np.sqrt(max(cv_target ** 2 - cv_pack ** 2, 0.01 ** 2)))
        factors = np.exp(s_spec * rng.standard_normal(n))
        E_mean = float(np.mean([p.E for p in points]))
        E_spec = np.array([p.E for p in points]) * factors * level
        d, F = points[0].curve
        curve_name = f"{out_csv.stem}_curve_{ci + 1}.csv"
        # the representative specimen: specimen 1's curve (its packing, its specimen factor, the level)
        write_curve(out_csv.parent / curve_name, d, F * (E_spec[0] / points[0].E))
        row = dict(cu_vol_frac=cu, porosity=porosity, E_GPa=E_spec.mean() / 1e9,
                   E_std_GPa=E_spec.std(ddof=1) / 1e9, n=n, curve_file=curve_name, setup=setup)
        t = dict(cu_vol_frac=cu, porosity=porosity, E_model_GPa=E_mean / 1e9, E_true_GPa=E_mean * level / 1e9,
                 specimen_sigma=s_spec, packing_cv=cv_pack)
        if all(p.strength is not None for p in points):
            S_spec = np.array([p.strength for p in points]) * np.exp(sigma_s * rng.standard_normal(n)) * level_s
            row.update(strength_MPa=S_spec.mean() / 1e6, strength_std_MPa=S_spec.std(ddof=1) / 1e6)
            S_mean = float(np.mean([p.strength for p in points]))
            t.update(strength_model_MPa=S_mean / 1e6, strength_true_MPa=S_mean * level_s / 1e6)
        rows_out.append(row)
        truth.append(t)
    out_rows = rows_out
    with_strength = all("strength_MPa" in r for r in out_rows)
    with_setup = any(not r["setup"].is_default for r in out_rows)
    header = ["cu_vol_frac", "porosity", "E_GPa", "E_std_GPa", "n"]
    header += ["strength_MPa", "strength_std_MPa"] if with_strength else []
    header += list(SETUP_COLUMNS) if with_setup else []
    header += ["curve_file"]
    with open(out_csv, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in out_rows:
            line = [f"{r['cu_vol_frac']:.4f}", f"{r['porosity']:.4f}", f"{r['E_GPa']:.6g}",
                    f"{r['E_std_GPa']:.6g}", r["n"]]
            if with_strength:
                line += [f"{r['strength_MPa']:.6g}", f"{r['strength_std_MPa']:.6g}"]
            if with_setup:
                line += [f"{v:.6g}" for v in r["setup"].columns().values()]
            w.writerow(line + [r["curve_file"]])
    answers = dict(effect=effect, magnitude=magnitude, seed=int(seed), level=level,
                   total_cv_target=cv_target, strength_level=level_s if with_strength else None,
                   strength_specimen_sigma=sigma_s if with_strength else None,
                   packing_seeds=seeds, compositions=truth,
                   parameter=None if effect not in fx.INFO else fx.INFO[effect].parameter,
                   identifiable_from_moduli=None if effect not in fx.INFO else not fx.INFO[effect].scales_uniformly,
                   in_library=effect is None or effect in fx.INFO, effect_log_change=log_change)
    # what the benchmark expects: a uniform effect is absorbed by calibration ("none"/"ambiguous"/absorbed)
    answers["identifiable"] = True if effect is None else answers["identifiable_from_moduli"]
    if answers_json:
        Path(answers_json).write_text(json.dumps(answers, indent=2) + "\n")
    return answers


def _row_setup(r):
    """A requested row's test (span_mm, b_mm, h_mm, rate_mm_s; absent: Table 1's)."""
    d = Setup()
    return Setup(span=float(r.get("span_mm", d.span * 1e3)) * 1e-3, b=float(r.get("b_mm", d.b * 1e3)) * 1e-3,
                 h=float(r.get("h_mm", d.h * 1e3)) * 1e-3, rate=float(r.get("rate_mm_s", d.rate * 1e3)) * 1e-3)


make_twin.OUTSIDE_EFFECTS = outside.MAGNITUDES     # what the benchmark adds to the library's twins
make_twin.PAIR_TWINS = outside.PAIRS


def write_curve(path, deflection, force):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["deflection_m", "force_N"])
        for d, f in zip(deflection, force):
            w.writerow([f"{d:.6e}", f"{f:.6e}"])


# the twins shipped in tests/data/gap/ (names that do not reveal the effect; answers in tests/data/gap_answers.json):
# (name, effect, magnitude, seed of the scatter draws, packing seed: the benchmark's packing sets, so that the beams
# are shared with it)
SHIPPED = (("twin_01", "bridges", 2.0, 11, 301), ("twin_02", None, None, 12, 101),
           ("twin_03", "compliance", 1.2e-3, 13, 302), ("twin_04", "contacts", 1.0, 14, 303),
           ("twin_05", "viscoelastic", 1.0, 15, 301), ("twin_06", "pores", 2.0, 16, 302),
           ("twin_07", "coordination", 3.0, 17, 303), ("twin_08", None, None, 18, 102),
           ("twin_09", "size", 10.0, 19, 301))
