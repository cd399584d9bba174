"""How much of a benchmark twin's shrink error is chance, with the diagnosis's own model exactly right.

For every named identifiable twin of a `gap benchmark` run, experiments are drawn from the TRUE effect at its TRUE
magnitude on the campaign's simulations (the twin's own level, its specimens' variances s2 and the campaign's
seed variance v: the band the diagnosis assumes), and each is scored as the benchmark scores the twin:

    shrink error = |gap after - gap after (true effect, true magnitude)|
                   / (gap before - gap after (true effect, true magnitude))

with the gap after as the diagnosis reports it (the parameter fitted to the predicted compositions) and, for
comparison, leaving each composition out of the fit, and the reported figure less its median optimism (the median
of rms(fitted) - rms(at the generating value) over a parametric bootstrap drawn at each draw's own fitted value:
the bootstrap the diagnosis's interval of the true gap uses). These draws hold no model error at all: what they give is
the spread of the shrink error that the specimens' and seeds' scatter alone makes, at that twin's signal. The
printout has per twin the probability of a shrink error above 20 %, the quantile of the twin's observed error
among the draws, and over all twins the expected number beyond 20 % and the chance that none is (the target
"every named twin within 20 %").

    PYTHONPATH=tools /usr/bin/python3 bench/gap_shrink_chance.py BENCHMARK_OUT CACHE_DIR [--draws 2000]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from liggghts_bpm.gap import benchmark, data, effects, inference, simulate


def chance(experiment, spec, tables, cal_rows, effect, magnitude, n, rng, n_boot=200):
    """Shrink errors of n experiments drawn from `effect` at `magnitude` (benchmark.chance_draws): the reported gap
    after, leaving each composition out, and the reported one less its median optimism."""
    draws = benchmark.chance_draws(experiment, spec, tables, cal_rows, effect, magnitude, n, rng, effects.INFO)
    fam, ys = draws.family, draws.ys
    after_fit = inference.rms(fam.at_fit(ys)["E"])
    after_loco = inference.rms(fam.held_out(ys)[0]["E"][0])
    after_bc = after_fit - optimism(fam, ys, n_boot, rng)
    return tuple(draws.shrink_error(a) for a in (after_fit, after_loco, after_bc))


def optimism(fam, ys, n_boot, rng):
    """Per draw, the median over n_boot replicates drawn at that draw's fitted value of rms(at_fit) - rms at the
    generating value (the diagnosis's bootstrap error, error_at_generator): the fitted figure's optimism."""
    B = next(iter(ys.values())).shape[0]
    j = np.argmin(fam.chi2_all(None, ys), axis=-1)
    out = np.empty(B)
    for i in range(B):
        rep = {}
        for q in fam.verdict_quantities():
            m, v = fam.MV[q.name]
            logk, _, _ = inference.level_and_chi2(ys[q.name][i], q.s2, m[j[i]:j[i] + 1], v[j[i]:j[i] + 1],
                                                  fam.cal, fam.pred, q.level_calibrated)
            rep[q.name] = m[j[i]] + logk[0] + rng.standard_normal((n_boot, len(q.s2))) * np.sqrt(q.s2 + v[j[i]])
        Eq = next(q for q in fam.quantities if q.name == "E")
        m, v = fam.MV["E"]
        at_gen = inference.rms(inference.relative_error_at(rep["E"], Eq.s2, m[j[i]:j[i] + 1], v[j[i]:j[i] + 1],
                                                           fam.cal, fam.pred, Eq.level_calibrated))
        out[i] = np.median(inference.rms(fam.at_fit(rep)["E"]) - at_gen)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("benchmark_out")
    ap.add_argument("cache_dir")
    ap.add_argument("--draws", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    out = Path(args.benchmark_out)
    rows = json.loads((out / "benchmark.json").read_text())["twins"]
    camp_path = out / "CAMPAIGN.json"
    spec = data.read_campaign(camp_path)
    campaign = spec.to_simulator()
    memo, rng, res = {}, np.random.default_rng(args.seed), []
    for r in rows:
        if r.get("kind") != "identifiable" or r.get("shrink_error") is None:
            continue
        experiment, spec_, cal_rows = data.load_inputs(out / "twins" / r["label"] / "EXP.csv", camp_path)
        tables = inference.collect_tables(experiment, campaign, simulate.simulate, effects.INFO,
                                          inference.SimulationRuns(memo, args.cache_dir))
        e, e_loco, e_bc = chance(experiment, spec_, tables, cal_rows, r["effect"], float(r["magnitude"]),
                                 args.draws, rng)
        res.append(dict(label=r["label"], signal=r["signal_over_band"], observed=r["shrink_error"],
                        p_beyond=float(np.mean(e > 0.2)), median=float(np.median(e)),
                        q90=float(np.percentile(e, 90)), quantile=float(np.mean(e <= r["shrink_error"])),
                        p_beyond_leave_one_out=float(np.mean(e_loco > 0.2)),
                        median_leave_one_out=float(np.median(e_loco)),
                        p_beyond_corrected=float(np.mean(e_bc > 0.2)), median_corrected=float(np.median(e_bc))))
    print("| twin | signal / band | observed shrink error | P(> 20 %) by chance | median | 90 % point | "
          "observed's quantile | leaving each composition out: P(> 20 %), median | optimism-corrected: P(> 20 %), "
          "median |")
    print("|---|---|---|---|---|---|---|---|---|")
    for x in sorted(res, key=lambda x: x["signal"]):
        print(f"| {x['label']} | {x['signal']:.2f} | {100 * x['observed']:.0f} % | {100 * x['p_beyond']:.0f} % | "
              f"{100 * x['median']:.0f} % | {100 * x['q90']:.0f} % | {x['quantile']:.2f} | "
              f"{100 * x['p_beyond_leave_one_out']:.0f} %, {100 * x['median_leave_one_out']:.0f} % | "
              f"{100 * x['p_beyond_corrected']:.0f} %, {100 * x['median_corrected']:.0f} % |")
    p = np.array([x["p_beyond"] for x in res])
    obs = sum(x["observed"] > 0.2 for x in res)
    p_loco = np.array([x["p_beyond_leave_one_out"] for x in res])
    p_bc = np.array([x["p_beyond_corrected"] for x in res])
    print(f"\n{len(res)} named identifiable twins; beyond 20 %: observed {obs}, expected by chance alone "
          f"{p.sum():.1f}; chance that none is beyond: {100 * np.prod(1 - p):.0f} % (leaving each composition "
          f"out of the fit: expected {p_loco.sum():.1f}, none beyond {100 * np.prod(1 - p_loco):.0f} %; "
          f"optimism-corrected: expected {p_bc.sum():.1f}, none beyond {100 * np.prod(1 - p_bc):.0f} %)")
    (out / "shrink_chance.json").write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
