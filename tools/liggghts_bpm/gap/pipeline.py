"""The `gap diagnose` pipeline below the command line: read and validate the inputs, run the simulations,
infer, write the report; and the progress lines it prints. The command layer (cli.py) and the benchmark both
call `diagnose_files`."""
from __future__ import annotations

import copy
import functools
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from . import data, inference, protocol, report
from .protocol import SimRequest
from .workers import Workers


class Progress:
    """Throttled 'what, done/total, elapsed, ETA' lines on stderr."""

    def __init__(self, label, quiet=False, every_s=2.0, stream=None):
        self.label, self.quiet, self.every = label, quiet, every_s
        self.stream = stream or sys.stderr
        self.last = 0.0

    def __call__(self, done, total, elapsed):
        if self.quiet:
            return
        now = time.perf_counter()
        if done < total and now - self.last < self.every:
            return
        self.last = now
        eta = elapsed / done * (total - done) if done else float("nan")
        print(f"[gap {self.label}] {done}/{total} simulations, {elapsed:.0f} s elapsed, ETA {eta:.0f} s",
              file=self.stream, flush=True)

    def say(self, text):
        if not self.quiet:
            print(f"[gap {self.label}] {text}", file=self.stream, flush=True)


def _simulator():
    from . import effects, simulate
    return simulate.simulate, effects.INFO


def _batch_for(simulate):
    """The simulator's simulate_batch when `simulate` is the real simulator (worker processes), else None."""
    try:
        from . import simulate as sim_mod
    except ImportError:
        return None
    if simulate is getattr(sim_mod, "simulate", None) and hasattr(sim_mod, "simulate_batch"):
        return sim_mod.simulate_batch
    return None


def _bond_analysis(experiment, campaign, simulate, diag, ranking, per, cal_rows, cache_dir):
    """Per-bond forces of the baseline and the best alternative at the composition with the largest |z|."""
    alt = diag.effect or next((r["effect"] for r in ranking if r["value"] is not None
                               and r["value"] != r["baseline_value"]), None)
    if alt is None:
        return None, "every effect's fitted value is its baseline value: no alternative to map"
    value = next(r["value"] for r in ranking if r["effect"] == alt)
    zs = [abs(r["z"]) if i not in set(cal_rows) else -1 for i, r in enumerate(per["baseline"])]
    i = max(range(len(zs)), key=lambda k: zs[k])
    comp = experiment.compositions[i]
    seed = list(campaign.seeds)[0]
    kw = {} if cache_dir is None else {"cache_dir": cache_dir}
    if not inference.supports(simulate, "bonds"):
        return None, "per-bond forces not available from the simulator: no bond map"
    base = SimRequest(comp.cu_vol_frac, comp.porosity, seed=seed)
    pb = simulate(base, campaign, want_bonds=True, **kw)
    pa = simulate(base.with_effect(alt, value), campaign, want_bonds=True, **kw)
    bb, ba = getattr(pb, "bond_forces", None), getattr(pa, "bond_forces", None)
    need = ("x", "z", "F_n")
    if not bb or not ba or not all(k in bb and k in ba for k in need):
        return None, "per-bond forces not available from the simulator: no bond map"
    summary = report.bond_map_summary(bb, ba, dict(pb.info or {}))
    summary.update(alternative=alt, value=value, cu_vol_frac=comp.cu_vol_frac, seed=seed)
    return summary, dict(base=bb, alt=ba, alt_name=alt, info=dict(pb.info or {}))


@dataclass(frozen=True, eq=False)
class DiagnoseOptions:
    """How `gap diagnose` runs: the simulator and its effects' infos (None: the real ones), a memo of finished
    simulations shared between diagnoses, the simulations' cache folder, a Progress, whether it predicts
    curves and bond pictures, worker processes or a Dask scheduler, a floor of the experiment's standard
    deviations."""
    simulate: Callable | None = None
    infos: dict | None = None
    memo: dict | None = None
    cache_dir: object = None
    progress: object = None
    curves: bool = True
    bonds: bool = True
    processes: int = 2
    std_floor: float | None = None
    scheduler: str | None = None


def diagnose_files(experiment_path, campaign_path, out_dir, options: DiagnoseOptions | None = None):
    """The whole `gap diagnose`: read and validate, simulate, infer, write. Returns the diagnosis dict.

    With the real simulator the simulations run on options.processes worker processes, or on the workers of the
    Dask scheduler options.scheduler (simulate_batch, workers.Workers); they share results through a cache
    folder: options.cache_dir (on a cluster: one every worker sees), or a temporary one removed at the end."""
    o = options or DiagnoseOptions()
    simulate, infos, memo, cache_dir, progress = (protocol.simulator(o.simulate), o.infos, o.memo, o.cache_dir,
                                                  o.progress)
    curves, bonds, processes, std_floor, scheduler = o.curves, o.bonds, o.processes, o.std_floor, o.scheduler
    tmp_cache = None
    pool = Workers(processes, scheduler)
    if cache_dir is None and pool.parallel and (simulate is None or _batch_for(simulate) is not None):
        tmp_cache = cache_dir = tempfile.mkdtemp(prefix="gap_cache_")
    try:
        return _diagnose_files(experiment_path, campaign_path, out_dir, simulate, infos, memo, cache_dir,
                               progress, curves, bonds, pool, std_floor)
    finally:
        if tmp_cache is not None:
            shutil.rmtree(tmp_cache, ignore_errors=True)


class _Requested:
    """What a recording simulator returns: any positive numbers will do (the recording pass is thrown away)."""
    E = 1.0
    strength = 1.0
    bond_forces = None
    info = None


def prefetch(steps, diag, batch, campaign, cache_dir, processes, supports=()):
    """Run every simulation the steps (callables (simulate, diag)) will ask for on the workers first: each step
    runs once on a copy of diag with a simulator that only records its requests, which then go to `batch`
    (into the shared cache), so that the real steps, one simulation after the other in this process, only read
    the cache. supports: what the real simulator does (its `supports`), which the recorder says it does too."""
    requests, seen = [], set()

    def record(request, campaign_, *, want_curve=False, want_bonds=False, cache_dir=None):
        if request.key() not in seen:
            seen.add(request.key())
            requests.append(request)
        return _Requested()
    record.supports = frozenset(supports)
    record.protocol = protocol.PROTOCOL
    for step in steps:
        try:
            step(record, copy.deepcopy(diag))
        except (ArithmeticError, ValueError, TypeError):   # a recording pass on placeholder numbers
            pass
    if requests:
        batch(requests, campaign, cache_dir=cache_dir, processes=processes)
    return len(requests)


SETUP_COLUMN_OF = {"span_factor": "span_mm", "rate_factor": "rate_mm_s", "b_factor": "b_mm", "h_factor": "h_mm"}


def check_rows(experiment, simulate):
    """Every row's test must be one the simulator can run (it says so through simulate.check_measurement;
    a simulator without it runs any); an InputError names the row and the column."""
    check = getattr(simulate, "check_measurement", None)
    if check is None:
        return
    for c in experiment.compositions:
        meas = c.setup.measurement()
        if meas is None:
            continue
        try:
            check(meas)
        except ValueError as err:
            key = next((k for k in SETUP_COLUMN_OF if k in str(err)), "span_factor")
            raise data.InputError(experiment.path, f"the simulator cannot run this test: {err} (relative to "
                                                   f"Table 1's)", c.row, SETUP_COLUMN_OF[key]) from None


def _diagnose_files(experiment_path, campaign_path, out_dir, simulate, infos, memo, cache_dir, progress, curves,
                    bonds, pool, std_floor):
    t0 = time.perf_counter()
    progress = progress or Progress("diagnose", quiet=True)
    experiment, spec, cal_rows = data.load_inputs(experiment_path, campaign_path, std_floor)
    for w in experiment.warnings:
        progress.say(f"warning: {w}")
    if simulate is None or infos is None:
        simulate, infos = _simulator()
    check_rows(experiment, simulate)
    campaign = spec.to_simulator()
    progress.say(f"{len(experiment.compositions)} rows x {len(spec.seeds)} seeds, "
                 f"{len(infos)} effects")
    batch = _batch_for(simulate) if pool.parallel else None
    if batch is not None and pool.scheduler is not None:
        batch = functools.partial(batch, scheduler=pool.scheduler)
        progress.say(f"simulations on the Dask scheduler {pool.scheduler} ({pool.count()} workers)")
    tables = inference.collect_tables(experiment, campaign, simulate, infos, inference.SimulationRuns(
        memo, cache_dir, batch, pool.count()), progress=progress)
    t_sim = time.perf_counter() - t0
    diag = inference.diagnose(experiment, spec, tables, infos, cal_rows)
    if diag.next_measurement is not None:
        progress.say("predicting the separating measurement")
        predictions = (
            lambda sim, d: inference.candidate_predictions(experiment, campaign, sim, d, cache_dir=cache_dir),
            lambda sim, d: inference.recommend_rows(experiment, campaign, sim, d, infos, cal_rows, cache_dir=cache_dir))
        if batch is not None and cache_dir is not None:
            n = prefetch(predictions, diag, batch, campaign, cache_dir, pool.count(),
                         supports=getattr(simulate, "supports", ()))
            progress.say(f"  {n} simulations of the predictions run on the workers")
        for predict in predictions:
            predict(simulate, diag)
    plot_curves = None
    if curves and experiment.has_curves:
        progress.say("curves")
        cur, plot_curves = inference.curve_evidence(experiment, campaign, simulate, infos, diag, cal_rows,
                                                    cache_dir=cache_dir)
        diag.curves = cur
        if cur is not None:
            plot_curves = dict(plot=plot_curves)
    elif diag.absorbed or diag.weak:
        for a in diag.absorbed + diag.weak:
            a["curve_evidence"] = "No curves given: it cannot be checked from these data."
    diag.notes.extend(f"input warning: {w}" for w in experiment.warnings)
    d = report.diagnosis_dict(diag, experiment, spec)
    bond_plot = None
    if bonds:
        progress.say("bond forces")
        summary, bond_plot = _bond_analysis(experiment, campaign, simulate, diag, d["ranking"],
                                            d["per_composition"], cal_rows, cache_dir)
        d["bond_map"] = report._clean(summary)
        if summary is None:
            d["notes"].append(bond_plot)
            bond_plot = None
    d["_exp_std"] = [c.E_std for c in experiment.compositions]
    d["_exp_sem"] = [c.E_sem for c in experiment.compositions]
    d["timing"] = dict(simulations=tables.n_calls, simulation_s=t_sim, total_s=time.perf_counter() - t0)
    d = report.write_report(d, out_dir, curves=plot_curves, bonds=bond_plot)
    d["timing"]["total_s"] = time.perf_counter() - t0
    report.write_json(Path(out_dir) / "diagnosis.json", d)
    progress.say(f"verdict {d['verdict']}; wrote {Path(out_dir) / 'report.md'} "
                 f"({d['timing']['total_s']:.0f} s)")
    return d
