"""Twins the library cannot explain, on the real simulator: effects outside the library (gap/outside.py) and two
library effects at once, each diagnosed blind with moduli only and with strengths (sigma_b calibrated), scored
by the benchmark's rules (benchmark.score). The twins' packings are the benchmark's packing sets 301-303.

    PYTHONPATH=tools /usr/bin/python3 bench/gap_outside.py [--out DIR] [--cache-dir DIR]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from liggghts_bpm.gap import benchmark, data, effects, inference, outside, twin
from liggghts_bpm.gap.pipeline import DiagnoseOptions, Progress, diagnose_files


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/gap_outside")
    ap.add_argument("--cache-dir", default="out/gap_cache")
    args = ap.parse_args()
    out = Path(args.out)
    plan = [(n, m) for n, mags in outside.MAGNITUDES.items() for m in mags]
    plan += [(f"{a}+{b}", (ma, mb)) for (a, ma), (b, mb) in outside.PAIRS]
    rows = []
    for k, (effect, mag) in enumerate(plan):
        label = f"{effect}_{mag if not isinstance(mag, tuple) else '_'.join(f'{x:g}' for x in mag)}"
        tdir = out / label
        tdir.mkdir(parents=True, exist_ok=True)
        seed = 401 + k
        campaign = data.read_campaign(None).to_simulator()
        answers = twin.make_twin(campaign, effect, mag, seed, tdir / "EXP.csv", twin.TwinOptions(
            cache_dir=args.cache_dir, packing_seed=benchmark.EFFECT_PACKING_GROUPS[k % 3]))
        for mode, camp in (("moduli", {}), ("strength", {"calibrate": ["E_b", "sigma_b"]})):
            cp = tdir / f"CAMPAIGN_{mode}.json"
            cp.write_text(json.dumps(camp) + "\n")
            d = diagnose_files(tdir / "EXP.csv", cp, tdir / mode, DiagnoseOptions(
                cache_dir=args.cache_dir, progress=Progress(f"{label} {mode}", quiet=True), bonds=False))
            experiment, spec, cal = data.load_inputs(tdir / "EXP.csv", cp)
            sig = benchmark.signal_over_band(experiment, spec, _tables(experiment, spec, args.cache_dir), cal,
                                             effect, mag, answers.get("effect_log_change"))
            sc = benchmark.score(dict(effect=effect, absorbed_share=None), d, effects.INFO, sig)
            row = dict(twin=label, mode=mode, verdict=d["verdict"], named=benchmark.named_effects(d),
                       kind=sc["kind"], ok=sc["ok"], confident_wrong=sc.get("confident_wrong"), signal=sig,
                       adequacy_p=d["adequacy"]["p_value"], explained=d["explained"]["fraction_removed"],
                       gap_before=d["gap_before"]["E"]["rms"], gap_after=d["gap_after"]["E"]["rms"],
                       none_of_these=d["weights"]["weights"]["none of these"])
            rows.append(row)
            print(f"{label:40s} {mode:8s} {row['kind']:12s} signal {sig:4.1f}  verdict {d['verdict']:12s} "
                  f"{','.join(row['named']) or '-':28s} adequacy p {row['adequacy_p']:.3g}  removed "
                  f"{100 * row['explained']:.0f} %  none-of-these {100 * row['none_of_these']:.0f} %  "
                  f"{'ok' if row['ok'] else 'WRONG' if row['confident_wrong'] else 'not ok'}", flush=True)
    (out / "summary.json").write_text(json.dumps(rows, indent=2) + "\n")


def _tables(experiment, spec, cache_dir):
    from liggghts_bpm.gap import simulate
    return inference.collect_tables(experiment, spec.to_simulator(), simulate.simulate, effects.INFO,
                                    inference.SimulationRuns(cache_dir=cache_dir))


if __name__ == "__main__":
    main()
