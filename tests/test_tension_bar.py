"""The main job's pipeline on a small bar: a simple-cubic bonded lattice in
quasi-static tension has the closed-form modulus E = k_n/a (k_n = E_b A/L0)
and fails at chains x sigma_n x A_b."""
import subprocess

from conftest import MPIRUN, DRIVER, ROOT

from liggghts_bpm import lattice


def test_lattice_bar_modulus_and_strength(driver, tmp_path):
    lattice.make_bar(lattice.LatticeBar(shape=(10, 3, 3)), tmp_path / "bar.data",
                     tmp_path / "bar.json")
    proc = subprocess.run(
        [*MPIRUN, "-np", "2", str(DRIVER), "-in",
         str(ROOT / "examples/tension_bar/in.tension_bar"), "-var", "data", "bar.data",
         "-var", "nsteps", "50000", "-log", "log.liggghts"],
        cwd=tmp_path, capture_output=True, text=True, errors="replace")
    assert proc.returncode == 0 and "ERROR" not in proc.stdout, proc.stdout[-3000:]
    r = lattice.analyse(tmp_path / "curve.txt", tmp_path / "bar.json",
                                    plot=tmp_path / "bar.png")
    print(r)
    assert abs(r["E_rel_diff"]) < 0.01
    assert abs(r["F_peak_rel_diff"]) < 0.02
    assert r["broken_final"] >= 9      # every chain broke
    assert (tmp_path / "bar.png").stat().st_size > 10000
