#!/usr/bin/python3
"""Paper-scale four-point bending benchmark.

Generates the calibration beam of the paper at full scale (inputs/sample_65.5.json,
flat faces, seed 1: ~15,900 polydisperse copper spheres, ~47,800 musen/elastic
bonds), prepares the bending deck exactly as `bpm bend` does for a
real run (four bend/roller rollers at 10 mm/s, the stable time step of the
bonds, background damping, curve output), runs a fixed number of steps at
mpirun -np 1 and -np 2, and reports particle-steps/s, bond-updates/s, LIGGGHTS's
timing breakdown and memory, plus the projected wall time of the whole bending
run to failure (roller travel `--failure-travel`, default 2 % of the span,
from the demo runs of `bpm study`).

    PYTHONPATH=tools /usr/bin/python3 bench/bench_bending.py [--steps 4000] [--np 1 2]

Writes bench/results_bending.md (and the section of bench/README.md between the
BENDING markers). Like bench_bonds.py it waits for a quiet machine before each
run and records the CPU other processes used.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
from pathlib import Path

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
import bench_bonds as bb  # noqa: E402  (bench/ is the script's own directory)

from liggghts_bpm import bending, mainjob  # noqa: E402  (PYTHONPATH=tools, as bench_bonds)
from liggghts_bpm.launcher import mpirun_command  # noqa: E402

MARK_BEGIN = "<!-- BENDING-RESULTS-BEGIN -->"
MARK_END = "<!-- BENDING-RESULTS-END -->"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=4000)
    p.add_argument("--np", type=int, nargs="+", default=[1, 2])
    p.add_argument("--sample", default="sample_65.5.json")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--failure-travel", type=float, default=0.02,
                   help="roller travel to failure, fraction of the span")
    p.add_argument("--mass-scale", type=float, default=mainjob.MASS_SCALE,
                   help="density (mass) scaling of the run (the main job's and the paper decks' default)")
    p.add_argument("--build", default=str(ROOT / "build"))
    p.add_argument("--out", default=str(BENCH / "out" / "bending"))
    p.add_argument("--results", default=str(BENCH / "results_bending.md"))
    p.add_argument("--readme", default=str(BENCH / "README.md"))
    p.add_argument("--quiet-cores", type=float, default=0.25)
    p.add_argument("--wait-timeout", type=float, default=1800)
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    log = lambda m: print(m, flush=True)  # noqa: E731
    started = _dt.datetime.utcnow()

    # the binaries, copied so that a rebuild does not change what is measured
    bindir, env = bb.snapshot_binaries(a.build, out)

    data = out / f"beam_{Path(a.sample).stem}_s{a.seed}.data"
    summ_path = data.with_suffix(".json")
    bb.flat_faced_beam(a.sample, a.seed, data, summ_path, log)
    summary = json.loads(summ_path.read_text())

    runs = []
    for np_ in a.np:
        rdir = out / f"np{np_}"
        info = bending.bend(bending.BendingOptions(
            data=str(data), out=str(rdir), summary=str(summ_path), steps=a.steps,
            no_static=True, prepare_only=True, np=np_, mass_scale=a.mass_scale,
            # one curve point: a real run writes ~400 over millions of steps, so output is not
            # part of its step cost (a short bench with 400 points would spend ~20 % in output)
            points=1,
            executable=str(bindir / "liggghts-bpm"), quiet=True))
        waited, busy = bb.wait_quiet(a.quiet_cores, a.wait_timeout, log)
        cmd = ["/usr/bin/time", "-v", "-o", str(rdir / "time.txt")] + mpirun_command(
            np_, info["command"] + ["-screen", "none"], export=["LD_LIBRARY_PATH"])
        text, wall, busy_run = bb.timed_run(cmd, rdir, env, f"np {np_}")
        res = bb.parse_log(text)
        tv = bb.parse_time_v(rdir / "time.txt")
        ours = tv.get("user", 0.0) + tv.get("sys", 0.0)
        other = max(0.0, busy_run - ours / wall)
        steps_fail = a.failure_travel * info["span"] / (info["vars"]["vload"] * info["dt"])
        loop = res["loop"]
        row = dict(np=np_, loop=loop, times=res["times"], mem_mb=res["mem_mb"],
                   maxrss_mb=tv.get("maxrss_kb", 0) / 1024, other_cores=other,
                   particles=info["particles"], bonds=info["bonds"], steps=a.steps,
                   dt=info["dt"], particle_steps_per_s=info["particles"] * a.steps / loop,
                   bond_updates_per_s=info["bonds"] * a.steps / res["times"].get("Bond", loop),
                   steps_to_failure=steps_fail,
                   projected_hours=steps_fail * loop / a.steps / 3600, wall=wall,
                   command=" ".join(cmd[cmd.index("mpirun"):]))
        runs.append(row)
        log(f"np {np_}: loop {loop:.2f} s for {a.steps} steps, "
            f"{row['particle_steps_per_s'] / 1e6:.2f} M particle-steps/s, "
            f"{row['bond_updates_per_s'] / 1e6:.2f} M bond-updates/s, mem {row['mem_mb']} MB, "
            f"projected run to failure {row['projected_hours']:.1f} h")
    report = build_report(a, summary, runs, started)
    update_readme(Path(a.results), report)     # its own block: the page keeps the other sections
    update_readme(Path(a.readme), report)
    (out / "runs.json").write_text(json.dumps(runs, indent=2))
    print(report)


def build_report(a, summary, runs, started):
    m = bb.machine_info()
    r0 = runs[0]
    lines = [
        "# Paper-scale four-point bending benchmark", "",
        f"Date: {started:%Y-%m-%d %H:%M} UTC  ",
        f"Machine: {m['model']}, {m['cpus']} CPUs ({m['threads_per_core']} thread/core), "
        f"{m['mem_total']}, Linux {m['kernel']}  ",
        f"Commit: {bb._git('rev-parse', '--short', 'HEAD')}  ",
        f"Command: `PYTHONPATH=tools /usr/bin/python3 bench/bench_bending.py --steps {a.steps} --np "
        f"{' '.join(map(str, a.np))}`", "",
        f"Sample: {a.sample} at full scale (flat faces, seed {a.seed}): "
        f"{summary['particles']} particles, {summary['bonds']} bonds, "
        f"phi_Cu {summary['copper_vol_fraction']:.4f}, Z {summary['mean_coordination']:.3f}. "
        f"Deck: examples/four_point_bending/in.4pb as prepared by tools/bpm bend "
        f"(musen/elastic, pair none, 4 x fix bend/roller, fix viscous, curve output), "
        f"mass scale {a.mass_scale:g} (the paper decks' and the main job's default), "
        f"dt = {r0['dt']:.3e} s, {a.steps} steps, one curve point (output outside the loop: "
        f"LIGGGHTS 3.8's timer has no Modify column, so the fixes (rollers, nve/sphere, "
        f"viscous) are in Other).", "",
        "| np | loop (s) | Pair | Bond | Neigh | Comm | Outpt | Other | particle-steps/s "
        "| bond-updates/s | Mem/proc (MB) | max RSS (MB) | other cores | projected run to "
        "failure |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        t = r["times"]
        lines.append(
            f"| {r['np']} | {r['loop']:.2f} | {t.get('Pair', 0):.2f} | {t.get('Bond', 0):.2f} | "
            f"{t.get('Neigh', 0):.2f} | {t.get('Comm', 0):.2f} | {t.get('Outpt', 0):.2f} | "
            f"{t.get('Other', 0):.2f} | {r['particle_steps_per_s'] / 1e6:.2f} M | "
            f"{r['bond_updates_per_s'] / 1e6:.2f} M | {r['mem_mb']} | {r['maxrss_mb']:.0f} | "
            f"{r['other_cores']:.2f} | {r['projected_hours']:.1f} h |")
    lines += ["",
              f"Projection: a run to failure needs a roller travel of about "
              f"{100 * a.failure_travel:g} % of the span = {r0['steps_to_failure']:.3g} steps "
              f"at 10 mm/s with this time step; projected time = steps x loop time per step. "
              f"(The static strength path puts the peak of this beam at 58.0 um of roller travel, "
              f"1.6 % of the 3.6 mm span; a measured DEM run to failure at full scale is in "
              f"bench/results_bending.md, section 'Full-scale run to failure'.) Bond time "
              f"includes the bond damping (0.05) of the bending deck.", ""]
    return "\n".join(lines) + "\n"


def update_readme(path, report):
    text = path.read_text() if path.exists() else ""
    block = f"{MARK_BEGIN}\n{report}{MARK_END}"
    if MARK_BEGIN in text and MARK_END in text:
        pre = text.split(MARK_BEGIN)[0]
        post = text.split(MARK_END)[1]
        text = pre + block + post
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.write_text(text)


if __name__ == "__main__":
    main()
