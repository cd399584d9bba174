#!/usr/bin/python3
"""Static strength (sequentially linear analysis, liggghts_bpm.strength) against
DEM four-point bending to failure on the same reduced-scale beams.

For each sample and seed: generate the flat-faced beam (`tools/bpm generate`), run the
DEM to failure (`tools/bpm bend --deflection D --dumps N`, np 2; skipped when the run's
result.json exists), run the SLA on the same beam and supports, and compare the peak
load, the deflection at the peak (roller travel and load rows relative to the support
rows, the DEM's d_beam), the load at the first break and the bonds broken up to the
peak (from the DEM's bond dumps: a bond is broken from the first snapshot in which it
is flagged broken or gone).

    PYTHONPATH=tools /usr/bin/python3 bench/strength_vs_dem.py --out out/strength_vs_dem \\
        [--samples 65.5 62] [--seeds 1 2 3] [--scale 0.25 0.4 0.4] [--deflection 2e-5] \\
        [--dumps 200] [--np 2] [--anchor] [--table bench/results_strength.md]

Not a test (each DEM run takes minutes); the table goes to doc/VERIFICATION.md.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from liggghts_bpm import bending, inputs, strength
from liggghts_bpm.model import Beam, Rollers, StrengthOptions
from liggghts_bpm.params import BondParams
from liggghts_bpm.beam_theory import flexural_strength
from liggghts_bpm.io import read_data, read_dump_snapshots

ROOT = Path(__file__).resolve().parents[1]
BPM = str(ROOT / "tools" / "bpm")


def sh(cmd, log):
    t0 = time.perf_counter()
    with open(log, "w") as fh:
        subprocess.run(cmd, check=True, stdout=fh, stderr=subprocess.STDOUT)
    return time.perf_counter() - t0


def dem_breaks(run_dir, bonds):
    """{bond index: step of the first bond dump in which it is broken or gone}."""
    key = {(min(i, j), max(i, j)): k for k, (i, j) in enumerate(bonds)}
    files = sorted(Path(run_dir).glob("dump.bonds.*"), key=lambda p: int(p.suffix[1:]))
    first = {}
    for f in files:
        step = int(f.suffix[1:])
        snap = read_dump_snapshots(f, item="ITEM: ENTRIES",
                                   columns=["a1", "a2", "type", "stretch", "Fn", "Ft", "Mn",
                                            "Mt", "sigma", "tau", "broken"])[-1][2]
        seen = set()
        for a1, a2, *_, broken in snap:
            kk = key[(int(min(a1, a2)) - 1, int(max(a1, a2)) - 1)]
            if broken < 0.5:
                seen.add(kk)
        for kk in range(len(bonds)):
            if kk not in seen and kk not in first:
                first[kk] = step
    return first


def dem_slide(run_dir, x0):
    """Mean x displacement of the DEM beam's particles in the last particle dump before
    the first break (rigid sliding on the frictionless rollers; the SLA holds x)."""
    files = sorted(Path(run_dir).glob("dump.particles.*"), key=lambda p: int(p.suffix[1:]))
    info, c = bending.load(run_dir)
    first = c["step"][np.argmax(c["broken"] > 0)] if c["broken"].max() > 0 else c["step"][-1]
    before = [f for f in files if int(f.suffix[1:]) < first]
    if not before:
        return None
    step, cols, arr = read_dump_snapshots(before[-1])[-1]
    pos = np.zeros_like(x0)
    pos[arr[:, 0].astype(int) - 1] = arr[:, 2:5]
    return float(np.mean(pos[:, 0] - x0[:, 0]))


def dem_summary(run_dir, bonds):
    res = bending.analyse_dir(run_dir)
    info, c = bending.load(run_dir)
    # the quasi-static peak: the largest load while the upper and lower rollers balance
    # (within 2 %); at the instant of failure the upper rollers see a dynamic spike
    # (the beam snaps, the lower rollers' load drops) that F.max() would take
    balanced = np.abs(c["F"] - c["Fsup"]) <= 0.02 * np.abs(c["F"])
    k = int(np.argmax(np.where(balanced, c["F"], -np.inf)))
    d_beam = (c["zl"] - c["zl"][0]) - (c["zu"] - c["zu"][0])
    kb = int(np.argmax(c["broken"] > 0)) if c["broken"].max() > 0 else None
    every = info["vars"]["every"]
    brk = dem_breaks(run_dir, bonds)
    peak_step = int(c["step"][k])
    return dict(F_max=float(c["F"][k]),
                strength_peak=float(flexural_strength(c["F"][k], res["L"], res["a"], res["b"], res["h"])),
                F_max_raw=float(c["F"].max()), d_at_peak=float(c["droll"][k]),
                d_rows_at_peak=float(d_beam[k]), broken_at_peak=int(c["broken"][k]),
                F_first_break=float(c["F"][kb - 1]) if kb else None,
                d_first_break=float(c["droll"][kb - 1]) if kb else None,
                strength=res["strength"], failed=res["failed"], E_beam=res["E_beam"],
                quasi_static=res["quasi_static"], kinetic_fraction=res["kinetic_fraction"],
                force_balance=res["force_balance"], broken_final=int(c["broken"][-1]),
                breaks=brk, peak_step=peak_step, every=every,
                wall_seconds=info.get("wall_seconds"), x_rollers=[info["vars"][k] for k in
                                                                  ("xl1", "xl2", "xu1", "xu2")])


def compare(data, run_dir, log):
    dat = read_data(data)
    x, r, bonds = dat["positions"], dat["radii"], dat["bonds"]
    span, center, load_offset, geo = inputs.resolve_setup(dat, None, None, None, data)
    info = json.loads((Path(run_dir) / "run.json").read_text())
    v = info["vars"]
    sla = strength.bending_strength(Beam(x, r, bonds), BondParams(v["Eb"], v["nub"], v["sigma"], v["sigmat"], v["Db"]),
                                    Rollers(span, center, load_offset, v["rroller"]),
                                    StrengthOptions(anchor_travel=info["static_hertz"]["travel"]))
    if info.get("anchor") and sla["anchors"] != info["static_hertz"]["anchors"]:
        raise RuntimeError(f"anchors differ: SLA {sla['anchors']}, DEM {info['static_hertz']['anchors']}")
    dem = dem_summary(run_dir, bonds)
    # same rollers?
    xs = [sla["support_x"][0], sla["support_x"][1], sla["load_x"][0], sla["load_x"][1]]
    roller_dx = float(np.max(np.abs(np.array(xs) - np.array(dem["x_rollers"]))))
    # break sets up to the peak: the DEM's bonds broken in snapshots up to the first one
    # at or after its peak, the SLA's removed before its peak state
    snaps = sorted(set(dem["breaks"].values()))
    dem_set = {b for b, s in dem["breaks"].items() if s <= dem["peak_step"]}
    sla_set = {b["bond"] for b in sla["breaks"][:sla["broken_at_peak"]]}
    first_dem_step = snaps[0] if snaps else None
    first_dem = sorted(b for b, s in dem["breaks"].items() if s == first_dem_step)
    mid = 0.5 * (x[bonds[:, 0]] + x[bonds[:, 1]])
    zlo = (x[:, 2] - r).min()
    h = sla["h"]
    lx = sla["load_x"]

    def where(b):
        return dict(x=float(mid[b, 0]), face=float((mid[b, 2] - zlo) / h),
                    zone="moment zone" if lx[0] <= mid[b, 0] <= lx[1] else "shear span")
    out = dict(data=str(data), run=str(run_dir), particles=len(x), bonds=len(bonds),
               anchored=bool(info.get("anchor")), slide_x=dem_slide(run_dir, x),
               roller_dx=roller_dx, sla={k: sla[k] for k in (
                   "F_max", "d_at_peak", "d_rows_at_peak", "strength", "broken_at_peak",
                   "stop", "seconds", "first_cracks")},
               dem={k: v for k, v in dem.items() if k != "breaks"})
    out["sla"]["F_first_break"] = sla["steps"][0]["F"]
    out["sla"]["d_first_break"] = sla["steps"][0]["d"]
    out["sla"]["first_break"] = dict(bond=sla["breaks"][0]["bond"], **where(sla["breaks"][0]["bond"]))
    out["sla"]["breaks_to_peak"] = [dict(bond=b["bond"], **where(b["bond"]))
                                    for b in sla["breaks"][:max(1, sla["broken_at_peak"])]]
    out["dem"]["first_breaks"] = [dict(bond=b, **where(b)) for b in first_dem]
    out["dem"]["breaks_to_peak"] = [dict(bond=b, step=dem["breaks"][b], **where(b))
                                    for b in sorted(dem_set, key=lambda b: dem["breaks"][b])]
    out["same_first_bond"] = bool(sla["breaks"][0]["bond"] in first_dem)
    out["overlap_to_peak"] = (len(dem_set & sla_set) / len(dem_set | sla_set)
                              if dem_set | sla_set else None)
    log(json.dumps({k: out[k] for k in ("same_first_bond", "overlap_to_peak", "roller_dx")}))
    return out


def table(rows):
    def pct(a, b):
        return f"{100 * (a / b - 1):+.1f} %"
    lines = ["| beam | particles / bonds | F_max DEM / SLA (mN) | diff | travel at peak DEM / SLA (µm) "
             "| diff | rows' deflection at peak DEM / SLA (µm) | diff | first break DEM / SLA (mN) "
             "| strength DEM / SLA (MPa) | DEM F.max() (mN) | broken at peak DEM / SLA | first bond same | overlap to peak "
             "| quasi-static | DEM slide before 1st break (µm) | DEM wall (s) | SLA (s) |",
             "|" + "---|" * 18]
    for rw in rows:
        s, d = rw["sla"], rw["dem"]
        fb = (f"{d['F_first_break'] * 1e3:.2f} / {s['F_first_break'] * 1e3:.2f}"
              if d["F_first_break"] else "– / " + f"{s['F_first_break'] * 1e3:.2f}")
        st = f"{d['strength_peak'] / 1e6:.1f}" if d["failed"] else "(no failure)"
        lines.append(
            f"| {rw['label']} | {rw['particles']} / {rw['bonds']} | {d['F_max'] * 1e3:.2f} / "
            f"{s['F_max'] * 1e3:.2f} | {pct(s['F_max'], d['F_max'])} | {d['d_at_peak'] * 1e6:.2f} / "
            f"{s['d_at_peak'] * 1e6:.2f} | {pct(s['d_at_peak'], d['d_at_peak'])} | "
            f"{d['d_rows_at_peak'] * 1e6:.2f} / {s['d_rows_at_peak'] * 1e6:.2f} | "
            f"{pct(s['d_rows_at_peak'], d['d_rows_at_peak'])} | {fb} | {st} / {s['strength'] / 1e6:.1f} | {d['F_max_raw'] * 1e3:.1f} | "
            f"{d['broken_at_peak']} / {s['broken_at_peak']} | {'yes' if rw['same_first_bond'] else 'no'} | "
            f"{rw['overlap_to_peak']:.2f} | {'yes' if d['quasi_static'] else 'NO'} | "
            f"{(rw['slide_x'] or 0) * 1e6:+.2f} | "
            f"{d['wall_seconds'] or 0:.0f} | {s['seconds']:.2f} |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="out/strength_vs_dem")
    p.add_argument("--samples", nargs="+", default=["65.5"])
    p.add_argument("--seeds", type=int, nargs="+", default=[1])
    p.add_argument("--scale", type=float, nargs=3, default=[0.25, 0.4, 0.4])
    p.add_argument("--deflection", type=float, default=2e-5)
    p.add_argument("--dumps", type=int, default=200)
    p.add_argument("--np", type=int, default=2)
    p.add_argument("--anchor", action="store_true",
                   help="DEM with `bpm bend --anchor` (the static solver's two anchor particles "
                        "held in x, y: no rigid sliding on the frictionless rollers)")
    p.add_argument("--table", default=None, help="write the markdown table to this file")
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)

    def log(m):
        print(m, file=sys.stderr, flush=True)
    rows = []
    for sample in a.samples:
        for seed in a.seeds:
            tag = f"{sample}_s{seed}"
            data = out / f"beam_{tag}.data"
            if not data.exists():
                sh([BPM, "generate", "--params", str(ROOT / "inputs" / f"sample_{sample}.json"),
                    "--out", str(data), "--summary", str(out / f"beam_{tag}.json"), "--flat-faces",
                    "--scale", *map(str, a.scale), "--seed", str(seed), "--quiet"], out / f"gen_{tag}.log")
            run = out / (f"dem_{tag}" + ("_anchored" if a.anchor else ""))
            if not (run / "result.json").exists():
                log(f"{tag}: DEM run ...")
                wall = sh([BPM, "bend", "--data", str(data), "--out", str(run), "--deflection",
                           str(a.deflection), "--dumps", str(a.dumps), "--np", str(a.np), "--quiet"]
                          + (["--anchor"] if a.anchor else []), out / f"{run.name}.log")
                log(f"{tag}: DEM {wall:.0f} s")
            row = compare(data, run, log)
            row["label"] = f"{sample} % seed {seed}" + (", anchored" if a.anchor else "")
            rows.append(row)
            (out / f"compare_{run.name}.json").write_text(json.dumps(row, indent=2, default=float))
    text = table(rows)
    print(text)
    if a.table:
        Path(a.table).write_text(f"Scale {' x '.join(map(str, a.scale))}, DEM travel "
                                 f"{a.deflection:g} m, np {a.np}.\n\n" + text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
