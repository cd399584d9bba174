"""Shared helpers for the LIGGGHTS deck tests: build, run, parse."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
# LIGGGHTS_BPM_BUILD: test another build folder (default build/)
BUILD = Path(os.environ.get("LIGGGHTS_BPM_BUILD", str(ROOT / "build"))).resolve()
DRIVER = BUILD / "liggghts-bpm"
PLUGIN = BUILD / "libliggghts_bpm.so"
sys.path.insert(0, str(ROOT / "tools"))    # the one path entry: the liggghts_bpm package

from liggghts_bpm.io import parse_thermo, read_dump_snapshots  # noqa: E402
from liggghts_bpm.launcher import MPIRUN as _MPIRUN  # noqa: E402

MPIRUN = [*_MPIRUN, "--bind-to", "none"]

# common head of the bonded-sphere decks
DECK_HEAD = """\
units           si
atom_style      hybrid sphere molecular
atom_modify     map array sort 0 0.0
boundary        {boundary}
newton          off on
communicate     single cutoff {cutoff} vel yes
{processors}
read_data       {data}
neighbor        {skin} bin
neigh_modify    delay 0 every 1 check yes
"""


def kill_session(leader):
    """SIGKILL every process of the session `leader` started (mpirun's ranks, a Dask worker's nanny and
    worker), as a batch system's preemption does."""
    import signal
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[3]) == leader:
                os.kill(int(stat.parent.name), signal.SIGKILL)
        except (OSError, ValueError, IndexError):
            pass


def ensure_build():
    """Configure and build the plugin and driver once per test session."""
    if not (BUILD / "CMakeCache.txt").exists():
        subprocess.run(["cmake", "-S", str(ROOT), "-B", str(BUILD)], check=True,
                       stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", str(BUILD), "-j2", "--target", "liggghts-bpm"],
                   check=True,
                   stdout=subprocess.DEVNULL)


@pytest.fixture(scope="session")
def driver():
    ensure_build()
    return DRIVER


@pytest.fixture(scope="session")
def exe(request):
    """The driver the deck tests run: $BPM_DRIVER (another build of it),
    else the default build (built once)."""
    if os.environ.get("BPM_DRIVER"):
        return Path(os.environ["BPM_DRIVER"])
    return request.getfixturevalue("driver")


def bonded_run_setup(coeff, dt, style="musen/elastic"):
    """Deck lines of a bonded run without contacts: bond style and
    coefficients, no pair style, nve/sphere integration, time step."""
    return (f"bond_style      {style}\nbond_coeff      {coeff}\npair_style      none\n"
            f"fix             integ all nve/sphere\ntimestep        {dt}\n")


def deck_head(data, boundary="f f f", cutoff=1e-4, skin=2e-5, processors=""):
    return DECK_HEAD.format(boundary=boundary, cutoff=cutoff, skin=skin,
                            processors=processors, data=data)


class Run:
    def __init__(self, proc, cwd, log="log.liggghts"):
        self.returncode = proc.returncode
        self.output = proc.stdout + proc.stderr
        self.cwd = Path(cwd)
        # the log is rank 0's alone: on the screen another rank's late-flushed lines (stock read_restart prints
        # "version 3 8" on every rank) can land inside a thermo row
        path = self.cwd / log
        self.log = path.read_text(errors="replace") if path.is_file() else ""

    def thermo(self):
        """Thermo rows of the last run as a dict of column -> array (from the log when there is one)."""
        return parse_thermo(self.log if "Step " in self.log else self.output)


def run_deck(cwd, deck, np_=1, executable=None, check=True, timeout=900,
             env=None):
    """Write `deck` to cwd/in.deck and run it with the driver (mpirun if np_>1)."""
    cwd = Path(cwd)
    (cwd / "in.deck").write_text(deck)
    exe = str(executable or DRIVER)
    cmd = ([*MPIRUN, "-np", str(np_)] if np_ > 1 else []) + \
        [exe, "-in", "in.deck", "-log", "log.liggghts"]
    e = dict(os.environ)
    e.update(env or {})
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, errors="replace",
                          timeout=timeout, env=e)
    r = Run(proc, cwd)
    if check and (proc.returncode != 0 or "ERROR" in r.output):
        raise AssertionError(f"LIGGGHTS run failed ({proc.returncode}):\n"
                             + r.output[-4000:])
    return r


def read_dump(path):
    """Read a LAMMPS text dump: list of (step, columns, array) per snapshot."""
    return read_dump_snapshots(path)


def copper_mass(radius, density=8930.0):
    return density * 4.0 / 3.0 * np.pi * radius ** 3
