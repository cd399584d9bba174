"""Error reporting: every error line, stock or plugin, from any rank,
reaches stdout/stderr and the log, and the log keeps everything written
before the error, whether output goes to a terminal, a file or a pipe; through
the driver and through LD_PRELOAD into the stock liggghts, at np 1 and np 2.

Stock LIGGGHTS 3.8 loses them: Error::one writes to the (block-buffered)
screen only and MPI_Abort kills the unflushed buffers, so with stdout in a
file or pipe the message is gone and log.liggghts is left empty."""
import os
import pty
import shutil
import subprocess

import pytest

from conftest import DECK_HEAD, MPIRUN, PLUGIN
from liggghts_bpm.io import DataFile, write_data

BEFORE = "this line was printed before the error"

# stock Error::one on rank 0: read_data of a missing file
STOCK_DECK = f"""\
units           si
atom_style      hybrid sphere molecular
atom_modify     map array
newton          off on
print           "{BEFORE}"
read_data       no_such_file.data
"""
STOCK_MESSAGE = "Cannot open file no_such_file.data"

# the plugin's one-rank error, raised on rank 1 at np 2 (both particles in the
# upper half of x with 'processors 2 1 1'): a bond wider than both particles
PLUGIN_DECK = DECK_HEAD.format(boundary="f f f", cutoff=1e-4, skin=1e-5,
                               processors="processors      2 1 1", data="pair.data") + f"""\
bond_style      musen/elastic
bond_coeff      1 6e9 0.3 150e6 150e6 40e-6
pair_style      none
fix             integ all nve/sphere
timestep        1e-9
print           "{BEFORE}"
run             10
"""
PLUGIN_MESSAGE = "has diameter D_b = 4e-05 larger than both particles"


def command(route, np_, exe):
    if route == "driver":
        prog = [str(exe)]
        env_args = []
    else:
        liggghts = shutil.which("liggghts")
        if liggghts is None:
            pytest.fail("stock 'liggghts' executable not found (apt-get install liggghts)")
        prog = [liggghts]
        env_args = ["-x", f"LD_PRELOAD={PLUGIN}"]
    args = prog + ["-in", "in.deck", "-log", "log.liggghts"]
    if np_ > 1:
        return [*MPIRUN, *env_args, "-np", str(np_), *args], {}
    return args, ({"LD_PRELOAD": str(PLUGIN)} if route == "preload" else {})


def run(cwd, cmd, extra_env, mode):
    """Run with stdout+stderr to a file, a pipe or a terminal; return
    (exit code, everything the terminal/file/pipe received)."""
    env = dict(os.environ, **extra_env)
    if mode == "pipe":
        p = subprocess.run(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, timeout=120)
        return p.returncode, p.stdout.decode(errors="replace")
    if mode == "file":
        with open(cwd / "screen.txt", "wb") as f:
            p = subprocess.run(cmd, cwd=cwd, env=env, stdout=f, stderr=f, timeout=120)
        return p.returncode, (cwd / "screen.txt").read_text(errors="replace")
    master, slave = pty.openpty()
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdin=slave, stdout=slave, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:            # EIO: every writer closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return p.wait(timeout=120), b"".join(chunks).decode(errors="replace")


CASES = [(route, mode, np_, which)
         for route in ("driver", "preload")
         for mode in ("file", "pipe", "terminal")
         for np_, which in ((1, "stock"), (2, "stock"), (2, "plugin"))]


@pytest.mark.parametrize("route,mode,np_,which", CASES,
                         ids=[f"{r}-{m}-np{n}-{w}" for r, m, n, w in CASES])
def test_error_reaches_screen_and_log(exe, tmp_path, route, mode, np_, which):
    if which == "stock":
        deck, message = STOCK_DECK, STOCK_MESSAGE
    else:
        write_data(tmp_path / "pair.data", DataFile(positions=[(6e-5, 0, 0), (1e-4, 0, 0)],
                   diameters=3e-5, densities=8930.0, bonds=[(0, 1)],
                   box=((-1.5e-4, 1.5e-4),) * 3))
        deck, message = PLUGIN_DECK, PLUGIN_MESSAGE
    (tmp_path / "in.deck").write_text(deck)
    cmd, env = command(route, np_, exe)
    rc, screen = run(tmp_path, cmd, env, mode)
    assert rc != 0
    assert message in screen, screen[-3000:]
    log = (tmp_path / "log.liggghts").read_text(errors="replace")
    assert BEFORE in log, "the log lost what was written before the error:\n" + log[-2000:]
    assert message in log, "the error is not in the log:\n" + log[-2000:]
    if which == "plugin":
        assert "ERROR on proc 1" in log
