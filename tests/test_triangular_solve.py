"""The project's triangular solves with a SuperLU factorisation (liggghts_bpm.triangular) against a dense
solve and SuperLU's own, on a bonded network's stiffness and on an unsymmetric matrix (row pivots)."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from liggghts_bpm import lattice, static, triangular
from test_pair_oscillation import DB, E, NU


def test_the_library_is_built_and_used():
    """tools/setup.sh builds build/libbpm_static.so; without it every test below would test SuperLU alone."""
    assert triangular.available(), f"{triangular.LIBRARY} not built: bash tools/setup.sh"
    assert static.ScaledLU(sp.identity(4, format="csc")).backend == "triangular"


def network_stiffness():
    """Free-DOF stiffness of a jittered lattice bar with one end's particles held (SPD)."""
    rng = np.random.default_rng(5)
    idx, x, bonds = lattice.lattice_bar(6, 3, 3, 40e-6)
    x = x + rng.uniform(-2e-6, 2e-6, x.shape)
    r = rng.uniform(14e-6, 16e-6, len(x))
    K = static.assemble(x, r, bonds, E, NU, DB).tocsr()
    held = np.where(x[:, 0] < x[:, 0].min() + 1e-6)[0]
    fixed = (6 * held[:, None] + np.arange(6)).ravel()
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    return K[free][:, free].tocsc()


@pytest.mark.parametrize("k", [1, 6, 64])
def test_scaled_lu_matches_a_dense_solve(k):
    A = network_stiffness()
    lu = static.ScaledLU(A)
    assert lu.backend == "triangular"
    B = np.random.default_rng(k).normal(size=(A.shape[0], k))
    X = lu.solve(B)
    ref = np.linalg.solve(A.toarray(), B)
    assert np.abs(X - ref).max() < 1e-9 * np.abs(ref).max()
    x1 = lu.solve(B[:, 0])                              # one column as a vector
    assert x1.shape == (A.shape[0],)
    assert np.abs(x1 - ref[:, 0]).max() < 1e-9 * np.abs(ref[:, 0]).max()


def test_a_right_hand_side_on_few_dofs_is_exact_to_rounding():
    """A bond removal's columns (12 nonzero rows): the skipped zero columns change nothing beyond rounding
    against SuperLU's full solve of the same scaled system."""
    A = network_stiffness()
    n = A.shape[0]
    D = 1 / np.sqrt(A.diagonal())
    As = (sp.diags(D) @ A @ sp.diags(D)).tocsc()
    lu = spla.splu(As, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    mine = triangular.TriangularFactor(lu)
    rows = np.random.default_rng(2).choice(n, 12, replace=False)
    W = np.zeros((n, 6))
    W[rows] = np.random.default_rng(3).normal(size=(12, 6))
    ref = lu.solve(W)
    assert np.abs(mine.solve(W) - ref).max() < 1e-13 * np.abs(ref).max()
    assert np.array_equal(mine.solve(np.zeros((n, 6))), np.zeros((n, 6)))


def test_unsymmetric_matrix_with_row_pivots():
    """Partial pivoting (perm_r differs from perm_c): the permutations are applied the right way round."""
    rng = np.random.default_rng(7)
    n = 300
    A = sp.random(n, n, density=0.02, random_state=8, format="csc") + sp.diags(rng.uniform(0.1, 1.0, n))
    A = A.tocsc()
    lu = spla.splu(A, permc_spec="COLAMD")
    assert not np.array_equal(lu.perm_r, lu.perm_c)
    B = rng.normal(size=(n, 3))
    X = triangular.TriangularFactor(lu).solve(B)
    assert np.abs(A @ X - B).max() < 1e-10 * np.abs(B).max()
    assert np.abs(X - np.linalg.solve(A.toarray(), B)).max() < 1e-9 * np.abs(X).max()


def test_zero_pivot_names_its_column():
    lu = spla.splu(sp.csc_matrix(np.diag([2.0, 4.0, 8.0])))
    factor = triangular.TriangularFactor(lu)
    assert np.allclose(factor.solve(np.ones(3)), [0.5, 0.25, 0.125], rtol=1e-15)
    factor.U_diagonal[:] = [2.0, 0.0, 8.0]
    with pytest.raises(ValueError, match="zero pivot in column 1"):
        factor.solve(np.ones(3))
