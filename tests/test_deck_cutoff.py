"""The ghost cutoff that `bpm bend` gives in.4pb: every bond's partner must be a ghost on the other side of a
subdomain boundary. LIGGGHTS 3.8 makes a granular atom j a ghost within cut/2 + skin/2 + r_j of a subdomain
(checked against its own ghost counts in tests/test_mpi_np4.py), and the owner of a crossing bond can sit on the
boundary, so the partner at distance l is reached only if l <= cut/2 + skin/2 + r_j."""
import numpy as np
import pytest

from liggghts_bpm import bending


@pytest.mark.parametrize("gap", [0.0, 5e-6, 30e-6])   # touching neighbours; bonds across a gap (by proximity)
def test_every_bond_partner_is_within_the_ghost_reach(gap):
    rng = np.random.default_rng(4)
    n = 1000
    radii = rng.uniform(3e-6, 20e-6, n)                # the 6-40 um powder: a small partner is the worst case
    i, j = np.arange(0, n, 2), np.arange(1, n, 2)      # disjoint bonded pairs
    length = radii[i] + radii[j] + gap * rng.uniform(0, 1, len(i))
    u = rng.normal(size=(len(i), 3))
    x = np.empty((n, 3))
    x[i] = rng.uniform(0, 1e-3, (len(i), 3))
    x[j] = x[i] + length[:, None] * u / np.linalg.norm(u, axis=1)[:, None]
    cut = bending.deck_cutoff(x, radii, np.stack([i, j], axis=1))
    reach = 0.5 * cut + 0.5 * bending.DECK_SKIN + np.minimum(radii[i], radii[j])
    assert np.all(length <= reach)
    assert cut >= 1.2 * length.max()                     # bond increments need both atoms
