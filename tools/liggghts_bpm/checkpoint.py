"""Checkpoints of a DEM bending run and its continuation after a kill.

The loading stage (examples/four_point_bending/in.loading) writes restart
files checkpoint.<step> every `checkpoint` steps, each with the forces of its
step (fix restart/forces), so a run continued from one (in.4pb with
`start restart`) steps on exactly as the uninterrupted run. Here: the
interval from a wall-time or step request, which checkpoints are complete,
the variables that continue a run, and the curve pieced together again.

A checkpoint is complete once the log has the thermo line of its step:
LIGGGHTS writes a step's restart file before its thermo line, and the
loading stage flushes the log at every thermo line.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .io import thermo_row
from .params import CHECKPOINT_EVERY, DEM_RANK_SECONDS_PER_PARTICLE_STEP

THERMO_COLUMNS = 8          # in.loading's thermo_style: step cpuremain droll Fload Fsup nbonds nbroken ke
CURVE = "curve.txt"
FILE = re.compile(r"^checkpoint\.(\d+)$")
SEGMENT = re.compile(r"^curve\.resume\.(\d+)\.txt$")
RESUME_LOG = re.compile(r"^log\.resume\.(\d+)\.liggghts$")
SPEC = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*(steps?|s|sec|min|h)?\s*$")
UNIT_SECONDS = {"s": 1.0, "sec": 1.0, "min": 60.0, "h": 3600.0}


@dataclass(frozen=True)
class CheckpointInterval:
    """A request: `value` steps, or `value` seconds of wall time; 0 = none."""
    value: float
    unit: str                   # "steps" | "seconds"

    @property
    def off(self):
        return self.value == 0


def parse_interval(spec) -> CheckpointInterval:
    """'5min', '300s', '2h', '20000steps', '0' / 'off' / 'none' (no checkpoints);
    a bare number is minutes. ValueError names what is accepted."""
    if spec is None:
        spec = CHECKPOINT_EVERY
    text = str(spec).strip().lower()
    if text in ("0", "off", "none", "no"):
        return CheckpointInterval(0, "steps")
    m = SPEC.match(text)
    if not m or float(m.group(1)) <= 0:
        raise ValueError(f"checkpoint interval {spec!r}: give wall time ('5min', '300s', '2h'), a step "
                         f"count ('20000steps') or 'off'")
    value, unit = float(m.group(1)), m.group(2) or "min"
    if unit.startswith("step"):
        if value != int(value):
            raise ValueError(f"checkpoint interval {spec!r}: a step count must be a whole number")
        return CheckpointInterval(int(value), "steps")
    return CheckpointInterval(value * UNIT_SECONDS[unit], "seconds")


def interval_steps(interval: CheckpointInterval, particles, ranks, every):
    """Steps between checkpoints, a multiple of the curve interval `every` (the
    restart lands on a curve point and its thermo line). Wall time becomes
    steps by the cost per particle-step and rank measured on the project's
    2-core VM (params.DEM_RANK_SECONDS_PER_PARTICLE_STEP): deterministic, so a
    run and its continuation agree on where the checkpoints lie."""
    if interval.off:
        return 0
    if interval.unit == "steps":
        steps = interval.value
    else:
        rate = max(ranks, 1) / (DEM_RANK_SECONDS_PER_PARTICLE_STEP * max(particles, 1))
        steps = interval.value * rate
    return int(max(1, math.ceil(steps / every)) * every)


def logs(run_dir):
    """The run's LIGGGHTS logs: the first run's, then each continuation's by its start step."""
    run_dir = Path(run_dir)
    cont = sorted(((int(m.group(1)), p) for p in run_dir.iterdir() if (m := RESUME_LOG.match(p.name))))
    return [p for p in [run_dir / "log.liggghts"] + [p for _, p in cont] if p.exists()]


def thermo_steps(run_dir):
    """Every step a thermo line of the loading was written for, over all logs."""
    steps = set()
    for log in logs(run_dir):
        for line in log.read_text(errors="replace").splitlines():
            row = thermo_row(line, THERMO_COLUMNS)
            if row is not None:
                steps.add(int(row[0]))
    return steps


def complete_checkpoints(run_dir):
    """Steps of the checkpoint files that were written to the end, ascending."""
    run_dir = Path(run_dir)
    written = sorted(int(m.group(1)) for p in run_dir.iterdir() if (m := FILE.match(p.name)))
    done = thermo_steps(run_dir)
    return [s for s in written if s in done]


def read_rows(path):
    """(header lines, rows as an (n, k) array) of a curve file."""
    lines = Path(path).read_text().splitlines()
    header = [l for l in lines if l.startswith("#")]
    body = [l.split() for l in lines if l.strip() and not l.startswith("#")]
    rows = np.array([[float(v) for v in r] for r in body]) if body else np.zeros((0, 0))
    return header, rows


def write_rows(path, header, rows):
    """The curve file again, written whole under a temporary name, then renamed."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    text = "\n".join(header + [" ".join(repr(float(v)) if v != int(v) else str(int(v)) for v in r)
                               for r in rows])
    tmp.write_text(text + "\n")
    tmp.replace(path)


def merge_curves(run_dir):
    """Fold every continuation's curve (curve.resume.<step>.txt) into curve.txt:
    the rows up to its start step from what came before, the later ones from
    it. Returns the number of rows."""
    run_dir = Path(run_dir)
    segments = sorted(((int(m.group(1)), p) for p in run_dir.iterdir() if (m := SEGMENT.match(p.name))))
    header, rows = read_rows(run_dir / CURVE)
    for start, path in segments:
        _, more = read_rows(path)
        keep = rows[rows[:, 0] <= start] if len(rows) else rows
        rows = np.vstack([keep, more[more[:, 0] > start]]) if len(more) else keep
    if segments:
        write_rows(run_dir / CURVE, header, rows)
        for _, path in segments:
            path.unlink()
    return len(rows)


@dataclass(frozen=True)
class Continuation:
    """Where and how a killed run goes on."""
    step: int                   # the checkpoint's step
    restart_file: str
    end_step: int               # the loading's last step
    peak_load: float            # largest upper-roller load up to the checkpoint (runto failure)
    variables: dict             # the deck variables that continue the run


def continuation(run_dir, info, stop_fraction=None) -> Continuation | None:
    """The newest complete checkpoint of the run in run_dir (run.json `info`), as
    deck variables; None when there is none. The curve is folded together
    first; with `stop_fraction` (runto failure) a run whose stop condition
    already held at the checkpoint ends there."""
    run_dir = Path(run_dir)
    steps = complete_checkpoints(run_dir)
    if not steps:
        return None
    step = steps[-1]
    merge_curves(run_dir)
    _, rows = read_rows(run_dir / CURVE)
    upto = rows[rows[:, 0] <= step] if len(rows) else rows
    if not len(upto) or int(upto[-1, 0]) != step:
        raise ValueError(f"{run_dir}: the curve has no row at the checkpoint's step {step}: the checkpoint "
                         f"and the curve are not of one run")
    peak = float(max(upto[:, 2].max(), 0.0))
    end = int(info.get("nsteps", info["vars"]["nsteps"]))
    if stop_fraction and upto[-1, 9] > 0 and upto[-1, 2] < stop_fraction * peak:
        end = step               # the loading had stopped there
    variables = dict(start="restart", restartfile=f"checkpoint.{step}", endstep=end,
                     Fpeaksofar=peak, curve=f"curve.resume.{step}.txt")
    return Continuation(step, f"checkpoint.{step}", end, peak, variables)


def remove_files(run_dir):
    """Delete the checkpoint files of a finished run."""
    for p in Path(run_dir).iterdir():
        if FILE.match(p.name):
            p.unlink()


def leftovers(run_dir):
    """A former run's checkpoints, continuation logs and curves in run_dir."""
    run_dir = Path(run_dir)
    return [p for p in run_dir.iterdir()
            if FILE.match(p.name) or SEGMENT.match(p.name) or RESUME_LOG.match(p.name)]


def dump_files_at(run_dir, step):
    """The particle/bond dumps of one step: a continued run rewrites them at its
    set-up from recomputed forces, so they are kept and put back."""
    return {p: p.read_bytes() for p in Path(run_dir).glob(f"dump.*.{step}")}
