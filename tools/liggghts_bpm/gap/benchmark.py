"""Blind benchmark of the gap diagnosis (issue 10): twins of every effect at its two magnitudes plus no-effect
twins, each diagnosed from its CSV files only; confusion table, right-first share, shrink error.

The benchmark knows the answers because it made the twins; `diagnose` does not see them (it reads EXP.csv and
CAMPAIGN.json from disk, like any user). All twins share one campaign, so the diagnosis's own simulations are
the same for every twin: they are memoised once for the whole benchmark.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from . import data, inference
from .cli import Progress, diagnose_files
from .report import _clean, write_json

NO_EFFECT_SEEDS = (101, 102, 103, 104, 105)
QUICK_NO_EFFECT_SEEDS = (101, 102)
BENCH_CAMPAIGN = {"calibrate": ["E_b", "sigma_b"]}   # the twins give strengths: calibrate their level too
QUICK_CAMPAIGN = BENCH_CAMPAIGN   # --quick: the default three seeds (two gave a false gap on a no-effect twin)
SIGNAL_OVER_BAND = 3.0   # issue 10: each magnitude's held-out signal >= 3x the scatter band


QUICK_IDENTIFIABLE = ("bridges",)   # --quick: an effect whose held-out signal is far above the band (11x)
EFFECT_PACKING_GROUPS = (301, 302, 303)   # effect twins cycle over these packing sets (each twin its own scatter)


def plan(infos, quick=False):
    """[(label, effect or None, magnitude or None, seed, packing seed)]. --quick: the larger magnitude of the
    first identifiable effect and of the first absorbed one, and two no-effect twins. Effect twins draw
    their specimen scatter, level and porosities from their own seed and take their packings from one of
    EFFECT_PACKING_GROUPS in turn (never the diagnosis's); no-effect twins have packings of their own."""
    twins = []
    seed = 200
    names = list(infos)
    if quick:
        quick_ident = [n for n in QUICK_IDENTIFIABLE if n in names]
        ident = (quick_ident or [n for n in names if not infos[n].scales_uniformly])[:1]
        absorbed = [n for n in names if infos[n].scales_uniformly][:1]
        for n in ident + absorbed:
            seed += 1
            twins.append((f"{n}_{max(infos[n].twin_magnitudes):g}", n, float(max(infos[n].twin_magnitudes)), seed,
                          EFFECT_PACKING_GROUPS[(seed - 201) % len(EFFECT_PACKING_GROUPS)]))
        no_seeds = QUICK_NO_EFFECT_SEEDS
    else:
        for n in names:
            for mag in infos[n].twin_magnitudes:
                seed += 1
                twins.append((f"{n}_{mag:g}", n, float(mag), seed,
                              EFFECT_PACKING_GROUPS[(seed - 201) % len(EFFECT_PACKING_GROUPS)]))
        no_seeds = NO_EFFECT_SEEDS
    twins += [(f"none_seed{s}", None, None, s, s) for s in no_seeds]
    return twins


def true_gap_after(experiment, spec, tables, cal_rows, effect, magnitude):
    """Held-out RMS relative error of E with the TRUE effect at the TRUE magnitude (level recalibrated): the gap
    that is left when the missing physics is exactly right -- the reference for the predicted shrink."""
    cal, pred = _split(experiment, cal_rows)
    q = inference.quantities_from_experiment(experiment, spec.calibrate)[0]
    if effect is None:
        table = tables.baseline
        m, v = inference.Surrogate(table.grid, table.E)(np.array([0.0]))
    else:
        s = inference.Surrogate(tables.effects[effect].grid, tables.effects[effect].E)
        m, v = s(np.array([magnitude]))
    logk, vk, _ = inference.level_and_chi2(q.y, q.s2, m, v, cal, pred)
    rel = np.exp(m[0, pred] + logk[0] - q.y[pred]) - 1.0
    return float(inference.rms(rel))


def _split(experiment, cal_rows):
    cal = np.array(sorted(cal_rows))
    pred = np.array([i for i in range(len(experiment.compositions)) if i not in set(cal_rows)])
    return cal, pred


def effect_change(tables, effect, magnitude):
    """ln E_effect(magnitude) - ln E_baseline per composition (seed means), and the baseline's seed variance."""
    m0, v0 = inference.Surrogate(tables.baseline.grid, tables.baseline.E)(np.array([0.0]))
    m1, _ = inference.Surrogate(tables.effects[effect].grid, tables.effects[effect].E)(np.array([magnitude]))
    return m1[0] - m0[0], v0[0]


def signal_over_band(experiment, spec, tables, cal_rows, effect, magnitude):
    """Largest |held-out change of ln E| the effect makes (after recalibration) over the band sigma."""
    if effect is None:
        return 0.0
    cal, pred = _split(experiment, cal_rows)
    q = inference.quantities_from_experiment(experiment, spec.calibrate)[0]
    d, v0 = effect_change(tables, effect, magnitude)
    d = d - d[cal].mean()
    sigma = np.sqrt(q.s2 + v0)
    return float(np.max(np.abs(d[pred]) / sigma[pred]))


def level_and_shape(experiment, tables, cal_rows, effect, magnitude):
    """How the effect changes ln E: the level shift at the calibration composition(s), which calibration
    removes, and the largest change of shape left at a held-out composition. absorbed = the share of the
    effect's largest raw change of E that calibration takes out."""
    if effect is None:
        return dict(level=0.0, shape=0.0, absorbed=None)
    cal, pred = _split(experiment, cal_rows)
    d, _ = effect_change(tables, effect, magnitude)
    level = float(d[cal].mean())
    shape = float(np.max(np.abs(d[pred] - level)))
    raw = float(np.max(np.abs(d[pred])))
    return dict(level=float(np.expm1(level)), shape=shape,
                absorbed=float(max(0.0, 1.0 - shape / raw)) if raw > 0 else None)


def score(twin, d, infos, signal):
    """Right / wrong / counts-as for one twin.

    identifiable: not scales_uniformly and held-out signal >= 3x band -> right when the verdict is the true effect,
        or ambiguous with it among the candidates;
    absorbed (scales_uniformly) or weak (signal < 3x band): not counted as misses; fine when the verdict is none,
        ambiguous, the effect listed as absorbed, or the true effect itself; wrong only when another effect is named.
    """
    effect = twin["effect"]
    if effect is None:
        return dict(kind="no-effect", ok=d["verdict"] == "none")
    right = d["verdict"] == effect or (d["verdict"] == "ambiguous" and effect in d["candidates"])
    if infos[effect].scales_uniformly or signal < SIGNAL_OVER_BAND:
        ok = right or d["verdict"] == "none" or effect in [a["effect"] for a in d["absorbed"]]
        ab = twin.get("absorbed_share")
        why = ("scales_uniformly (calibration absorbs it)" if infos[effect].scales_uniformly else
               f"held-out signal {signal:.1f} < {SIGNAL_OVER_BAND:g} x band"
               + (f": calibration absorbs {100 * ab:.0f} % of its change of E (level "
                  f"{100 * twin['level_change']:+.0f} %, shape {100 * twin['shape_change']:.1f} %)"
                  if ab is not None else ""))
        return dict(kind="non-identifiable", ok=bool(ok), named_right=bool(right), why=why)
    return dict(kind="identifiable", ok=bool(right), strictly_first=d["verdict"] == effect)


def run_benchmark(out_dir, quick=False, quiet=False, cache_dir=None, simulate=None, infos=None, make_twin=None,
                  campaign_json=None):
    """Make the twins, diagnose each blind, write DIR/benchmark.json and DIR/benchmark.md."""
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if simulate is None or infos is None or make_twin is None:
        from . import effects, simulate as sim_mod, twin as twin_mod
        simulate, infos, make_twin = sim_mod.simulate, effects.INFO, twin_mod.make_twin
    camp_path = out / "CAMPAIGN.json"
    if campaign_json is None:
        campaign_json = QUICK_CAMPAIGN if quick else BENCH_CAMPAIGN
    camp_path.write_text(json.dumps(campaign_json, indent=2) + "\n")
    spec = data.read_campaign(camp_path)
    campaign = spec.to_simulator()
    cache_dir = cache_dir or str(out / "cache")
    memo = {}
    prog = Progress("benchmark", quiet=quiet)
    twins = plan(infos, quick)
    results = []
    for k, (label, effect, magnitude, seed, packing_seed) in enumerate(twins, 1):
        t0 = time.perf_counter()
        tdir = out / "twins" / label
        tdir.mkdir(parents=True, exist_ok=True)
        prog.say(f"twin {k}/{len(twins)}: {label} (elapsed {time.perf_counter() - t_start:.0f} s)")
        make_twin(campaign, effect, magnitude, seed, str(tdir / "EXP.csv"), cache_dir=cache_dir,
                  packing_seed=packing_seed)
        t_twin = time.perf_counter() - t0
        d = diagnose_files(tdir / "EXP.csv", camp_path, tdir / "diagnosis", simulate=simulate, infos=infos,
                           memo=memo, cache_dir=cache_dir, progress=Progress(f"diagnose {label}", quiet=quiet),
                           bonds=False)
        # reference numbers (the benchmark knows the answer; the diagnosis did not)
        experiment, _, cal_rows = data.load_inputs(tdir / "EXP.csv", camp_path)
        tables = inference.collect_tables(experiment, campaign, simulate, infos, memo=memo, cache_dir=cache_dir)
        signal = signal_over_band(experiment, spec, tables, cal_rows, effect, magnitude)
        before = d["gap_before"]["E"]["rms"]
        after_true = true_gap_after(experiment, spec, tables, cal_rows, effect, magnitude)
        shrink_true = before - after_true
        shrink_pred = before - d["gap_after"]["E"]["rms"]
        row = dict(label=label, effect=effect, magnitude=magnitude, seed=seed, packing_seed=packing_seed,
                   verdict=d["verdict"],
                   chosen=d["effect"], value=d["value"], candidates=d["candidates"],
                   absorbed=[a["effect"] for a in d["absorbed"]], gap_p_value=d["tests"]["gap"]["p_value"],
                   gap_before=before, gap_after=d["gap_after"]["E"]["rms"], gap_after_true=after_true,
                   shrink_true=shrink_true, shrink_pred=shrink_pred, signal_over_band=signal,
                   seconds_twin=t_twin, seconds_diagnose=time.perf_counter() - t0 - t_twin)
        ls = level_and_shape(experiment, tables, cal_rows, effect, magnitude)
        row.update(level_change=ls["level"], shape_change=ls["shape"], absorbed_share=ls["absorbed"])
        if effect is not None and shrink_true > 0 and row["verdict"] != "none":
            row["shrink_error"] = abs(shrink_pred - shrink_true) / shrink_true
        row.update(score(row, d, infos, signal))
        results.append(row)
        write_json(out / "benchmark.json", _clean(dict(twins=results, partial=True)))
    summary = summarise(results, infos)
    summary.update(quick=quick, seconds=time.perf_counter() - t_start, campaign=spec.as_json(),
                   n_twins=len(results))
    res = _clean(dict(summary=summary, twins=results))
    write_json(out / "benchmark.json", res)
    write_markdown(res, out / "benchmark.md")
    return res


def summarise(results, infos):
    verdicts = sorted({r["verdict"] for r in results} | {"none", "ambiguous"})
    truths = [n for n in infos if any(r["effect"] == n for r in results)] + ["none"]
    confusion = {t: {v: 0 for v in verdicts} for t in truths}
    for r in results:
        confusion[r["effect"] or "none"][r["verdict"]] += 1
    ident = [r for r in results if r["kind"] == "identifiable"]
    noeff = [r for r in results if r["kind"] == "no-effect"]
    nonid = [r for r in results if r["kind"] == "non-identifiable"]
    shrink = [r["shrink_error"] for r in ident if r.get("shrink_error") is not None]
    return dict(confusion=confusion, verdict_columns=verdicts,
                identifiable=len(ident), right_first=sum(r["ok"] for r in ident),
                right_first_share=(sum(r["ok"] for r in ident) / len(ident)) if ident else None,
                strictly_first=sum(bool(r.get("strictly_first")) for r in ident),
                no_effect=len(noeff), none_on_no_effect=sum(r["ok"] for r in noeff),
                non_identifiable=len(nonid), non_identifiable_ok=sum(r["ok"] for r in nonid),
                non_identifiable_named_right=sum(bool(r.get("named_right")) for r in nonid),
                shrink_errors=shrink, shrink_within_20pct=sum(e <= 0.2 for e in shrink),
                median_shrink_error=float(np.median(shrink)) if shrink else None,
                targets=dict(right_first_share=">= 0.90", none_on_no_effect="all", shrink_error="<= 0.20"))


def write_markdown(res, path):
    s, twins = res["summary"], res["twins"]
    cols = s["verdict_columns"]
    L = [f"# Gap-diagnosis benchmark{' (--quick)' if s['quick'] else ''}", "",
         f"{s['n_twins']} twins, {s['seconds']:.0f} s. Campaign: `{json.dumps(s['campaign'])}`.", "",
         "## Confusion table (rows: true effect; columns: verdict)", "",
         "| true \\ verdict | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for t, row in s["confusion"].items():
        L.append(f"| **{t}** | " + " | ".join(str(row[c]) if row[c] else "·" for c in cols) + " |")
    share = s["right_first_share"]
    L += ["", f"- identifiable twins: right effect first (or among the ambiguous candidates) on "
              f"{s['right_first']}/{s['identifiable']}" + (f" = {100 * share:.0f} %" if share is not None else "")
          + f" (strictly first: {s['strictly_first']}); target >= 90 %",
          f"- no-effect twins: verdict none on {s['none_on_no_effect']}/{s['no_effect']}; target all",
          f"- non-identifiable twins (absorbed by calibration or signal < 3x band; not counted as misses): "
          f"{s['non_identifiable_ok']}/{s['non_identifiable']} got none / an absorbed note / the right effect "
          f"({s['non_identifiable_named_right']} named right)",
          f"- shrink error |predicted - true| / true: {s['shrink_within_20pct']}/{len(s['shrink_errors'])} within 20 %"
          + (f", median {100 * s['median_shrink_error']:.0f} %" if s["median_shrink_error"] is not None else ""),
          "", "## Twins", "",
          "| twin | kind | verdict | candidates | fitted | signal/band | E level / shape change (absorbed) | "
          "gap before → after (true after) | shrink error | ok | s |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in twins:
        ab = r.get("absorbed_share")
        change = ("–" if ab is None else
                  f"{100 * r['level_change']:+.0f} % / {100 * r['shape_change']:.1f} % ({100 * ab:.0f} %)")
        L.append(f"| {r['label']} | {r['kind']} | {r['verdict']} | {', '.join(r['candidates']) or '–'} | "
                 f"{'–' if r['value'] is None else format(r['value'], '.3g')} | {r['signal_over_band']:.1f} | "
                 f"{change} | "
                 f"{100 * r['gap_before']:.1f} % → {100 * r['gap_after']:.1f} % ({100 * r['gap_after_true']:.1f} %) | "
                 f"{'–' if r.get('shrink_error') is None else format(100 * r['shrink_error'], '.0f') + ' %'} | "
                 f"{'yes' if r['ok'] else '**no**'} | {r['seconds_twin'] + r['seconds_diagnose']:.0f} |")
    L += ["", "true after: held-out RMS error with the true effect at the true magnitude (the floor the diagnosis "
              "can reach); shrink = gap before − gap after. E level / shape change: the effect's change of E at "
              "the calibration composition (calibration removes it) and its largest change of ln E left at a "
              "held-out composition; absorbed: the share of its largest raw change of E that calibration takes "
              "out.", ""]
    whys = [(r["label"], r["why"]) for r in twins if r.get("why")]
    if whys:
        L += ["Non-identifiable twins:", ""] + [f"- {label}: {why}" for label, why in whys] + [""]
    Path(path).write_text("\n".join(L))
