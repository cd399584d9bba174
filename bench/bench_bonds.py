#!/usr/bin/python3
"""Paper-scale bond benchmark for liggghts-bpm.

One invocation:
  1. builds a jittered fcc lattice of 17,269 copper spheres filling a
     4270 x 256 x 235 um beam, bonds nearest neighbours closest first (at most
     6 per particle, ~50k bonds) and writes it once with write_data;
  2. runs N steps (default 5000) of three configurations with that topology
     at each MPI size (default np 1 and 2):
       (a) harmonic_gran : stock bond_style harmonic + pair gran Hertz
       (b) musen_gran    : bond_style musen/elastic + pair gran Hertz
       (c) musen_none    : bond_style musen/elastic + pair_style none
       (d) harmonic_none : bond_style harmonic + pair_style none (reference,
                           and the memory baseline for the bond history)
  3. parses LIGGGHTS's "Loop time" and timing breakdown, the memory line and
     /usr/bin/time -v's max RSS, prints a table with throughputs, ratios and
     the benchmark's targets, and writes it to bench/results.md (and into the
     results section of bench/README.md);
  4. optionally (--profile) profiles a shorter np 1 run of (c) with perf
     (valgrind --tool=callgrind if perf cannot record) into
     bench/profile_before.txt.

Before each timed run it waits until the machine is quiet (other processes
using < --quiet-cores of CPU, from /proc/stat), and it records how much CPU
other processes used during each run.

The binaries are copied into bench/out/bin first (and run with
LD_LIBRARY_PATH pointing there), so a rebuild of build/ during the benchmark
does not change what is measured.

  PYTHONPATH=tools /usr/bin/python3 bench/bench_bonds.py [--steps 5000] [--np 1 2] [--profile]

(PYTHONPATH=tools: it uses the liggghts_bpm package's data writer and launcher.)
"""
from __future__ import annotations

import argparse
import datetime as _dt
import hashlib
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
try:
    from liggghts_bpm.io import DataFile, write_data
    from liggghts_bpm.launcher import liggghts_command, mpirun_command
except ImportError:
    sys.exit("bench/bench_bonds.py uses the liggghts_bpm package (tools/): run it as "
             "PYTHONPATH=tools /usr/bin/python3 bench/bench_bonds.py")

# ---------------------------------------------------------------- sample ---

N_PARTICLES = 17269
BEAM = (4270e-6, 256e-6, 235e-6)        # m
DENSITY = 8930.0                         # copper, kg/m^3
E_B, NU_B, D_B = 6e9, 0.3, 20e-6         # bond_coeff 1 6e9 0.3 1e12 1e12 20e-6
MAX_COORD = 6
# fcc nearest-neighbour offsets on the half-spacing grid (forward half)
FCC_HALF = np.array([(1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1)])

CONFIGS = {
    "harmonic_gran": ("a", "in.harmonic_gran", "bond harmonic + pair gran hertz"),
    "musen_gran": ("b", "in.musen_gran", "bond musen/elastic + pair gran hertz"),
    "musen_none": ("c", "in.musen_none", "bond musen/elastic + pair none"),
    "harmonic_none": ("d", "in.harmonic_none", "reference: bond harmonic + pair none"),
}
HISTORY_BYTES = 16 * 8                  # musen/elastic: 14 doubles + partner tag + centre distance


def choose_lattice(n_target, beam):
    """Half-grid spacing h and grid counts of the fcc lattice (sites with
    i+j+k even) whose extent (n-1) h + d, d = sqrt(2) h the nn distance,
    fits the beam best with at least n_target sites."""
    best = None
    for h in np.arange(15e-6, 25e-6, 0.0005e-6):
        d = math.sqrt(2.0) * h
        n = [int(math.floor((L - d) / h + 1e-9)) + 1 for L in beam]
        total = n[0] * n[1] * n[2]
        count = (total + (n[0] % 2) * (n[1] % 2) * (n[2] % 2)) // 2
        if count < n_target:
            continue
        ext = [(k - 1) * h + d for k in n]
        mismatch = sum(abs(e - L) / L for e, L in zip(ext, beam))
        score = (count - n_target) / n_target + mismatch
        if best is None or score < best[0]:
            best = (score, h, n, count, ext)
    return best[1:]


def build_sample(path, seed=20240605, jitter=0.01, dscale=1.0, vsigma=0.05):
    """Jittered fcc lattice of monodisperse copper spheres with bonds to the
    nearest neighbours, closest pairs first, at most MAX_COORD per sphere."""
    rng = np.random.default_rng(seed)
    h, n, count, ext = choose_lattice(N_PARTICLES, BEAM)
    nn = math.sqrt(2.0) * h
    diam = dscale * nn
    ijk = np.array([(i, j, k) for i in range(n[0]) for j in range(n[1])
                    for k in range(n[2]) if (i + j + k) % 2 == 0])
    # vacancies: remove random sites down to exactly N_PARTICLES
    keep = np.sort(rng.choice(len(ijk), N_PARTICLES, replace=False))
    ijk = ijk[keep]
    grid = -np.ones(n, dtype=np.int64)
    grid[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = np.arange(len(ijk))
    x = ijk * h + diam / 2 + rng.uniform(-jitter * nn, jitter * nn, size=ijk.shape)

    pairs = []
    for off in FCC_HALF:
        o = ijk + off
        ok = np.all((o >= 0) & (o < np.array(n)), axis=1)
        j = np.full(len(ijk), -1)
        j[ok] = grid[o[ok, 0], o[ok, 1], o[ok, 2]]
        sel = j >= 0
        pairs.append(np.stack([np.nonzero(sel)[0], j[sel]], axis=1))
    pairs = np.concatenate(pairs)
    dist = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    order = np.argsort(dist, kind="stable")
    deg = np.zeros(len(x), dtype=int)
    chosen = []
    for p in order:
        a, b = pairs[p]
        if deg[a] < MAX_COORD and deg[b] < MAX_COORD:
            deg[a] += 1
            deg[b] += 1
            chosen.append(p)
    chosen = np.array(chosen)
    bonds = pairs[chosen]                 # first atom (lattice-forward site) owns the bond
    blen = dist[chosen]
    overlap = diam - dist                 # all nn pairs (bonded or not)

    v = rng.normal(0.0, vsigma, size=x.shape)
    w = rng.normal(0.0, vsigma / (diam / 2), size=x.shape)
    margin = 2 * diam
    box = [(x[:, k].min() - margin, x[:, k].max() + margin) for k in range(3)]
    write_data(path, DataFile(x, diam, DENSITY, bonds, box, velocities=v, omegas=w,
               title="liggghts-bpm bond benchmark: jittered fcc copper beam"))

    r = diam / 2
    rb = min(D_B, diam) / 2
    L0 = blen - 2 * math.sqrt(r * r - rb * rb)          # 'length surface'
    A = math.pi * rb * rb
    k_n = E_B * A / L0.mean()
    owned = np.bincount(bonds[:, 0], minlength=len(x))
    return dict(
        particles=int(len(x)), bonds=int(len(bonds)),
        mean_coordination=float(2 * len(bonds) / len(x)),
        coordination_histogram={int(c): int(m) for c, m in
                                zip(*np.unique(deg, return_counts=True))},
        max_bonds_owned_per_atom=int(owned.max()),
        mean_bonds_owned_per_atom=float(owned.mean()),
        lattice="fcc (jittered), grid %d x %d x %d half-cells" % tuple(n),
        half_spacing=h, nn_distance=nn, diameter=diam, density=DENSITY,
        jitter_halfwidth=jitter * nn, sites=int(count),
        vacancies=int(count - N_PARTICLES),
        extent=[float(x[:, k].max() - x[:, k].min() + diam) for k in range(3)],
        beam=list(BEAM),
        bond_length_center=dict(min=float(blen.min()), mean=float(blen.mean()),
                                max=float(blen.max())),
        bond_L0_surface_mean=float(L0.mean()),
        bond_area=A, k_n=k_n,
        harmonic_K=k_n / 2.0, harmonic_R0=float(blen.mean()),
        nn_pairs=int(len(pairs)),
        initial_contacts=int(np.sum(overlap > 0)),
        initial_bonded_contacts=int(np.sum(overlap[chosen] > 0)),
        max_initial_overlap=float(overlap.max()),
        velocity_sigma=vsigma, omega_sigma=vsigma / r,
        box=[list(b) for b in box],
    )


# ----------------------------------------------------------- machine state ---

def cpu_jiffies():
    with open("/proc/stat") as f:
        v = [int(t) for t in f.readline().split()[1:]]
    busy = v[0] + v[1] + v[2] + v[5] + v[6] + (v[7] if len(v) > 7 else 0)
    return busy, sum(v[:8])


def flat_faced_beam(sample, seed, data, summary, log):
    """The full-scale flat-faced generator beam of inputs/<sample> at `data` (+ its summary JSON), generated
    once and reused by later calls."""
    from liggghts_bpm import generator, study
    if not Path(data).exists():
        t0 = time.time()
        generator.write_outputs(study.beam(sample, 1.0, seed), data, summary)
        log(f"generated {Path(data).name} in {time.time() - t0:.0f} s")


def snapshot_binaries(build, out):
    """Copy liggghts-bpm and libliggghts_bpm.so of `build` into out/bin (a rebuild does not change what is
    measured); returns (bindir, environment with LD_LIBRARY_PATH = bindir)."""
    bindir = Path(out) / "bin"
    bindir.mkdir(parents=True, exist_ok=True)
    for f in ("liggghts-bpm", "libliggghts_bpm.so"):
        shutil.copy2(Path(build) / f, bindir / f)
    return bindir, dict(os.environ, LD_LIBRARY_PATH=str(bindir))


def timed_run(cmd, rdir, env, label):
    """Run an mpirun command in rdir (stdout to stdout.txt), timing it: (LIGGGHTS log text, wall s, cores busy
    on the whole machine during the run). Exits naming the run when it fails."""
    rdir = Path(rdir)
    b0, _ = cpu_jiffies()
    t0 = time.time()
    with open(rdir / "stdout.txt", "w") as so:
        pr = subprocess.run(cmd, cwd=rdir, env=env, stdout=so, stderr=subprocess.STDOUT)
    wall = time.time() - t0
    b1, _ = cpu_jiffies()
    text = (rdir / "log.liggghts").read_text()
    if pr.returncode != 0:
        raise SystemExit(f"{label} failed, see {rdir}:\n{text[-2000:]}")
    return text, wall, (b1 - b0) / os.sysconf("SC_CLK_TCK") / wall


def busy_cores(interval=2.0):
    b0, _ = cpu_jiffies()
    time.sleep(interval)
    b1, _ = cpu_jiffies()
    return (b1 - b0) / os.sysconf("SC_CLK_TCK") / interval


QUIET_WINDOWS = 5


def wait_quiet(max_cores, timeout, log):
    """Wait until the other processes use < max_cores CPU over QUIET_WINDOWS
    consecutive 2-s windows (at most timeout s). Returns (seconds waited,
    last busy)."""
    t0 = time.time()
    good = 0
    last = None
    announced = False
    while True:
        last = busy_cores(2.0)
        good = good + 1 if last < max_cores else 0
        if good >= QUIET_WINDOWS:
            return time.time() - t0, last
        if time.time() - t0 > timeout:
            log(f"  !! machine still busy ({last:.2f} cores) after {timeout:.0f} s; "
                "timing anyway")
            return time.time() - t0, last
        if not announced and good == 0:
            log(f"  waiting for a quiet machine (busy {last:.2f} cores, "
                f"loadavg {os.getloadavg()[0]:.2f}) ...")
            announced = True


def machine_info():
    info = {}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            k, _, v = line.partition(":")
            info[k.strip()] = v.strip()
    except OSError:
        pass
    return dict(model=info.get("Model name", platform.processor()),
                cpus=info.get("CPU(s)", str(os.cpu_count())),
                threads_per_core=info.get("Thread(s) per core", "?"),
                kernel=platform.release(),
                mem_total=_meminfo())


def _meminfo():
    try:
        for line in open("/proc/meminfo"):
            if line.startswith("MemTotal"):
                return line.split(":")[1].strip()
    except OSError:
        return "?"


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


# ---------------------------------------------------------------- parsing ---

RE_LOOP = re.compile(r"Loop time of (\S+) on (\d+) procs.*? for (\d+) steps with (\d+) atoms")
RE_TIME = re.compile(r"^(Pair|Bond|Kspce|Neigh|Comm|Outpt|Modfy|Other)\s+time \(%\) = (\S+) \((\S+)\)")
RE_MEM = re.compile(r"Memory usage per processor = (\S+) Mbytes")
RE_MAXB = re.compile(r"(\d+) = max bonds/atom")
RE_NEIGH = re.compile(r"^(Total # of neighbors|Ave neighs/atom|Neighbor list builds|Dangerous builds) = (\S+)")


def parse_log(text):
    res = dict(times={}, neigh={})
    m = None
    for m in RE_LOOP.finditer(text):
        pass
    if m is None:
        raise RuntimeError("no 'Loop time' line in the log")
    res["loop"] = float(m.group(1))
    res["procs"] = int(m.group(2))
    res["steps"] = int(m.group(3))
    res["atoms"] = int(m.group(4))
    tail = text[m.end():]
    for line in tail.splitlines():
        t = RE_TIME.match(line)
        if t:
            res["times"][t.group(1)] = float(t.group(2))
        nb = RE_NEIGH.match(line)
        if nb:
            res["neigh"][nb.group(1)] = float(nb.group(2))
    mems = RE_MEM.findall(text)
    res["mem_mb"] = float(mems[-1]) if mems else None
    mb = RE_MAXB.findall(text)
    res["max_bonds_per_atom"] = int(mb[-1]) if mb else None
    # thermo rows: step atoms ke cpu
    rows = re.findall(r"^\s*(\d+)\s+(\d+)\s+(\S+)\s+(\S+)\s*$", text, re.M)
    res["thermo"] = [(int(a), int(b), float(c), float(d)) for a, b, c, d in rows]
    return res


def parse_time_v(path):
    out = {}
    if not Path(path).exists():
        return out
    for line in Path(path).read_text().splitlines():
        k, _, v = line.strip().rpartition(": ")
        if k == "Maximum resident set size (kbytes)":
            out["maxrss_kb"] = int(v)
        elif k == "User time (seconds)":
            out["user"] = float(v)
        elif k == "System time (seconds)":
            out["sys"] = float(v)
        elif k.startswith("Elapsed (wall clock) time"):
            parts = [float(p) for p in v.split(":")]
            s = 0.0
            for p in parts:
                s = s * 60 + p
            out["wall"] = s
    return out


# ------------------------------------------------------------------ runs ---

def mpirun_cmd(np_, binary, deck, variables, logfile, extra_prefix=()):
    """mpirun -np N -x LD_LIBRARY_PATH [extra_prefix] binary -in deck ... (launcher)."""
    return mpirun_command(np_, list(extra_prefix) + liggghts_command(
        binary, deck, variables, logfile, screen="none"), export=["LD_LIBRARY_PATH"])


def run_one(name, np_, binary, variables, outdir, env, log, quiet_cores, wait_timeout,
            sub="run"):
    tag, deck, _ = CONFIGS[name]
    rdir = outdir / f"{name}_np{np_}" / sub
    rdir.mkdir(parents=True, exist_ok=True)
    waited, busy_before = wait_quiet(quiet_cores, wait_timeout, log)
    cmd = mpirun_cmd(np_, binary, BENCH / deck, variables, rdir / "log.liggghts")
    full = ["/usr/bin/time", "-v", "-o", str(rdir / "time.txt")] + cmd
    load_before = os.getloadavg()[0]
    b0, _ = cpu_jiffies()
    t0 = time.time()
    with open(rdir / "stdout.txt", "w") as so, open(rdir / "stderr.txt", "w") as se:
        p = subprocess.run(full, cwd=rdir, env=env, stdout=so, stderr=se)
    wall = time.time() - t0
    b1, _ = cpu_jiffies()
    text = (rdir / "log.liggghts").read_text() if (rdir / "log.liggghts").exists() else ""
    if p.returncode != 0:
        raise RuntimeError(f"{name} np{np_} failed (rc {p.returncode}); see {rdir}:\n"
                           + text[-2000:] + (rdir / "stderr.txt").read_text()[-2000:])
    res = parse_log(text)
    tv = parse_time_v(rdir / "time.txt")
    ours = tv.get("user", 0.0) + tv.get("sys", 0.0)
    res.update(name=name, tag=tag, np=np_, wall=wall, time_v=tv,
               other_cores=max(0.0, ((b1 - b0) / os.sysconf("SC_CLK_TCK") - ours) / wall),
               busy_before=busy_before, waited=waited, load_before=load_before,
               load_after=os.getloadavg()[0],
               command=" ".join(_shq(c) for c in cmd))
    return res


def _shq(s):
    s = str(s)
    return s if re.fullmatch(r"[\w./=:+-]+", s) else "'" + s.replace("'", "'\\''") + "'"


# --------------------------------------------------------------- profile ---

def profile(binary, variables, outdir, env, log, steps, quiet_cores, wait_timeout):
    pdir = outdir / "profile"
    pdir.mkdir(parents=True, exist_ok=True)
    v = dict(variables, nsteps=steps)
    wait_quiet(quiet_cores, wait_timeout, log)
    perf = shutil.which("perf")
    header = []
    if perf:
        data = pdir / "perf.data"
        cmd = mpirun_cmd(1, binary, BENCH / "in.musen_none", v, pdir / "log.liggghts",
                         extra_prefix=[perf, "record", "-F", "1999", "-o", str(data), "--"])
        p = subprocess.run(cmd, cwd=pdir, env=env, capture_output=True, text=True)
        if p.returncode == 0 and data.exists():
            rep = subprocess.run([perf, "report", "-i", str(data), "--stdio", "--no-children",
                                  "--sort", "symbol,dso", "-g", "none",
                                  "--percent-limit", "0.1"],
                                 capture_output=True, text=True, cwd=pdir)
            lines = []
            for ln in rep.stdout.splitlines():
                if not ln.strip() or ln.lstrip().startswith("#"):
                    continue
                f = ln.split()
                while f and f[-1] == "-":
                    f.pop()
                # "55.56%  [.] symbol with spaces  dso"
                lines.append(f"{f[0]:>8}  {f[1]} {' '.join(f[2:-1])}   ({f[-1]})")
            header = [f"# perf profile of configuration (c) musen_none, np 1, {steps} steps",
                      "# command: " + " ".join(_shq(c) for c in cmd),
                      "# report:  perf report -i perf.data --stdio --no-children "
                      "--sort symbol,dso",
                      "# (self time; includes read_data and setup of the "
                      f"{steps}-step run)", ""]
            return header, lines, "perf"
        log("  perf record failed; falling back to callgrind:\n" + p.stderr[-1000:])
    vg = shutil.which("valgrind")
    if not vg:
        return ["# neither perf nor valgrind available"], [], None
    out = pdir / "callgrind.out"
    cmd = mpirun_cmd(1, binary, BENCH / "in.musen_none", dict(v, nsteps=min(steps, 300)),
                     pdir / "log.liggghts",
                     extra_prefix=[vg, "--tool=callgrind", f"--callgrind-out-file={out}"])
    subprocess.run(cmd, cwd=pdir, env=env, capture_output=True, text=True)
    rep = subprocess.run(["callgrind_annotate", str(out)], capture_output=True, text=True)
    header = [f"# callgrind profile of configuration (c) musen_none, np 1, "
              f"{min(steps, 300)} steps", "# command: " + " ".join(_shq(c) for c in cmd), ""]
    lines = [ln for ln in rep.stdout.splitlines() if re.match(r"^\s*[\d,]+ \(", ln)]
    return header, lines, "callgrind"


# --------------------------------------------------------------- report ---

def fmt_rate(x):
    return f"{x / 1e6:.2f} M" if x >= 1e6 else f"{x / 1e3:.1f} k"


def build_report(sample, runs, args, minfo, started, binfo, prof_top):
    N, M = sample["particles"], sample["bonds"]
    rows = []
    by = {(r["name"], r["np"]): r for r in runs}
    for r in runs:
        t = r["times"]
        steps = r["steps"]
        bond_t = t.get("Bond", float("nan"))
        r["particle_steps"] = N * steps / r["loop"]
        r["bond_updates"] = M * steps / bond_t if bond_t > 0 else float("nan")
        r["bond_updates_core"] = r["bond_updates"] / r["np"]
        rss = r["time_v"].get("maxrss_kb")
        cells = [f"({r['tag']}) {r['name']}", str(r["np"]), f"{r['loop']:.2f}"]
        cells += [f"{t[k]:.2f}" if k in t else "-" for k in
                  ("Pair", "Bond", "Neigh", "Comm", "Outpt", "Modfy", "Other")]
        cells += [fmt_rate(r["particle_steps"]) + "/s", fmt_rate(r["bond_updates"]) + "/s",
                  fmt_rate(r["bond_updates_core"]) + "/s",
                  f"{r['mem_mb']:.1f}" if r["mem_mb"] is not None else "-",
                  f"{rss / 1024:.0f}" if rss else "-", f"{r['other_cores']:.2f}"]
        rows.append("| " + " | ".join(cells) + " |")

    def ratio(a, b):
        return a / b if (a and b) else float("nan")

    checks = []
    ratios = []
    for np_ in args.np:
        a, b = by.get(("harmonic_gran", np_)), by.get(("musen_gran", np_))
        if a and b:
            q = ratio(b["particle_steps"], a["particle_steps"])
            per_pass = [la / lb for la, lb in zip(a["pass_loops"], b["pass_loops"])]
            ratios.append(f"(b)/(a) particle-steps/s at np {np_}: **{q:.3f}** (fastest passes; "
                          f"pass by pass: {', '.join(f'{x:.3f}' for x in per_pass)})")
            checks.append((f"(b)/(a) >= 0.6 at np {np_}", q, q >= 0.6))
    b1, b2 = by.get(("musen_gran", 1)), by.get(("musen_gran", 2))
    if b1 and b2:
        s = ratio(b1["loop"], b2["loop"])
        per_pass = [l1 / l2 for l1, l2 in zip(b1["pass_loops"], b2["pass_loops"])]
        ratios.append(f"(b) np2/np1 speed-up (loop time np1 / np2): **{s:.3f}** (pass by pass: "
                      f"{', '.join(f'{x:.3f}' for x in per_pass)})")
        checks.append(("(b) np2/np1 >= 1.8", s, s >= 1.8))
    c1, c2 = by.get(("musen_none", 1)), by.get(("musen_none", 2))
    if c1 and c2:
        ratios.append(f"(c) np2/np1 speed-up: {ratio(c1['loop'], c2['loop']):.3f}")
    a1, a2 = by.get(("harmonic_gran", 1)), by.get(("harmonic_gran", 2))
    if a1 and a2:
        ratios.append(f"(a) np2/np1 speed-up: {ratio(a1['loop'], a2['loop']):.3f}")
    for r in runs:
        if r["name"].startswith("musen"):
            x = r["bond_updates_core"]
            checks.append((f"bond compute >= 23 M bond-updates/s per core, ({r['tag']}) np {r['np']}",
                           x / 1e6, x >= 23e6))
    # history memory: fix bond/history/bpm keeps one row per bond (law width + 2 base columns)
    # of the owned atoms in a pool (compacted at reneighboring, 1/16 + 256
    # spare rows) plus two ints per atom (nmax rows); musen/elastic's local
    # bond list is 20 B per bond, allocated in chunks of 4096
    mem_lines = []
    pool = HISTORY_BYTES * (1 + 1 / 16) + 256 * HISTORY_BYTES / M + 8 * N / M
    list_b = 20 * math.ceil(M / 4096) * 4096 / M
    mem_lines.append(
        f"bond history: {HISTORY_BYTES} B per bond (16 doubles), one row per bond of the "
        f"owned atoms in a pool with 1/16 + 256 spare rows, plus 8 B per atom "
        f"(bonds per atom = {M / N:.3f}) -> {pool:.0f} B per bond at np 1; musen's local "
        f"bond list adds {list_b:.1f} B per bond (20 B, in chunks of 4096)")
    measured = None
    for np_ in args.np:
        a, b = by.get(("harmonic_none", np_)), by.get(("musen_none", np_))
        if not (a and b and a["mem_mb"] is not None and b["mem_mb"] is not None):
            continue
        dmb = b["mem_mb"] - a["mem_mb"]
        per = dmb * 1024 * 1024 * np_ / M
        if np_ == 1:
            measured = per - list_b
        mem_lines.append(
            f"np {np_}: 'Memory usage per processor' (c) musen_none - (d) harmonic_none = "
            f"{dmb:.2f} MB per proc = history fix + local bond list -> {per:.0f} B per bond"
            + (f" = {per - list_b:.0f} history + {list_b:.0f} list" if np_ == 1 else
               " (x np; ghosts hold no history rows)"))
    a, b = by.get(("harmonic_gran", 1)), by.get(("musen_gran", 1))
    if a and b and a["mem_mb"] is not None and b["mem_mb"] is not None:
        mem_lines.append(
            f"(for reference, (b) - (a) at np 1 is {b['mem_mb'] - a['mem_mb']:.2f} MB)")
    hist = measured if measured is not None else pool
    checks.append(("bond history <= 200 B per bond ('Memory usage per processor' (c) - (d) "
                   "at np 1 minus the bond list; the pool formula gives "
                   f"{pool:.0f} B)", hist, hist <= 200))

    out = []
    out.append("# Bond benchmark results\n")
    out.append(f"Date: {started}  ")
    out.append(f"Machine: {minfo['model']}, {minfo['cpus']} CPUs "
               f"({minfo['threads_per_core']} thread/core), {minfo['mem_total']}, "
               f"Linux {minfo['kernel']}  ")
    out.append(f"Binaries: {binfo}  ")
    out.append(f"Generated by: `PYTHONPATH=tools /usr/bin/python3 bench/bench_bonds.py {META['argv']}`"
               f" (wall {META['wall']:.0f} s)\n")
    out.append("## Sample\n")
    s = sample
    out.append(f"- {s['particles']} copper spheres, d = {s['diameter'] * 1e6:.2f} um, "
               f"{s['lattice']}, nn distance {s['nn_distance'] * 1e6:.2f} um, jitter "
               f"+-{s['jitter_halfwidth'] * 1e6:.2f} um per coordinate, "
               f"{s['vacancies']} random vacancies")
    out.append(f"- extent {' x '.join(f'{e * 1e6:.0f}' for e in s['extent'])} um "
               f"(beam {' x '.join(f'{e * 1e6:.0f}' for e in s['beam'])} um)")
    out.append(f"- {s['bonds']} bonds, nearest neighbours closest first, at most "
               f"{MAX_COORD} per sphere: mean coordination {s['mean_coordination']:.3f} "
               f"(histogram {dict((int(k), v) for k, v in s['coordination_histogram'].items())}); "
               "bond length "
               f"{s['bond_length_center']['min'] * 1e6:.2f}-"
               f"{s['bond_length_center']['max'] * 1e6:.2f} um (centres), "
               f"mean L0 (surface) {s['bond_L0_surface_mean'] * 1e6:.2f} um")
    out.append(f"- initially {s['initial_contacts']} of {s['nn_pairs']} nn pairs overlap "
               f"({s['initial_bonded_contacts']} of them bonded), max overlap "
               f"{s['max_initial_overlap'] * 1e6:.2f} um; random velocities "
               f"sigma {s['velocity_sigma']} m/s, spins sigma {s['omega_sigma']:.0f} rad/s")
    out.append(f"- (a) harmonic: K = E_b A_b / (2 L0) = {s['harmonic_K']:.4g} N/m "
               f"(energy K (r-r0)^2), R0 = mean centre distance {s['harmonic_R0']:.6g} m")
    out.append(f"- {args.steps} steps, dt {args.dt:g} s, neighbor skin {args.skin_frac:g} d, "
               f"communicate cutoff {VARS_CACHE['cut']:.3g} m, thermo every {args.thermo}\n")
    out.append("## Timings\n")
    out.append("Times in seconds (LIGGGHTS breakdown, averaged over procs). particle-steps/s = "
               "N x steps / loop time; bond-updates/s = bonds x steps / Bond time (per core: "
               "/ np). Mem = LIGGGHTS 'Memory usage per processor'; RSS = /usr/bin/time -v "
               "max RSS (largest process); other = CPU cores used by other processes "
               f"during the run. Each row is the fastest of {args.repeat} interleaved passes "
               "(every configuration and np once per pass); a try during which other "
               f"processes used > {args.max_other} cores is dropped and repeated (up to "
               f"{args.retries} times). The spread between passes is host noise of this "
               "virtual machine (the stock configuration (a) varies as much as the others).\n")
    out.append("| config | np | loop | Pair | Bond | Neigh | Comm | Outpt | Modfy | Other | "
               "particle-steps/s | bond-updates/s | per core | Mem MB | RSS MB | other |")
    out.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    out.extend(rows)
    out.append("")
    out.append("Neighbour statistics and load:\n")
    out.append("| config | np | neighbors | ave neighs/atom | builds | dangerous | "
               "busy before | loadavg before/after | wall s | loop time of each pass | "
               "disturbed tries dropped |")
    out.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in runs:
        n = r["neigh"]
        out.append(f"| ({r['tag']}) {r['name']} | {r['np']} | "
                   f"{n.get('Total # of neighbors', float('nan')):.0f} | "
                   f"{n.get('Ave neighs/atom', float('nan')):.3g} | "
                   f"{n.get('Neighbor list builds', float('nan')):.0f} | "
                   f"{n.get('Dangerous builds', float('nan')):.0f} | "
                   f"{r['busy_before']:.2f} | {r['load_before']:.2f}/{r['load_after']:.2f} | "
                   f"{r['wall']:.1f} | {', '.join(f'{x:.2f}' for x in r['pass_loops'])} | "
                   f"{r['disturbed']} |")
    out.append("")
    out.append("## Ratios\n")
    out.extend(f"- {x}" for x in ratios)
    out.append("")
    out.append("## Memory\n")
    out.extend(f"- {x}" for x in mem_lines)
    out.append("")
    out.append("## Targets\n")
    out.append("| target | measured | result |")
    out.append("|---|---|---|")
    for name, val, ok in checks:
        out.append(f"| {name} | {val:.3f} | {'PASS' if ok else 'FAIL'} |")
    out.append("")
    if prof_top:
        out.append(f"## Profile of (c), np 1 (top 10, see {Path(args.profile_out).name})\n")
        out.append("```")
        out.extend(prof_top[:10])
        out.append("```\n")
    out.append("## Commands\n")
    out.append("```")
    for r in runs:
        out.append(r["command"])
    out.append("```")
    out.append("(each run under `/usr/bin/time -v`, in bench/out/<config>_np<N>/, with "
               "LD_LIBRARY_PATH=bench/out/bin)\n")
    return "\n".join(out) + "\n", checks


VARS_CACHE = {}
META = {}
T_START = time.time()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--np", type=int, nargs="+", default=[1, 2])
    p.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    p.add_argument("--dt", type=float, default=1e-9)
    p.add_argument("--skin-frac", type=float, default=0.1, help="neighbor skin / diameter")
    p.add_argument("--thermo", type=int, default=1000)
    p.add_argument("--build", default=str(ROOT / "build"), help="folder with liggghts-bpm "
                   "and libliggghts_bpm.so")
    p.add_argument("--build-label", default="",
                   help="what the binaries were built from (default: this tree's git HEAD)")
    p.add_argument("--out", default=str(BENCH / "out"))
    p.add_argument("--results", default=str(BENCH / "results.md"))
    p.add_argument("--readme", default=str(BENCH / "README.md"),
                   help="README whose results section is replaced ('' to skip)")
    p.add_argument("--profile", action="store_true", help="also profile (c) np 1")
    p.add_argument("--profile-steps", type=int, default=1000)
    p.add_argument("--profile-out", default=str(BENCH / "profile_before.txt"))
    p.add_argument("--quiet-cores", type=float, default=0.25,
                   help="wait until other processes use less CPU than this (cores)")
    p.add_argument("--wait-timeout", type=float, default=1800)
    p.add_argument("--max-other", type=float, default=0.15,
                   help="repeat a run if other processes used more CPU (cores) during it")
    p.add_argument("--retries", type=int, default=2)
    p.add_argument("--repeat", type=int, default=2,
                   help="passes over all runs; the table shows each run's fastest pass")
    p.add_argument("--report-only", action="store_true",
                   help="rewrite the reports from bench/out/runs.json without running")
    args = p.parse_args(argv)
    if args.report_only:
        return report_only(args)

    started = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M:%S %Z")
    outdir = Path(args.out)
    outdir.mkdir(parents=True, exist_ok=True)
    logf = open(outdir / "bench.log", "a")

    def log(msg):
        print(msg, flush=True)
        logf.write(msg + "\n")
        logf.flush()

    # snapshot the binaries
    bindir = outdir / "bin"
    bindir.mkdir(exist_ok=True)
    src = Path(args.build)
    for f in ("liggghts-bpm", "libliggghts_bpm.so"):
        shutil.copy2(src / f, bindir / f)
    binary = bindir / "liggghts-bpm"
    mtime = _dt.datetime.fromtimestamp((src / "libliggghts_bpm.so").stat().st_mtime)
    binfo = (f"{src}/liggghts-bpm sha256 {sha256(binary)}, libliggghts_bpm.so sha256 "
             f"{sha256(bindir / 'libliggghts_bpm.so')} (built {mtime:%Y-%m-%d %H:%M:%S}); "
             + (args.build_label if args.build_label else
                f"working tree at git HEAD {_git('rev-parse', '--short', 'HEAD')}"
                f"{' + uncommitted src_plugin changes' if _git('status', '--short', 'src_plugin') else ''}"))
    env = dict(os.environ, LD_LIBRARY_PATH=str(bindir) + (":" + os.environ["LD_LIBRARY_PATH"]
                                                         if os.environ.get("LD_LIBRARY_PATH") else ""),
               OMPI_MCA_rmaps_base_oversubscribe="1")

    data = outdir / "beam.data"
    t = time.time()
    sample = build_sample(data)
    (outdir / "sample.json").write_text(json.dumps(sample, indent=2))
    log(f"sample: {sample['particles']} particles, {sample['bonds']} bonds "
        f"(coordination {sample['mean_coordination']:.3f}), d {sample['diameter'] * 1e6:.2f} um, "
        f"extent {[round(e * 1e6) for e in sample['extent']]} um, "
        f"{sample['initial_contacts']} initial contacts; written in {time.time() - t:.1f} s")

    variables = dict(benchdir=BENCH, data=data,
                     cut=f"{1.3 * sample['bond_length_center']['max']:.6g}",
                     skin=f"{args.skin_frac * sample['diameter']:.6g}",
                     K=f"{sample['harmonic_K']:.10g}", R0=f"{sample['harmonic_R0']:.10g}",
                     dt=args.dt, thermo=args.thermo, nsteps=args.steps)
    VARS_CACHE.update(cut=float(variables["cut"]))
    minfo = machine_info()
    log(f"machine: {minfo['model']}, {minfo['cpus']} CPUs; loadavg {os.getloadavg()}")

    kept = {}
    for rep in range(args.repeat):
        for np_ in args.np:
            for name in args.configs:
                log(f"run ({CONFIGS[name][0]}) {name} np {np_}, {args.steps} steps, "
                    f"pass {rep + 1}/{args.repeat}")
                tries = []
                for attempt in range(args.retries + 1):
                    r = run_one(name, np_, binary, variables, outdir, env, log,
                                args.quiet_cores, args.wait_timeout,
                                sub=f"pass{rep + 1}_try{attempt + 1}")
                    tries.append(r)
                    if r["other_cores"] <= args.max_other:
                        break
                    log(f"  other processes used {r['other_cores']:.2f} cores during the run "
                        f"(loop {r['loop']:.2f} s)" + ("; repeating" if attempt < args.retries
                                                        else "; keeping the least disturbed try"))
                r = min(tries, key=lambda t: (t["other_cores"] > args.max_other, t["loop"]))
                r["disturbed_tries"] = len(tries) - 1 if r["other_cores"] <= args.max_other \
                    else len(tries)
                bad = [row for row in r["thermo"] if row[1] != sample["particles"]
                       or not math.isfinite(row[2])]
                if bad:
                    log(f"  !! atoms lost or ke not finite: {bad[:3]}")
                log(f"  loop {r['loop']:.2f} s  " + " ".join(f"{k} {v:.2f}" for k, v in
                                                             r["times"].items())
                    + f"  mem {r['mem_mb']} MB  other {r['other_cores']:.2f} cores  "
                      f"ke {r['thermo'][0][2]:.3g} -> {r['thermo'][-1][2]:.3g} J")
                kept.setdefault((name, np_), []).append(r)
    # representative of each (config, np): the fastest pass (least host noise)
    runs = []
    for np_ in args.np:
        for name in args.configs:
            passes = kept[(name, np_)]
            r = dict(min(passes, key=lambda t: t["loop"]))
            r["pass_loops"] = [round(t["loop"], 2) for t in passes]
            r["disturbed"] = sum(t["disturbed_tries"] for t in passes)
            runs.append(r)

    prof_top = None
    if args.profile:
        log(f"profile (c) np 1, {args.profile_steps} steps")
        header, lines, tool = profile(binary, variables, outdir, env, log,
                                      args.profile_steps, args.quiet_cores, args.wait_timeout)
        Path(args.profile_out).write_text("\n".join(header + lines[:40]) + "\n")
        prof_top = lines[:10]
        log("\n".join(prof_top))

    META.update(argv=" ".join(_shq(a) for a in sys.argv[1:]), wall=time.time() - T_START)
    (outdir / "runs.json").write_text(json.dumps(dict(
        meta=dict(META, started=started, binfo=binfo, minfo=minfo, prof_top=prof_top,
                  cut=VARS_CACHE["cut"], args=vars(args)),
        runs=[{k: v for k, v in r.items() if k != "thermo"} for r in runs]),
        indent=2, default=str))
    write_reports(sample, runs, args, minfo, started, binfo, prof_top)
    return 0


def write_reports(sample, runs, args, minfo, started, binfo, prof_top):
    report, checks = build_report(sample, runs, args, minfo, started, binfo, prof_top)
    Path(args.results).write_text(report)
    if args.readme:
        update_readme(Path(args.readme), report)
    print()
    print(report)


def report_only(args):
    """Rewrite results.md / README from bench/out/runs.json (no runs)."""
    outdir = Path(args.out)
    saved = json.loads((outdir / "runs.json").read_text())
    meta = saved["meta"]
    sample = json.loads((outdir / "sample.json").read_text())
    META.update(argv=meta["argv"], wall=meta["wall"])
    VARS_CACHE.update(cut=meta["cut"])
    for k in ("steps", "np", "dt", "skin_frac", "thermo", "repeat", "max_other", "retries"):
        setattr(args, k, meta["args"][k])
    write_reports(sample, saved["runs"], args, meta["minfo"], meta["started"], meta["binfo"],
                  meta["prof_top"])
    return 0


def _git(*a):
    try:
        return subprocess.run(["git", "-C", str(ROOT)] + list(a), capture_output=True,
                              text=True).stdout.strip()
    except OSError:
        return ""


BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"


def update_readme(path, report):
    if not path.exists():
        return
    text = path.read_text()
    if BEGIN not in text or END not in text:
        return
    body = report.split("\n", 1)[1].replace("\n## ", "\n### ")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(head + BEGIN + "\n" + body + "\n" + END + tail)


if __name__ == "__main__":
    sys.exit(main())
