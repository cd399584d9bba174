"""`gap` command group (issue 10): diagnose, twin, benchmark.

    tools/bpm gap diagnose  --experiment EXP.csv --campaign CAMPAIGN.json --out DIR
    tools/bpm gap twin      --campaign CAMPAIGN.json --effect NAME --magnitude X --seed K --out EXP.csv
    tools/bpm gap benchmark --out DIR [--quick]

Before the merge: PYTHONPATH=tools /usr/bin/python3 -m liggghts_bpm.gap.cli gap diagnose ...
Progress and ETA go to stderr (--quiet: none); --json prints the result JSON on stdout. Input errors exit 2.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from . import data, inference, report
from .data import InputError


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
    """G2's simulate_batch when `simulate` is the real simulator (worker processes), else None."""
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
    try:
        pb = simulate(comp.cu_vol_frac, comp.porosity, None, None, seed, campaign, want_bonds=True, **kw)
        pa = simulate(comp.cu_vol_frac, comp.porosity, alt, float(value), seed, campaign, want_bonds=True, **kw)
    except TypeError:
        return None, "per-bond forces not available from the simulator: no bond map"
    bb, ba = getattr(pb, "bond_forces", None), getattr(pa, "bond_forces", None)
    need = ("x", "z", "F_n")
    if not bb or not ba or not all(k in bb and k in ba for k in need):
        return None, "per-bond forces not available from the simulator: no bond map"
    summary = report.bond_map_summary(bb, ba, dict(pb.info or {}))
    summary.update(alternative=alt, value=value, cu_vol_frac=comp.cu_vol_frac, seed=seed)
    return summary, dict(base=bb, alt=ba, alt_name=alt, info=dict(pb.info or {}))


def diagnose_files(experiment_path, campaign_path, out_dir, simulate=None, infos=None, memo=None, cache_dir=None,
                   progress=None, curves=True, bonds=True, processes=2):
    """The whole `gap diagnose`: read and validate, simulate, infer, write. Returns the diagnosis dict.

    With the real simulator the simulations run on `processes` worker processes (simulate_batch); they share
    results through a cache folder: cache_dir, or a temporary one removed at the end."""
    import shutil
    import tempfile
    tmp_cache = None
    if cache_dir is None and processes > 1 and (simulate is None or _batch_for(simulate) is not None):
        tmp_cache = cache_dir = tempfile.mkdtemp(prefix="gap_cache_")
    try:
        return _diagnose_files(experiment_path, campaign_path, out_dir, simulate, infos, memo, cache_dir,
                               progress, curves, bonds, processes)
    finally:
        if tmp_cache is not None:
            shutil.rmtree(tmp_cache, ignore_errors=True)


def _diagnose_files(experiment_path, campaign_path, out_dir, simulate, infos, memo, cache_dir, progress, curves,
                    bonds, processes):
    t0 = time.perf_counter()
    progress = progress or Progress("diagnose", quiet=True)
    experiment, spec, cal_rows = data.load_inputs(experiment_path, campaign_path)
    if simulate is None or infos is None:
        simulate, infos = _simulator()
    campaign = spec.to_simulator()
    progress.say(f"{len(experiment.compositions)} compositions x {len(spec.seeds)} seeds, "
                 f"{len(infos)} effects")
    batch = _batch_for(simulate) if processes > 1 else None
    tables = inference.collect_tables(experiment, campaign, simulate, infos, progress=progress, memo=memo,
                                      cache_dir=cache_dir, batch=batch, processes=processes)
    t_sim = time.perf_counter() - t0
    diag = inference.diagnose(experiment, spec, tables, infos, cal_rows)
    if diag.next_measurement is not None:
        progress.say("predicting the separating measurement")
        inference.candidate_predictions(experiment, campaign, simulate, diag, cache_dir=cache_dir)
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


# ------------------------------------------------------------------------------------------ commands
def cmd_diagnose(args):
    prog = Progress("diagnose", quiet=args.quiet)
    d = diagnose_files(args.experiment, args.campaign, args.out, progress=prog, cache_dir=args.cache_dir,
                       processes=args.processes)
    if args.json:
        print(json.dumps(d, indent=2))
    elif not args.quiet:
        print(f"verdict: {d['verdict']}" + (f" ({d['parameter']} = {d['value']:.4g})" if d.get("effect") else "")
              + (f"; candidates {', '.join(d['candidates'])}" if d["verdict"] == "ambiguous" else ""))
        print(f"held-out RMS error in E: {100 * d['gap_before']['E']['rms']:.1f} % -> "
              f"{100 * d['gap_after']['E']['rms']:.1f} %; report: {Path(args.out) / 'report.md'}")
    return 0


def cmd_twin(args):
    from . import effects, twin
    spec = data.read_campaign(args.campaign)
    name = args.effect
    if name != "none" and name not in effects.INFO:
        raise InputError("--effect", f"unknown effect '{name}' (one of: none, {', '.join(effects.INFO)})")
    if name != "none" and args.magnitude is None:
        raise InputError("--magnitude", f"effect '{name}' needs a magnitude")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    kw = {} if args.cache_dir is None else {"cache_dir": args.cache_dir}
    if not args.quiet:
        print(f"[gap twin] simulating {name} at {args.magnitude} (seed {args.seed}) at the five Table 4 "
              "compositions ...", file=sys.stderr, flush=True)
    try:
        twin.make_twin(spec.to_simulator(), None if name == "none" else name,
                       None if name == "none" else float(args.magnitude), int(args.seed), args.out, **kw)
    except ValueError as err:   # e.g. a magnitude the effect does not accept
        raise InputError("--magnitude", str(err)) from None
    if args.json:
        print(json.dumps(dict(out=str(args.out))))
    elif not args.quiet:
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def cmd_benchmark(args):
    from . import benchmark
    campaign_json = None
    if args.campaign:
        campaign_json = data.read_campaign(args.campaign).as_json()   # validated: unknown keys are an error
    res = benchmark.run_benchmark(args.out, quick=args.quick, quiet=args.quiet, cache_dir=args.cache_dir,
                                  campaign_json=campaign_json)
    if args.json:
        print(json.dumps(res["summary"], indent=2))
    elif not args.quiet:
        print((Path(args.out) / "benchmark.md").read_text())
    return 0


def _guarded(fn):
    """Input errors (InputError) -> message on stderr and exit code 2, whoever dispatches args.func."""
    def wrapper(args):
        try:
            return fn(args)
        except InputError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    wrapper.__name__ = fn.__name__
    return wrapper


def register(subparsers):
    """Add the `gap` group to a parent argparse subparsers object (tools/bpm and main() below)."""
    gap = subparsers.add_parser("gap", help="sim-to-real gap diagnosis (issue 10)",
                                description="Where the model departs from the experiment, which unmodelled effect "
                                            "causes it and how far it shrinks.")
    sub = gap.add_subparsers(dest="gap_command", required=True)

    def common(p):
        p.add_argument("--quiet", action="store_true", help="no progress on stderr")
        p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
        p.add_argument("--cache-dir", default=None, help="on-disk simulation cache (default: a temporary one)")
        p.add_argument("--processes", type=int, default=2, help="worker processes for the simulations (default 2)")

    p = sub.add_parser("diagnose", help="diagnose an experiment against the simulator")
    p.add_argument("--experiment", required=True, help="EXP.csv")
    p.add_argument("--campaign", default=None, help="CAMPAIGN.json (default: all defaults from inputs/)")
    p.add_argument("--out", required=True, help="output folder (diagnosis.json, report.md, PNGs)")
    common(p)
    p.set_defaults(func=_guarded(cmd_diagnose))

    p = sub.add_parser("twin", help="write a pseudo-experiment with one effect switched on")
    p.add_argument("--campaign", default=None)
    p.add_argument("--effect", required=True, help="effect name or 'none'")
    p.add_argument("--magnitude", type=float, default=None)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", required=True, help="EXP.csv to write (curve files beside it)")
    common(p)
    p.set_defaults(func=_guarded(cmd_twin))

    p = sub.add_parser("benchmark", help="blind diagnosis of twins of every effect; confusion table")
    p.add_argument("--out", required=True)
    p.add_argument("--quick", action="store_true", help="a subset in a few minutes")
    p.add_argument("--campaign", default=None,
                   help="CAMPAIGN.json of the diagnoses, e.g. more packing seeds or another scale (default: "
                        '{"calibrate": ["E_b", "sigma_b"]}; a file without "calibrate" calibrates E_b only)')
    common(p)
    p.set_defaults(func=_guarded(cmd_benchmark))
    return gap


def run(args):
    """Dispatch a parsed `gap ...` namespace (exit code: 0, or 2 on input errors)."""
    return args.func(args)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="bpm")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(argv)
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
