"""The plugin's styles are reachable from the driver and from the stock
`liggghts` with LD_PRELOAD, and the hook fails loudly when it cannot fire."""
import os
import subprocess
import sys

import numpy as np

from conftest import BUILD, PLUGIN, bonded_run_setup, deck_head, read_dump, run_deck
from liggghts_bpm.io import DataFile, write_data

DECK = deck_head("pair.data") + f"""
{bonded_run_setup("1 6e9 0.3 150e6 150e6 20e-6", "1e-9")}compute         b all bond/musen
thermo_style    custom step c_b[1] c_b[3]
thermo          100
dump            d all custom 500 final.dump id x y z
dump_modify     d sort id format "%d %.17g %.17g %.17g"
run             500
"""


def pair(tmp_path):
    write_data(tmp_path / "pair.data", DataFile(positions=[(20e-6, 0, 0), (-20e-6, 0, 0)],
               diameters=30e-6, densities=8930.0, bonds=[(0, 1)],
               box=((-1e-4, 1e-4),) * 3, velocities=[(0.05, 0, 0), (-0.05, 0, 0)]))


def test_ld_preload_into_stock_liggghts_matches_driver(driver, tmp_path):
    a, b = tmp_path / "driver", tmp_path / "preload"
    for d in (a, b):
        d.mkdir()
        pair(d)
    run_deck(a, DECK)
    res = run_deck(b, DECK, executable="/usr/bin/liggghts",
                   env={"LD_PRELOAD": str(PLUGIN)})
    assert res.thermo()["b[3]"][-1] > 0
    xa = read_dump(a / "final.dump")[-1][2]
    xb = read_dump(b / "final.dump")[-1][2]
    assert np.array_equal(xa, xb)
    assert xa[0, 1] != 20e-6   # the pair did move


def test_stock_liggghts_without_plugin_does_not_know_the_style(tmp_path):
    pair(tmp_path)
    res = run_deck(tmp_path, DECK, executable="/usr/bin/liggghts", check=False)
    assert "Invalid bond style" in res.output


def test_hook_that_cannot_fire_fails_at_load(driver, tmp_path):
    """libliggghts linked before the plugin: the load-time check stops."""
    pair(tmp_path)
    res = run_deck(tmp_path, DECK, executable=BUILD / "liggghts-bpm-mislinked",
                   check=False)
    assert res.returncode != 0
    assert "libliggghts will not call its Force::new_bond hook" in res.output


def test_hook_that_cannot_fire_fails_the_self_test(driver, tmp_path):
    """Same mis-linked driver with the load-time check disabled: the driver's
    run-time self-test must stop before the input is read."""
    pair(tmp_path)
    res = run_deck(tmp_path, DECK, executable=BUILD / "liggghts-bpm-mislinked",
                   check=False, env={"LIGGGHTS_BPM_SKIP_LOAD_CHECK": "1"})
    assert "liggghts-bpm self-test failed" in res.output
    assert "Reading data file" not in res.output


def test_plugin_loaded_late_without_global_scope_fails_loudly(driver):
    """dlopen after libliggghts, RTLD_LOCAL: the load-time check must stop."""
    code = (
        "import ctypes, os\n"
        "ctypes.CDLL('libliggghts.so.3', mode=os.RTLD_NOW | os.RTLD_GLOBAL)\n"
        f"ctypes.CDLL({str(PLUGIN)!r}, mode=os.RTLD_NOW | os.RTLD_LOCAL)\n"
        "print('loaded silently')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "loaded silently" not in proc.stdout
    assert proc.returncode == 3
    assert "FATAL" in proc.stderr
