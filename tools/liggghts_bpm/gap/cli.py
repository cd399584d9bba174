"""`gap` command group: diagnose, twin, benchmark.

    tools/bpm gap diagnose  --experiment EXP.csv --campaign CAMPAIGN.json --out DIR
    tools/bpm gap twin      --campaign CAMPAIGN.json --effect NAME --magnitude X --seed K --out EXP.csv
    tools/bpm gap benchmark --out DIR [--quick] [--draws N]

Without tools/bpm: PYTHONPATH=tools /usr/bin/python3 -m liggghts_bpm.gap.cli gap diagnose ...
Progress and ETA go to stderr (--quiet: none); --json prints the result JSON on stdout. Input errors exit 2.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import benchmark, data, effects, outside, protocol, twin, workers
from .data import InputError
from .pipeline import DiagnoseOptions, Progress, diagnose_files


# ------------------------------------------------------------------------------------------ commands
def cmd_diagnose(args):
    if args.std_floor is not None and not 0.0 < args.std_floor < 1.0:
        raise InputError("--std-floor", f"{args.std_floor:g} must be a relative standard deviation in (0, 1), "
                                        "e.g. 0.02")
    prog = Progress("diagnose", quiet=args.quiet)
    simulate, infos = None, None
    if args.effects:
        from . import simulate as sim_mod
        names = [n.strip() for n in args.effects.split(",") if n.strip()]
        unknown = [n for n in names if n not in effects.INFO]
        if unknown or not names:
            raise InputError("--effects", f"unknown effect(s) {', '.join(unknown) or '(none given)'} (the library: "
                                          f"{', '.join(effects.INFO)})")
        simulate, infos = sim_mod.simulate, {n: effects.INFO[n] for n in names}
    d = diagnose_files(args.experiment, args.campaign, args.out, DiagnoseOptions(
        simulate=simulate, infos=infos, cache_dir=args.cache_dir, progress=prog, processes=args.processes,
        std_floor=args.std_floor, scheduler=args.scheduler))
    if args.json:
        print(json.dumps(d, indent=2))
    elif not args.quiet:
        named = f" {d['effect']} ({d['parameter']} = {d['value']:.4g})" if d.get("effect") else ""
        if d["verdict"] == "two_effects":
            named = " " + " + ".join(d["effects"])
        print(f"verdict: {d['verdict']}" + ("" if d["verdict"] == d.get("effect") else named)
              + (f" ({d['parameter']} = {d['value']:.4g})" if d["verdict"] == d.get("effect") else "")
              + (f"; candidates {', '.join(d['candidates'])}" if d["verdict"] == "ambiguous" else ""))
        print(f"  {d['meaning']}")
        a = d.get("adequacy") or {}
        print(f"held-out RMS error in E: {100 * d['gap_before']['E']['rms']:.1f} % -> "
              f"{100 * d['gap_after']['E']['rms']:.1f} % ({100 * d['explained']['fraction_removed']:.0f} % of the "
              f"gap removed); adequacy of {d.get('named_model') or 'the baseline'}: p = {a.get('p_value', float('nan')):.2g}")
        w = d["weights"]["weights"]
        print("weights: " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in sorted(w.items(), key=lambda kv: -kv[1])[:4]))
        print(f"report: {Path(args.out) / 'report.md'}")
    return 0


def cmd_twin(args):
    spec = data.read_campaign(args.campaign)
    name = args.effect
    known = ["none", *effects.INFO, *outside.IMPLEMENTATIONS]
    try:
        outside_impl = None if name in known else outside.implementation(name)
    except ValueError as err:
        raise InputError("--effect", str(err)) from None
    if name not in known and outside_impl is None:
        raise InputError("--effect", f"unknown effect '{name}' (one of: {', '.join(known)}, or a pair 'a+b' of "
                                     "library effects)")
    mags = args.magnitude or []
    want = 0 if name == "none" else (2 if "+" in name else 1)
    if len(mags) != want:
        raise InputError("--magnitude", f"effect '{name}' needs {want} magnitude(s), got {len(mags)}")
    magnitude = None if want == 0 else (tuple(mags) if want == 2 else float(mags[0]))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    if not args.quiet:
        print(f"[gap twin] simulating {name} at {args.magnitude} (seed {args.seed}) at "
              + (f"the rows of {args.rows}" if args.rows else "the five Table 4 compositions") + " ...",
              file=sys.stderr, flush=True)
    rows = data.read_rows(args.rows) if args.rows else None
    try:
        twin.make_twin(spec.to_simulator(), None if name == "none" else name, magnitude, int(args.seed), args.out,
                       twin.TwinOptions(cache_dir=args.cache_dir, processes=args.processes, rows=rows,
                                        scheduler=args.scheduler))
    except ValueError as err:   # e.g. a magnitude the effect does not accept
        raise InputError("--magnitude", str(err)) from None
    if args.json:
        print(json.dumps(dict(out=str(args.out))))
    elif not args.quiet:
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def load_simulator(path):
    """A simulator from a Python file (`--simulator FILE.py`): it defines `simulate` (the calling convention of
    protocol.py, declared in `simulate.protocol`; `simulate.supports` says what it does beyond E,
    inference.supports), `INFOS` (name -> EffectInfo-like) and `make_twin` (twin.make_twin's signature) -- e.g. the
    analytic fake of the tests, or another model of the same specimens."""
    import importlib.util
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "simulator file not found")
    spec = importlib.util.spec_from_file_location(f"gap_simulator_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    missing = [n for n in ("simulate", "INFOS", "make_twin") if not hasattr(module, n)]
    if missing:
        raise InputError(path, f"a simulator file must define simulate, INFOS and make_twin (missing: "
                               f"{', '.join(missing)})")
    try:
        simulate = protocol.simulator(module.simulate)
    except ValueError as e:
        raise InputError(path, str(e)) from None
    return simulate, module.INFOS, module.make_twin


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"a whole number >= 1, not {text!r}")
    return value


def cmd_benchmark(args):
    campaign_json = None
    if args.campaign:
        campaign_json = data.read_campaign(args.campaign).as_json()   # validated: unknown keys are an error
    sim = load_simulator(args.simulator) if args.simulator else (None, None, None)
    res = benchmark.run_benchmark(args.out, benchmark.BenchmarkOptions(
        quick=args.quick, quiet=args.quiet, cache_dir=args.cache_dir, simulate=sim[0], infos=sim[1],
        make_twin=sim[2], campaign_json=campaign_json, processes=args.processes, scheduler=args.scheduler,
        draws=args.draws))
    if args.json:
        print(json.dumps(res["summary"], indent=2))
    elif not args.quiet:
        print((Path(args.out) / "benchmark.md").read_text())
    return 0


def cmd_merge(args):
    e = data.merge_experiments(args.files, args.out)
    if not args.quiet:
        print(f"wrote {args.out}: {len(e.compositions)} rows", file=sys.stderr)
    return 0


def _guarded(fn):
    """Input errors (InputError) -> message on stderr and exit code 2, a simulation that failed (SimulationError)
    -> its message and exit code 1, whoever dispatches args.func."""
    def wrapper(args):
        try:
            return fn(args)
        except InputError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        except protocol.SimulationError as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
    wrapper.__name__ = fn.__name__
    return wrapper


def _scheduler_arg(text):
    try:
        return workers.check_scheduler(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def register(subparsers):
    """Add the `gap` group to a parent argparse subparsers object (tools/bpm and main() below)."""
    gap = subparsers.add_parser("gap", help="sim-to-real gap diagnosis",
                                description="Where the model departs from the experiment, which unmodelled effect "
                                            "causes it and how far it shrinks.")
    sub = gap.add_subparsers(dest="gap_command", required=True)

    def common(p):
        p.add_argument("--quiet", action="store_true", help="no progress on stderr")
        p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
        p.add_argument("--cache-dir", default=None, help="on-disk simulation cache (default: a temporary one)")
        p.add_argument("--processes", type=int, default=2, help="worker processes for the simulations (default 2)")
        p.add_argument("--scheduler", default=None, type=_scheduler_arg, metavar="ADDRESS",
                       help="run the simulations on a Dask distributed cluster instead: its scheduler's address "
                            "(tcp://host:8786) or scheduler file (.json), or local:N for one started here with N "
                            "workers (their PYTHONPATH must reach tools/; --cache-dir a folder every worker sees)")

    p = sub.add_parser("diagnose", help="diagnose an experiment against the simulator")
    p.add_argument("--experiment", required=True, help="EXP.csv")
    p.add_argument("--campaign", default=None, help="CAMPAIGN.json (default: all defaults from inputs/)")
    p.add_argument("--out", required=True, help="output folder (diagnosis.json, report.md, PNGs)")
    p.add_argument("--effects", default=None, metavar="A,B",
                   help="weigh only these effects of the library (default: all); 'none of these' then means none "
                        "of the ones named")
    p.add_argument("--std-floor", type=float, default=None, metavar="CV",
                   help="replace a standard deviation of 0 (or empty) on a row with n >= 2 by CV x the mean, with a "
                        "warning (default: such a row is an error)")
    common(p)
    p.set_defaults(func=_guarded(cmd_diagnose))

    p = sub.add_parser("twin", help="write a pseudo-experiment with one effect switched on")
    p.add_argument("--campaign", default=None)
    p.add_argument("--effect", required=True,
                   help="a library effect, an effect outside the library (" + ", ".join(outside.IMPLEMENTATIONS)
                        + "), a pair 'a+b' of library effects, or 'none'")
    p.add_argument("--magnitude", type=float, nargs="+", default=None,
                   help="the effect's parameter value (two values for a pair 'a+b')")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", required=True, help="EXP.csv to write (curve files beside it)")
    p.add_argument("--rows", default=None,
                   help="CSV of rows to make instead of the five Table 4 compositions (cu_vol_frac, porosity, "
                        "optional span_mm, b_mm, h_mm, rate_mm_s, n): e.g. a diagnosis's recommended rows; the same "
                        "--seed gives the same level and scatter as the twin's first file")
    common(p)
    p.set_defaults(func=_guarded(cmd_twin))

    p = sub.add_parser("merge", help="one EXP.csv from several (e.g. a diagnosis's recommended rows, measured)")
    p.add_argument("files", nargs="+", help="EXP.csv files")
    p.add_argument("--out", required=True, help="the merged EXP.csv")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_guarded(cmd_merge))

    p = sub.add_parser("benchmark", help="blind diagnosis of twins of every effect; confusion table")
    p.add_argument("--out", required=True)
    p.add_argument("--quick", action="store_true", help="a subset in a few minutes")
    p.add_argument("--draws", type=_positive_int, default=benchmark.DRAWS, metavar="N",
                   help=f"make every effect twin N times, each draw with seeds of its own (default "
                        f"{benchmark.DRAWS}; --quick: one)")
    p.add_argument("--simulator", default=None, metavar="FILE.py",
                   help="benchmark another simulator: a Python file defining simulate, INFOS and make_twin "
                        "(default: the static fast path and its effect library)")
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
