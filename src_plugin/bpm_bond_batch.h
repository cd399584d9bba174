/* ----------------------------------------------------------------------
   liggghts-bpm: the one-bond update of bpm_bond_kernel.h for a batch of
   bonds at once (structure of arrays), for the bond loop's hot path.

   Same equations and operation order as BPM::update_bond with
   increment = true and rotation objective; each stage is a branch-free loop
   over the batch, so independent bonds overlap in the pipeline (the scalar
   kernel is bound by its own sqrt/div latency chain) and the compiler can
   vectorise. tests/kernel/test_bond_kernel.cpp checks it against the scalar
   kernel bond by bond (breakage, damping, flipped bonds, large spins).
------------------------------------------------------------------------- */

#ifndef LMP_BPM_BOND_BATCH_H
#define LMP_BPM_BOND_BATCH_H

#include "bpm_bond_kernel.h"
#include <cmath>

namespace BPM {

static const int BATCH_SIZE = 16;

// Spin angles above this use std::cos/sin; below, the Taylor series to
// phi^8 / phi^9 is exact in double precision (next terms < 3e-27).
static const double SMALL_SPIN_ANGLE = 1.0e-2;

struct BondBatch {
  int n;  // bonds in the batch (<= BATCH_SIZE)
  // inputs: d = x_i - x_j, dv = v_i - v_j, spins, history (updated in place)
  alignas(64) double d[3][BATCH_SIZE], dv[3][BATCH_SIZE];
  alignas(64) double wi[3][BATCH_SIZE], wj[3][BATCH_SIZE];
  alignas(64) double L0[BATCH_SIZE], Ft[3][BATCH_SIZE], Mt[3][BATCH_SIZE];
  alignas(64) double Mn[3][BATCH_SIZE], dprev[3][BATCH_SIZE];
  // each bond's particles and type
  alignas(64) double ri[BATCH_SIZE], rj[BATCH_SIZE], Db[BATCH_SIZE];
  alignas(64) double E[BATCH_SIZE], G[BATCH_SIZE];
  alignas(64) double sigma_n[BATCH_SIZE], sigma_t[BATCH_SIZE];
  alignas(64) double mi[BATCH_SIZE], mj[BATCH_SIZE];   // damping only
  // outputs
  alignas(64) double F[3][BATCH_SIZE], Ti[3][BATCH_SIZE], Tj[3][BATCH_SIZE];
  alignas(64) double energy[BATCH_SIZE];
  alignas(64) int broke[BATCH_SIZE];

  // load bond k's radii, type and history (layout of HistoryIndex)
  void load(int k, const BondType &t, double r_i, double r_j, const double *h)
  {
    ri[k] = r_i; rj[k] = r_j; Db[k] = t.diameter;
    E[k] = t.E; G[k] = t.G; sigma_n[k] = t.sigma_n; sigma_t[k] = t.sigma_t;
    L0[k] = h[H_L0];
    for (int a = 0; a < 3; a++) {
      Ft[a][k] = h[H_FT+a]; Mt[a][k] = h[H_MT+a]; Mn[a][k] = h[H_MN+a];
      dprev[a][k] = h[H_DPREV+a];
    }
  }
  // fill the unused columns n..BATCH_SIZE-1 with copies of bond 0, so every
  // stage loop runs over the whole (fixed-size) batch
  void pad()
  {
    for (int k = n; k < BATCH_SIZE; k++) {
      for (int a = 0; a < 3; a++) {
        d[a][k] = d[a][0]; dv[a][k] = dv[a][0]; wi[a][k] = wi[a][0]; wj[a][k] = wj[a][0];
        Ft[a][k] = Ft[a][0]; Mt[a][k] = Mt[a][0]; Mn[a][k] = Mn[a][0]; dprev[a][k] = dprev[a][0];
      }
      L0[k] = L0[0]; ri[k] = ri[0]; rj[k] = rj[0]; Db[k] = Db[0];
      E[k] = E[0]; G[k] = G[0]; sigma_n[k] = sigma_n[0]; sigma_t[k] = sigma_t[0];
      mi[k] = mi[0]; mj[k] = mj[0];
    }
  }
  // write bond k's history back (and the broken flag)
  void store(int k, double *h) const
  {
    for (int a = 0; a < 3; a++) {
      h[H_FT+a] = Ft[a][k]; h[H_MT+a] = Mt[a][k]; h[H_MN+a] = Mn[a][k];
      h[H_DPREV+a] = dprev[a][k];
    }
    if (broke[k]) h[H_BROKEN] = 1.0;
  }
};

// apply X <- R_spin R_align X (the scalar apply_rotation) to one stored vector
inline void batch_rotate(int nb, double (*X)[BATCH_SIZE], const double (*c)[BATCH_SIZE],
                         const double *cosa, const double *f_align, const double *align,
                         const double (*n)[BATCH_SIZE], const double *cs, const double *sn)
{
  for (int k = 0; k < nb; k++) {
    const double x0 = X[0][k], x1 = X[1][k], x2 = X[2][k];
    const double c0 = c[0][k], c1 = c[1][k], c2 = c[2][k];
    // alignment (skipped for a flipped bond, as in the scalar kernel)
    const double f = (c0*x0 + c1*x1 + c2*x2)*f_align[k];
    const double a0 = x0*cosa[k] + (c1*x2 - c2*x1) + f*c0;
    const double a1 = x1*cosa[k] + (c2*x0 - c0*x2) + f*c1;
    const double a2 = x2*cosa[k] + (c0*x1 - c1*x0) + f*c2;
    const bool al = align[k] != 0.0;
    const double y0 = al ? a0 : x0, y1 = al ? a1 : x1, y2 = al ? a2 : x2;
    // spin about n by phi (cs = 1, sn = 0 leaves y as it is)
    const double n0 = n[0][k], n1 = n[1][k], n2 = n[2][k];
    const double nX = (n0*y0 + n1*y1 + n2*y2)*(1.0 - cs[k]);
    X[0][k] = y0*cs[k] + (n1*y2 - n2*y1)*sn[k] + n0*nX;
    X[1][k] = y1*cs[k] + (n2*y0 - n0*y2)*sn[k] + n1*nX;
    X[2][k] = y2*cs[k] + (n0*y1 - n1*y0)*sn[k] + n2*nX;
  }
}

/* ---------------------------------------------------------------------
   update_bond(increment = true, rotation objective) for bonds 0..n-1.
   Broken-on-this-update bonds get broke = 1 and zero forces; their history
   is updated as in the scalar kernel (the caller stores it with the flag).
------------------------------------------------------------------------ */
inline void update_batch(BondBatch &b, const BondOptions &opt, double dt, unsigned want)
{
  if (b.n < 1) return;
  if (b.n < BATCH_SIZE) b.pad();
  const int B = BATCH_SIZE, nb = BATCH_SIZE;
  alignas(64) double n[3][B], half_d[3][B], vt[3][B], wt[3][B], wnv[3][B], wsum[3][B];
  alignas(64) double c[3][B], cosa[B], f_align[B], cs[B], sn[B], phi[B];
  alignas(64) double L[B], inv_L0[B], Fn_mag[B], vn[B];
  alignas(64) double align[B];
  alignas(64) double R[B], A[B], I[B], J[B];

  // the bond_section of the scalar kernel: D = min(D_b, 2 r_i, 2 r_j)
  const bool surface = opt.length_mode == LENGTH_SURFACE;
  alignas(64) double off_i[B], off_j[B];
  for (int k = 0; k < nb; k++) {
    double D = b.Db[k];
    if (2.0*b.ri[k] < D) D = 2.0*b.ri[k];
    if (2.0*b.rj[k] < D) D = 2.0*b.rj[k];
    const double Rk = 0.5*D;
    R[k] = Rk;
    A[k] = BPM_PI*Rk*Rk;
    I[k] = 0.25*BPM_PI*Rk*Rk*Rk*Rk;
    J[k] = 2.0*I[k];
    // eq. (3): L = L_c - sqrt(r_i^2 - R_b^2) - sqrt(r_j^2 - R_b^2)
    const double ci = (b.ri[k] - Rk)*(b.ri[k] + Rk), cj = (b.rj[k] - Rk)*(b.rj[k] + Rk);
    off_i[k] = surface ? std::sqrt(ci > 0.0 ? ci : 0.0) : 0.0;
    off_j[k] = surface ? std::sqrt(cj > 0.0 ? cj : 0.0) : 0.0;
  }

  // geometry, eq. (1) and the relative motion at the bond midpoint
  for (int k = 0; k < nb; k++) {
    const double d0 = b.d[0][k], d1 = b.d[1][k], d2 = b.d[2][k];
    const double Lc = std::sqrt(d0*d0 + d1*d1 + d2*d2);
    const double inv_Lc = 1.0/Lc;
    const double n0 = d0*inv_Lc, n1 = d1*inv_Lc, n2 = d2*inv_Lc;
    n[0][k] = n0; n[1][k] = n1; n[2][k] = n2;
    L[k] = Lc - off_i[k] - off_j[k];
    inv_L0[k] = 1.0/b.L0[k];
    const double strain = (L[k] - b.L0[k])*inv_L0[k];
    Fn_mag[k] = -b.E[k]*A[k]*strain;

    const double s0 = b.wi[0][k] + b.wj[0][k], s1 = b.wi[1][k] + b.wj[1][k],
                 s2 = b.wi[2][k] + b.wj[2][k];
    wsum[0][k] = s0; wsum[1][k] = s1; wsum[2][k] = s2;
    const double h0 = 0.5*d0, h1 = 0.5*d1, h2 = 0.5*d2;
    half_d[0][k] = h0; half_d[1][k] = h1; half_d[2][k] = h2;
    const double vr0 = b.dv[0][k] - (s1*h2 - s2*h1);
    const double vr1 = b.dv[1][k] - (s2*h0 - s0*h2);
    const double vr2 = b.dv[2][k] - (s0*h1 - s1*h0);
    const double wr0 = b.wi[0][k] - b.wj[0][k], wr1 = b.wi[1][k] - b.wj[1][k],
                 wr2 = b.wi[2][k] - b.wj[2][k];
    const double vnk = vr0*n0 + vr1*n1 + vr2*n2, wn = wr0*n0 + wr1*n1 + wr2*n2;
    vn[k] = vnk;
    vt[0][k] = vr0 - vnk*n0; vt[1][k] = vr1 - vnk*n1; vt[2][k] = vr2 - vnk*n2;
    wnv[0][k] = wn*n0; wnv[1][k] = wn*n1; wnv[2][k] = wn*n2;
    wt[0][k] = wr0 - wnv[0][k]; wt[1][k] = wr1 - wnv[1][k]; wt[2][k] = wr2 - wnv[2][k];
  }

  // rotation with the bond: align n_prev -> n, spin about n by phi
  for (int k = 0; k < nb; k++) {
    const double p0 = b.dprev[0][k], p1 = b.dprev[1][k], p2 = b.dprev[2][k];
    const double inv_Lp = 1.0/std::sqrt(p0*p0 + p1*p1 + p2*p2);
    const double q0 = p0*inv_Lp, q1 = p1*inv_Lp, q2 = p2*inv_Lp;
    const double n0 = n[0][k], n1 = n[1][k], n2 = n[2][k];
    c[0][k] = q1*n2 - q2*n1; c[1][k] = q2*n0 - q0*n2; c[2][k] = q0*n1 - q1*n0;
    const double ca = q0*n0 + q1*n1 + q2*n2;
    cosa[k] = ca;
    align[k] = ca > -0.999999 ? 1.0 : 0.0;
    f_align[k] = ca > -0.999999 ? 1.0/(1.0 + ca) : 0.0;
    const double ph = (wsum[0][k]*n0 + wsum[1][k]*n1 + wsum[2][k]*n2)*0.5*dt;
    phi[k] = ph;
    const double p2h = ph*ph;
    cs[k] = 1.0 - p2h*(0.5 - p2h*(1.0/24 - p2h*(1.0/720 - p2h*(1.0/40320))));
    sn[k] = ph*(1.0 - p2h*(1.0/6 - p2h*(1.0/120 - p2h*(1.0/5040 - p2h*(1.0/362880)))));
  }
  for (int k = 0; k < nb; k++)
    if (std::fabs(phi[k]) > SMALL_SPIN_ANGLE) { cs[k] = std::cos(phi[k]); sn[k] = std::sin(phi[k]); }

  batch_rotate(nb, b.Ft, c, cosa, f_align, align, n, cs, sn);
  batch_rotate(nb, b.Mt, c, cosa, f_align, align, n, cs, sn);
  batch_rotate(nb, b.Mn, c, cosa, f_align, align, n, cs, sn);

  // eq. (4): increments; keep F_t, M_t normal to the bond and M_n along it
  for (int k = 0; k < nb; k++) {
    const double ct = dt*b.G[k]*inv_L0[k]*A[k];
    const double cb = dt*b.E[k]*inv_L0[k]*I[k];
    const double ctor = dt*b.G[k]*inv_L0[k]*J[k];
    const double n0 = n[0][k], n1 = n[1][k], n2 = n[2][k];
    double f0 = b.Ft[0][k] - vt[0][k]*ct, f1 = b.Ft[1][k] - vt[1][k]*ct,
           f2 = b.Ft[2][k] - vt[2][k]*ct;
    double m0 = b.Mt[0][k] - wt[0][k]*cb, m1 = b.Mt[1][k] - wt[1][k]*cb,
           m2 = b.Mt[2][k] - wt[2][k]*cb;
    const double t0 = b.Mn[0][k] - wnv[0][k]*ctor, t1 = b.Mn[1][k] - wnv[1][k]*ctor,
                 t2 = b.Mn[2][k] - wnv[2][k]*ctor;
    const double fn = f0*n0 + f1*n1 + f2*n2;
    f0 -= fn*n0; f1 -= fn*n1; f2 -= fn*n2;
    const double mn = m0*n0 + m1*n1 + m2*n2;
    m0 -= mn*n0; m1 -= mn*n1; m2 -= mn*n2;
    const double tn = t0*n0 + t1*n1 + t2*n2;
    b.Ft[0][k] = f0; b.Ft[1][k] = f1; b.Ft[2][k] = f2;
    b.Mt[0][k] = m0; b.Mt[1][k] = m1; b.Mt[2][k] = m2;
    b.Mn[0][k] = tn*n0; b.Mn[1][k] = tn*n1; b.Mn[2][k] = tn*n2;
    b.dprev[0][k] = b.d[0][k]; b.dprev[1][k] = b.d[1][k]; b.dprev[2][k] = b.d[2][k];
  }

  // eq. (5): breakage
  alignas(64) double dead[B];
  for (int k = 0; k < nb; k++) dead[k] = 0.0;
  if (opt.breakable) {
    for (int k = 0; k < nb; k++) {
      const double Ft_abs = std::sqrt(b.Ft[0][k]*b.Ft[0][k] + b.Ft[1][k]*b.Ft[1][k] +
                                      b.Ft[2][k]*b.Ft[2][k]);
      const double Mt_abs = std::sqrt(b.Mt[0][k]*b.Mt[0][k] + b.Mt[1][k]*b.Mt[1][k] +
                                      b.Mt[2][k]*b.Mt[2][k]);
      const double Mn_abs = std::sqrt(b.Mn[0][k]*b.Mn[0][k] + b.Mn[1][k]*b.Mn[1][k] +
                                      b.Mn[2][k]*b.Mn[2][k]);
      const double sign = (L[k] < b.L0[k]) ? -1.0 : 1.0;
      const double sigma = sign*std::fabs(Fn_mag[k])/A[k] + Mt_abs*R[k]/I[k];
      const double tau = Ft_abs/A[k] + Mn_abs*R[k]/J[k];
      dead[k] = (sigma >= b.sigma_n[k] || tau >= b.sigma_t[k]) ? 1.0 : 0.0;
    }
  }
  for (int k = 0; k < nb; k++) b.broke[k] = dead[k] != 0.0;

  if (want & WANT_ENERGY) {
    for (int k = 0; k < nb; k++) {
      const double L0 = b.L0[k], dL = L[k] - L0;
      const double kn = b.E[k]*A[k]/L0;
      const double kt = b.G[k]*A[k]/L0, kb = b.E[k]*I[k]/L0, ktor = b.G[k]*J[k]/L0;
      double ft2 = 0.0, mt2 = 0.0, mn2 = 0.0;
      for (int a = 0; a < 3; a++) {
        ft2 += b.Ft[a][k]*b.Ft[a][k]; mt2 += b.Mt[a][k]*b.Mt[a][k]; mn2 += b.Mn[a][k]*b.Mn[a][k];
      }
      const double e = 0.5*(kn*dL*dL) + 0.5*ft2/kt + 0.5*mt2/kb + 0.5*mn2/ktor;
      b.energy[k] = dead[k] != 0.0 ? 0.0 : e;
    }
  }

  // optional damping (BETA x critical per mode), then forces and torques
  alignas(64) double Fd[3][B], Md[3][B];
  if (opt.damping > 0.0) {
    const double beta2 = 2.0*opt.damping;
    for (int k = 0; k < nb; k++) {
      const double L0 = b.L0[k];
      const double kn = b.E[k]*A[k]/L0;
      const double m_red = b.mi[k]*b.mj[k]/(b.mi[k] + b.mj[k]);
      const double Ii = 0.4*b.mi[k]*b.ri[k]*b.ri[k], Ij = 0.4*b.mj[k]*b.rj[k]*b.rj[k];
      const double I_red = Ii*Ij/(Ii + Ij);
      const double cn = beta2*std::sqrt(kn*m_red);
      const double ctan = beta2*std::sqrt(b.G[k]*A[k]/L0*m_red);
      const double cbend = beta2*std::sqrt(b.E[k]*I[k]/L0*I_red);
      const double ctors = beta2*std::sqrt(b.G[k]*J[k]/L0*I_red);
      for (int a = 0; a < 3; a++) {
        Fd[a][k] = -cn*vn[k]*n[a][k] - ctan*vt[a][k];
        Md[a][k] = -cbend*wt[a][k] - ctors*wnv[a][k];
      }
    }
  } else {
    for (int a = 0; a < 3; a++)
      for (int k = 0; k < nb; k++) Fd[a][k] = Md[a][k] = 0.0;
  }

  for (int k = 0; k < nb; k++) {
    const double live = 1.0 - dead[k];
    const double s0 = b.Ft[0][k] + Fd[0][k], s1 = b.Ft[1][k] + Fd[1][k],
                 s2 = b.Ft[2][k] + Fd[2][k];
    b.F[0][k] = (Fn_mag[k]*n[0][k] + s0)*live;
    b.F[1][k] = (Fn_mag[k]*n[1][k] + s1)*live;
    b.F[2][k] = (Fn_mag[k]*n[2][k] + s2)*live;
    const double h0 = half_d[0][k], h1 = half_d[1][k], h2 = half_d[2][k];
    const double l0 = h1*s2 - h2*s1, l1 = h2*s0 - h0*s2, l2 = h0*s1 - h1*s0;
    const double M0 = b.Mn[0][k] + b.Mt[0][k] + Md[0][k];
    const double M1 = b.Mn[1][k] + b.Mt[1][k] + Md[1][k];
    const double M2 = b.Mn[2][k] + b.Mt[2][k] + Md[2][k];
    b.Ti[0][k] = (M0 - l0)*live; b.Ti[1][k] = (M1 - l1)*live; b.Ti[2][k] = (M2 - l2)*live;
    b.Tj[0][k] = (-M0 - l0)*live; b.Tj[1][k] = (-M1 - l1)*live; b.Tj[2][k] = (-M2 - l2)*live;
  }
}

} // namespace BPM

#endif
