"""Replications of one benchmark twin kind: twins of EFFECT at MAGNITUDE with other scatter seeds (packing sets
301-303 in turn, as `gap benchmark` draws them), each diagnosed blind; prints the verdict, the held-out signal over
the band and the shrink error of each, and the median. How much one benchmark twin's shrink error is luck.

  PYTHONPATH=tools /usr/bin/python3 bench/gap_replicate.py coordination 2 211,212,213,214,215,216 OUT CACHE_DIR
"""
import json, sys
from pathlib import Path
import numpy as np
from liggghts_bpm.gap import benchmark as B, data, inference, effects as fx, simulate as S
from liggghts_bpm.gap.pipeline import DiagnoseOptions, diagnose_files
from liggghts_bpm.gap.twin import TwinOptions, make_twin
if len(sys.argv) != 6:
    sys.exit(__doc__)
effect, magnitude = sys.argv[1], float(sys.argv[2]); seeds = [int(s) for s in sys.argv[3].split(",")]
out = Path(sys.argv[4]); cache = sys.argv[5]
out.mkdir(parents=True, exist_ok=True)
camp_path = out / "CAMPAIGN.json"; camp_path.write_text(json.dumps(B.BENCH_CAMPAIGN))
spec = data.read_campaign(camp_path); campaign = spec.to_simulator()
memo = {}; rows = []
for k, seed in enumerate(seeds):
    label = f"{effect}_{magnitude:g}_s{seed}"
    csv = out / label / "EXP.csv"
    make_twin(campaign, effect, magnitude, seed, csv, TwinOptions(cache_dir=cache,
                                                                   packing_seed=B.EFFECT_PACKING_GROUPS[k % 3]))
    d = diagnose_files(csv, camp_path, out / label / "diagnosis",
                       DiagnoseOptions(memo=memo, cache_dir=cache, progress=None, bonds=False))
    experiment, _, cal_rows = data.load_inputs(csv, camp_path)
    tables = inference.collect_tables(experiment, campaign, S.simulate, fx.INFO, inference.SimulationRuns(memo, cache))
    sig = B.signal_over_band(experiment, spec, tables, cal_rows, effect, magnitude)
    before = d["gap_before"]["E"]["rms"]; after = d["gap_after"]["E"]["rms"]
    at = B.true_gap_after(experiment, spec, tables, cal_rows, effect, magnitude)
    err = abs((before - after) - (before - at)) / (before - at) if before > at else float("nan")
    rows.append(dict(label=label, verdict=d["verdict"], candidates=d["candidates"], value=d["value"], signal=sig,
                     before=before, after=after, true_after=at, shrink_error=err))
    print(f"{label}: {d['verdict']} {d['candidates']} fitted {d['value']} signal {sig:.1f} gap {before:.3f} -> {after:.3f} (true {at:.3f}) shrink err {err:.0%}", flush=True)
(out / "rows.json").write_text(json.dumps(rows, indent=1, default=str))
e = np.array([r["shrink_error"] for r in rows])
print("right:", sum(r["verdict"] == effect or effect in (r["candidates"] or []) for r in rows), "/", len(rows),
      "shrink err median", np.nanmedian(e), "within 20 %:", int(np.sum(e <= 0.2)), "/", len(rows))
