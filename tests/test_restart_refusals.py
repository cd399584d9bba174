"""A restart file the bond history cannot trust is refused with an error that
names the problem: an untagged (older) bond block or bond history block, an
older history version, another coefficient count, more bond slots per atom
than the run has (global block or an atom's block), a file truncated in the
bond block. Each file is a good restart of a bonded pair with one field
patched (or cut), found by its style name in the binary layout."""
import struct

import pytest

from bonded_samples import BOND_COEFF
from conftest import bonded_run_setup, deck_head, run_deck
from liggghts_bpm.io import DataFile, write_data

NCOEFF = 5                    # E_b nu_b sigma_n sigma_t D_b
HISTORY_VERSION = 3           # fix bond/history/bpm's restart block


@pytest.fixture(scope="module")
def good_restart(driver, tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    write_data(d / "pair.data", DataFile(positions=[(16e-6, 0, 0), (-16e-6, 0, 0)],
               diameters=30e-6, densities=8930.0, bonds=[(0, 1)],
               box=((-2e-4, 2e-4),) * 3, velocities=[(0.01, 0, 0), (-0.01, 0, 0)]))
    deck = deck_head("pair.data") + bonded_run_setup(BOND_COEFF, 1e-9) + \
        "run 10\nwrite_restart   good.restart\n"
    run_deck(d, deck)
    return (d / "good.restart").read_bytes()


def restarted(restart):
    return f"""units           si
read_restart    {restart}
atom_modify     sort 0 0.0
communicate     single cutoff 1e-4 vel yes
neighbor        2e-5 bin
neigh_modify    delay 0 every 1 check yes
pair_style      none
fix             integ all nve/sphere
timestep        1e-9
run             10
"""


def bond_block(data):
    """Offset of the bond style's block: int version, int ncoeff, 3 ints, damping, coeffs."""
    k = data.find(b"musen/elastic\x00")
    assert k > 0
    return k + len(b"musen/elastic\x00")


def history_block(data):
    """Offset of the history fix's global block (after its int size): doubles
    version tag, width, broken column, last step, slots per atom, counts.
    (The style's first mention; the second lists its per-atom blocks.)"""
    k = data.find(b"bond/history/bpm\x00")
    assert k > 0
    k += len(b"bond/history/bpm\x00")
    assert struct.unpack_from("<i", data, k)[0] == 7 * 8
    return k + 4


def owner_atom_block(data):
    """Offset of the bonded atom's history block: doubles size (16 + 2), slots (1)."""
    key = struct.pack("<2d", 16 + 2, 1)
    assert data.count(key) == 1
    return data.find(key)


def patched(data, fmt, offset, value):
    out = bytearray(data)
    struct.pack_into(fmt, out, offset, value)
    return bytes(out)


CASES = {
    "bond_block_untagged": (lambda b: patched(b, "<i", bond_block(b), 0),
                            "bond block has no version tag (found 0"),
    "coefficient_count": (lambda b: patched(b, "<i", bond_block(b) + 4, NCOEFF + 2),
                          f"holds {NCOEFF + 2} coefficients per bond type, this law has {NCOEFF}"),
    "history_unversioned": (lambda b: patched(b, "<d", history_block(b), 10.0),
                            f"has no version {HISTORY_VERSION} block (found an unversioned block)"),
    "history_older_version": (lambda b: patched(b, "<d", history_block(b),
                                                -1000.0 - (HISTORY_VERSION - 1)),
                              f"(found version {HISTORY_VERSION - 1})"),
    "history_slots": (lambda b: patched(b, "<d", history_block(b) + 4 * 8, 4.0),
                      "has 4 bond slots per atom, this run has 1"),
    "atom_block_slots": (lambda b: patched(b, "<d", owner_atom_block(b) + 8, 3.0),
                         "restart file has more bond slots per atom than this run"),
    "truncated_in_bond_block": (lambda b: b[:bond_block(b) + 10],
                                "Bond style musen/elastic: restart file is truncated"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_damaged_restart_is_refused(driver, tmp_path, good_restart, case):
    damage, message = CASES[case]
    (tmp_path / "bad.restart").write_bytes(damage(good_restart))
    res = run_deck(tmp_path, restarted("bad.restart"), check=False, timeout=60)
    assert res.returncode != 0 and "ERROR" in res.output, res.output[-2000:]
    assert message in res.output, res.output[-2000:]


def test_good_restart_runs(driver, tmp_path, good_restart):
    """Counter-check: the unpatched file restarts."""
    (tmp_path / "good.restart").write_bytes(good_restart)
    run_deck(tmp_path, restarted("good.restart"))
