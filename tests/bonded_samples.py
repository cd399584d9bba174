"""Small bonded samples for the deck tests (written with liggghts_bpm.io)."""
import numpy as np

from liggghts_bpm.io import DataFile, write_data

R = 15e-6
SPACING = 40e-6
RHO = 8930.0
BOND_COEFF = "1 6e9 0.3 1e12 1e12 20e-6"   # unbreakable copper-PVB bond


def lattice_cluster(path, shape=(3, 3, 2), v_rms=1e-3, w_rms=10.0, seed=1,
                    jitter=1e-6, box=2e-4, drift=(0.0, 0.0, 0.0), origin=None):
    """Jittered simple-cubic cluster, bonds between lattice neighbours,
    random velocities and spins (zero mean). Returns (positions, bonds)."""
    rng = np.random.default_rng(seed)
    idx = np.array([(i, j, k) for i in range(shape[0]) for j in range(shape[1])
                    for k in range(shape[2])])
    x = idx * SPACING
    x = x - x.mean(axis=0) if origin is None else x + np.asarray(origin)
    x = x + rng.uniform(-jitter, jitter, x.shape)
    bonds = []
    for a in range(len(idx)):
        for b in range(a + 1, len(idx)):
            if np.abs(idx[a] - idx[b]).sum() == 1:
                bonds.append((a, b) if rng.random() < 0.5 else (b, a))
    v = rng.normal(0, v_rms, x.shape)
    v -= v.mean(axis=0)
    v += np.asarray(drift)
    w = rng.normal(0, w_rms, x.shape)
    write_data(path, DataFile(x, 2 * R, RHO, bonds, box=((-box, box),) * 3,
               velocities=v, omegas=w))
    return x, np.array(bonds)


def chain(path, n=10, box=(-3e-4, 3e-4), drift=10.0, v_rms=1e-3, w_rms=10.0,
          seed=2, x_start=None, zigzag=5e-6):
    """Open zig-zag chain along x in a periodic box, drifting along x."""
    rng = np.random.default_rng(seed)
    x0 = box[0] + 0.5 * SPACING if x_start is None else x_start
    x = np.zeros((n, 3))
    x[:, 0] = x0 + SPACING * np.arange(n)
    x[:, 1] = zigzag * (-1) ** np.arange(n)
    bonds = [(k, k + 1) if k % 2 else (k + 1, k) for k in range(n - 1)]
    v = rng.normal(0, v_rms, x.shape)
    v -= v.mean(axis=0)
    v[:, 0] += drift
    w = rng.normal(0, w_rms, x.shape)
    write_data(path, DataFile(x, 2 * R, RHO, bonds,
               box=(box, (-1e-4, 1e-4), (-1e-4, 1e-4)), velocities=v, omegas=w))
    return x, np.array(bonds)
