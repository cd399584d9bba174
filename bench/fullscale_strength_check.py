"""The static strength path (and, with --modulus, the static modulus) on the 15 archived full-scale beams (bench/fullscale_dem/<run>/), timed, against the
archived record (static_strength.json, written by bench/fullscale_static_resolve.py with the path of that day):
the strength, the peak load and the broken-bond sequence (bond ids, in order) must be the same. The beam is
regenerated (the generator is deterministic; checked by the particle count) unless --beams holds
<run>/beam.data. One core; nothing in the archive is rewritten.

  PYTHONPATH=tools /usr/bin/python3 bench/fullscale_strength_check.py [--beams DIR] [--keep DIR] [--modulus] [RUN ...]

--modulus: the main job's static modulus instead (mainjob.static_modulus: static.HertzFourPoint on the Hertz
rollers to the DEM run's travel at its peak, then to the secant-corrected travel on the same factorisation), each
of the two paths timed (the first with the assembly and the factorisation), E (eq. 6, zone) against the run's
archived static_E_eq6 and static_E_zone.

Prints one markdown row per beam; --json FILE also writes them.
"""
import argparse
import json
import re
import tempfile
import time
from pathlib import Path

from liggghts_bpm import bending, mainjob, static, strength
from liggghts_bpm.inputs import beam_inputs, nominal_of
from liggghts_bpm.model import Loading, SolveOptions
from liggghts_bpm.params import TABLE3

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
ARCHIVE = BENCH / "fullscale_dem"


def beam_of(run, beams, out):
    """(data, summary) of the run's beam: <beams>/<run>/ if there, else generated into `out`."""
    if beams and (Path(beams) / run.name / "beam.data").exists():
        return Path(beams) / run.name / "beam.data", Path(beams) / run.name / "beam.json"
    cu, seed = re.fullmatch(r"([0-9.]+)_s([0-9]+)", run.name).groups()
    _, data, summary = mainjob.make_beam(ROOT / "inputs" / f"sample_{cu}.json", int(seed), (1.0, 1.0, 1.0), out)
    return data, summary


def beam_setup(run, beams, keep):
    """(Beam, Rollers) of an archived run (inputs.beam_inputs, as mainjob.run reads them), its particle count
    checked."""
    particles = json.loads((run / "result.json").read_text())["particles"]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(keep) / run.name if keep else Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        data, summary = beam_of(run, beams, out)
        beam, rollers, _ = beam_inputs(bending.BendingOptions(data=str(data), summary=str(summary)))
    if len(beam.radii) != particles:
        raise SystemExit(f"{run.name}: {len(beam.radii)} particles, the run had {particles}: not its beam")
    return beam, rollers


def check_modulus(run, beams=None, keep=None):
    result = json.loads((run / "result.json").read_text())
    run_json = run / "dem" / "run.json"          # the DEM's cross-sections; without it the solver's own (the same rule)
    section_x = json.loads(run_json.read_text())["section_x"] if run_json.exists() else None
    beam, rollers = beam_setup(run, beams, keep)
    options, seconds = SolveOptions(nominal=nominal_of(beam.geometry), section_x=section_x), []

    t0 = time.perf_counter()
    solver = static.HertzFourPoint(beam, TABLE3, rollers, options)

    def static_to(travel):
        out = solver.curve(Loading(travel=travel))
        seconds.append(time.perf_counter() - t0 - sum(seconds))
        return out
    # mainjob.static_modulus: to the DEM's travel at its peak, then one secant correction on the same solver
    hertz = static_to(result["d_at_peak"])
    hertz = static_to(result["d_at_peak"] * result["F_max"] / hertz["F"])
    return dict(run=run.name, particles=result["particles"], seconds=seconds,
                E_rel=hertz["E_load"] / result["static_E_eq6"] - 1, zone_rel=hertz["E_zone"] / result["static_E_zone"] - 1,
                E=hertz["E_load"], zone=hertz["E_zone"])


def check(run, beams=None, keep=None):
    archived = json.loads((run / "static_strength.json").read_text())
    beam, rollers = beam_setup(run, beams, keep)
    t0 = time.perf_counter()
    sla = mainjob.static_strength(beam, rollers, TABLE3)
    seconds = time.perf_counter() - t0
    seq = strength.break_sequence(sla)
    new_ids = [b["bond"] for b in seq["breaks"]]
    old_ids = [b["bond"] for b in archived["breaks"]]
    first_diff = next((k for k, (a, b) in enumerate(zip(new_ids, old_ids)) if a != b),
                      None if len(new_ids) == len(old_ids) else min(len(new_ids), len(old_ids)))
    return dict(run=run.name, particles=len(beam.radii), bonds=len(beam.bonds), breaks=len(new_ids),
                seconds=seconds, strength=seq["strength"], strength_rel=seq["strength"] / archived["strength"] - 1,
                peak_rel=seq["F_max"] / archived["F_max"] - 1, identical=first_diff is None,
                first_difference=first_diff, searches=sla.get("searches"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="*", help="run names under bench/fullscale_dem (default: all)")
    ap.add_argument("--beams", help="a directory with <run>/beam.data, beam.json (else regenerated)")
    ap.add_argument("--keep", help="generate the beams into this directory and keep them")
    ap.add_argument("--json", type=Path, help="also write the rows here")
    ap.add_argument("--modulus", action="store_true", help="the static modulus instead of the strength")
    a = ap.parse_args(argv)
    runs = [ARCHIVE / r for r in a.runs] or sorted(p for p in ARCHIVE.iterdir()
                                                   if (p / "static_strength.json").exists())
    if a.modulus:
        print("| beam | particles | E eq. 6 (GPa) | / archived − 1 | E zone (GPa) | / archived − 1 | seconds (two solves) |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
        rows = []
        for run in runs:
            r = check_modulus(run, a.beams, a.keep)
            rows.append(r)
            print(f"| {r['run']} | {r['particles']} | {r['E'] / 1e9:.4f} | {r['E_rel']:.1e} | {r['zone'] / 1e9:.4f} "
                  f"| {r['zone_rel']:.1e} | {r['seconds'][0]:.1f} + {r['seconds'][1]:.1f} |", flush=True)
            if a.json:
                a.json.write_text(json.dumps(rows, indent=1) + "\n")
        return
    print("| beam | particles | bonds | breaks | strength (MPa) | strength / archived − 1 | peak / archived − 1 "
          "| broken-bond sequence | seconds |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    rows = []
    for run in runs:
        r = check(run, a.beams, a.keep)
        rows.append(r)
        same = "identical" if r["identical"] else f"differs from break {r['first_difference'] + 1}"
        print(f"| {r['run']} | {r['particles']} | {r['bonds']} | {r['breaks']} | {r['strength'] / 1e6:.4f} "
              f"| {r['strength_rel']:.1e} | {r['peak_rel']:.1e} | {same} | {r['seconds']:.1f} |", flush=True)
        if a.json:
            a.json.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
