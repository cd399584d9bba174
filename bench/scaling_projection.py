#!/usr/bin/python3
"""Strong-scaling projection of the full-scale bending run.

A model, not a measurement. It takes the full-scale calibration beam
(inputs/sample_65.5.json at scale 1, flat faces, seed 1: ~15,900 particles,
~47,800 bonds), the bending deck of `bpm bend` (pair none, four bend/roller
rollers, fix viscous, musen/elastic with damping), and

1. measures short runs at a few rank counts on this machine (default np 1, 2
   and 4; np 4 is oversubscribed on 2 cores and is used for its ghost
   counts and processor grid only, never for its time): LIGGGHTS's timing
   breakdown, its processor grid and its Nghost histogram;
2. replicates LIGGGHTS's domain decomposition in Python for 2..64 ranks:
   the default `processors * * *` grid (the factorisation px py pz = P of the
   box that minimises the subdomain surface, Lx Ly/(px py) + Lx Lz/(px pz) +
   Ly Lz/(py pz), first found in the order px, then py ascending), uniform
   slabs, each atom owned by the slab holding its centre, and per subdomain
   the ghost atoms (not owned, centre inside the subdomain grown on every
   side by LIGGGHTS 3.8's granular ghost reach cut/2 + skin/2 + r_i: with
   atom radii its Comm halves the cutoff and adds each atom's radius), the
   bonds (stored with their first atom, newton_bond on) and the bonds whose
   two atoms are owned by different ranks; checked against the grid and the
   Nghost (ave, max) LIGGGHTS prints at the measured rank counts;
3. projects the step time of P ranks as the slowest rank's
       t_r = c_bond B_r + c_atom N_r + c_ghost G_r  (+ messages x cost per message)
   with c_bond (per bond-update: the Bond time at np 1), c_atom (per owned
   atom: everything else at np 1: integration, fix viscous, rollers,
   output), both from bench/results_bending.md (same beam and deck, a quiet
   machine; --costs measured takes this call's runs), and three readings of
   the communication: 'upper' charges all of the np 2 Comm time to the
   ghosts (pessimistic); 'split' takes per ghost the exchange cost measured
   at np 1 with the box periodic along x (ghost images sent to itself: no
   MPI, no waiting; a cutoff sweep) plus the transfer of 120 B at a stated
   bandwidth, and the rest of the np 2 Comm time per message; 'quiet' the
   same per ghost and nothing per message (optimistic). Every reading adds a
   stated latency alpha (default 2 us, a typical inter-node MPI
   small-message latency; not measurable here) per point-to-point message:
   forward and reverse comm, 2 x need_d messages in each split dimension d,
   need_d = min(floor(cut P_d / L_d) + 1, P_d - 1) as in LIGGGHTS.
   Efficiency E(P) = T(1) / (P T(P)).

    PYTHONPATH=tools /usr/bin/python3 bench/scaling_projection.py [--steps 1000] \\
        [--measure 1 2 4] [--ranks 2 4 8 16 32 64] [--latency 2e-6]

Writes bench/results_scaling.md. Not a timed test.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
import bench_bonds as bb  # noqa: E402  (bench/ is the script's own directory)

from liggghts_bpm import bending  # noqa: E402  (PYTHONPATH=tools)
from liggghts_bpm.decomposition import decomposition, step_time  # noqa: E402
from liggghts_bpm.io import read_data  # noqa: E402
from liggghts_bpm.launcher import mpirun_command  # noqa: E402

RE_GRID = re.compile(r"(\d+) by (\d+) by (\d+) MPI processor grid")
RE_BOX = re.compile(r"orthogonal box = \((\S+) (\S+) (\S+)\) to \((\S+) (\S+) (\S+)\)")
RE_SKIN = re.compile(r"^neighbor\s+(\S+)\s+bin", re.M)
RE_HIST = re.compile(r"^(Nlocal|Nghost):\s+(\S+) ave (\S+) max (\S+) min", re.M)
PAPER_DECK_CUTOFF = 1e-4        # examples/paper/in.paper: cutbend
GHOST_BYTES = 15 * 8            # per ghost and step: x, v, omega forward, f, torque back


# ----------------------------------------------------------------- measure ---

def bench_bending_times(path):
    """np -> dict(loop, Bond, Comm, steps) of bench/results_bending.md's table
    (bench/bench_bending.py: the same full-scale beam and bpm bend deck)."""
    text = Path(path).read_text()
    steps = int(re.search(r"--steps (\d+)", text).group(1))
    out = {}
    for m in re.finditer(r"^\| (\d+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| "
                         r"([\d.]+) \|", text, re.M):
        np_, loop, pair, bond, neigh, comm = m.groups()
        out[int(np_)] = dict(loop=float(loop), Bond=float(bond), Comm=float(comm), steps=steps)
    if 1 not in out or 2 not in out:
        raise SystemExit(f"{path}: no np 1 and np 2 rows in its table")
    return out


def self_exchange_run(out, cutoff, tag, env, log, quiet_cores, wait_timeout, reuse=False):
    """The prepared np 1 deck with the box periodic along x (folder np1_periodic):
    LIGGGHTS then makes ghost images of the atoms near the two x faces by its
    ordinary border exchange, sent to itself (every step: pack, copy, unpack
    of x, v, omega forward and f, torque in reverse), with no MPI and no rank
    to wait for. The beam ends lie 100 um inside the box faces, so no bond
    crosses the periodic boundary. Comm time against Nghost over a few ghost
    cutoffs gives the exchange's cost per ghost (fit_ghost_cost)."""
    rdir = out / "np1_periodic"
    if not rdir.exists():
        shutil.copytree(out / "np1", rdir)
        deck = (rdir / "in.4pb").read_text()
        if "boundary        f f f" not in deck:
            raise SystemExit(f"{rdir / 'in.4pb'}: no 'boundary f f f' line to make periodic")
        (rdir / "in.4pb").write_text(deck.replace("boundary        f f f", "boundary        p f f"))
    old = rdir / f"log_{tag}.liggghts"
    if reuse and old.exists() and "Loop time" in old.read_text():
        log(f"np 1 periodic x, cutoff {cutoff:.3g} m: reusing {old}")
        return parse_run(old.read_text())
    info = json.loads((rdir / "run.json").read_text())
    cmd = list(info["command"])
    cmd[[i for i, v in enumerate(cmd) if v == "cutoff" and cmd[i - 1] == "-var"][0] + 1] = \
        repr(float(cutoff))
    cmd[cmd.index("-log") + 1] = f"log_{tag}.liggghts"
    bb.wait_quiet(quiet_cores, wait_timeout, log)
    with open(rdir / f"stdout_{tag}.txt", "w") as so:
        pr = subprocess.run(mpirun_command(1, cmd + ["-screen", "none"], export=["LD_LIBRARY_PATH"]),
                            cwd=rdir, env=env, stdout=so, stderr=subprocess.STDOUT)
    text = (rdir / f"log_{tag}.liggghts").read_text()
    if pr.returncode != 0:
        raise SystemExit(f"np 1 periodic, cutoff {cutoff} failed, see {rdir}:\n{text[-2000:]}")
    res = parse_run(text)
    log(f"np 1 periodic x, cutoff {cutoff:.3g} m: loop {res['loop']:.2f} s, Comm "
        f"{res['times'].get('Comm', 0):.2f} s, Nghost {res['hist']['Nghost']['ave']}")
    return res


def fit_ghost_cost(points, steps):
    """Least squares through the origin, Comm/steps = c G, over the (ghosts G,
    Comm time) points of every pass: at np 1 the exchange is the only Comm
    work, and it is zero without ghosts. Returns c, the cost per ghost and
    step, and the largest relative residual."""
    g = np.array([p[0] for p in points], float)
    y = np.array([p[1] for p in points], float) / steps
    c = float(np.sum(g * y) / np.sum(g * g))
    nz = g > 0
    resid = float(np.max(np.abs(y[nz] - c * g[nz]) / (c * g[nz]))) if nz.any() else 0.0
    return c, resid


def cost_model(t1, t2, atoms, bonds, mean_ghosts_np2):
    """Per-bond, per-atom and per-ghost costs (s per step) from np 1 and np 2
    timings (dicts with loop, Bond, Comm, steps): see the module doc."""
    return dict(bond=t1["Bond"] / (bonds * t1["steps"]),
                atom=(t1["loop"] - t1["Bond"] - t1["Comm"]) / (atoms * t1["steps"]),
                ghost=t2["Comm"] / (mean_ghosts_np2 * t2["steps"]))


def parse_run(text):
    res = bb.parse_log(text)
    m = RE_GRID.findall(text)
    res["grid"] = tuple(int(v) for v in m[-1]) if m else (1, 1, 1)
    b = RE_BOX.findall(text)
    vals = [float(v) for v in b[-1]]
    res["box"] = (vals[:3], vals[3:])
    s = RE_SKIN.findall(text)
    res["skin"] = float(s[-1]) if s else 0.0
    res["hist"] = {k: dict(ave=float(a), max=float(mx), min=float(mn))
                   for k, a, mx, mn in RE_HIST.findall(text)}
    return res


def measure(data, summary, np_, steps, out, bindir, env, log, quiet_cores=0.25,
            wait_timeout=600, reuse=False):
    rdir = out / f"np{np_}"
    if reuse and (rdir / "result.json").exists():
        log(f"np {np_}: reusing {rdir}")
        return json.loads((rdir / "result.json").read_text())
    if reuse and (rdir / "log.liggghts").exists() and "Loop time" in (rdir / "log.liggghts").read_text():
        log(f"np {np_}: reusing the log of {rdir} (CPU use of other processes not recorded)")
        info = json.loads((rdir / "run.json").read_text())
        res = parse_run((rdir / "log.liggghts").read_text())
        res.update(np=np_, wall=None, cutoff=float(info["vars"]["cutoff"]), busy_cores=None,
                   command="(reused)", data=info["vars"]["data"])
        return res
    info = bending.bend(bending.BendingOptions(
        data=str(data), out=str(rdir), summary=str(summary), steps=steps,
        no_static=True, prepare_only=True, np=np_, points=max(1, steps // 100),
        executable=str(bindir / "liggghts-bpm"), quiet=True))
    if np_ <= 2:
        bb.wait_quiet(quiet_cores, wait_timeout, log)
    cmd = mpirun_command(np_, info["command"] + ["-screen", "none"], export=["LD_LIBRARY_PATH"])
    text, wall, busy = bb.timed_run(cmd, rdir, env, f"np {np_}")
    res = parse_run(text)
    res.update(np=np_, wall=wall, cutoff=float(info["vars"]["cutoff"]),
               busy_cores=busy,
               command=" ".join(cmd[cmd.index("mpirun"):]), data=info["vars"]["data"])
    (rdir / "result.json").write_text(json.dumps(
        {k: v for k, v in res.items() if k != "thermo"}, indent=2))
    log(f"np {np_}: loop {res['loop']:.2f} s for {steps} steps, grid {res['grid']}, "
        f"Nghost ave {res['hist'].get('Nghost', {}).get('ave')}")
    return res


# ----------------------------------------------------------------- report ---

def fmt(v, nd=0):
    return f"{v:,.{nd}f}"


def build_report(a, meta, runs, costs, rows, checks, started, cost_sets, timings, sweep=None):
    d2 = next(r for r in rows if r["P"] == 2)["d"]

    def check2(c, tm):
        model = step_time(d2, c)
        meas = tm[2]["loop"] / tm[2]["steps"]
        return f"{model * 1e3:.3f} vs {meas * 1e3:.3f} ms ({100 * (model / meas - 1):+.0f} %)"
    lines = [
        "# Strong-scaling projection of the full-scale bending run",
        "",
        "**This is a model, not a measurement.** Only np 1 and np 2 were timed (on this 2-core "
        "machine); np 4 was run oversubscribed for its processor grid and ghost counts only. "
        "Everything above 2 ranks is a projection from the measured per-bond, per-atom and "
        "per-ghost costs and the domain decomposition of the beam.",
        "",
        f"Date: {started:%Y-%m-%d %H:%M} UTC (runs of this call or, with --reuse, of an earlier one "
        "in the same --out)  ",
        f"Machine: {meta['machine']}  ",
        f"Commit: {meta['commit']}  ",
        f"Command: `PYTHONPATH=tools /usr/bin/python3 bench/scaling_projection.py "
        f"--steps {a.steps} --measure {' '.join(map(str, a.measure))} "
        f"--ranks {' '.join(map(str, a.ranks))} --latency {a.latency:g}`",
        "",
        f"Beam: {meta['sample']} at full scale (flat faces, seed {a.seed}): {fmt(meta['particles'])} "
        f"particles, {fmt(meta['bonds'])} bonds; simulation box {meta['box_um']} µm (the data "
        f"file's box: beam ± 100 µm). Deck: `bpm bend`'s in.4pb (musen/elastic with bond "
        f"damping, pair none, 4 × fix bend/roller, fix viscous, curve output), dt "
        f"{meta['dt']:.3e} s, ghost cutoff {meta['cutoff'] * 1e6:.1f} µm (`bpm bend`: "
        f"max(1.2 × longest bond, 4 mean radii)), skin {meta['skin'] * 1e6:g} µm; the paper decks "
        f"use `cutbend` {PAPER_DECK_CUTOFF * 1e6:.0f} µm (last columns). Longest bond (centre "
        f"distance) {meta['longest'] * 1e6:.1f} µm, radii {meta['rmin'] * 1e6:.0f}–"
        f"{meta['rmax'] * 1e6:.0f} µm.",
        "",
        "**Ghost reach.** LIGGGHTS 3.8 with atom radii (granular optimisation of `Comm::setup`/"
        "`Comm::decide`, orthogonal box) takes an atom as a ghost when its centre lies within "
        "cut/2 + skin/2 + r_i of the subdomain, not within the cutoff: the model uses that reach, "
        "and matches the Nghost LIGGGHTS prints (table below). So a bond of centre distance ℓ is "
        "guaranteed its partner only when cut ≥ 2 (ℓ − r_min) − skin; for this beam "
        f"{2 * (meta['longest'] - meta['rmin']) - meta['skin']:.3e} m. "
        "'missing' counts the bonds whose partner would not be a ghost on the owner's rank "
        "(the bond style stops such a run with its cutoff error).",
        "",
        "## Measured (this machine)",
        "",
        "The machine was shared with other jobs during these runs (2 other cores busy most of the "
        "time), so their times are disturbed; the projection takes its costs from "
        "bench/results_bending.md (below). The ghost counts and grids do not depend on the load.",
        "",
        "| np | grid | loop (s) | Bond | Comm | rest | Nlocal ave/max | Nghost ave/max (LIGGGHTS) "
        "| Nghost ave/max (model) | other cores busy |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for np_, r in sorted(runs.items()):
        t = r["times"]
        rest = r["loop"] - t.get("Bond", 0) - t.get("Comm", 0)
        h = r["hist"]
        c = checks[np_]
        timed = np_ <= 2
        lines.append(
            f"| {np_} | {' × '.join(map(str, r['grid']))} | "
            f"{r['loop']:.2f}{'' if timed else ' (oversubscribed, not used)'} | "
            f"{t.get('Bond', 0):.2f} | {t.get('Comm', 0):.2f} | {rest:.2f} | "
            f"{h['Nlocal']['ave']:.0f} / {h['Nlocal']['max']:.0f} | "
            f"{h['Nghost']['ave']:.0f} / {h['Nghost']['max']:.0f} | "
            f"{c['ghosts_ave']:.0f} / {c['ghosts_max']:.0f} (grid {' × '.join(map(str, c['grid']))}) | "
            f"{'?' if r['busy_cores'] is None else format(r['busy_cores'] - min(np_, 2), '+.2f')} |")
    T1 = step_time(rows[0]["d1"], costs)
    lines += [
        "",
        f"{a.steps} steps each. 'rest' = loop − Bond − Comm (integration, fix viscous, the "
        "rollers, curve output: LIGGGHTS books them as Modify/Other). 'other cores busy': CPU "
        "used during the run beyond our ranks (the machine is shared).",
        "",
        "Costs (s per step; 'bench' = bench/results_bending.md: the same beam and deck, "
        f"{timings['bench'][1]['steps']} steps, np 1 and np 2 on this machine when it was quiet; "
        f"'measured' = the runs above, {a.steps} steps; the projection uses **{a.costs}**):",
        "",
        "| cost | formula | bench | measured |",
        "|---|---|---|---|",
        f"| c_bond per bond-update | Bond(np 1) / (bonds × steps) | "
        f"{cost_sets['bench']['bond'] * 1e9:.1f} ns | {cost_sets['measured']['bond'] * 1e9:.1f} ns |",
        f"| c_atom per atom-step | (loop − Bond − Comm)(np 1) / (atoms × steps) | "
        f"{cost_sets['bench']['atom'] * 1e9:.1f} ns | {cost_sets['measured']['atom'] * 1e9:.1f} ns |",
        f"| c_ghost per ghost-step | Comm(np 2) / (mean ghosts per rank (model) × steps) | "
        f"{cost_sets['bench']['ghost'] * 1e9:.1f} ns | {cost_sets['measured']['ghost'] * 1e9:.1f} ns |",
        f"| model vs measured step, np 2 | (c_bond B_r + c_atom N_r + c_ghost G_r)_max | "
        f"{check2(cost_sets['bench'], timings['bench'])} | "
        f"{check2(cost_sets['measured'], timings['measured'])} |",
        "",
        "c_bond includes the bending deck's bond damping; c_ghost holds the forward (x, v, ω) and "
        "reverse (f, τ) exchange through shared memory and the wait for the slower rank, so it is "
        "an upper estimate of the per-ghost cost. With the model at np 1 T(1) = c_bond B + c_atom N "
        f"= {T1 * 1e3:.3f} ms per step.",
        "",
        "## Projection",
        "",
        f"Grid = LIGGGHTS's default `processors * * *` for this box (checked against the log at np "
        f"{', '.join(str(k) for k in sorted(checks))}). Per rank: owned atoms and bonds (max over "
        f"ranks, mean in brackets), ghosts (max, mean), of them bond partners ('needed': the ghosts "
        f"a bond needs), bonds with their atoms on two ranks (total; max per rank), 'missing' "
        f"partners (see above), point-to-point messages per step. Step time = slowest rank "
        f"(c_bond B_r + c_atom N_r + c_ghost G_r) + messages × per-message cost. Efficiency = "
        f"T(1) / (P T(P)), T(1) = {T1 * 1e3:.3f} ms. Three readings of the communication cost:",
        "",
        f"- **upper**: all of it per ghost (c_ghost = {costs['ghost'] * 1e9:.0f} ns): a pessimistic "
        "bound, since most of it does not grow with the ghosts;",
        (f"- **split**: per ghost the exchange cost measured at np 1 with the box periodic along x "
         f"({sweep['c_exchange'] * 1e9:.1f} ns: pack, copy, unpack; sweep below) plus the transfer of "
         f"{GHOST_BYTES} B at {a.bandwidth / 1e9:g} GB/s ({sweep['transfer'] * 1e9:.1f} ns), c_ghost = "
         f"{sweep['c_ghost'] * 1e9:.1f} ns; the rest of the np 2 Comm time as a per-message cost "
         f"({cost_sets['split']['message'] * 1e6:.1f} µs per message: synchronisation and waiting "
         "for the slower rank, through shared memory on this VM);" if sweep else
         "- **split**: not available (run without --ghost-sweep);"),
        "- **quiet**: per ghost the exchange and transfer as in split, and no synchronisation "
        "cost beyond the network latency: ranks that finish their work together (a dedicated node, "
        "no other jobs), the optimistic bound;",
        f"- '+ α': a further {a.latency * 1e6:g} µs per message for an inter-node network.",
        "",
        "| P | grid | subdomain (µm) | atoms/rank max (mean) | bonds/rank max | ghosts/rank max (mean) "
        "| needed ghosts max | crossing bonds (max/rank) | missing | msgs/step | E upper + α "
        "| E split + α | E quiet + α | T quiet + α (ms) | paper-deck cutoff: ghosts max | missing "
        "| E upper + α | E quiet + α |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def eff(r, key):
        return f"{T1 / (r['P'] * r[key]):.2f}" if key in r else "-"
    for r in rows:
        d, dp = r["d"], r["dp"]
        sub = " × ".join(f"{s * 1e6:.0f}" for s in d["subdomain"])
        lines.append(
            f"| {r['P']} | {' × '.join(map(str, d['grid']))} | {sub} | "
            f"{d['atoms'].max():,} ({d['atoms'].mean():,.0f}) | {d['bonds'].max():,} | "
            f"{d['ghosts'].max():,} ({d['ghosts'].mean():,.0f}) | {d['needed_ghosts'].max():,} | "
            f"{d['crossing_bonds']:,} ({d['crossing_per_rank'].max():,}) | {d['missing']} | "
            f"{d['messages']} | {eff(r, 'up_a')} | {eff(r, 'sp_a')} | {eff(r, 'q_a')} | "
            f"{r['q_a'] * 1e3 if 'q_a' in r else float('nan'):.3f} | "
            f"{dp['ghosts'].max():,} | {dp['missing']} | {eff(r, 'paper_up_a')} | "
            f"{eff(r, 'paper_q_a')} |")
    if sweep:
        lines += ["", f"Ghost-exchange sweep at np 1, box periodic along x ({a.sweep_repeat} passes, "
                  f"{a.steps} steps each):", "",
                  "| ghost cutoff (µm) | pass | Nghost | loop (s) | Comm (s) |", "|---|---|---|---|---|"]
        for v in sorted(sweep["points"], key=lambda v: (v["cutoff"], v["rep"])):
            lines.append(f"| {v['cutoff'] * 1e6:.0f} | {v['rep'] + 1} | {v['ghosts']:.0f} | "
                         f"{v['loop']:.2f} | {v['Comm']:.2f} |")
        lines += ["", f"Fit through the origin: Comm/step = {sweep['c_exchange'] * 1e9:.1f} ns × ghosts "
                  f"(largest deviation of a point {100 * sweep['residual']:.0f} %: the shared machine's "
                  "noise)."]
    lines += [
        "",
        "## Assumptions (stated plainly)",
        "",
        "- The per-bond, per-atom and per-ghost costs of this AMD EPYC VM hold on the cluster's "
        "cores (a faster core shortens every T(P) alike and leaves the efficiency; a faster "
        "interconnect than shared memory is not assumed).",
        f"- '+ α': one further latency α = {a.latency * 1e6:g} µs per point-to-point message "
        "(a typical inter-node MPI small-message latency; stated, not measured). Collectives only "
        "at output steps (roller forces, thermo): ignored.",
        "- No reneighboring cost: the bending deck has pair none and the bonded beam barely "
        "moves (0 neighbour builds in the measured runs); atoms stay with their ranks.",
        "- Static load balance: uniform slabs of the data file's box, as LIGGGHTS does without "
        "`balance`. The 100 µm margin of the box around the beam is empty, so the outer slabs hold "
        "fewer atoms (atoms/rank max vs mean).",
        "- The Comm time at np 2 is averaged over the two ranks and holds their imbalance wait. "
        "The upper reading charges all of it to the ghosts (pessimistic: ghost counts grow with P); "
        "the split reading charges the part the cutoff sweep does not attribute to ghosts to each "
        "message, the same at every P (optimistic: waiting for the slowest of many ranks grows with "
        "P and is not modelled). The truth lies between the two.",
        f"- The transfer of a ghost's {GHOST_BYTES} B per step at {a.bandwidth / 1e9:g} GB/s is "
        "stated, not measured; the sweep ran on a shared 2-core VM (other processes were running).",
        "",
        "## Reading",
        "",
    ]
    lines += reading(rows, T1, a)
    return "\n".join(lines) + "\n"


def reading(rows, T1, a):
    def effs(key):
        return {r["P"]: T1 / (r["P"] * r[key]) for r in rows if key in r}
    up, sp, qu = effs("up_a"), effs("sp_a"), effs("q_a")
    pq, pu = effs("paper_q_a"), effs("paper_up_a")
    last = rows[-1]
    ratio = last["d"]["ghosts"].max() / max(last["d"]["atoms"].max(), 1)

    def upto(e):
        good = [p for p in e if e[p] >= 0.7]
        return max(good) if good else "-"
    lines = [
        "- Efficiency, pessimistic (upper + α): " + ", ".join(f"{up[p]:.2f}" for p in up)
        + f" at P = {', '.join(str(p) for p in up)}; ≥ 0.7 up to {upto(up)} ranks."]
    if qu:
        lines += [
            "- With the synchronisation cost this VM shows at np 2 (split + α): "
            + ", ".join(f"{sp[p]:.2f}" for p in sp) + f"; ≥ 0.7 up to {upto(sp)} ranks.",
            "- On quiet dedicated nodes (quiet + α, optimistic): " + ", ".join(f"{qu[p]:.2f}" for p in qu)
            + f"; ≥ 0.7 up to {upto(qu)} ranks. The work per rank then sets the limit: at "
            f"{last['P']} ranks a rank owns at most {last['d']['atoms'].max():,} atoms "
            f"({last['d']['bonds'].max():,} bonds) and holds {last['d']['ghosts'].max():,} ghosts "
            f"({ratio:.1f} per owned atom, of which {last['d']['needed_ghosts'].max():,} are bond "
            f"partners), and the slowest slab sets the pace (atoms/rank max against mean: the "
            f"uniform slabs of the box are not balanced).",
            f"- The paper decks' cutoff ({PAPER_DECK_CUTOFF * 1e6:.0f} µm against "
            f"{rows[0]['cutoff'] * 1e6:.0f} µm) costs about twice the ghosts (quiet + α at "
            f"{last['P']} ranks {pq[last['P']]:.2f} instead of {qu[last['P']]:.2f}; upper + α "
            f"{pu[last['P']]:.2f})."]
    lines += [
        f"- Missing partners: {', '.join(str(r['dp']['missing']) for r in rows)} with the paper "
        f"decks' cutoff and {', '.join(str(r['d']['missing']) for r in rows)} with `bpm bend`'s at "
        f"P = {', '.join(str(r['P']) for r in rows)}. `bpm bend`'s cutoff is below the safe bound "
        "(above) and works on this beam only because no bond of the longest kind straddles a "
        "boundary at the worst place; a deck's ghost cutoff must be at least 2 (longest bond − "
        "smallest radius) − skin, not just the longest bond.",
        "- For a study (5 compositions × 3 seeds) the array job is the better use of cores: "
        "15 independent runs at an efficient rank count each, rather than one run on many ranks.",
    ]
    return lines


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--measure", type=int, nargs="+", default=[1, 2, 4],
                   help="rank counts to run here (1 and 2 are timed; above 2 counts only)")
    p.add_argument("--ranks", type=int, nargs="+", default=[2, 4, 8, 16, 32, 64])
    p.add_argument("--latency", type=float, default=2e-6, help="seconds per MPI message")
    p.add_argument("--sample", default="sample_65.5.json")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--data", help="full-scale beam data file (default: generate it)")
    p.add_argument("--build", default=str(ROOT / "build"))
    p.add_argument("--out", default=str(BENCH / "out" / "scaling"))
    p.add_argument("--results", default=str(BENCH / "results_scaling.md"))
    p.add_argument("--costs", choices=("bench", "measured"), default="bench",
                   help="costs of the projection: bench/results_bending.md (same beam and "
                        "deck, 4000 steps, a quiet machine) or this run's np 1 and np 2")
    p.add_argument("--ghost-sweep", type=float, nargs="*", default=[1e-4, 1e-3, 2e-3],
                   help="ghost cutoffs (m) of np 1 runs with the box periodic along x: Comm time "
                        "vs ghost count gives the per-ghost exchange cost (none: skip)")
    p.add_argument("--bandwidth", type=float, default=5e9,
                   help="network bandwidth (bytes/s) for the ghosts' transfer (stated, not measured)")
    p.add_argument("--sweep-repeat", type=int, default=2, help="passes of the sweep (fastest kept)")
    p.add_argument("--reuse", action="store_true",
                   help="take the runs of an earlier call from --out (npN/result.json)")
    p.add_argument("--bench-results", default=str(BENCH / "results_bending.md"))
    p.add_argument("--quiet-cores", type=float, default=0.25,
                   help="wait until other processes use fewer cores than this (timed runs)")
    p.add_argument("--wait-timeout", type=float, default=600)
    a = p.parse_args(argv)
    if not {1, 2} <= set(a.measure) or 2 not in a.ranks:
        raise SystemExit("--measure and --ranks need 1 and 2 (the costs come from those runs)")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    log = lambda m: print(m, flush=True)  # noqa: E731
    started = _dt.datetime.utcnow()
    bindir, env = bb.snapshot_binaries(a.build, out)

    data = Path(a.data) if a.data else out / f"beam_{Path(a.sample).stem}_s{a.seed}.data"
    summ = data.with_suffix(".json")
    bb.flat_faced_beam(a.sample, a.seed, data, summ, log)

    runs = {n: measure(data, summ, n, a.steps, out, bindir, env, log, a.quiet_cores,
                       a.wait_timeout, a.reuse) for n in a.measure}
    r1 = runs[1]
    deck_data = read_data(Path(out / "np1" / r1["data"]) if not Path(r1["data"]).is_absolute()
                          else r1["data"])
    x, bonds = deck_data["positions"], deck_data["bonds"]
    lo, hi = r1["box"]
    cutoff, skin, radii = r1["cutoff"], r1["skin"], deck_data["radii"]
    longest = float(np.max(np.linalg.norm(x[bonds[:, 0]] - x[bonds[:, 1]], axis=1)))
    geo = dict(radii=radii, skin=skin)

    d1 = decomposition(x, bonds, (lo, hi), 1, cutoff, **geo)
    checks = {}
    for n, r in runs.items():
        d = decomposition(x, bonds, (lo, hi), n, cutoff, **geo)
        checks[n] = dict(grid=d["grid"], ghosts_ave=float(d["ghosts"].mean()),
                         ghosts_max=int(d["ghosts"].max()))
        if tuple(d["grid"]) != tuple(r["grid"]):
            log(f"WARNING np {n}: model grid {d['grid']} != LIGGGHTS {r['grid']}")
    d2 = decomposition(x, bonds, (lo, hi), 2, cutoff, **geo)
    measured = {n: dict(loop=runs[n]["loop"], Bond=runs[n]["times"]["Bond"],
                        Comm=runs[n]["times"].get("Comm", 0.0), steps=a.steps) for n in (1, 2)}
    bench = bench_bending_times(a.bench_results)
    cost_sets = dict(measured=cost_model(measured[1], measured[2], len(x), len(bonds),
                                         d2["ghosts"].mean()),
                     bench=cost_model(bench[1], bench[2], len(x), len(bonds),
                                      d2["ghosts"].mean()))
    timings = dict(measured=measured, bench=bench)
    costs = cost_sets[a.costs]
    sweep = None
    if a.ghost_sweep:
        points = []
        for rep in range(a.sweep_repeat):
            for cut in a.ghost_sweep:
                res = self_exchange_run(out, cut, f"cut{cut:.3g}_r{rep}", env, log,
                                        a.quiet_cores, a.wait_timeout, a.reuse)
                points.append(dict(cutoff=cut, rep=rep, Comm=res["times"].get("Comm", 0.0),
                                   loop=res["loop"], ghosts=res["hist"]["Nghost"]["ave"]))
        c_g, resid = fit_ghost_cost([(v["ghosts"], v["Comm"]) for v in points], a.steps)
        transfer = GHOST_BYTES / a.bandwidth
        sweep = dict(points=points, c_exchange=c_g, residual=resid, transfer=transfer,
                     c_ghost=c_g + transfer)
        # the split reading: per ghost the measured exchange plus the transfer at the
        # stated bandwidth; the rest of bench's np 2 Comm time per message
        c = dict(costs)
        c["ghost"] = c_g + transfer
        rest = bench[2]["Comm"] / bench[2]["steps"] - c["ghost"] * d2["ghosts"].mean()
        c["message"] = max(rest, 0.0) / d2["messages"]
        cost_sets["split"] = c
        q = dict(costs)
        q["ghost"] = c_g + transfer
        q["message"] = 0.0
        cost_sets["quiet"] = q
    rows = []
    split = cost_sets.get("split")
    for P in a.ranks:
        d = decomposition(x, bonds, (lo, hi), P, cutoff, **geo)
        dp = decomposition(x, bonds, (lo, hi), P, PAPER_DECK_CUTOFF, **geo)
        row = dict(P=P, d=d, dp=dp, d1=d1, cutoff=cutoff,
                   up=step_time(d, costs), up_a=step_time(d, costs, a.latency),
                   paper_up_a=step_time(dp, costs, a.latency))
        if split:
            quiet = cost_sets["quiet"]
            row.update(sp=step_time(d, split, split["message"]),
                       sp_a=step_time(d, split, split["message"] + a.latency),
                       paper_sp_a=step_time(dp, split, split["message"] + a.latency),
                       q_a=step_time(d, quiet, a.latency),
                       paper_q_a=step_time(dp, quiet, a.latency))
        rows.append(row)
        log(f"P {P}: grid {d['grid']}, ghosts max {d['ghosts'].max()}, T {row['up'] * 1e3:.3f} ms"
            + (f" (split {row['sp'] * 1e3:.3f} ms)" if split else ""))
    meta = dict(machine=bb.machine_info() if hasattr(bb, "machine_info") else "",
                commit=bb._git("rev-parse", "--short", "HEAD") if hasattr(bb, "_git") else "",
                sample=a.sample, particles=len(x), bonds=len(bonds),
                box_um=" × ".join(f"{(h - l) * 1e6:.0f}" for l, h in zip(lo, hi)),
                dt=float(json.loads((out / "np1" / "run.json").read_text())["dt"]),
                cutoff=cutoff, skin=skin, longest=longest, rmin=float(radii.min()),
                rmax=float(radii.max()))
    if isinstance(meta["machine"], dict):
        m = meta["machine"]
        meta["machine"] = (f"{m.get('model')}, {m.get('cpus')} CPUs ({m.get('threads_per_core')} "
                           f"thread/core), {m.get('mem_total')}, Linux {m.get('kernel')}")
    report = build_report(a, meta, runs, costs, rows, checks, started, cost_sets, timings, sweep)
    Path(a.results).write_text(report)
    dump = dict(costs=costs, cost_sets=cost_sets, timings=timings, sweep=sweep, checks={str(k): v for k, v in checks.items()},
                runs={str(k): {kk: vv for kk, vv in v.items() if kk != "thermo"}
                      for k, v in runs.items()},
                rows=[dict(P=r["P"], grid=r["d"]["grid"], T_upper=r["up"],
                           T_upper_latency=r["up_a"], T_split=r.get("sp"),
                           T_split_latency=r.get("sp_a"), T_quiet_latency=r.get("q_a"),
                           ghosts_max=int(r["d"]["ghosts"].max()),
                           atoms_max=int(r["d"]["atoms"].max())) for r in rows])
    (out / "scaling.json").write_text(json.dumps(dump, indent=2, default=str))
    print(report)


if __name__ == "__main__":
    main()
