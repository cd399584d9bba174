// Triangular solves with the factors of a sparse LU (P_r A P_c = L U, both in compressed sparse
// columns), for the static solver's Python side (tools/liggghts_bpm/triangular.py, through ctypes).
//
// The right-hand sides are k columns stored row by row (x[i*k + c]), so each stored entry of L or U
// updates k consecutive numbers: one pass over the factors serves every column. The pass is bound by
// reading the factors from memory, which is why it beats a column-by-column solve on a few columns.
// Columns whose k entries are all zero are skipped; that is exact, and a right-hand side on a few
// DOFs (a bond's removal) then touches only what it reaches in L.
//
// Built without -march=native and without contracting a*b - c into one rounding, so that the numbers
// do not depend on the machine's vector units.

extern "C" {

// x <- L^-1 x; L unit lower triangular (entries on or above the diagonal are ignored).
void bpm_lower_unit_solve(int n, int k, const int *indptr, const int *indices, const double *data,
                          double *x)
{
    for (int j = 0; j < n; ++j) {
        const double *xj = x + static_cast<long>(j) * k;
        bool nonzero = false;
        for (int c = 0; c < k; ++c) nonzero |= (xj[c] != 0.0);
        if (!nonzero) continue;
        for (int p = indptr[j]; p < indptr[j + 1]; ++p) {
            const int i = indices[p];
            if (i <= j) continue;
            const double v = data[p];
            double *xi = x + static_cast<long>(i) * k;
            for (int c = 0; c < k; ++c) xi[c] -= v * xj[c];
        }
    }
}

// x <- U^-1 x; U upper triangular with its diagonal given apart (entries on or below the diagonal
// in `data` are ignored). Returns 0, or j + 1 for a zero pivot in column j (x then incomplete).
int bpm_upper_solve(int n, int k, const int *indptr, const int *indices, const double *data,
                    const double *diagonal, double *x)
{
    for (int j = n - 1; j >= 0; --j) {
        if (diagonal[j] == 0.0) return j + 1;
        double *xj = x + static_cast<long>(j) * k;
        bool nonzero = false;
        for (int c = 0; c < k; ++c) {
            xj[c] /= diagonal[j];
            nonzero |= (xj[c] != 0.0);
        }
        if (!nonzero) continue;
        for (int p = indptr[j]; p < indptr[j + 1]; ++p) {
            const int i = indices[p];
            if (i >= j) continue;
            const double v = data[p];
            double *xi = x + static_cast<long>(i) * k;
            for (int c = 0; c < k; ++c) xi[c] -= v * xj[c];
        }
    }
    return 0;
}

}
