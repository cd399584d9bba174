"""The paper's study at full scale by DEM (issue 11 section 4): the five Table 4 samples at the full Table 1 size,
seeds 1-3, each bent to failure by `tools/bpm fourpoint --scale 1 --np 2 --travel-factor 1.15 --seed K` (which
also solves the static path on the same beam). A run takes about 18 minutes on this 2-core machine, so the study
is kept run by run: --archive copies a finished run's result.json, dem/run.json and dem/curve.txt (13 kB + 90 kB)
into bench/fullscale_dem/<cu>_s<seed>/, and the analysis works from that archive alone:
`tools/bpm collect` (liggghts_bpm.study.collect_runs: the DEM's E by eq. (6), moment zone and strength from each
curve; the static path's E and strength from the run's result.json) on a copy, mean +- standard deviation per
composition, the Fig. 4-like plot with DEM and static side by side. Writes bench/fullscale_dem/study/ and prints
the tables of doc/VERIFICATION.md's full-scale DEM section.

  PYTHONPATH=tools /usr/bin/python3 bench/fullscale_dem.py [--archive /work/fs_study] [--figure PNG]
"""
import argparse
import json
import shutil
import tempfile
from pathlib import Path

from liggghts_bpm import study

HERE = Path(__file__).resolve().parent / "fullscale_dem"
KEEP = ("result.json", "dem/run.json", "dem/curve.txt")


def archive(src):
    """Copy every finished fourpoint run under src (a result.json beside dem/curve.txt) into the archive."""
    done = []
    for res in sorted(Path(src).glob("*/result.json")):
        run = res.parent
        if not (run / "dem" / "curve.txt").exists():
            continue
        dst = HERE / run.name
        (dst / "dem").mkdir(parents=True, exist_ok=True)
        for k in KEEP:
            shutil.copy2(run / k, dst / k)
        done.append(run.name)
    return done


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--archive", default=None, help="folder of finished `bpm fourpoint` runs to archive first")
    ap.add_argument("--figure", default=None, help="also copy the Fig. 4-like plot here")
    a = ap.parse_args()
    if a.archive:
        print("archived:", ", ".join(archive(a.archive)) or "nothing new")
    with tempfile.TemporaryDirectory() as tmp:
        tmp_root = str(Path(tmp).resolve())
        for run in sorted(p for p in HERE.iterdir() if (p / "result.json").exists()):
            shutil.copytree(run, Path(tmp) / run.name)
        s = study.collect_runs(tmp_root, HERE / "study")
    for line in study.campaign_table(s):
        print(line)
    print()
    print("| vol% Cu | seeds | E eq. 6 DEM (GPa) | E zone DEM (GPa) | strength DEM (MPa) | E eq. 6 static (GPa) | "
          "strength static (MPa) | quasi-static |")
    print("|---|---|---|---|---|---|---|---|")

    def ms(x, unit, nd):
        return "–" if not x else f"{x['mean'] / unit:.{nd}f} ± {x['std'] / unit:.{nd}f}"
    for r in s["compositions"]:
        print(f"| {r['copper_vol_percent']:g} | {r['runs']} | {ms(r['E_beam'], 1e9, 3)} | {ms(r['E_zone'], 1e9, 3)} | "
              f"{ms(r['strength'], 1e6, 2)} | {ms(r['static_E_load'], 1e9, 3)} | "
              f"{ms(r['static_strength'], 1e6, 2)} | {r['quasi_static']}/{r['runs']} |")
    def num(x, unit, nd):
        return "–" if x is None else f"{x / unit:.{nd}f}"
    runs = sorted(s["runs"], key=lambda r: (r["copper_vol_percent"], Path(r["dir"]).parent.name))
    print()
    print("| run | particles | E eq. 6 (GPa) | E zone (GPa) | peak (mN) | strength (MPa) | static E (GPa) | "
          "static strength (MPa) | quasi-static |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in runs:
        st = r.get("static") or {}
        print(f"| {Path(r['dir']).parent.name} | {r['particles']} | {num(r['E_beam'], 1e9, 3)} | "
              f"{num(r['E_zone'], 1e9, 3)} | {num(r['F_max'], 1e-3, 2)} | {num(r['strength'], 1e6, 2)} | "
              f"{num(st.get('E_load'), 1e9, 3)} | {num(st.get('strength'), 1e6, 2)} | "
              f"{'yes' if r['quasi_static'] else 'NO'} |")
    for i in s["incomplete"]:
        print(f"INCOMPLETE {i['dir']}: {i['reason']}")
    if a.figure:
        shutil.copy2(HERE / "study" / "modulus_strength_vs_copper.png", a.figure)
    # the analysis ran on a temporary copy: name the archive's folders instead
    text = json.dumps(s, indent=2, default=float).replace(tmp_root, str(HERE.relative_to(HERE.parents[1])))
    (HERE / "study" / "campaign.json").write_text(text + "\n")


if __name__ == "__main__":
    main()
