"""Shrink error of finished twins under another campaign: each twin's EXP.csv (a `gap benchmark` folder and/or
`bench/gap_replicate.py` folders) is diagnosed again with CAMPAIGN (e.g. more packing seeds) for its known effect:
gap before, the held-out (leave-one-composition-out) gap after the fitted effect, the gap with the true effect at
the true magnitude, the shrink error |predicted - true| / true and the fitted parameter. The twins are not made
again (their specimens do not depend on the campaign), so this isolates the campaign's own packing noise.

  PYTHONPATH=tools /usr/bin/python3 bench/gap_seed_study.py CAMPAIGN.json CACHE_DIR BENCH_DIR [REPLICATE_DIR ...]
"""
import json
import sys
from pathlib import Path

import numpy as np

from liggghts_bpm.gap import benchmark as B, data, effects as fx, inference, simulate as S

if len(sys.argv) < 4:
    sys.exit(__doc__)
camp, cache, bench = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3])
items = [(bench / "twins" / t["label"] / "EXP.csv", t["effect"], t["magnitude"])
         for t in json.loads((bench / "benchmark.json").read_text())["twins"]
         if t["effect"] and t.get("kind") == "identifiable"]
for rep in map(Path, sys.argv[4:]):
    for r in json.loads((rep / "rows.json").read_text()):
        effect, magnitude = r["label"].split("_")[:2]
        items.append((rep / r["label"] / "EXP.csv", effect, float(magnitude)))
spec = data.read_campaign(camp)
campaign = spec.to_simulator()
memo, errors = {}, []
print(f"campaign {camp}: seeds {list(campaign.seeds)}")
print("| twin | gap before | after (held out) | true after | shrink error | fitted | held-out fits |")
print("|---|---|---|---|---|---|---|")
for csv, effect, magnitude in items:
    experiment, _, cal_rows = data.load_inputs(csv, camp)
    tables = inference.collect_tables(experiment, campaign, S.simulate, fx.INFO, inference.SimulationRuns(memo, cache))
    qs = inference.quantities_from_experiment(experiment, spec.calibrate)
    cal, pred = B._split(experiment, cal_rows)
    base = inference.ModelFamily(tables.baseline, qs, cal, pred)
    before = float(inference.rms(base.held_out()[0]["E"][0]))
    fam = inference.ModelFamily(tables.effects[effect], qs, cal, pred,
                                baseline_value=float(fx.INFO[effect].baseline_value))
    ho, values = fam.held_out()
    after = float(inference.rms(ho["E"][0]))
    true = B.true_gap_after(experiment, spec, tables, cal_rows, effect, magnitude)
    err = abs((before - after) - (before - true)) / (before - true) if before > true else float("nan")
    errors.append(err)
    print(f"| {csv.parent.name} | {100 * before:.1f} % | {100 * after:.1f} % | {100 * true:.1f} % | "
          f"{100 * err:.0f} % | {fam.fit().value:.3g} | {', '.join(format(v, '.3g') for v in values)} |", flush=True)
e = np.array(errors)
print(f"shrink error within 20 %: {int(np.sum(e <= 0.2))}/{len(e)}, median {100 * np.nanmedian(e):.0f} %, "
      f"max {100 * np.nanmax(e):.0f} %")
