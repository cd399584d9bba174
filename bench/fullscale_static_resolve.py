"""Re-solve the static path of archived `bpm fourpoint` runs (bench/fullscale_dem/, bench/reduced_dem/) with the
current strength.bending_strength, and write its record (strength.break_sequence) as the run's
static_strength.json, which `tools/bpm collect` and bench/fullscale_dem.py then take for the static strength.
For runs made before the displacement-controlled stop (c2bed44): their sequence must be the first part of the
new one (checked). The beam is regenerated (the generator is deterministic: the same seed gives the run's beam;
checked by the particle count) unless --beams holds OUT/<run>/beam.data from the run.

  PYTHONPATH=tools /usr/bin/python3 bench/fullscale_static_resolve.py [--reduced] [--beams /work/fs_study] [RUN ...]

About 6 min of one core per full-scale beam (the sequence runs to 100-200 states), seconds at 0.35 x 0.5 x 0.5.
"""
import argparse
import json
import re
import tempfile
import time
from pathlib import Path

from liggghts_bpm import inputs, mainjob, strength
from liggghts_bpm.model import Beam, Rollers
from liggghts_bpm.io import read_data
from liggghts_bpm.params import TABLE3

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
SCALES = {"fullscale_dem": (1.0, 1.0, 1.0), "reduced_dem": (0.35, 0.5, 0.5)}


def beam_of(run, scale, beams, tmp):
    """(data, summary) paths of the run's beam: OUT/<run>/ under beams, else regenerated."""
    if beams and (Path(beams) / run.name / "beam.data").exists():
        return Path(beams) / run.name / "beam.data", Path(beams) / run.name / "beam.json"
    cu, seed = re.fullmatch(r"([0-9.]+)_s([0-9]+)", run.name).groups()
    _, data, summary = mainjob.make_beam(ROOT / "inputs" / f"sample_{cu}.json", int(seed), scale, tmp)
    return data, summary


def resolve(run, scale, beams=None):
    result = json.loads((run / "result.json").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        data, summary = beam_of(run, scale, beams, tmp)
        dat = read_data(data)
        if len(dat["radii"]) != result["particles"]:
            raise SystemExit(f"{run.name}: the beam has {len(dat['radii'])} particles, the run "
                             f"{result['particles']}: not the run's beam")
        _, center, load_offset, g = inputs.resolve_setup(dat, summary=str(summary))
        span = json.loads(Path(summary).read_text())["bending_geometry"]["support_span"]
    t0 = time.perf_counter()
    sla = mainjob.static_strength(Beam.from_data(dat), Rollers(span, center, load_offset, g.roller_radius), TABLE3)
    seq = strength.break_sequence(sla)
    old_file = run / "static_strength.json"
    old = json.loads(old_file.read_text()) if old_file.exists() else None
    if old:
        n = len(old["states"]["F"]) - 1           # the old stop state broke nothing
        if any(abs(a / c - 1) > 1e-9 for a, c in zip(seq["states"]["F"][:n], old["states"]["F"][:n])):
            raise SystemExit(f"{run.name}: the new sequence does not start with the archived one")
    seq["source"] = (f"re-solved after the run by bench/fullscale_static_resolve.py (strength.bending_strength, "
                     f"stop: {seq['stop']})" + (f"; the archived sequence had {len(old['states']['F'])} states, "
                                                f"peak {old['F_max'] * 1e3:.2f} mN" if old else ""))
    old_file.write_text(json.dumps(seq) + "\n")
    return (f"{run.name}: peak {seq['F_max'] * 1e3:.2f} mN after {seq['broken_at_peak']} breaks, "
            f"{len(seq['states']['F'])} states" + (f" (was {old['F_max'] * 1e3:.2f} mN, {len(old['states']['F'])})"
                                                  if old else "") + f", {time.perf_counter() - t0:.0f} s")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="*", help="archived run names (default: every run of the archive)")
    ap.add_argument("--reduced", action="store_true", help="bench/reduced_dem/ (0.35 x 0.5 x 0.5)")
    ap.add_argument("--beams", default=None, help="folder of the runs' OUT dirs holding their beam.data")
    a = ap.parse_args()
    here = BENCH / ("reduced_dem" if a.reduced else "fullscale_dem")
    names = a.runs or sorted(p.name for p in here.iterdir() if (p / "result.json").exists())
    for name in names:
        print(resolve(here / name, SCALES[here.name], a.beams), flush=True)


if __name__ == "__main__":
    main()
