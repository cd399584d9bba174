"""Wall time of a full-scale gap diagnosis on many Dask workers, projected from measured costs.

Measured here: (1) Dask's cost per task on this machine, a LocalCluster of 2 single-threaded workers running
no-op tasks and tasks that write and read back one cache entry of a full-scale solve's size (cache traffic);
(2) the per-simulation cost at full scale from the archived full-scale runs (bench/fullscale_dem/*/result.json:
static modulus + static strength seconds, one core); (3) the task count from the effect library (rows x seeds x
(1 + grid points)). The projection: the beams first (one task per composition and seed), then the simulations
cut into tasks (simulate.split_groups), scheduled longest first on W workers (LPT), plus Dask's per-task cost.

    /usr/bin/python3 bench/gap_cluster_projection.py [--workers 64 256] [--tasks 400]
        [--strength-json S.json [--modulus-json M.json]]

--strength-json / --modulus-json: per-beam costs measured today by bench/fullscale_strength_check.py --json
(and its --modulus run) instead of the archived seconds (a beam without a measured modulus keeps its archived one).
"""
from __future__ import annotations

import argparse
import glob
import heapq
import json
import os
import pickle
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from liggghts_bpm.gap import effects  # noqa: E402
from liggghts_bpm.gap.simulate import write_entry  # noqa: E402

ROWS, SEEDS = 5, 3                     # the five Table 4 compositions, three packing seeds (the default campaign)
ENTRY_BYTES_REDUCED = 70e3             # a solve's cache entry on the reduced beam (~1,000 particles)
PARTICLES_FULL, PARTICLES_REDUCED = 15900, 1000


def noop(x):
    return x


def cache_round_trip(args):
    folder, k, nbytes = args
    path = Path(folder) / f"solve_{k}.pkl"
    write_entry(path, np.zeros(nbytes // 8))
    with open(path, "rb") as fh:
        return len(pickle.load(fh))


def measure_dask(n_tasks, entry_bytes):
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.gather(client.map(noop, range(20), pure=False))          # warm
        t0 = time.perf_counter()
        client.gather(client.map(noop, range(n_tasks), pure=False))
        per_noop = (time.perf_counter() - t0) / n_tasks * 2            # 2 workers: wall x 2 = worker-seconds
        with tempfile.TemporaryDirectory(dir=ROOT / "out" if (ROOT / "out").exists() else None) as d:
            n = max(n_tasks // 4, 20)
            t0 = time.perf_counter()
            client.gather(client.map(cache_round_trip, [(d, k, int(entry_bytes)) for k in range(n)], pure=False))
            per_cache = (time.perf_counter() - t0) / n * 2
    return per_noop, per_cache


def archived_costs(strength_json=None, modulus_json=None):
    """Static modulus + static strength seconds per archived full-scale beam: the archived run's own, or where
    given the measured ones (fullscale_strength_check.py --json rows: run, seconds)."""
    strength = {r["run"]: r["seconds"] for r in json.loads(Path(strength_json).read_text())} if strength_json else {}
    modulus = {r["run"]: sum(r["seconds"]) for r in json.loads(Path(modulus_json).read_text())} if modulus_json else {}
    costs = []
    for f in sorted(glob.glob(str(ROOT / "bench" / "fullscale_dem" / "*" / "result.json"))):
        run = Path(f).parent.name
        s = json.loads(Path(f).read_text())["seconds"]
        costs.append(modulus.get(run, s["static_E"]) + strength.get(run, s["static_strength"]))
    return np.array(costs)


def lpt(durations, workers):
    """Makespan of longest-processing-time-first scheduling."""
    heap = [0.0] * workers
    for d in sorted(durations, reverse=True):
        heapq.heappush(heap, heapq.heappop(heap) + d)
    return max(heap)


def project(workers, per_sim, overhead, seed=0):
    """(hours, tasks, busy fraction) of one diagnosis on `workers` workers: beams first, then the simulations
    cut into about 2 x workers tasks; each simulation's cost drawn from the archived ones."""
    rng = np.random.default_rng(seed)
    jobs = 1 + sum(len(i.grid) for i in effects.INFO.values())
    groups = ROWS * SEEDS
    sims = groups * jobs
    beam_stage = lpt(rng.choice(per_sim, groups) * 0.3, workers)    # beam + baseline solve: ~30 % of a simulation
    size = max(1, -(-sims // (2 * workers)))
    tasks = [rng.choice(per_sim, min(size, sims - k)).sum() + overhead for k in range(0, sims, size)]
    span = beam_stage + lpt(tasks, workers)
    busy = (sum(tasks) + beam_stage) / (span * workers)
    return span / 3600, len(tasks), busy, sims


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 16, 64, 256])
    ap.add_argument("--tasks", type=int, default=400, help="tasks for the Dask overhead measurement")
    ap.add_argument("--strength-json", help="measured static strength seconds per beam")
    ap.add_argument("--modulus-json", help="measured static modulus seconds per beam")
    a = ap.parse_args()
    entry = ENTRY_BYTES_REDUCED * PARTICLES_FULL / PARTICLES_REDUCED
    per_noop, per_cache = measure_dask(a.tasks, entry)
    per_sim = archived_costs(a.strength_json, a.modulus_json)
    print(f"machine: {os.cpu_count()} cores; Dask per task {1e3 * per_noop:.1f} ms (no-op), "
          f"{1e3 * per_cache:.1f} ms with one {entry / 1e6:.1f} MB cache entry written and read back")
    source = "measured" if a.strength_json else "archived"
    print(f"full-scale simulation (static modulus + strength, one core, {len(per_sim)} beams, {source}): "
          f"{per_sim.min():.0f}-{per_sim.max():.0f} s, mean {per_sim.mean():.0f} s")
    print("| workers | tasks | simulations | wall time (h) | workers busy |")
    print("| --- | --- | --- | --- | --- |")
    for w in a.workers:
        hours, ntasks, busy, sims = project(w, per_sim, per_cache)
        print(f"| {w} | {ntasks} | {sims} | {hours:.2f} | {100 * busy:.0f} % |")


if __name__ == "__main__":
    main()
