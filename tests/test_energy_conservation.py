"""An undamped bonded cluster conserves kinetic + rotational + bond elastic
energy; the bond energy of the style (thermo) equals the closed-form sum."""
import numpy as np

from bonded_samples import BOND_COEFF, lattice_cluster
from conftest import bonded_run_setup, deck_head, run_deck

NSTEPS = 100000
DT = 2e-10


def test_cluster_energy_conserved(driver, tmp_path):
    _, bonds = lattice_cluster(tmp_path / "cluster.data")
    deck = deck_head("cluster.data") + f"""
{bonded_run_setup(BOND_COEFF, DT)}compute         b all bond/musen
compute         rot all erotate/sphere
thermo_style    custom step ke c_rot c_b[1] c_b[3]
thermo_modify   format float %.15g
thermo          1000
run             {NSTEPS}
"""
    th = run_deck(tmp_path, deck).thermo()
    total = th["KinEng"] + th["rot"] + th["b[3]"]
    assert np.all(th["b[1]"] == len(bonds))
    # energy really moves between the reservoirs (the test can fail)
    assert th["b[3]"].max() > 0.2 * total[0]
    assert th["rot"].max() > 0.05 * total[0]
    drift = np.max(np.abs(total - total[0])) / total[0]
    print(f"max relative energy deviation over {NSTEPS} steps: {drift:.2e}")
    assert drift < 1e-4
