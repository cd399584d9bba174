"""The paper's study at full scale by DEM (the size effect of the reduced beams): the five Table 4 samples at the full Table 1 size,
seeds 1-3, each bent to failure by `tools/bpm fourpoint --scale 1 --np 2 --travel-factor 1.15 --seed K` (which
also solves the static path on the same beam). A run takes about 18 minutes on this 2-core machine, so the study
is kept run by run: --archive copies a finished run's result.json, dem/run.json and dem/curve.txt (13 kB + 90 kB)
into bench/fullscale_dem/<cu>_s<seed>/, and the analysis works from that archive alone:
`tools/bpm collect` (liggghts_bpm.study.collect_runs: the DEM's E by eq. (6), moment zone and strength from each
curve; the static path's E and strength from the run's result.json) on a copy, mean +- standard deviation per
composition, the Fig. 4-like plot with DEM and static side by side. Writes bench/fullscale_dem/study/ and prints
the tables of doc/VERIFICATION.md's full-scale DEM section: per composition, relative to 65.5 % (what calibration
at 65.5 % leaves), per run, and the DEM's path to failure against the static path's break sequence (the run's
static_strength.json).

  PYTHONPATH=tools /usr/bin/python3 bench/fullscale_dem.py [--archive /work/fs_study] [--figure PNG]

--reduced: the same for the size-effect comparison at 0.35 x 0.5 x 0.5 (bench/reduced_dem_queue.sh; archive
bench/reduced_dem/), and the table of reduced / full-scale ratios per composition.
"""
import argparse
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

from liggghts_bpm import study

BENCH = Path(__file__).resolve().parent
FULL, REDUCED = BENCH / "fullscale_dem", BENCH / "reduced_dem"
KEEP = ("result.json", "dem/run.json", "dem/curve.txt")
OPTIONAL = ("static_strength.json",)      # the static path's break sequence (bpm fourpoint since this study)


def archive(src, here):
    """Copy every finished fourpoint run under src (a result.json beside dem/curve.txt) into the archive here."""
    done = []
    for res in sorted(Path(src).glob("*/result.json")):
        run = res.parent
        if not (run / "dem" / "curve.txt").exists():
            continue
        dst = here / run.name
        # the same run archived before: its archived static_strength.json may be a later re-solve, kept;
        # a new run (a rerun) replaces everything
        same_run = (dst / "result.json").exists() and \
            (dst / "result.json").read_bytes() == (run / "result.json").read_bytes()
        (dst / "dem").mkdir(parents=True, exist_ok=True)
        for k in KEEP + tuple(k for k in OPTIONAL if (run / k).exists() and not (same_run and (dst / k).exists())):
            shutil.copy2(run / k, dst / k)
        done.append(run.name)
    return done


def recorded_run(run):
    """A run kept as its result.json alone (no curve: made before the archive, see its recorded.txt) as a
    collect_runs record: the figures `bpm fourpoint` printed for it, DEM and static path."""
    r = json.loads((run / "result.json").read_text())
    return dict(dir=str(run), name=r["sample"], copper_vol_percent=round(100 * r["copper_vol_fraction"], 1),
                particles=r["particles"], E_beam=r["E_eq6"], E_zone=r["E_zone"], strength=r["strength"],
                failed=r["failed"], F_max=r["F_max"], quasi_static=r["quasi_static"],
                broken_bonds=r["broken_bonds"], linear_range_found=True, recorded=True,
                static=study.static_of_fourpoint(run / "dem", r["particles"]))


def failure_paths(here):
    """DEM against static path to failure, per archived run with a static_strength.json: the first break of
    each (DEM: the first curve row with a broken bond), the DEM's peak and its broken bonds there, the static
    load with as many breaks reached under displacement control (the largest F of the record-travel states with
    at most that many breaks), the static peak and its breaks."""
    rows = []
    for run in sorted(p for p in here.iterdir()
                      if (p / "static_strength.json").exists() and (p / "dem" / "curve.txt").exists()):
        r = json.loads((run / "result.json").read_text())
        seq = json.loads((run / "static_strength.json").read_text())
        c = np.loadtxt(run / "dem" / "curve.txt")
        travel, f_lower, broken = c[:, 1], c[:, 3], c[:, 9]
        i1 = int(np.argmax(broken > 0))
        n_peak = int(broken[np.argmin(abs(travel - r["d_at_peak"]))])
        st = seq["states"]
        reached = [F for F, n, ok in zip(st["F"], st["broken_before"], st["displacement_controlled"])
                   if ok and n <= n_peak]
        first = seq["breaks"][0]
        rows.append(dict(run=run.name, dem_first=(f_lower[i1], travel[i1]), static_first=(first["load"], first["d"]),
                         dem_peak=(r["F_max"], r["d_at_peak"]), dem_broken_at_peak=n_peak,
                         static_at_that_count=max(reached), static_peak=(seq["F_max"], seq["d_at_peak"]),
                         static_broken_at_peak=seq["broken_at_peak"],
                         ratio=r["strength"] / seq["strength"] if r["strength"] else None))
    return rows


def size_figure(full, reduced, path):
    """Fig. 4-like: E (eq. 6) and flexural strength against the copper content, mean +- sd over the seeds, the
    full-scale DEM and static path beside the 0.35 x 0.5 x 0.5 DEM (the size effect)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.2))
    series = ((full, "E_beam", "strength", "full Table 1 beam, DEM", dict(fmt="o-", color="C0")),
              (full, "static_E_load", "static_strength", "full Table 1 beam, static path",
               dict(fmt="o", mfc="none", color="gray")),
              (reduced, "E_beam", "strength", "0.35 × 0.5 × 0.5 beam, DEM", dict(fmt="^--", color="C1")))
    for k, (ax, unit, ylabel) in enumerate(((axes[0], 1e9, "flexural modulus E, eq. (6) (GPa)"),
                                            (axes[1], 1e6, "flexural strength at the peak load (MPa)"))):
        for dx, (rows, kE, kS, label, style) in zip((0.0, -0.12, 0.12), series):
            key = (kE, kS)[k]
            pts = [(r["copper_vol_percent"] + dx, r[key]) for r in rows if r.get(key)]
            ax.errorbar([x for x, _ in pts], [v["mean"] / unit for _, v in pts],
                        yerr=[v["std"] / unit for _, v in pts], capsize=3, label=label, **style)
        ax.set_xlabel("copper content (vol%)")
        ax.set_ylabel(ylabel)
        ax.set_xlim(61, 70)
        ax.set_ylim(0, 1.15 * ax.get_ylim()[1])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle("four-point bending of the Table 4 samples, Table 3 bonds (E_PVB 6 GPa, 150 MPa), seeds 1-3: "
                 "mean ± standard deviation", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--archive", default=None, help="folder of finished `bpm fourpoint` runs to archive first")
    ap.add_argument("--figure", default=None, help="also copy the Fig. 4-like plot here")
    ap.add_argument("--reduced", action="store_true",
                    help="the 0.35 x 0.5 x 0.5 archive (bench/reduced_dem/), compared with the full-scale one")
    a = ap.parse_args()
    here = REDUCED if a.reduced else FULL
    beam = "0.35 x 0.5 x 0.5 of the Table 1 beam" if a.reduced else "full Table 1 beam"
    if a.archive:
        print("archived:", ", ".join(archive(a.archive, here)) or "nothing new")
    if not here.is_dir():
        raise SystemExit(f"no archive {here}: run the queue and archive its runs first (--archive OUT)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp_root = str(Path(tmp).resolve())
        for run in sorted(p for p in here.iterdir() if (p / "dem" / "curve.txt").exists()):
            shutil.copytree(run, Path(tmp) / run.name)
        n = sum(1 for _ in Path(tmp).iterdir())
        s = study.collect_runs(tmp_root, here / "study", study.CollectOptions(
            label=f"{beam}, {n} DEM runs of bench/{here.name} (seeds 1-3)"))
    recorded = [recorded_run(p) for p in sorted(here.iterdir())
                if (p / "result.json").exists() and not (p / "dem" / "curve.txt").exists()]
    if recorded:        # into the means and the plot beside the runs analysed from their curves
        s["runs"] += recorded
        s["compositions"] = study.composition_rows(s["runs"])
        study.plot_campaign(here / "study" / "modulus_strength_vs_copper.png", s["compositions"], None,
                            f"{beam}, {len(s['runs'])} DEM runs of bench/{here.name} (seeds 1-3)")
    for line in study.campaign_table(s):
        print(line)
    print()
    print("| vol% Cu | seeds | E eq. 6 DEM (GPa) | E zone DEM (GPa) | strength DEM (MPa) | E eq. 6 static (GPa) | "
          "strength static (MPa) | quasi-static |")
    print("|---|---|---|---|---|---|---|---|")

    def ms(x, unit, nd):
        if not x:
            return "–"
        if x["n"] < 2:          # one seed: no standard deviation
            return f"{x['mean'] / unit:.{nd}f} (1 seed)"
        return f"{x['mean'] / unit:.{nd}f} ± {x['std'] / unit:.{nd}f}"
    for r in s["compositions"]:
        print(f"| {r['copper_vol_percent']:g} | {r['runs']} | {ms(r['E_beam'], 1e9, 3)} | {ms(r['E_zone'], 1e9, 3)} | "
              f"{ms(r['strength'], 1e6, 2)} | {ms(r['static_E_load'], 1e9, 3)} | "
              f"{ms(r['static_strength'], 1e6, 2)} | {r['quasi_static']}/{r['runs']} |")
    # calibration at 65.5 % (linear scaling of E_b and sigma_b, as the paper did) multiplies every composition
    # alike: what it leaves is each figure relative to 65.5 % (sd by first-order propagation of both means' sd)
    cal = next((r for r in s["compositions"] if abs(r["copper_vol_percent"] - 65.5) < 1e-6), None)
    if cal:
        print()
        print("| vol% Cu | E/E(65.5 %) DEM | E/E(65.5 %) static | strength/strength(65.5 %) DEM | "
              "strength/strength(65.5 %) static |")
        print("|---|---|---|---|---|")

        def rel(x, x0):
            if not x or not x0 or x["n"] < 2 or x0["n"] < 2:
                return "–"
            q = x["mean"] / x0["mean"]
            sd = q * ((x["std"] / x["mean"]) ** 2 + (x0["std"] / x0["mean"]) ** 2) ** 0.5
            return f"{q:.3f} ± {sd:.3f}" if x is not x0 else "1"
        for r in s["compositions"]:
            print(f"| {r['copper_vol_percent']:g} | {rel(r['E_beam'], cal['E_beam'])} | "
                  f"{rel(r['static_E_load'], cal['static_E_load'])} | {rel(r['strength'], cal['strength'])} | "
                  f"{rel(r['static_strength'], cal['static_strength'])} |")

    def num(x, unit, nd):
        return "–" if x is None else f"{x / unit:.{nd}f}"
    runs = sorted(s["runs"], key=lambda r: (r["copper_vol_percent"], Path(r["dir"]).parent.name
                                            if not r.get("recorded") else Path(r["dir"]).name))
    print()
    print("| run | particles | E eq. 6 (GPa) | E zone (GPa) | peak (mN) | strength (MPa) | static E (GPa) | "
          "static strength (MPa) | quasi-static |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in runs:
        st = r.get("static") or {}
        name = Path(r["dir"]).name + " (result.json only)" if r.get("recorded") else Path(r["dir"]).parent.name
        print(f"| {name} | {r['particles']} | {num(r['E_beam'], 1e9, 3)} | "
              f"{num(r['E_zone'], 1e9, 3)} | {num(r['F_max'], 1e-3, 2)} | {num(r['strength'], 1e6, 2)} | "
              f"{num(st.get('E_load'), 1e9, 3)} | {num(st.get('strength'), 1e6, 2)} | "
              f"{'yes' if r['quasi_static'] else 'NO'} |")
    for i in s["incomplete"]:
        print(f"INCOMPLETE {i['dir']}: {i['reason']}")
    paths = failure_paths(here)
    if paths:
        print()
        print("| run | first break DEM (mN at µm) | static | DEM peak (mN at µm) | DEM broken at its peak | static load "
              "with as many breaks (mN) | static peak (mN at µm) | static broken at its peak | strength DEM/static |")
        print("|---|---|---|---|---|---|---|---|---|")

        def fd(x):
            return f"{x[0] * 1e3:.1f} at {x[1] * 1e6:.1f}"
        for q in paths:
            ratio_text = "– (no failure)" if q["ratio"] is None else f"{q['ratio']:.3f}"
            print(f"| {q['run']} | {fd(q['dem_first'])} | {fd(q['static_first'])} | {fd(q['dem_peak'])} | "
                  f"{q['dem_broken_at_peak']} | {q['static_at_that_count'] * 1e3:.1f} | {fd(q['static_peak'])} | "
                  f"{q['static_broken_at_peak']} | {ratio_text} |")
    if a.reduced and (FULL / "study" / "campaign.json").exists():
        full = {r["copper_vol_percent"]: r for r in json.loads((FULL / "study" / "campaign.json").read_text())
                ["compositions"]}
        print()
        print("| vol% Cu | E eq. 6 reduced / full, DEM | static | strength reduced / full, DEM | static |")
        print("|---|---|---|---|---|")

        def ratio(x, y):
            return "–" if not x or not y else f"{x['mean'] / y['mean']:.3f}"
        for r in s["compositions"]:
            f = full.get(r["copper_vol_percent"])
            if f:
                print(f"| {r['copper_vol_percent']:g} | {ratio(r['E_beam'], f['E_beam'])} | "
                      f"{ratio(r['static_E_load'], f['static_E_load'])} | {ratio(r['strength'], f['strength'])} | "
                      f"{ratio(r['static_strength'], f['static_strength'])} |")
    if a.figure:
        reduced = REDUCED / "study" / "campaign.json"
        if not a.reduced and reduced.exists():
            size_figure(s["compositions"], json.loads(reduced.read_text())["compositions"], a.figure)
        else:
            shutil.copy2(here / "study" / "modulus_strength_vs_copper.png", a.figure)
    # the analysis ran on a temporary copy: name the archive's folders instead
    text = json.dumps(s, indent=2, default=float).replace(tmp_root, str(here.relative_to(here.parents[1])))
    (here / "study" / "campaign.json").write_text(text + "\n")


if __name__ == "__main__":
    main()
