"""Solves with a SuperLU factorisation done by the project's own triangular solves (build/libbpm_static.so,
src_static/triangular_solve.cpp): P_r A P_c = L U, so A^-1 b = P_c U^-1 L^-1 P_r b.

SciPy's SuperLU solves a block of right-hand sides column by column through the reference BLAS; these pass
over the factors once for all the columns (a removal's 6, the contact columns' 64), which reading the
factors from memory bounds: on a full-scale beam's factor (46.5 M entries) 6 columns take about 0.10 s
against 0.19 s. The results differ from SuperLU's by rounding only (measured 2e-15 relative).

Without the library (the plugin not built: tools/setup.sh builds it) `TriangularFactor.of` returns None and
the caller keeps SuperLU's own solve."""
from __future__ import annotations

import ctypes

import numpy as np

from .params import ROOT

LIBRARY = ROOT / "build" / "libbpm_static.so"
SOURCE = ROOT / "src_static" / "triangular_solve.cpp"     # what the library is built from

_POINTER = ctypes.c_void_p


def _load():
    if not LIBRARY.exists():
        return None
    lib = ctypes.CDLL(str(LIBRARY))
    lib.bpm_lower_unit_solve.argtypes = [ctypes.c_int, ctypes.c_int] + [_POINTER] * 4
    lib.bpm_lower_unit_solve.restype = None
    lib.bpm_upper_solve.argtypes = [ctypes.c_int, ctypes.c_int] + [_POINTER] * 5
    lib.bpm_upper_solve.restype = ctypes.c_int
    return lib


_LIB = _load()


def available():
    """Whether the triangular solves are built (else SuperLU's solve is used)."""
    return _LIB is not None


def _ptr(a):
    return a.ctypes.data_as(_POINTER)


class TriangularFactor:
    """L (unit lower) and U of a SuperLU object in compressed sparse columns, with the permutations."""

    def __init__(self, lu):
        n = lu.shape[0]
        L, U = lu.L.tocsc(), lu.U.tocsc()
        self.n = n
        self.L = (L.indptr.astype(np.intc), L.indices.astype(np.intc), np.ascontiguousarray(L.data))
        self.U = (U.indptr.astype(np.intc), U.indices.astype(np.intc), np.ascontiguousarray(U.data))
        self.U_diagonal = np.ascontiguousarray(U.diagonal())
        self.perm_r, self.perm_c = lu.perm_r.copy(), lu.perm_c.copy()
        if np.any(self.U_diagonal == 0):
            raise ValueError("zero pivot in the factorisation (a singular matrix)")

    @classmethod
    def of(cls, lu):
        """The factor of SuperLU object `lu`, or None when the library is not built."""
        return cls(lu) if available() else None

    def solve(self, B):
        """A^-1 B for B of shape (n,) or (n, k)."""
        B = np.asarray(B, dtype=float)
        one = B.ndim == 1
        k = 1 if one else B.shape[1]
        y = np.empty((self.n, k))
        y[self.perm_r] = B[:, None] if one else B          # P_r b
        Lp, Li, Lx = self.L
        _LIB.bpm_lower_unit_solve(self.n, k, _ptr(Lp), _ptr(Li), _ptr(Lx), _ptr(y))
        Up, Ui, Ux = self.U
        bad = _LIB.bpm_upper_solve(self.n, k, _ptr(Up), _ptr(Ui), _ptr(Ux), _ptr(self.U_diagonal), _ptr(y))
        if bad:
            raise ValueError(f"zero pivot in column {bad - 1} of U")
        x = y[self.perm_c]                                   # P_c z
        return x[:, 0] if one else x
