"""The gap diagnosis on data it did not make: the project's 15 full-scale DEM runs of the paper's study.

The archived runs (bench/fullscale_dem/<cu>_s<seed>/result.json: Table 1's beam, 15-17 k particles, bent to failure
by DEM) are written as an EXP.csv -- one row per composition, E = the mean of the three seeds' E (eq. 6), E_std their
standard deviation, n = 3, the Table 1 geometry (EXP.csv's default) -- and diagnosed against the default campaign
(the reduced 0.3 x 0.4 x 0.5 beam, static path). What separates the two is known: the beam's size (and the DEM's
0.5-2 % below the static path). So the answer must be `none` or `size`, never another effect. Run once with moduli
only and once with strengths (sigma_b calibrated too).

    PYTHONPATH=tools /usr/bin/python3 bench/gap_fullscale_check.py [--out DIR] [--cache-dir DIR]

Prints the verdicts and writes DIR/moduli/, DIR/strength/ (diagnosis.json, report.md) and DIR/EXP_*.csv.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from liggghts_bpm.gap.pipeline import DiagnoseOptions, Progress, diagnose_files

ROOT = Path(__file__).resolve().parents[1]
ARCHIVE = ROOT / "bench" / "fullscale_dem"


def composition_rows(archive=ARCHIVE):
    """{sample fraction: [result.json dicts]} of the archived full-scale runs."""
    rows = {}
    for f in sorted(archive.glob("*_s*/result.json")):
        cu = float(f.parent.name.split("_s")[0]) / 100
        rows.setdefault(cu, []).append(json.loads(f.read_text()))
    return rows


def write_exp(path, rows, strength):
    lines = ["cu_vol_frac,porosity,E_GPa,E_std_GPa,n" + (",strength_MPa,strength_std_MPa" if strength else "")]
    for cu, runs in sorted(rows.items()):
        E = np.array([r["E_eq6"] for r in runs]) / 1e9
        line = f"{cu},0.05,{E.mean():.6g},{E.std(ddof=1):.6g},{len(E)}"
        if strength:
            S = np.array([r["strength"] for r in runs]) / 1e6
            line += f",{S.mean():.6g},{S.std(ddof=1):.6g}"
        lines.append(line)
    path.write_text("\n".join(lines) + "\n")
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/gap_fullscale")
    ap.add_argument("--cache-dir", default="out/gap_cache")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = composition_rows()
    assert sum(len(v) for v in rows.values()) == 15, "expected the 15 archived full-scale runs"
    summary = {}
    for label, strength, campaign in (("moduli", False, {}), ("strength", True, {"calibrate": ["E_b", "sigma_b"]})):
        exp = write_exp(out / f"EXP_{label}.csv", rows, strength)
        camp = out / f"CAMPAIGN_{label}.json"
        camp.write_text(json.dumps(campaign) + "\n")
        d = diagnose_files(exp, camp, out / label, DiagnoseOptions(cache_dir=args.cache_dir, progress=Progress(label),
                                                                  bonds=False))
        per = d["per_composition"]["baseline"]
        summary[label] = dict(verdict=d["verdict"], effects=d["effects"], candidates=d["candidates"],
                              gap_p=d["tests"]["gap"]["p_value"], heldout_rms_before=d["gap_before"]["E"]["rms"],
                              heldout_rms_after=d["gap_after"]["E"]["rms"],
                              adequacy_p=d["adequacy"]["p_value"], weights=d["weights"]["weights"],
                              residuals=[(r["cu_vol_frac"], r["residual"], r["z"]) for r in per],
                              leaning=d.get("leaning"),
                              size_row=next((r for r in d["ranking"] if r["effect"] == "size"), None))
        print(f"{label}: verdict {d['verdict']} {d['effects']} (gap p = {d['tests']['gap']['p_value']:.3g}; "
              f"held-out RMS {100 * d['gap_before']['E']['rms']:.1f} % -> {100 * d['gap_after']['E']['rms']:.1f} %)")
        for cu, res, z in summary[label]["residuals"]:
            print(f"    {100 * cu:5.1f} % Cu: E_exp/E_sim - 1 = {100 * res:+.1f} %, z = {z:+.2f}")
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
