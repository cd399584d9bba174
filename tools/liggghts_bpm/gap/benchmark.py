"""Blind benchmark of the gap diagnosis: twins of every effect at its two magnitudes plus no-effect
twins, each diagnosed from its CSV files only; confusion table, right-first share, shrink error.

The benchmark knows the answers because it made the twins; `diagnose` does not see them (it reads EXP.csv and
CAMPAIGN.json from disk, like any user). All twins share one campaign, so the diagnosis's own simulations are
the same for every twin: they are memoised once for the whole benchmark.
"""
from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from . import data, inference, protocol
from .pipeline import DiagnoseOptions, Progress, diagnose_files
from .report import _clean, write_json
from .twin import TwinOptions

NO_EFFECT_SEEDS = (101, 102, 103, 104, 105)
QUICK_NO_EFFECT_SEEDS = (101, 102)
BENCH_CAMPAIGN = {"calibrate": ["E_b", "sigma_b"]}   # the twins give strengths: calibrate their level too
QUICK_CAMPAIGN = BENCH_CAMPAIGN   # --quick: the default three seeds (two gave a false gap on a no-effect twin)
SIGNAL_OVER_BAND = 3.0   # each magnitude's held-out signal >= 3x the scatter band
N_NULL = 400             # no-effect experiments drawn from the baseline for the false-alarm rate
N_NULL_QUICK = 100
CHANCE_DRAWS = 400       # experiments per named identifiable twin drawn from its true effect: the shrink's chance
SHRINK_TOLERANCE = 0.2   # the shrink error the target allows
IDENTIFIABLE_TARGET = 0.9   # the share of identifiable library twins the target wants right


QUICK_IDENTIFIABLE = ("bridges",)   # --quick: an effect whose held-out signal is well above the band (4.6x)
EFFECT_PACKING_GROUPS = (301, 302, 303)   # a draw's effect twins cycle over these packing sets (own scatter each)
PACKING_DRAW_STRIDE = 1000   # draw d takes the groups + (d - 1) x this: every draw its own packings
# every effect twin made four times: one draw of a twin near 3x the band is a coin's toss, and with two draws the
# identifiable twins were 6, so one miss moved their share by 17 points (bench/results_gap.md)
DRAWS = 4


def plan(infos, quick=False, outside=None, pairs=(), draws=DRAWS):
    """[(label, effect or None, magnitude or None, seed, packing seed)]. --quick: the larger magnitude of the
    first identifiable effect and of the first absorbed one, and two no-effect twins. Effect twins draw
    their specimen scatter, level and porosities from their own seed and take their packings from one of
    EFFECT_PACKING_GROUPS in turn, moved by PACKING_DRAW_STRIDE for every later draw (never the diagnosis's; a
    twin drawn again has other packings, so its draws differ by the packings' scatter too); no-effect twins have
    packings of their own.
    outside: {name: magnitudes} of effects that only the twin maker knows (not in `infos`: the library cannot
    name them); pairs: ((effect_a, magnitude_a), (effect_b, magnitude_b)) twins with two library effects at
    once (effect "a+b", magnitude (m_a, m_b)). draws: every effect twin is made this many times, each draw
    with seeds of its own (labels "_d2", "_d3", ...), the later draws after the first so that the first draw's
    seeds do not depend on their number."""
    twins = []
    seed = 200

    def add(label, effect, magnitude, draw=1):
        nonlocal seed
        seed += 1
        group = EFFECT_PACKING_GROUPS[(seed - 201) % len(EFFECT_PACKING_GROUPS)] + PACKING_DRAW_STRIDE * (draw - 1)
        twins.append((label, effect, magnitude, seed, group))

    names = list(infos)
    if quick:
        quick_ident = [n for n in QUICK_IDENTIFIABLE if n in names]
        ident = (quick_ident or [n for n in names if not infos[n].scales_uniformly])[:1]
        absorbed = [n for n in names if infos[n].scales_uniformly][:1]
        for n in ident + absorbed:
            add(f"{n}_{max(infos[n].twin_magnitudes):g}", n, float(max(infos[n].twin_magnitudes)))
        no_seeds = QUICK_NO_EFFECT_SEEDS
    else:
        for draw in range(1, draws + 1):
            tag = "" if draw == 1 else f"_d{draw}"
            for n in names:
                for mag in infos[n].twin_magnitudes:
                    add(f"{n}_{mag:g}{tag}", n, float(mag), draw)
            for n, mags in (outside or {}).items():
                for mag in mags:
                    add(f"{n}_{mag:g}{tag}", n, float(mag), draw)
            for (a, ma), (b, mb) in pairs:
                add(f"{a}_{ma:g}+{b}_{mb:g}{tag}", f"{a}+{b}", (float(ma), float(mb)), draw)
        no_seeds = NO_EFFECT_SEEDS
    twins += [(f"none_seed{s}", None, None, s, s) for s in no_seeds]
    return twins


def _library_parts(effect, magnitude, infos):
    """[(name, magnitude)] of the library effects in a twin (none for a no-effect or outside-library twin)."""
    if effect is None:
        return []
    if "+" in effect:
        return [(n, float(m)) for n, m in zip(effect.split("+"), magnitude) if n in infos]
    return [(effect, float(magnitude))] if effect in infos else []


def true_gap_after(experiment, spec, tables, cal_rows, effect, magnitude, infos=None):
    """Held-out RMS relative error of E with the TRUE effect(s) at the TRUE magnitude(s) (level recalibrated): the
    gap that is left when the missing physics is exactly right -- the reference for the predicted shrink. A pair
    of library effects: combined as the diagnosis combines them (inference.combine_effects). None for an effect
    outside the library."""
    cal, pred = _split(experiment, cal_rows)
    q = inference.quantities_from_experiment(experiment, spec.calibrate)[0]
    infos = infos if infos is not None else tables.effects
    parts = _library_parts(effect, magnitude, infos)
    if effect is not None and not parts:
        return None
    m0, v0 = inference.Surrogate(tables.baseline.grid, tables.baseline.E)(np.array([0.0]))
    single = [inference.Surrogate(tables.effects[name].grid, tables.effects[name].E)(np.array([mag]))
              for name, mag in parts]
    m, v = single[0] if single else (m0, v0)
    if len(single) == 2:     # as the diagnosis combines a pair
        m, v = inference.combine_effects(*single[0], *single[1], m0, v0, _series_flags(infos, parts))
    return float(inference.rms(inference.relative_error_at(q.y, q.s2, m, v, cal, pred)))


@dataclass(frozen=True, eq=False)
class ChanceDraws:
    """Experiments drawn from a twin's true (single) effect at its true magnitude within the band the diagnosis
    assumes (the twin's specimens' variances s2, the campaign's seed variance v, the twin's level): no model error
    at all. family: the effect's model family; ys {quantity: (n, C)}; before and after_true (n,): each draw's gap
    before and its gap with the true effect at the true magnitude; gap_seen (n,): the diagnosis's gap rule fires
    on the draw (a verdict can name the effect only then)."""
    family: object
    ys: dict
    before: np.ndarray
    after_true: np.ndarray
    gap_seen: np.ndarray

    def shrink_error(self, after):
        """|after - after_true| / (before - after_true) for the draws whose true shrink is positive (as
        the benchmark scores a twin)."""
        shrink = self.before - self.after_true
        ok = shrink > 0
        return np.abs(after[ok] - self.after_true[ok]) / shrink[ok]

    def reported_shrink_error(self):
        """The shrink error of the gap after the diagnosis reports (the parameter fitted to the predicted rows)."""
        return self.shrink_error(inference.rms(self.family.at_fit(self.ys)["E"]))


def chance_draws(experiment, spec, tables, cal_rows, effect, magnitude, n, rng, infos):
    """n ChanceDraws of a twin's library effect at its magnitude (dense-grid refits, as the diagnosis's bootstrap)."""
    cal, pred = _split(experiment, cal_rows)
    C = len(experiment.compositions)
    quantities = inference.quantities_from_experiment(experiment, spec.calibrate)
    if tables.baseline.strength is None:
        quantities = [q for q in quantities if q.name == "E"]
    base, families, shape_max = inference.model_families(tables, quantities, cal, pred, infos)
    testable, _ = inference.testable_effects(families, shape_max, inference.absorbed_effects(tables, infos), C)
    fam = families[effect]
    ys, truth = {}, {}
    for q in fam.verdict_quantities():
        m, v = truth[q.name] = fam.surr[q.name](np.array([float(magnitude)]))
        logk, _, _ = inference.level_and_chi2(q.y, q.s2, m, v, cal, pred, q.level_calibrated)
        ys[q.name] = m[0] + logk[0] + rng.standard_normal((n, C)) * np.sqrt(q.s2 + v[0])
    Eq = next(q for q in quantities if q.name == "E")
    after_true = inference.rms(inference.relative_error_at(ys["E"], Eq.s2, *truth["E"], cal, pred))
    before = inference.rms(base.held_out(ys)[0]["E"][0])
    seen = np.asarray(inference.gap_rule(base, families, testable, ys=ys)["significant"], dtype=bool)
    return ChanceDraws(fam, ys, before, after_true, seen)


def at_least_tail(p, k):
    """P(at least k of independent events with probabilities p occur): the Poisson-binomial tail, by convolution."""
    pmf = np.array([1.0])
    for pi in p:
        pmf = np.convolve(pmf, [1.0 - pi, pi])
    return float(pmf[k:].sum())


def _split(experiment, cal_rows):
    cal = np.array(sorted(cal_rows))
    pred = np.array([i for i in range(len(experiment.compositions)) if i not in set(cal_rows)])
    return cal, pred


def effect_change(tables, effect, magnitude):
    """ln E_effect(magnitude) - ln E_baseline per composition (seed means), and the baseline's seed variance."""
    m0, v0 = inference.Surrogate(tables.baseline.grid, tables.baseline.E)(np.array([0.0]))
    m1, _ = inference.Surrogate(tables.effects[effect].grid, tables.effects[effect].E)(np.array([magnitude]))
    return m1[0] - m0[0], v0[0]


def library_change(tables, parts, infos=None):
    """ln E change per composition of the library effect(s) `parts` [(name, magnitude)], a pair combined as the
    diagnosis combines it (inference.pair_change: a product, or the series law for a compliance)."""
    changes = [effect_change(tables, name, mag)[0] for name, mag in parts]
    if len(changes) == 1:
        return changes[0]
    return inference.pair_change(changes[0], changes[1], _series_flags(infos, parts))


def _series_flags(infos, parts):
    return tuple(inference.in_series(infos, name) for name, _ in parts)


def signal_over_band(experiment, spec, tables, cal_rows, effect, magnitude, log_change=None, infos=None):
    """Largest |held-out change of ln E| the effect makes (after recalibration) over the band sigma. A library
    effect's change comes from the campaign's simulations; an effect outside the library from the twin maker's
    answers (`log_change`: its noise-free change of ln E per composition), else 0."""
    parts = _library_parts(effect, magnitude, tables.effects)
    if parts:
        return change_over_band(experiment, spec, tables, cal_rows, library_change(tables, parts, infos))
    if log_change is not None and effect is not None:
        return change_over_band(experiment, spec, tables, cal_rows, log_change)
    return 0.0


def change_over_band(experiment, spec, tables, cal_rows, log_change):
    """Largest |held-out change of ln E| (per composition, recalibrated at the calibration rows) over the band
    sigma. With the twin maker's noise-free change on the twin's own packings (`effect_log_change`), the signal
    the twin's data hold; with the library's change, the signal the diagnosis's simulations predict for it."""
    cal, pred = _split(experiment, cal_rows)
    sigma = _band_sigma(experiment, spec, tables, cal_rows)
    d = np.asarray(log_change, dtype=float)
    d = d - d[cal].mean()
    return float(np.max(np.abs(d[pred]) / sigma[pred]))


def _band_sigma(experiment, spec, tables, cal_rows):
    """The band of ln E per row that the benchmark's signals are measured against: the band the diagnosis predicts
    a held-out row with (inference.prediction), sigma_h^2 = s2_h + v_h + var ln k -- the row's specimens and seed
    scatter, and the calibrated level's variance var ln k = 1 / sum_cal 1/(s2_c + v_c), which a held-out row
    inherits from the calibration row(s)."""
    q = inference.quantities_from_experiment(experiment, spec.calibrate)[0]
    _, v0 = inference.Surrogate(tables.baseline.grid, tables.baseline.E)(np.array([0.0]))
    cal, _ = _split(experiment, cal_rows)
    var_level = 1.0 / float(np.sum(1.0 / (q.s2[cal] + v0[0][cal])))
    return np.sqrt(q.s2 + v0[0] + var_level)


def _best_mimic(change, tables, names, cal, pred, sigma, n_grid=201):
    """The smallest largest held-out |change of ln E - an effect's change| over the band that one of `names`,
    refitted over its grid, leaves (both recalibrated at `cal`): below SIGNAL_OVER_BAND that effect describes
    `change` within the band. Returns (value, the effect)."""
    m0, _ = inference.Surrogate(tables.baseline.grid, tables.baseline.E)(np.array([0.0]))
    best, who = np.inf, None
    for name in names:
        t = tables.effects[name]
        grid = np.linspace(float(t.grid[0]), float(t.grid[-1]), n_grid)
        m1, _ = inference.Surrogate(t.grid, t.E)(grid)
        res = np.asarray(change)[None, :] - (m1 - m0[0])          # (grid, C)
        res = res - res[:, cal].mean(axis=1, keepdims=True)
        value = float(np.min(np.max(np.abs(res[:, pred]) / sigma[pred], axis=1)))
        if value < best:
            best, who = value, name
    return best, who


def pair_beyond_single(experiment, spec, tables, cal_rows, effect, magnitude, n_grid=201, infos=None):
    """For a twin with two library effects: the largest held-out change of ln E that the pair makes beyond the
    best single effect of the two (either one, refitted over its grid to the pair's change), over the band
    sigma -- as signal_over_band, for what only the pair explains. Below SIGNAL_OVER_BAND a single effect of the
    pair describes the twin's moduli within the band, so the data cannot require the second one. None for any
    other twin."""
    parts = _library_parts(effect, magnitude, tables.effects)
    if len(parts) != 2:
        return None
    cal, pred = _split(experiment, cal_rows)
    sigma = _band_sigma(experiment, spec, tables, cal_rows)
    pair = library_change(tables, parts, infos)
    return _best_mimic(pair, tables, [name for name, _ in parts], cal, pred, sigma, n_grid)[0]


def outside_beyond_library(experiment, spec, tables, cal_rows, effect, log_change, n_grid=201):
    """For a twin of an effect outside the library: what of its noise-free change of ln E (`log_change`, the twin
    maker's answer) no single library effect, refitted over its grid, describes -- the largest held-out residual
    over the band sigma, as pair_beyond_single. Below SIGNAL_OVER_BAND a library effect mimics the outside one
    within the band, so no data at this band can show that the library lacks it. Returns {"value", "mimic"} or
    None for any other twin."""
    if effect is None or effect in tables.effects or "+" in effect or log_change is None:
        return None
    cal, pred = _split(experiment, cal_rows)
    sigma = _band_sigma(experiment, spec, tables, cal_rows)
    value, mimic = _best_mimic(log_change, tables, list(tables.effects), cal, pred, sigma, n_grid)
    return dict(value=value, mimic=mimic)


def level_and_shape(experiment, tables, cal_rows, effect, magnitude, infos=None):
    """How the effect changes ln E: the level shift at the calibration composition(s), which calibration
    removes, and the largest change of shape left at a held-out composition. absorbed = the share of the
    effect's largest raw change of E that calibration takes out."""
    parts = _library_parts(effect, magnitude, tables.effects)
    if not parts:
        return dict(level=None, shape=None, absorbed=None)
    cal, pred = _split(experiment, cal_rows)
    d = library_change(tables, parts, infos)
    level = float(d[cal].mean())
    shape = float(np.max(np.abs(d[pred] - level)))
    raw = float(np.max(np.abs(d[pred])))
    return dict(level=float(np.expm1(level)), shape=shape,
                absorbed=float(max(0.0, 1.0 - shape / raw)) if raw > 0 else None)


NAMING_VERDICTS = ("ambiguous", "partial", "two_effects")


def named_effects(d):
    """Every library effect a verdict puts forward (the candidates of an ambiguous verdict included)."""
    if d["verdict"] in ("none", "unexplained"):
        return []
    if d["verdict"] == "ambiguous":
        return list(d["candidates"])
    return list(d.get("effects") or [d["verdict"]])


def _candidate_row(d, effect):
    """The ranking row of the twin's true (single) effect when an ambiguous verdict has it among its candidates."""
    if d["verdict"] == "ambiguous" and effect in d["candidates"]:
        return next((r for r in d.get("ranking") or [] if r.get("effect") == effect), None)
    return None


def predicted_gap_after(d, effect):
    """The RMS error of E at the held-out compositions that the diagnosis predicts once the twin's true effect is
    added (its parameter fitted): an ambiguous verdict with the true (single) effect among its candidates reports
    each candidate's own (its ranking row), and the shrink is that candidate's; every other verdict, the gap after
    of the model it names."""
    row = _candidate_row(d, effect)
    if row is not None and row.get("rms_E_after") is not None:
        return float(row["rms_E_after"])
    return float(d["gap_after"]["E"]["rms"])


def predicted_true_gap(d, effect):
    """(68 % interval, std) of the gap at the true effect's true magnitude that the diagnosis states: the named
    model's when it is the true effect, the true candidate's own for an ambiguous verdict; (None, None) else."""
    row = _candidate_row(d, effect)
    src = row if row is not None else (d["gap_after"]["E"] if d["effect"] == effect else {})
    return src.get("true_gap_ci68"), src.get("true_gap_std")


def score(twin, d, infos, signal):
    """Right / wrong for one twin, by kind.

    no-effect: right only when the verdict is none.
    absorbed (a library effect that scales every composition alike): right only when the verdict is none with
        the effect listed as absorbed -- calibration takes it out, so any named effect is wrong.
    weak (a library effect whose held-out signal is < 3x the band): right when the verdict is none, unexplained
        or puts the true effect forward; wrong when it names only other effects.
    identifiable library effect: right when the verdict is the effect, or ambiguous with it among the candidates.
    outside (an effect the library does not contain): right when the verdict is unexplained or partial; a
        single effect named confidently (the effect's name as the verdict, or two_effects) is a wrong name.
    outside-weak (an outside effect whose held-out signal is < 3x the band, or that a library effect refitted
        describes within 3x the band: outside_beyond_library): right when the verdict is none, unexplained,
        partial, or ambiguous with the outside trend among its explanations; a confident name is still wrong.
    two-effect (two library effects at once): right when the verdict is two_effects with that pair, or partial
        naming one of them; a single name is incomplete (not right).
    two-effect-weak (two library effects, but one of them alone describes the pair's change of E within 3x the
        band: pair_beyond_single, or the pair's own held-out signal is < 3x the band): right when the verdict
        puts forward either effect of the pair, and where the pair's signal is below the band also when it is
        none or unexplained (as for a weak single effect).
    """
    effect, verdict = twin["effect"], d["verdict"]
    named = named_effects(d)
    absorbed = [a["effect"] for a in d["absorbed"]]
    if effect is None:
        return dict(kind="no-effect", ok=verdict == "none", confident_wrong=bool(named))
    if effect not in infos and "+" not in effect:
        confident = verdict not in ("none", "unexplained", "partial", "ambiguous")
        beyond = twin.get("outside_beyond_library") or {}
        mimicked = beyond.get("value") is not None and beyond["value"] < SIGNAL_OVER_BAND
        if signal < SIGNAL_OVER_BAND or mimicked:
            # the data cannot show that the library lacks it: any verdict that does not name a library effect
            # as the answer is right, an ambiguous one only when it puts the outside trend forward
            ok = verdict in ("none", "unexplained", "partial") or (verdict == "ambiguous"
                                                                   and bool(twin.get("outside_rival_fits")))
            why = (f"held-out signal {signal:.1f} < {SIGNAL_OVER_BAND:g} x band" if signal < SIGNAL_OVER_BAND else
                   f"{beyond['mimic']} refitted describes its change of E within {beyond['value']:.1f} < "
                   f"{SIGNAL_OVER_BAND:g} x band")
            return dict(kind="outside-weak", ok=bool(ok), confident_wrong=bool(confident),
                        why=f"an effect outside the library, {why}: right is none, unexplained, partial, or "
                            "ambiguous with the outside trend among the explanations")
        return dict(kind="outside", ok=verdict in ("unexplained", "partial"), confident_wrong=bool(confident),
                    why="an effect outside the library: right is unexplained or partial")
    if "+" in effect:
        pair = set(effect.split("+"))
        beyond = twin.get("pair_beyond_single")
        faint = signal < SIGNAL_OVER_BAND
        if faint or (beyond is not None and beyond < SIGNAL_OVER_BAND):
            ok = (bool(set(named) & pair) or (verdict == "ambiguous" and bool(set(d["candidates"]) & pair))
                  or (faint and verdict in ("none", "unexplained")))
            why = (f"two effects whose held-out signal {signal:.1f} < {SIGNAL_OVER_BAND:g} x band: right is none, "
                   "unexplained or a verdict that puts forward either effect of the pair" if faint else
                   f"two effects, but one of them alone describes the pair's change of E within {beyond:.1f} < "
                   f"{SIGNAL_OVER_BAND:g} x band: right is a verdict that puts forward either effect of the pair")
            return dict(kind="two-effect-weak", ok=bool(ok), confident_wrong=bool(named and not set(named) & pair),
                        why=why)
        ok = (verdict == "two_effects" and set(named) == pair) or (verdict == "partial" and named[0] in pair)
        return dict(kind="two-effect", ok=bool(ok), confident_wrong=bool(named and not set(named) & pair),
                    incomplete=bool(verdict in pair))
    right = verdict == effect or (verdict == "ambiguous" and effect in d["candidates"])
    if infos[effect].scales_uniformly or twin.get("uniform_on_campaign"):
        ok = verdict == "none" and effect in absorbed
        return dict(kind="absorbed", ok=bool(ok), confident_wrong=bool(named),
                    why="one factor at every composition (calibration absorbs it): right only when the verdict "
                        "is none")
    if signal < SIGNAL_OVER_BAND:
        ab = twin.get("absorbed_share")
        ok = verdict in ("none", "unexplained") or effect in named
        why = (f"held-out signal {signal:.1f} < {SIGNAL_OVER_BAND:g} x band"
               + (f": calibration absorbs {100 * ab:.0f} % of its change of E (level "
                  f"{100 * twin['level_change']:+.0f} %, shape {100 * twin['shape_change']:.1f} %)"
                  if ab is not None else ""))
        return dict(kind="weak", ok=bool(ok), named_right=bool(right), why=why,
                    confident_wrong=bool(named and effect not in named))
    return dict(kind="identifiable", ok=bool(right), strictly_first=verdict == effect,
                confident_wrong=bool(named and effect not in named))


def null_experiments(experiment, spec, tables, infos, cal_rows, n=N_NULL, seed=4242, alpha=inference.ALPHA):
    """The gap rule on `n` experiments without any effect, drawn from the calibrated baseline: at every
    composition the true mean is the simulated seed mean times the level, off by its own seed-mean error
    (N(0, v_i) in ln E: the campaign's packings are one draw), and each of the template's n_i specimens scatters
    about it with the template's CV; mean and standard deviation are then formed as a researcher would, so the
    variance estimate is as uncertain as the template's. Returns the false-alarm count, rate and its
    Clopper-Pearson 95 % interval."""
    rng = np.random.default_rng(seed)
    comps = experiment.compositions
    C = len(comps)
    cal, pred = _split(experiment, cal_rows)
    q0 = inference.quantities_from_experiment(experiment, spec.calibrate)
    m0, v0 = inference.Surrogate(tables.baseline.grid, tables.baseline.E)(np.array([0.0]))
    logk = inference.level_and_chi2(q0[0].y, q0[0].s2, m0, v0, cal, pred)[0][0]
    cv = np.array([c.E_std / c.E for c in comps])
    nspec = np.array([c.n for c in comps])
    fired = 0
    for _ in range(n):
        true = m0[0] + logk + rng.standard_normal(C) * np.sqrt(v0[0])
        new = []
        for i, c in enumerate(comps):
            E = np.exp(true[i] + cv[i] * rng.standard_normal(nspec[i]))
            new.append(dataclasses.replace(c, E=float(E.mean()), E_std=float(E.std(ddof=1)) if nspec[i] > 1
                                           else c.E_std / c.E * float(E.mean()),
                                           strength=None, strength_std=None, curve=None))
        exp_k = dataclasses.replace(experiment, compositions=tuple(new))
        quantities = inference.quantities_from_experiment(exp_k, ("E_b",))
        base, families, shape_max = inference.model_families(tables, quantities, cal, pred, infos)
        testable, _ = inference.testable_effects(families, shape_max, inference.absorbed_effects(tables, infos), C)
        fired += bool(inference.gap_rule(base, families, testable, alpha)["significant"])
    lo, hi = inference.clopper_pearson(fired, n)
    return dict(n=int(n), fired=int(fired), rate=fired / n, ci95=[lo, hi], alpha=alpha,
                consistent=bool(lo <= alpha), quantity="E",
                method="experiments drawn from the calibrated baseline (seed-mean error and specimen scatter of "
                       "the template experiment), the gap rule applied to each")


@dataclass(frozen=True, eq=False)
class BenchmarkOptions:
    """How the benchmark runs: quick (the small campaign and fewer twins), quiet, the simulations' cache folder
    (None: DIR/cache), the simulator, its effects' infos and its twin maker (None: the real ones), the
    campaign (None: the benchmark's own), outside / pairs: twins of effects outside the library and of two
    library effects at once (plan(); None: those the twin maker offers, its OUTSIDE_EFFECTS and PAIR_TWINS
    attributes), n_null: no-effect experiments for the false-alarm rate (None: N_NULL; quick: N_NULL_QUICK),
    processes / scheduler: where the simulations run (workers.Workers: local processes, or a Dask scheduler),
    draws: how many times every effect twin is made (plan())."""
    quick: bool = False
    quiet: bool = False
    cache_dir: object = None
    simulate: Callable | None = None
    infos: dict | None = None
    make_twin: Callable | None = None
    campaign_json: dict | None = None
    outside: dict | None = None
    pairs: tuple | None = None
    n_null: int | None = None
    processes: int = 2
    scheduler: str | None = None
    draws: int = DRAWS


def run_benchmark(out_dir, options: BenchmarkOptions | None = None):
    """Make the twins, diagnose each blind, write DIR/benchmark.json and DIR/benchmark.md."""
    o = options or BenchmarkOptions()
    quick, quiet, cache_dir, simulate, infos, make_twin = o.quick, o.quiet, o.cache_dir, o.simulate, o.infos, \
        o.make_twin
    campaign_json, outside, pairs, n_null, processes, scheduler = o.campaign_json, o.outside, o.pairs, o.n_null, \
        o.processes, o.scheduler
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if simulate is None or infos is None or make_twin is None:
        from . import effects, simulate as sim_mod, twin as twin_mod
        simulate, infos, make_twin = sim_mod.simulate, effects.INFO, twin_mod.make_twin
    simulate = protocol.simulator(simulate)
    outside = getattr(make_twin, "OUTSIDE_EFFECTS", {}) if outside is None else outside
    pairs = getattr(make_twin, "PAIR_TWINS", ()) if pairs is None else pairs
    camp_path = out / "CAMPAIGN.json"
    if campaign_json is None:
        campaign_json = QUICK_CAMPAIGN if quick else BENCH_CAMPAIGN
    camp_path.write_text(json.dumps(campaign_json, indent=2) + "\n")
    spec = data.read_campaign(camp_path)
    campaign = spec.to_simulator()
    cache_dir = cache_dir or str(out / "cache")
    memo = {}
    prog = Progress("benchmark", quiet=quiet)
    twins = plan(infos, quick, outside, pairs, o.draws)
    # the twin maker's workers (an outside simulator's make_twin may not take them)
    results, null_template = [], None
    for k, (label, effect, magnitude, seed, packing_seed) in enumerate(twins, 1):
        t0 = time.perf_counter()
        tdir = out / "twins" / label
        tdir.mkdir(parents=True, exist_ok=True)
        prog.say(f"twin {k}/{len(twins)}: {label} (elapsed {time.perf_counter() - t_start:.0f} s)")
        answers = make_twin(campaign, effect, magnitude, seed, str(tdir / "EXP.csv"), TwinOptions(
            cache_dir=cache_dir, processes=processes, packing_seed=packing_seed, scheduler=scheduler)) or {}
        t_twin = time.perf_counter() - t0
        d = diagnose_files(tdir / "EXP.csv", camp_path, tdir / "diagnosis", DiagnoseOptions(
            simulate=simulate, infos=infos, memo=memo, cache_dir=cache_dir,
            progress=Progress(f"diagnose {label}", quiet=quiet), bonds=False, processes=processes,
            scheduler=scheduler))
        # reference numbers (the benchmark knows the answer; the diagnosis did not)
        experiment, _, cal_rows = data.load_inputs(tdir / "EXP.csv", camp_path)
        tables = inference.collect_tables(experiment, campaign, simulate, infos,
                                          inference.SimulationRuns(memo, cache_dir))
        if effect is None and null_template is None:
            null_template = (experiment, tables, cal_rows)
        signal = signal_over_band(experiment, spec, tables, cal_rows, effect, magnitude,
                                  answers.get("effect_log_change"), infos=infos)
        before = d["gap_before"]["E"]["rms"]
        after_true = true_gap_after(experiment, spec, tables, cal_rows, effect, magnitude, infos)
        shrink_true = None if after_true is None else before - after_true
        after_pred = predicted_gap_after(d, effect)
        shrink_pred = before - after_pred
        row = dict(label=label, effect=effect, magnitude=magnitude, seed=seed, packing_seed=packing_seed,
                   verdict=d["verdict"], effects=d.get("effects", []),
                   chosen=d["effect"], value=d["value"], candidates=d["candidates"],
                   outside_rival_fits=not (d.get("outside_rival") or {}).get("separated", True),
                   absorbed=[a["effect"] for a in d["absorbed"]], gap_p_value=d["tests"]["gap"]["p_value"],
                   adequacy_p=(d.get("adequacy") or {}).get("p_value"),
                   explained_fraction=(d.get("explained") or {}).get("fraction_removed"),
                   gap_before=before, gap_after=d["gap_after"]["E"]["rms"], gap_after_true=after_true,
                   gap_after_of_true_effect=after_pred,
                   gap_after_std=d["gap_after"]["E"].get("std"), gap_after_ci68=d["gap_after"]["E"].get("ci68"),
                   true_gap_ci68=predicted_true_gap(d, effect)[0], true_gap_std=predicted_true_gap(d, effect)[1],
                   shrink_true=shrink_true, shrink_pred=shrink_pred, signal_over_band=signal,
                   seconds_twin=t_twin, seconds_diagnose=time.perf_counter() - t0 - t_twin)
        row["uniform_on_campaign"] = bool(effect in inference.absorbed_effects(tables, infos))
        row["pair_beyond_single"] = pair_beyond_single(experiment, spec, tables, cal_rows, effect, magnitude,
                                                       infos=infos)
        row["outside_beyond_library"] = outside_beyond_library(experiment, spec, tables, cal_rows, effect,
                                                               answers.get("effect_log_change"))
        ls = level_and_shape(experiment, tables, cal_rows, effect, magnitude, infos)
        row.update(level_change=ls["level"], shape_change=ls["shape"], absorbed_share=ls["absorbed"])
        if shrink_true is not None and shrink_true > 0 and named_effects(d):
            row["shrink_error"] = abs(shrink_pred - shrink_true) / shrink_true
        row.update(score(row, d, infos, signal))
        if effect is not None and answers.get("effect_log_change") is not None:
            # the same twin scored by the signal its data hold (the effect's change on the twin's own packings,
            # which differs from the campaign's by the packings' response scatter)
            in_data = change_over_band(experiment, spec, tables, cal_rows, answers["effect_log_change"])
            by_data = score(row, d, infos, in_data)
            row.update(signal_in_data=in_data, kind_by_data=by_data["kind"], ok_by_data=by_data["ok"])
        if row["kind"] == "identifiable" and effect in infos:
            # the same twin with the diagnosis's model exactly right: how often its gap is seen at all, and how
            # often its shrink error is beyond 20 %
            draws = chance_draws(experiment, spec, tables, cal_rows, effect, magnitude, CHANCE_DRAWS,
                                 np.random.default_rng([seed, 20]), infos)
            row["gap_seen_chance"] = float(np.mean(draws.gap_seen))
            if row.get("shrink_error") is not None:
                e = draws.reported_shrink_error()
                row.update(shrink_chance_beyond=float(np.mean(e > SHRINK_TOLERANCE)),
                           shrink_error_quantile=float(np.mean(e <= row["shrink_error"])))
        results.append(row)
        write_json(out / "benchmark.json", _clean(dict(twins=results, partial=True)))
    null = None
    if null_template is not None:
        prog.say("no-effect experiments for the false-alarm rate")
        exp0, tab0, cal0 = null_template
        null = null_experiments(exp0, spec, tab0, infos, cal0,
                                n=n_null if n_null is not None else (N_NULL_QUICK if quick else N_NULL))
    summary = summarise(results, infos)
    summary.update(quick=quick, seconds=time.perf_counter() - t_start, campaign=spec.as_json(),
                   n_twins=len(results), false_alarm=null)
    res = _clean(dict(summary=summary, twins=results))
    write_json(out / "benchmark.json", res)
    write_markdown(res, out / "benchmark.md")
    return res


KINDS = ("identifiable", "outside", "two-effect", "absorbed", "weak", "outside-weak", "two-effect-weak",
         "no-effect")


def summarise(results, infos):
    verdicts = sorted({r["verdict"] for r in results} | {"none", "ambiguous", "unexplained", "partial"})
    truths = list(dict.fromkeys([r["effect"] or "none" for r in results if r["effect"]] + ["none"]))
    confusion = {t: {v: 0 for v in verdicts} for t in truths}
    for r in results:
        confusion[r["effect"] or "none"][r["verdict"]] += 1
    by_kind = {k: [r for r in results if r["kind"] == k] for k in KINDS}
    kinds = {k: dict(n=len(rs), ok=sum(bool(r["ok"]) for r in rs),
                     share=(sum(bool(r["ok"]) for r in rs) / len(rs)) if rs else None,
                     confident_wrong=sum(bool(r.get("confident_wrong")) for r in rs))
             for k, rs in by_kind.items()}
    kinds_by_data = {}
    for r in results:
        k = kinds_by_data.setdefault(r.get("kind_by_data", r["kind"]), dict(n=0, ok=0))
        k["n"] += 1
        k["ok"] += bool(r.get("ok_by_data", r["ok"]))
    shrink_by_data = [r["shrink_error"] for r in results
                      if r.get("kind_by_data") == "identifiable" and r.get("shrink_error") is not None]
    if "identifiable" in kinds_by_data:
        kinds_by_data["identifiable"].update(named=len(shrink_by_data), shrink_within_20pct=sum(
            e <= SHRINK_TOLERANCE for e in shrink_by_data))
    ident = by_kind["identifiable"]
    shrink = [r["shrink_error"] for r in ident if r.get("shrink_error") is not None]
    # the number beyond 20 % against its distribution with an exact model (each twin's chance from its own draws)
    chance = [r for r in ident if r.get("shrink_chance_beyond") is not None]
    p_beyond = [r["shrink_chance_beyond"] for r in chance]
    observed = sum(r["shrink_error"] > SHRINK_TOLERANCE for r in chance)
    # above its own draws' median a twin's error is a coin toss with an exact model; many more than half above
    # means a bias the twins share (one campaign diagnoses them all), which the count's tail does not see
    above = int(sum(r["shrink_error_quantile"] > 0.5 for r in chance))
    by_chance = dict(n=len(chance), observed_beyond=int(observed), expected_beyond=float(sum(p_beyond)),
                     p_all_within=float(np.prod([1.0 - p for p in p_beyond])),
                     p_at_least_observed=at_least_tail(p_beyond, observed),
                     above_median=above, above_median_p=at_least_tail([0.5] * len(chance), above))
    # identifiable twins whose gap the diagnosis did not see (verdict none) against their chance of being seen
    # with an exact model: the share the gap rule's power allows at these signals
    drawn = [r for r in ident if r.get("gap_seen_chance") is not None]
    p_unseen = [1.0 - r["gap_seen_chance"] for r in drawn]
    unseen = sum(r["verdict"] == "none" for r in drawn)
    allowed = int(np.floor((1.0 - IDENTIFIABLE_TARGET) * len(drawn) + 1e-9))   # unseen twins the target allows
    seen_by_chance = dict(n=len(drawn), observed_unseen=int(unseen), expected_unseen=float(sum(p_unseen)),
                          p_at_least_observed=at_least_tail(p_unseen, unseen),
                          p_seen_target=1.0 - at_least_tail(p_unseen, allowed + 1))
    # the shrink errors beyond 20 % against the diagnosis's own uncertainty of its gap after: |after - true
    # after| / std, the std of the gap at the true magnitude where the verdict names the true effect (else the
    # std of the gap after over repeats of the experiment)
    beyond = []
    for r in ident:
        if r.get("shrink_error") is not None and r["shrink_error"] > SHRINK_TOLERANCE:
            miss = abs(r["gap_after_of_true_effect"] - r["gap_after_true"])
            std = r.get("true_gap_std") or r.get("gap_after_std")
            beyond.append(dict(label=r["label"], error=r["shrink_error"], miss=miss, std=std,
                               std_of="true gap" if r.get("true_gap_std") else "repeats",
                               misses_over_std=miss / std if std else None))

    def inside(ci, t):
        return bool(ci and None not in ci and ci[0] <= t <= ci[1])
    # how often the true gap after lies inside the 68 % intervals the diagnosis reports: over repeats of the
    # experiment (every twin with a true gap after), and of the gap at the true magnitude (twins whose verdict
    # names the true effect); near 68 % when the stated uncertainty is right
    covered = [inside(r.get("gap_after_ci68"), r["gap_after_true"]) for r in results
               if r.get("gap_after_true") is not None and r.get("gap_after_ci68")
               and None not in r["gap_after_ci68"]]
    covered_true = [inside(r["true_gap_ci68"], r["gap_after_true"]) for r in results
                    if r.get("gap_after_true") is not None and r.get("true_gap_ci68")]
    targets = dict(identifiable=f">= {IDENTIFIABLE_TARGET:.2f}", outside=">= 0.80 and no confident wrong name",
                   no_effect="all", absorbed="all none", shrink_error="<= 0.20 on every named identifiable twin",
                   false_alarm="95 % interval contains or lies below alpha")
    share = kinds["identifiable"]["share"]
    met = dict(identifiable=share is None or share >= IDENTIFIABLE_TARGET,
               outside=kinds["outside"]["share"] is None or (kinds["outside"]["share"] >= 0.8
                                                             and kinds["outside"]["confident_wrong"] == 0),
               no_effect=kinds["no-effect"]["ok"] == kinds["no-effect"]["n"],
               absorbed=kinds["absorbed"]["ok"] == kinds["absorbed"]["n"],
               shrink_error=all(e <= SHRINK_TOLERANCE for e in shrink))
    return dict(confusion=confusion, verdict_columns=verdicts, kinds=kinds, kinds_by_data=kinds_by_data,
                identifiable=len(ident), right_first=kinds["identifiable"]["ok"],
                right_first_share=kinds["identifiable"]["share"],
                strictly_first=sum(bool(r.get("strictly_first")) for r in ident),
                no_effect=len(by_kind["no-effect"]), none_on_no_effect=kinds["no-effect"]["ok"],
                shrink_errors=shrink, shrink_within_20pct=sum(e <= SHRINK_TOLERANCE for e in shrink),
                median_shrink_error=float(np.median(shrink)) if shrink else None,
                shrink_beyond_20pct=beyond, shrink_by_chance=by_chance, seen_by_chance=seen_by_chance,
                after_coverage68=dict(n=len(covered), inside=int(sum(covered))),
                true_gap_coverage68=dict(n=len(covered_true), inside=int(sum(covered_true))),
                targets=targets, targets_met=met)


def write_markdown(res, path):
    s, twins = res["summary"], res["twins"]
    cols = s["verdict_columns"]
    L = [f"# Gap-diagnosis benchmark{' (--quick)' if s['quick'] else ''}", "",
         f"{s['n_twins']} twins, {s['seconds']:.0f} s. Campaign: `{json.dumps(s['campaign'])}`.", "",
         "## Confusion table (rows: true effect; columns: verdict)", "",
         "| true \\ verdict | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for t, row in s["confusion"].items():
        L.append(f"| **{t}** | " + " | ".join(str(row[c]) if row[c] else "·" for c in cols) + " |")
    L += ["", "## Scores by kind", "", "| kind | twins | right | share | confident wrong name | target | met |",
          "|---|---|---|---|---|---|---|"]
    target_of = {"identifiable": "identifiable", "outside": "outside", "no-effect": "no_effect",
                 "absorbed": "absorbed"}
    for k, v in s["kinds"].items():
        if not v["n"]:
            continue
        t = target_of.get(k)
        L.append(f"| {k} | {v['n']} | {v['ok']} | {100 * v['share']:.0f} % | {v['confident_wrong']} | "
                 f"{s['targets'][t] if t else '–'} | {('yes' if s['targets_met'][t] else '**no**') if t else '–'} |")
    sc = s.get("seen_by_chance")
    if sc and sc["n"]:
        L += ["", f"- identifiable twins whose gap was not seen (verdict none): {sc['observed_unseen']} of {sc['n']}; "
                  f"with the diagnosis's model exactly right ({CHANCE_DRAWS} experiments each, as below) expected "
                  f"{sc['expected_unseen']:.2g}, at least that many P = {sc['p_at_least_observed']:.2g} ("
                  + ("**more than chance**" if sc["p_at_least_observed"] < 0.05 else "within chance")
                  + f"); the gap seen on >= {100 * IDENTIFIABLE_TARGET:.0f} % of them "
                  f"{100 * sc['p_seen_target']:.0f} % likely: the gap rule's "
                  f"power at these signals bounds the identifiable share"]
    kd = (s.get("kinds_by_data") or {}).get("identifiable")
    if kd and kd["n"]:
        L += ["", f"- scored by the signal each twin's data hold (the effect's noise-free change on the twin's own "
                  f"packings, not the campaign's): identifiable twins {kd['n']}, right {kd['ok']} "
                  f"({100 * kd['ok'] / kd['n']:.0f} %), shrink within 20 % on {kd.get('shrink_within_20pct', 0)} of "
                  f"{kd.get('named', 0)} named; the two kinds differ by the effects' response scatter across "
                  "packings (the table's signal/band, in brackets)"]
    L += ["", f"- shrink error |predicted - true| / true on named identifiable twins: {s['shrink_within_20pct']}/"
              f"{len(s['shrink_errors'])} within 20 %"
          + (f", median {100 * s['median_shrink_error']:.0f} %" if s["median_shrink_error"] is not None else "")
          + f" (target: {s['targets']['shrink_error']}; met: {'yes' if s['targets_met']['shrink_error'] else '**no**'})"]
    for b in s.get("shrink_beyond_20pct") or []:
        L.append(f"  - {b['label']}: shrink error {100 * b['error']:.0f} %: its gap after misses the true one by "
                 f"{100 * b['miss']:.1f} points"
                 + (f", {b['misses_over_std']:.2f}× the std the diagnosis reports for "
                    + ("the gap at the true magnitude" if b.get("std_of") == "true gap" else
                       "its gap after over repeats of the experiment")
                    + f" ({100 * b['std']:.1f} points)" if b.get("misses_over_std") is not None else ""))
    bc = s.get("shrink_by_chance")
    if bc and bc["n"]:
        beyond_chance = bc["p_at_least_observed"] < 0.05
        L.append(f"- the same twins with the diagnosis's model exactly right ({CHANCE_DRAWS} experiments each, drawn "
                 f"from the true effect at its true magnitude within the band): beyond 20 % expected "
                 f"{bc['expected_beyond']:.2g} of {bc['n']} (all within: {100 * bc['p_all_within']:.0f} % likely), "
                 f"observed {bc['observed_beyond']} (P(at least that many) = {bc['p_at_least_observed']:.2g}: "
                 + ("**more than chance**: the shrink is worse than the band allows" if beyond_chance else
                    "within chance") + f"); observed errors above the draws' median on {bc['above_median']} of "
                 f"{bc['n']} (half when only chance acts: P(at least that many) = {bc['above_median_p']:.2g}"
                 + (": **more than chance**, a bias the twins share -- the campaign's packing draw, which more "
                    "seeds narrow, or the effects' form" if bc["above_median_p"] < 0.05 else ": within chance")
                 + ")")
    cov, cov_t = s.get("after_coverage68"), s.get("true_gap_coverage68")
    if cov_t and cov_t["n"]:
        L.append(f"- the true gap after inside the diagnosis's 68 % interval of the gap at the true magnitude "
                 f"(verdicts naming the true effect, or with it among their candidates): "
                 f"{cov_t['inside']}/{cov_t['n']} twins "
                 f"({100 * cov_t['inside'] / cov_t['n']:.0f} %; near 68 % when that uncertainty is right)")
    if cov and cov["n"]:
        L.append(f"- the true gap after inside the 68 % interval of the gap after over repeats of the experiment: "
                 f"{cov['inside']}/{cov['n']} twins ({100 * cov['inside'] / cov['n']:.0f} %)")
    fa = s.get("false_alarm")
    if fa:
        L.append(f"- false alarms on {fa['n']} no-effect experiments: {fa['fired']} = {100 * fa['rate']:.2f} % "
                 f"(95 % interval {100 * fa['ci95'][0]:.2f}–{100 * fa['ci95'][1]:.2f} %; alpha "
                 f"{100 * fa['alpha']:g} %: {'consistent' if fa['consistent'] else '**above alpha**'}); "
                 f"{fa['method']}")
    L += ["", "## Twins", "",
          "| twin | kind | verdict | named | fitted | signal/band (in its data) | E level / shape change (absorbed) | "
          "gap before → after (true after) | adequacy p | shrink error | ok | s |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in twins:
        ab = r.get("absorbed_share")
        change = ("–" if ab is None else
                  f"{100 * r['level_change']:+.0f} % / {100 * r['shape_change']:.1f} % ({100 * ab:.0f} %)")
        named = ", ".join(r["candidates"] if r["verdict"] == "ambiguous" else r.get("effects") or []) or "–"
        if r.get("outside_rival_fits"):
            named += " or outside (trend)"
        true_after = "–" if r["gap_after_true"] is None else f"{100 * r['gap_after_true']:.1f} %"
        L.append(f"| {r['label']} | {r['kind']} | {r['verdict']} | {named} | "
                 f"{'–' if not isinstance(r['value'], (int, float)) else format(r['value'], '.3g')} | "
                 f"{r['signal_over_band']:.1f}"
                 + (f" ({r['signal_in_data']:.1f})" if r.get("signal_in_data") is not None else "")
                 + f" | {change} | "
                 f"{100 * r['gap_before']:.1f} % → {100 * r['gap_after']:.1f} % ({true_after}) | "
                 f"{'–' if r.get('adequacy_p') is None else format(r['adequacy_p'], '.2g')} | "
                 f"{'–' if r.get('shrink_error') is None else format(100 * r['shrink_error'], '.0f') + ' %'} | "
                 f"{'yes' if r['ok'] else '**no**'} | {r['seconds_twin'] + r['seconds_diagnose']:.0f} |")
    L += ["", "signal/band: the largest held-out change of ln E the effect makes over the band, from the "
              "campaign's simulations (a library effect; it sets the kind) and, in brackets, from the twin maker's "
              "noise-free change on the twin's own packings (the signal its data hold).",
          "", "true after: held-out RMS error with the true effect(s) at the true magnitude(s) (the floor the "
              "diagnosis can reach; – for an effect outside the library); shrink = gap before − gap after (of the "
              "true effect where an ambiguous verdict lists it among its candidates, each with its own gap after). "
              "E level / shape change: the effect's change of E at the calibration composition (calibration "
              "removes it) and its largest change of ln E left at a held-out composition; absorbed: the share of "
              "its largest raw change of E that calibration takes out. adequacy p: the named model's held-out "
              "chi2 against replicated experiments (the baseline's for none / unexplained).", ""]
    whys = [(r["label"], r["why"]) for r in twins if r.get("why")]
    if whys:
        L += ["Notes on the twins:", ""] + [f"- {label}: {why}" for label, why in whys] + [""]
    Path(path).write_text("\n".join(L))
