"""The one way the tools start LIGGGHTS: the driver command line, mpirun
(Open MPI: --allow-run-as-root --oversubscribe), the environment, a
timeout, the output kept (a tail, or all of it in a file) and progress
events parsed from the thermo lines as they arrive."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from .io import thermo_row
from .params import ROOT

DEFAULT_EXECUTABLE = ROOT / "build" / "liggghts-bpm"
MPIRUN = ("mpirun", "--allow-run-as-root", "--oversubscribe")


def stderr_log(msg):
    """The tools' message log: one line on stderr, flushed."""
    print(msg, file=sys.stderr, flush=True)


def no_log(msg):
    """The message log of a quiet run."""


def default_log(quiet=False):
    """The message log of a tool whose caller gives none: stderr_log, or no_log if quiet."""
    return no_log if quiet else stderr_log


class LaunchError(RuntimeError):
    """LIGGGHTS failed (exit status, ERROR in its output, or timeout)."""


def liggghts_command(executable, deck, variables=None, log="log.liggghts", screen=None):
    """driver -in deck -log log [-screen screen] -var k v ... (floats as repr)."""
    cmd = [str(executable), "-in", str(deck), "-log", str(log)]
    if screen is not None:
        cmd += ["-screen", str(screen)]
    for k, v in (variables or {}).items():
        cmd += ["-var", k, repr(v) if isinstance(v, float) else str(v)]
    return cmd


def mpirun_command(np_, command, export=(), bind_to_none=False):
    """mpirun ... -np N [-x VAR ...] command (a list)."""
    cmd = list(MPIRUN) + (["--bind-to", "none"] if bind_to_none else []) + ["-np", str(np_)]
    for var in export:
        cmd += ["-x", var]
    return cmd + list(command)


@dataclass
class Progress:
    """One thermo line of a running job: step of nsteps, the elapsed wall
    time, the ETA (from LIGGGHTS' CPULeft column when given, else from the
    rate so far) and the row's numbers."""
    step: int
    nsteps: int | None
    elapsed: float
    eta: float | None
    row: list = field(default_factory=list)

    @property
    def fraction(self):
        return self.step / self.nsteps if self.nsteps else None


@dataclass
class RunResult:
    command: list
    cwd: str
    returncode: int
    wall_seconds: float
    tail: list
    timed_out: bool = False

    @property
    def output(self):
        return "".join(self.tail)

    @property
    def failed(self):
        return self.timed_out or self.returncode != 0 or any("ERROR" in l for l in self.tail)


@dataclass(frozen=True)
class ThermoWatch:
    """How a run's thermo lines become Progress events: `columns`, the count of columns of the deck's thermo
    lines; nsteps, the run's last step; eta_column, the index of a CPULeft column, else the ETA from the rate
    since first_step (a continued run's start); on_progress, the callback of every event."""
    columns: int
    nsteps: int | None = None
    eta_column: int | None = None
    on_progress: Callable | None = None
    first_step: int = 0


def run(command, cwd, env=None, timeout=None, watch: ThermoWatch | None = None, tail_lines=60, output_file=None,
        check=True):
    """Run `command` in cwd; env: variables added to os.environ. With
    `watch` every thermo line becomes a Progress event for its on_progress.
    output_file: keep the whole output there. check: raise LaunchError when it failed."""
    watch = watch or ThermoWatch(0)
    thermo_columns, nsteps, eta_column = watch.columns, watch.nsteps, watch.eta_column
    on_progress, first_step = watch.on_progress, watch.first_step
    e = dict(os.environ)
    e.update(env or {})
    t0 = time.time()
    tail, expired = [], threading.Event()
    out = open(output_file, "w") if output_file else None
    proc = subprocess.Popen(command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, errors="replace", env=e)

    def kill():
        expired.set()
        proc.kill()
    watchdog = threading.Timer(timeout, kill) if timeout else None
    if watchdog:
        watchdog.daemon = True
        watchdog.start()
    try:
        for line in proc.stdout:
            if out:
                out.write(line)
            tail.append(line)
            if len(tail) > tail_lines:
                del tail[0]
            if on_progress and thermo_columns:
                row = thermo_row(line, thermo_columns)
                if row is None:
                    continue
                step, el = int(row[0]), time.time() - t0
                if eta_column is not None:
                    eta = row[eta_column]
                elif nsteps and step > first_step:
                    eta = el * (nsteps - step) / (step - first_step)
                else:
                    eta = None
                on_progress(Progress(step, nsteps, el, eta, row))
        proc.wait()
    finally:
        if watchdog:
            watchdog.cancel()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if out:
            out.close()
    timed_out = expired.is_set()
    res = RunResult(list(command), str(cwd), proc.returncode, time.time() - t0, tail, timed_out)
    if check and res.failed:
        why = "timed out" if timed_out else f"exit status {proc.returncode}"
        raise LaunchError(f"LIGGGHTS failed in {cwd} ({why}):\n{res.output[-4000:]}")
    return res


def format_eta(seconds):
    return "--:--:--" if seconds is None else time.strftime("%H:%M:%S", time.gmtime(seconds))


def progress_printer(describe=None, stream=None, every=0.1, every_seconds=60.0):
    """An on_progress callback printing 'step k/n (p %), ETA hh:mm:ss' and
    describe(event) on stderr. On a terminal one line updated in place
    (carriage returns); elsewhere (a log file, a batch job's output, a pipe)
    a plain line at every `every` of the run (every 10 %), or every
    `every_seconds` of wall time when the step count is unknown. Call
    show.finish() after the run (ends the terminal's line)."""
    stream = stream or sys.stderr
    isatty = getattr(stream, "isatty", None)
    tty = bool(isatty and isatty())
    due = {"fraction": every, "elapsed": every_seconds}

    def text(ev):
        pct = f" ({100 * ev.fraction:5.1f} %)" if ev.fraction is not None else ""
        extra = (", " + describe(ev)) if describe else ""
        return f"  step {ev.step}/{ev.nsteps or '?'}{pct}, ETA {format_eta(ev.eta)}{extra}"

    def show(ev):
        if tty:
            stream.write(f"\r{text(ev)}   ")
        elif ev.fraction is not None:
            if ev.fraction + 1e-12 < due["fraction"]:
                return
            while due["fraction"] <= ev.fraction + 1e-12:
                due["fraction"] += every
            stream.write(text(ev) + "\n")
        else:
            if ev.elapsed < due["elapsed"]:
                return
            while due["elapsed"] <= ev.elapsed:
                due["elapsed"] += every_seconds
            stream.write(text(ev) + "\n")
        stream.flush()

    def finish():
        if tty:
            stream.write("\n")
            stream.flush()
    show.finish = finish
    return show
