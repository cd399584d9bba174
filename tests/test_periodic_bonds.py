"""Bonds across periodic boundaries and near the box's or the cutoff's
reach: a wrapped data file with image flags 0 runs as the same block inside
the box (the nearest image, as stock bond styles take it); a bond stretched
towards half the periodic box stops the run before its force would flip;
at np 1 a bond longer than the communication cutoff is a warning, once,
where np 2 stops."""
import re

import numpy as np
import pytest

from bonded_samples import BOND_COEFF, R, RHO, SPACING
from conftest import bonded_run_setup, deck_head, read_dump, run_deck
from liggghts_bpm.io import DataFile, write_data

DT = 1e-9
HALF = 1e-4                       # box [-HALF, HALF]^3, x periodic
L = 2 * HALF
PROCS = {1: "", 2: "processors      2 1 1"}
DUMP = """dump            fin all custom {every} final.dump id x y z fx fy fz
dump_modify     fin sort id format "%d %.17g %.17g %.17g %.17g %.17g %.17g"
"""
IMAGE_WARNING = "image flags"


def block(center_x, seed=3):
    """2x2x2 jittered cluster centred at (center_x, 0, 0), lattice-neighbour
    bonds, random velocities and spins plus a drift of 5 m/s along x.
    Returns unwrapped positions, bonds, velocities, spins."""
    rng = np.random.default_rng(seed)
    idx = np.array([(i, j, k) for i in range(2) for j in range(2) for k in range(2)])
    x = (idx - 0.5) * SPACING + rng.uniform(-1e-6, 1e-6, idx.shape)
    x[:, 0] += center_x
    bonds = [(a, b) for a in range(8) for b in range(a + 1, 8)
             if np.abs(idx[a] - idx[b]).sum() == 1]
    v = rng.normal(0, 5e-2, x.shape)
    v -= v.mean(axis=0)
    v[:, 0] += 5.0
    w = rng.normal(0, 500.0, x.shape)
    return x, bonds, v, w


def write_block(path, x, bonds, v, w, images=None):
    write_data(path, DataFile(x, 2 * R, RHO, bonds, box=((-HALF, HALF),) * 3,
               velocities=v, omegas=w, images=images))


def run_block(tmp_path, name, np_, x, bonds, v, w, images=None, nsteps=4000):
    d = tmp_path / f"{name}_np{np_}"
    d.mkdir()
    write_block(d / "block.data", x, bonds, v, w, images)
    deck = deck_head("block.data", boundary="p f f", processors=PROCS[np_]) + \
        bonded_run_setup(BOND_COEFF, DT) + "thermo 1000\n" + \
        DUMP.format(every=nsteps) + f"run {nsteps}\n"
    res = run_deck(d, deck, np_=np_)
    _, cols, arr = read_dump(d / "final.dump")[-1]
    arr = arr[np.argsort(arr[:, cols.index("id")])]
    pos = arr[:, [cols.index(c) for c in ("x", "y", "z")]]
    frc = arr[:, [cols.index(c) for c in ("fx", "fy", "fz")]]
    return pos, frc, res


def warnings(res, text):
    return [l for l in res.output.splitlines() if "WARNING" in l and text in l]


# ---- a wrapped block with image flags 0 = the same block inside the box ---------

def test_wrapped_block_with_zero_image_flags_runs_as_inside(driver, tmp_path):
    shift = HALF + 10e-6            # straddles x = +-HALF; one layer crosses it in the run
    x_in, bonds, v, w = block(0.0)
    x_out = x_in + [shift, 0, 0]
    wrapped = x_out.copy()
    crossed = wrapped[:, 0] >= HALF
    wrapped[crossed, 0] -= L
    assert crossed.sum() == 4 and (~crossed).sum() == 4
    flags = np.zeros((8, 3), dtype=int)
    flags[crossed, 0] = 1           # consistent: x + image * L = the unwrapped block

    inside, f_in, res_in = run_block(tmp_path, "inside", 1, x_in, bonds, v, w)
    assert not warnings(res_in, IMAGE_WARNING)
    ref_f = None
    for np_ in (1, 2):
        pos0, f0, res0 = run_block(tmp_path, "zero", np_, wrapped, bonds, v, w)
        pos1, f1, res1 = run_block(tmp_path, "flags", np_, wrapped, bonds, v, w, flags)
        # image flags 0: one warning naming one bond; consistent flags: none
        warn = warnings(res0, IMAGE_WARNING)
        assert len(warn) == 1, res0.output[-3000:]
        assert re.search(r"bond \d+-\d+", warn[0]) and "nearest image" in warn[0]
        assert not warnings(res1, IMAGE_WARNING)
        fscale = np.abs(f1).max()
        assert fscale > 0
        # same forces and positions whatever the image flags
        assert np.abs(pos0 - pos1).max() / SPACING < 1e-12
        assert np.abs(f0 - f1).max() / fscale < 1e-9
        # and as the block inside the box, moved by the shift (modulo L)
        dx = pos0 - inside - [shift, 0, 0]
        dx[:, 0] -= L * np.round(dx[:, 0] / L)
        print(f"np {np_}: wrapped vs inside |dx|/a {np.abs(dx).max() / SPACING:.1e}, "
              f"|df|/|f| {np.abs(f0 - f_in).max() / fscale:.1e}")
        assert np.abs(dx).max() / SPACING < 1e-8
        assert np.abs(f0 - f_in).max() / fscale < 1e-6
        if ref_f is None:
            ref_f = f0
        else:                       # np 1 = np 2
            assert np.abs(f0 - ref_f).max() / fscale < 1e-6
        # the crossing layer really crossed during the run
        assert np.sum(pos0[:, 0] < 0) != np.sum(wrapped[:, 0] < 0)



# ---- a bond stretched towards half the periodic box stops the run ----------------

PAIR_BOX = ((-150e-6, 150e-6), (-HALF, HALF), (-HALF, HALF))   # x periodic, L = 300 um
V_PULL = 10.0                     # each atom, m/s: the centre distance grows 20 nm a step


def pulled_pair_deck(np_, nsteps):
    return deck_head("pair.data", boundary="p f f", cutoff=1.8e-4,
                     processors=PROCS[np_]) + \
        bonded_run_setup(BOND_COEFF, DT, style="musen/elastic break no").replace(
            "fix             integ all nve/sphere\n", "") + f"""
group           a1 id 1
group           a2 id 2
fix             m1 a1 move linear {V_PULL} 0 0
fix             m2 a2 move linear {-V_PULL} 0 0
variable        dx equal x[1]-x[2]
variable        fx1 equal fx[1]
thermo_style    custom step v_dx v_fx1
thermo_modify   format float %.10g
thermo          100
run             {nsteps}
"""


@pytest.mark.parametrize("np_", [1, 2])
def test_bond_pulled_past_half_the_box_stops_the_run(driver, tmp_path, np_):
    """Centre distance 100 um -> 170 um along a periodic x of 300 um: at
    148.5 um ((1 - 0.01) L/2, step 2425) the run stops naming the bond and
    the step, on the screen and in the log, before the nearest image flips
    (at 150 um the force on atom 1 would change sign)."""
    write_data(tmp_path / "pair.data", DataFile(positions=[(50e-6, 0, 0), (-50e-6, 0, 0)],
               diameters=2 * R, densities=RHO, bonds=[(0, 1)], box=PAIR_BOX))
    res = run_deck(tmp_path, pulled_pair_deck(np_, 3500), np_=np_, check=False)
    out = res.output
    assert res.returncode != 0 and "ERROR" in out, out[-3000:]
    m = re.search(r"ERROR.*bond 1-2 \(type 1\) has stretched .* at step (\d+)", out)
    assert m, out[-3000:]
    assert 2424 <= int(m.group(1)) <= 2427, m.group(0)
    for text in ("half the periodic box", "along x", "box length 0.0003"):
        assert text in out, out[-3000:]
    log = (tmp_path / "log.liggghts").read_text()
    assert "ERROR" in log and "bond 1-2" in log
    # up to the stop the bond pulled atom 1 back (towards -x), never the other way
    rows = [l.split() for l in out.splitlines()
            if re.match(r"\s*\d+ [-0-9.e]+ [-0-9.e]+\s*$", l)]
    fx1 = np.array([float(r[2]) for r in rows if int(r[0]) > 0])
    assert len(fx1) >= 20 and np.all(fx1 < 0), fx1


# ---- a bond longer than the communication cutoff: np 1 warns where np 2 stops ------

CUTOFF_WARNING = "longer than the communication cutoff's ghost reach"


def outgrowing_pair_deck(np_, nsteps=10000):
    """Atom 1 held at x = 1 um, atom 2 pulled from x = -39 um to -139 um at
    10 m/s (np 2: the ranks meet at x = 0); cutoff 100 um, skin 20 um
    (reneighboring every 1001 steps): LIGGGHTS 3.8's granular ghost reach
    is cut/2 + skin/2 + r = 75 um."""
    return deck_head("pair.data", cutoff=1e-4, processors=PROCS[np_]) + \
        bonded_run_setup(BOND_COEFF, DT, style="musen/elastic break no").replace(
            "fix             integ all nve/sphere\n", "") + f"""
group           a1 id 1
group           a2 id 2
fix             m1 a1 move linear 0 0 0
fix             m2 a2 move linear -10 0 0
variable        dx equal x[1]-x[2]
thermo_style    custom step v_dx
thermo          500
run             {nsteps}
"""


@pytest.mark.parametrize("np_", [1, 2])
def test_bond_outgrowing_the_cutoff(driver, tmp_path, np_):
    """np 2 stops at the reneighboring of step 4004 (80 um) with the cutoff
    error; np 1 runs on to 140 um and warns once, at that same step, naming
    the bond and the cutoff to use."""
    write_data(tmp_path / "pair.data", DataFile(positions=[(1e-6, 0, 0), (-39e-6, 0, 0)],
               diameters=2 * R, densities=RHO, bonds=[(0, 1)],
               box=((-2e-4, 2e-4),) * 3))
    res = run_deck(tmp_path, outgrowing_pair_deck(np_), np_=np_, check=False)
    warn = warnings(res, CUTOFF_WARNING)
    if np_ == 1:                    # runs on, warned once, naming the bond
        assert res.returncode == 0 and "ERROR" not in res.output, res.output[-3000:]
        assert len(warn) == 1, warn
        m = re.search(r"bond 1-2 has a centre distance of ([0-9.e-]+) at step (\d+), "
                      r"longer than the communication cutoff's ghost reach 7.5e-05 "
                      r"\(cut/2 \+ skin/2 \+ partner radius: cutoff 0.0001, skin 2e-05\)"
                      r".* with X > ([0-9.e-]+)", warn[0])
        assert m, warn[0]
        assert 75e-6 < float(m.group(1)) < 85e-6 and int(m.group(2)) == 4004, warn[0]
        assert abs(float(m.group(3)) - (2 * (float(m.group(1)) - R) - 2e-5)) < 1e-9
        assert "Loop time" in res.output and "10000 " in res.output
        log = (tmp_path / "log.liggghts").read_text()
        assert sum(CUTOFF_WARNING in l for l in log.splitlines()) == 1
    else:                           # stops with the cutoff error, as before
        assert res.returncode != 0 and "ERROR" in res.output, res.output[-3000:]
        assert "is not known on proc" in res.output and "at step 4004" in res.output
