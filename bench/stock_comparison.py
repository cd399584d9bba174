"""Stock LIGGGHTS models beside musen/elastic on the same beams (the fair comparison).

    PYTHONPATH=tools /usr/bin/python3 bench/stock_comparison.py [--out out/stock] [--np 1]
        [--deflection 1.5e-6] [--compositions 62 69] [--report-only]

For each composition: one flat-faced generator beam (scale 0.3 0.45 0.45,
seed 1), the static path (`tools/bpm static`, E; `--strength`, peak load and
strength), and `tools/bpm bend` with every model variant on that beam
(same rollers, time step, loading speed, travel, background damping and
analysis): musen/elastic (no contacts), stock harmonic bonds without and
with `pair gran` Hertz contacts, stock `pair gran` + sJKR cohesion without
bonds. Writes OUT/stock_comparison.json and prints the markdown table of
bench/results_stock.md. Maxwell counting and the central-force floppy modes
of each beam (liggghts_bpm.stock) go beside them.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BPM = [sys.executable, str(ROOT / "tools" / "bpm")]
VARIANTS = [  # name, bpm bend arguments
    ("musen/elastic, no contacts", ["--model", "musen", "--pair", "none"]),
    ("harmonic, no contacts", ["--model", "harmonic", "--pair", "none"]),
    ("musen/elastic + pair gran Hertz (bonded pairs touch too)", ["--model", "musen", "--pair", "gran"]),
    ("harmonic + pair gran Hertz (bonded pairs touch too)", ["--model", "harmonic", "--pair", "gran"]),
    ("pair gran + sJKR cohesion, no bonds", ["--model", "cohesion"]),
]
SCALE = ["0.3", "0.45", "0.45"]


def bpm(args, json_file):
    """tools/bpm ARGS --json JSON_FILE; an existing JSON_FILE is reused (a rerun
    adds only what is missing)."""
    if Path(json_file).exists():
        return json.loads(Path(json_file).read_text())
    cmd = BPM + args + ["--quiet", "--json", str(json_file)]
    print("$ tools/bpm " + " ".join(args), file=sys.stderr, flush=True)
    t0 = time.time()
    p = subprocess.run(cmd, cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT / "tools")),
                       capture_output=True, text=True)
    if p.returncode != 0:
        print(p.stdout[-3000:], p.stderr[-3000:], file=sys.stderr)
        return dict(error=f"exit {p.returncode}", seconds=time.time() - t0)
    res = json.loads(Path(json_file).read_text())
    res["seconds"] = time.time() - t0
    Path(json_file).write_text(json.dumps(res, default=str))
    return res


def network_counts(data):
    sys.path.insert(0, str(ROOT / "tools"))
    from liggghts_bpm.io import read_data
    from liggghts_bpm.stock import central_force_floppy_modes, contact_pairs, maxwell_count
    dat = read_data(data)
    n, nb = len(dat["radii"]), len(dat["bonds"])
    x, r, b = dat["positions"], dat["radii"], dat["bonds"]
    deg = [0] * n
    for i, j in dat["bonds"]:
        deg[i] += 1
        deg[j] += 1
    return dict(particles=n, bonds=nb, central=maxwell_count(n, nb),
                beam=maxwell_count(n, nb, constraints_per_bond=6, dof_per_node=6),
                floppy=central_force_floppy_modes(dat["positions"], dat["bonds"]),
                contacts_at_start=len(contact_pairs(dat["positions"], dat["radii"], dat["bonds"])),
                bonded_overlapping=int((np.linalg.norm(x[b[:, 0]] - x[b[:, 1]], axis=1)
                                        < r[b[:, 0]] + r[b[:, 1]]).sum()),
                under_6_bonds=sum(d < 6 for d in deg), under_3_bonds=sum(d < 3 for d in deg))


def run_all(a):
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for c in a.compositions:
        beam, summ = out / f"beam_{c}.data", out / f"beam_{c}.json"
        gen_args = ["generate", "--params", f"inputs/sample_{c}.json", "--out", str(beam),
                    "--summary", str(summ), "--flat-faces", "--scale", *SCALE]
        if not beam.exists():
            bpm(gen_args, out / f"gen_{c}.json")
        row = dict(composition=c, generate="tools/bpm " + " ".join(gen_args),
                   network=network_counts(beam))
        row["static"] = bpm(["static", "--data", str(beam)], out / f"static_{c}.json")
        row["static_strength"] = bpm(["static", "--data", str(beam), "--strength"],
                                     out / f"strength_{c}.json")
        row["dem"] = {}
        for name, args in VARIANTS:
            tag = args[1] + "_" + (args[3] if len(args) > 3 else "gran_cohesion")
            rd = out / f"bend_{c}_{tag}"
            bend = ["bend", "--data", str(beam), "--out", str(rd), *args,
                    "--deflection", str(a.deflection), "--np", str(a.np)]
            res = bpm(bend, out / f"bend_{c}_{tag}.json")
            res["command"] = "tools/bpm " + " ".join(bend)
            row["dem"][name] = res
            (out / "stock_comparison.json").write_text(json.dumps(rows + [row], indent=1, default=str))
        rows.append(row)
    meta = dict(machine=f"{platform.node()} {platform.processor() or platform.machine()}, "
                        f"{os.cpu_count()} cores", date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                np=a.np, deflection=a.deflection, rows=rows)
    (out / "stock_comparison.json").write_text(json.dumps(meta, indent=1, default=str))
    return meta


def gpa(x):
    return "–" if x is None else f"{x / 1e9:.3f}"


def report(meta):
    lines = ["| vol% Cu | model | E eq. (6) | E moment zone | E determined? | kinetic/work | roller balance | "
             "F_max (mN) | strength | max pre-strain | LIGGGHTS wall (s) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in meta["rows"]:
        c = row["composition"]
        s, st = row["static"], row["static_strength"]
        lines.append(f"| {c} | static path, musen/elastic bonds (Hertz rollers) | {gpa(s.get('E_load'))} | "
                     f"{gpa(s.get('E_zone'))} | yes (linear solve) | – | – | "
                     f"{1e3 * st['F_max']:.3f} (SLA peak) | {st['strength'] / 1e6:.1f} MPa | – | "
                     f"{s.get('seconds', 0) + st.get('seconds', 0):.0f} |"
                     if "error" not in s and "error" not in st else f"| {c} | static | error | | | | | | | | |")
        for name, r in row["dem"].items():
            if "error" in r:
                lines.append(f"| {c} | {name} | run failed ({r['error']}) | | | | | | | | |")
                continue
            ok = r.get("E_determined")
            E = gpa(r["E_beam"]) if ok else f"not determined (fit {gpa(r['E_beam'])})"
            Ez = gpa(r["E_zone"]) if ok else f"(fit {gpa(r['E_zone'])})"
            why = "yes" if ok else ("NO: no linear range" if not r.get("linear_range_found")
                                   else "NO: not quasi-static")
            rl = r.get("relaxation")
            if rl and abs(rl["F_upper_end"]) > max(1e-2 * r["F_max"], 1e-4):
                why += f" (relaxed beam presses the still rollers with {1e3 * rl['F_upper_end']:.1f} mN)"
            if r.get("model") == "harmonic":
                strength = "never breaks (stock harmonic)"
            elif r.get("broken_bonds", 0) > 0.5 * r.get("bonds", 1):
                strength = (f"beam destroyed ({r['broken_bonds']} of {r['bonds']} bonds broken, "
                            f"in the relaxation)")
            elif r.get("failed"):
                strength = f"{r['strength'] / 1e6:.1f} MPa"
            else:
                strength = "no failure in the travel"
            pre = f"{r['harmonic']['max_prestrain']:.1e} ({r['harmonic']['ntypes']} types)" \
                if r.get("harmonic") else "0 (L0 at first use)" if r.get("model") == "musen" else "–"
            lines.append(f"| {c} | DEM {name} | {E} | {Ez} | {why} | {r['kinetic_fraction']:.1e} | "
                         f"{r['force_balance']:.1e} | {1e3 * r['F_max']:.3f} | {strength} | {pre} | "
                         f"{r.get('wall_seconds') or 0:.0f} |")
    lines += ["", "| vol% Cu | particles | bonds | Z | central-force floppy modes (rank of the rigidity "
              "matrix) | states of self-stress | particles with < 6 / < 3 bonds | non-bonded contacts "
              "at the start | bonded pairs overlapping (contacts under pair gran) |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in meta["rows"]:
        n = row["network"]
        lines.append(f"| {row['composition']} | {n['particles']} | {n['bonds']} | {n['central']['Z']:.3f} | "
                     f"{n['floppy']['floppy']} (rank {n['floppy']['rank']} of {n['bonds']} bonds, "
                     f"{3 * n['particles']} DOF) | {n['floppy']['self_stress']} | {n['under_6_bonds']} / "
                     f"{n['under_3_bonds']} | {n['contacts_at_start']} | {n['bonded_overlapping']} |")
    return "\n".join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="out/stock")
    p.add_argument("--np", type=int, default=1)
    p.add_argument("--deflection", type=float, default=1.5e-6)
    p.add_argument("--compositions", nargs="+", default=["62", "69"])
    p.add_argument("--report-only", action="store_true")
    a = p.parse_args()
    meta = json.loads((Path(a.out) / "stock_comparison.json").read_text()) if a.report_only \
        else run_all(a)
    print(f"machine: {meta['machine']}; date: {meta['date']}; np {meta['np']}; roller travel "
          f"{meta['deflection'] * 1e6:g} um at 10 mm/s")
    print(report(meta))


if __name__ == "__main__":
    main()
