"""Broken and lost bonds are two numbers: the main job reports the bond
style's broken count (compute bond/musen [2]) and its lost count ([4]: the
partner atom is gone, e.g. flown out of the box) apart in result.json, the
summary, the side-view panel titles and the curve file, and it stops the
loading once the beam has failed, so its pieces stay in the box and no bond
is lost."""
import json

import numpy as np
import pytest

from liggghts_bpm import bending, mainjob
from liggghts_bpm.pictures import side_view, snapshots

SCALE = (0.15, 0.4, 0.4)          # ~380 particles (tests/test_mainjob.py's beam)


@pytest.fixture(scope="module")
def job(tmp_path_factory, driver):
    d = tmp_path_factory.mktemp("broken_lost")
    # at constant speed: test_np2_stops_at_the_same_step bends the same beam again through bending.bend, whose
    # default is constant speed
    r = mainjob.run(mainjob.FourPointOptions(out=str(d), scale=SCALE, np=1, dumps=30, speedup=1.0,
                                             executable=str(driver), quiet=True))
    return r, d


def curve(d):
    return bending.read_curve_columns(d / "dem" / "curve.txt")


def test_result_and_curve_count_broken_and_lost_apart(job):
    r, d = job
    saved = json.loads((d / "result.json").read_text())
    assert isinstance(saved["broken_bonds"], int) and isinstance(saved["lost_bonds"], int)
    assert saved["broken_bonds"] > 0 and saved["lost_bonds"] == 0
    dem = json.loads((d / "dem" / "result.json").read_text())
    assert (dem["broken_bonds"], dem["lost_bonds"]) == (saved["broken_bonds"], saved["lost_bonds"])
    head = (d / "dem" / "curve.txt").read_text().splitlines()[0].split()
    assert head[-5:] == ["broken", "z_section_load1", "z_section_mid", "z_section_load2", "lost"]
    c = curve(d)
    assert int(c["broken"][-1]) == r.broken_bonds and int(c["lost"][-1]) == r.lost_bonds
    lines = mainjob.report_lines(r)
    assert (f"broken bonds: {r.broken_bonds} at the end of the run; lost bonds (partner atom gone): 0"
            in lines)


def test_the_run_stops_once_the_beam_has_failed(job):
    r, d = job
    info = json.loads((d / "dem" / "run.json").read_text())
    c = curve(d)
    assert r.failed and r.stopped_after_failure and info["stop_fraction"] == mainjob.STOP_FRACTION
    # stopped at the first curve point past failure, well before the planned travel
    assert c["step"][-1] < info["nsteps"] - info["vars"]["every"]
    assert r.d_end == pytest.approx(c["droll"][-1]) and r.d_end < r.travel
    peak = np.maximum.accumulate(c["F"])
    below = (c["broken"] > 0) & (c["F"] < mainjob.STOP_FRACTION * peak)
    assert below[-1] and not below[:-1].any()
    assert "stopped after failure at" in mainjob.report_lines(r)[1]
    log = (d / "dem" / "log.liggghts").read_text()
    assert f"in.runto_failure: loading stopped at step {int(c['step'][-1])}" in log
    # the last frame is the stopped beam, every atom still in it
    last_step, parts, _ = snapshots(d / "dem")[-1]
    assert last_step == int(c["step"][-1]) == r.panels[-1]["step"]
    assert len(np.loadtxt(parts, skiprows=9, ndmin=2)) == r.particles


def test_panel_titles_give_the_broken_count_and_the_lost_count(job):
    r, d = job
    c = curve(d)
    assert len(r.panels) == 3 and r.panels[-1]["broken"] == r.broken_bonds > 0
    for p in r.panels:
        k = int(np.nonzero(c["step"] == p["step"])[0][0])
        assert (p["broken"], p["lost"]) == (int(c["broken"][k]), int(c["lost"][k]))
        assert f"broken bonds {p['broken']} (cumulative), lost {p['lost']}" in p["title"]
        assert p["not_intact"] == p["broken"] + p["lost"]      # nothing gone uncounted
    line = next(l for l in mainjob.report_lines(r) if l.startswith("side-view panels"))
    assert line.startswith("side-view panels (cumulative broken / lost bonds): "
                           + ", ".join(f"{p['broken']} / 0 at {p['F'] * 1e3:.1f} mN" for p in r.panels))


def test_np2_stops_at_the_same_step(job, tmp_path, driver):
    """The stop rule on two ranks: the same curve to the same stop."""
    r, d = job
    info = json.loads((d / "dem" / "run.json").read_text())
    res = bending.bend(bending.BendingOptions(
        data=str(d / "beam.data"), out=str(tmp_path / "np2"), summary=str(d / "beam.json"),
        deflection=r.travel, mass_scale=r.mass_scale, vload=r.vload, np=2, no_static=True,
        E_estimate=info["static_E_load"], stop_fraction=mainjob.STOP_FRACTION,
        executable=str(driver), quiet=True))
    c1, c2 = curve(d), bending.read_curve_columns(tmp_path / "np2" / "curve.txt")
    assert res["stopped_after_failure"] and np.array_equal(c1["step"], c2["step"])
    assert np.array_equal(c1["broken"], c2["broken"]) and not c2["lost"].any()
    assert np.allclose(c1["F"], c2["F"], rtol=1e-6, atol=1e-6 * c1["F"].max())


def write_snapshot(run_dir, step, n_atoms, bonds):
    """A particle and a bond dump of `n_atoms` atoms on a line and intact `bonds` (atom1, atom2)."""
    head = f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF {{}}\n{{}}\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
    atoms = "".join(f"{i} 1 {i * 1e-5} 0 0 5e-6\n" for i in range(1, n_atoms + 1))
    (run_dir / f"dump.particles.{step}").write_text(
        head.format("ATOMS", n_atoms) + "ITEM: ATOMS id type x y z radius\n" + atoms)
    rows = "".join(f"{a} {b} 1 1 0 0 0 0 0 0 0\n" for a, b in bonds)
    (run_dir / f"dump.bonds.{step}").write_text(
        head.format("ENTRIES", len(bonds)) + "ITEM: ENTRIES " + " ".join(f"c_bl[{k}]" for k in range(1, 12))
        + "\n" + rows)


def test_lost_bonds_never_count_as_broken(tmp_path):
    """A run whose pieces left the box: 20 bonds at the start, 9 intact in the
    last dump; the curve says 5 broken and 4 lost, so 2 more left with their
    atoms. The panel says broken 5 (not 11), lost 4, and names the 2."""
    chain = [(i, i + 1) for i in range(1, 21)]
    write_snapshot(tmp_path, 100, 21, chain)
    write_snapshot(tmp_path, 200, 10, chain[:9])
    rows = np.zeros((2, len(bending.COLS)))
    col = {c: k for k, c in enumerate(bending.COLS)}
    rows[:, col["step"]] = (100, 200)
    rows[:, col["F"]] = (1e-3, 0)
    rows[1, col["broken"]], rows[1, col["lost"]] = 5, 4
    np.savetxt(tmp_path / "curve.txt", rows)
    panels = side_view(tmp_path / "side.png", snapshots(tmp_path),
                       run_info=dict(dir=str(tmp_path), bonds=len(chain)))
    assert [(p["broken"], p["lost"], p["not_intact"]) for p in panels] == [(0, 0, 0), (5, 4, 11)]
    assert "broken bonds 5 (cumulative), lost 4, 2 more gone with their atoms" in panels[1]["title"]
    # a curve from before the lost column: broken from its broken column, lost unknown
    np.savetxt(tmp_path / "curve.txt", rows[:, :-1])
    panels = side_view(tmp_path / "side.png", snapshots(tmp_path),
                       run_info=dict(dir=str(tmp_path), bonds=len(chain)))
    assert (panels[1]["broken"], panels[1]["lost"]) == (5, None)
    assert "broken bonds 5 (cumulative)" in panels[1]["title"] and "lost" not in panels[1]["title"]


@pytest.mark.parametrize("fraction", [0.0, 1.0, -0.2, 1.5])
def test_bad_stop_fraction(tmp_path, fraction):
    with pytest.raises(ValueError, match=r"stop_fraction .* must lie in \(0, 1\)"):
        mainjob.run(mainjob.FourPointOptions(out=str(tmp_path), stop_fraction=fraction, quiet=True))
    with pytest.raises(ValueError, match=r"stop_fraction .* must lie in \(0, 1\)"):
        bending.bend(bending.BendingOptions(data=str(tmp_path / "missing.data"), out=str(tmp_path),
                                           span=1e-3, stop_fraction=fraction))
