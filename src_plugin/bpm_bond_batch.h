/* ----------------------------------------------------------------------
   liggghts-bpm: the production kernel of bond_style musen/elastic, the
   one-bond update (tests/kernel/bpm_bond_scalar.h) for a batch of bonds at once
   (structure of arrays), and the stage functions every batched bond law
   is built from (bpm_bond_viscoelastic.h reuses them).

   Same equations and operation order as BPM::update_bond (both rotation
   modes, with or without increment); each stage is a branch-free loop over
   the batch, so independent bonds overlap in the pipeline (the scalar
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

typedef double Lanes[BATCH_SIZE];       // one value per bond of a batch
typedef double Lanes3[3][BATCH_SIZE];   // one 3-vector per bond

struct BondBatch {
  int n;  // bonds in the batch (<= BATCH_SIZE)
  // inputs: d = x_i - x_j, dv = v_i - v_j, spins, history (updated in place)
  alignas(64) Lanes3 d, dv, wi, wj;
  alignas(64) Lanes L0;
  alignas(64) Lanes3 Ft, Mt, Mn, dprev;
  // each bond's particles and type
  alignas(64) Lanes ri, rj, Db, E, G, sigma_n, sigma_t;
  // damping only: the particles' masses, and each bond's four damping
  // coefficients (normal, tangential, bending, torsion); damp_known: the
  // caller filled c_* for every lane (they depend on nothing that changes
  // during a run), else batch_damping computes them into c_*
  alignas(64) Lanes mi, mj;
  alignas(64) Lanes c_n, c_t, c_b, c_r;
  bool damp_known = false;
  // outputs
  alignas(64) Lanes3 F, Ti, Tj;
  alignas(64) Lanes energy;
  alignas(64) int broke[BATCH_SIZE];
  // reported with WANT_STRESS: breakage stresses, L/L0, the normal force
  // (> 0 in tension) and the magnitudes of the (total) stored loads
  alignas(64) Lanes sigma, tau, stretch, normal_force, Ft_abs, Mt_abs, Mn_abs;

  // the type whose constants lane k holds (a batch reused by a loop keeps
  // them: most lanes see the same type batch after batch)
  const BondType *lane_type[BATCH_SIZE] = {};

  // load bond k's radii, type and history (layout of HistoryIndex)
  void load(int k, const BondType &t, double r_i, double r_j, const double *h)
  {
    ri[k] = r_i; rj[k] = r_j;
    if (lane_type[k] != &t) {
      Db[k] = t.diameter;
      E[k] = t.E; G[k] = t.G; sigma_n[k] = t.sigma_n; sigma_t[k] = t.sigma_t;
      lane_type[k] = &t;
    }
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
      lane_type[k] = lane_type[0];
      mi[k] = mi[0]; mj[k] = mj[0];
      c_n[k] = c_n[0]; c_t[k] = c_t[0]; c_b[k] = c_b[0]; c_r[k] = c_r[0];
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

/* ---------------------------------------------------------------------
   stages (per lane k of a full batch; the caller padded it)
------------------------------------------------------------------------ */

// the bond's frame: section, length, unit vector and relative motion
struct BatchFrame {
  alignas(64) Lanes3 n, half_d, vt, wt, wnv, wsum;
  alignas(64) Lanes L, inv_L0, strain, vn;
  alignas(64) Lanes R, A, I, J;
  alignas(64) Lanes dead;   // 1.0: broke in this update
};

// section D = min(D_b, 2 r_i, 2 r_j), eq. (3) length, strain, the relative
// velocity at the bond midpoint and the relative spin
inline void batch_frame(const BondBatch &b, const BondOptions &opt, BatchFrame &f)
{
  const int nb = BATCH_SIZE;
  const bool surface = opt.length_mode == LENGTH_SURFACE;
  alignas(64) Lanes off_i, off_j;
  for (int k = 0; k < nb; k++) {
    double D = b.Db[k];
    if (2.0*b.ri[k] < D) D = 2.0*b.ri[k];
    if (2.0*b.rj[k] < D) D = 2.0*b.rj[k];
    const double Rk = 0.5*D;
    f.R[k] = Rk;
    f.A[k] = BPM_PI*Rk*Rk;
    f.I[k] = 0.25*BPM_PI*Rk*Rk*Rk*Rk;
    f.J[k] = 2.0*f.I[k];
    // eq. (3): L = L_c - sqrt(r_i^2 - R_b^2) - sqrt(r_j^2 - R_b^2)
    const double ci = (b.ri[k] - Rk)*(b.ri[k] + Rk), cj = (b.rj[k] - Rk)*(b.rj[k] + Rk);
    off_i[k] = surface ? std::sqrt(ci > 0.0 ? ci : 0.0) : 0.0;
    off_j[k] = surface ? std::sqrt(cj > 0.0 ? cj : 0.0) : 0.0;
  }
  for (int k = 0; k < nb; k++) {
    const double d0 = b.d[0][k], d1 = b.d[1][k], d2 = b.d[2][k];
    const double Lc = std::sqrt(d0*d0 + d1*d1 + d2*d2);
    const double inv_Lc = 1.0/Lc;
    const double n0 = d0*inv_Lc, n1 = d1*inv_Lc, n2 = d2*inv_Lc;
    f.n[0][k] = n0; f.n[1][k] = n1; f.n[2][k] = n2;
    f.L[k] = Lc - off_i[k] - off_j[k];
    f.inv_L0[k] = 1.0/b.L0[k];
    f.strain[k] = (f.L[k] - b.L0[k])*f.inv_L0[k];

    const double s0 = b.wi[0][k] + b.wj[0][k], s1 = b.wi[1][k] + b.wj[1][k],
                 s2 = b.wi[2][k] + b.wj[2][k];
    f.wsum[0][k] = s0; f.wsum[1][k] = s1; f.wsum[2][k] = s2;
    const double h0 = 0.5*d0, h1 = 0.5*d1, h2 = 0.5*d2;
    f.half_d[0][k] = h0; f.half_d[1][k] = h1; f.half_d[2][k] = h2;
    const double vr0 = b.dv[0][k] - (s1*h2 - s2*h1);
    const double vr1 = b.dv[1][k] - (s2*h0 - s0*h2);
    const double vr2 = b.dv[2][k] - (s0*h1 - s1*h0);
    const double wr0 = b.wi[0][k] - b.wj[0][k], wr1 = b.wi[1][k] - b.wj[1][k],
                 wr2 = b.wi[2][k] - b.wj[2][k];
    const double vnk = vr0*n0 + vr1*n1 + vr2*n2, wn = wr0*n0 + wr1*n1 + wr2*n2;
    f.vn[k] = vnk;
    f.vt[0][k] = vr0 - vnk*n0; f.vt[1][k] = vr1 - vnk*n1; f.vt[2][k] = vr2 - vnk*n2;
    f.wnv[0][k] = wn*n0; f.wnv[1][k] = wn*n1; f.wnv[2][k] = wn*n2;
    f.wt[0][k] = wr0 - f.wnv[0][k]; f.wt[1][k] = wr1 - f.wnv[1][k];
    f.wt[2][k] = wr2 - f.wnv[2][k];
    f.dead[k] = 0.0;
  }
}

// eq. (1): total normal force along n on i, -E A strain, for modulus E
inline void batch_normal_force(const BatchFrame &f, const double *E, double *Fn)
{
  for (int k = 0; k < BATCH_SIZE; k++) Fn[k] = -E[k]*f.A[k]*f.strain[k];
}

// the rotation of stored vectors with the bond (matrix T), objective mode:
// align n_prev -> n, then spin about n by phi = n.(w_i + w_j) dt/2
struct BatchRotation {
  alignas(64) Lanes3 c;
  alignas(64) Lanes cosa, f_align, align, cs, sn;
};

inline void batch_rotation(const BondBatch &b, const BatchFrame &f, double dt,
                           BatchRotation &rot)
{
  const int nb = BATCH_SIZE;
  alignas(64) Lanes phi;
  for (int k = 0; k < nb; k++) {
    const double p0 = b.dprev[0][k], p1 = b.dprev[1][k], p2 = b.dprev[2][k];
    const double inv_Lp = 1.0/std::sqrt(p0*p0 + p1*p1 + p2*p2);
    const double q0 = p0*inv_Lp, q1 = p1*inv_Lp, q2 = p2*inv_Lp;
    const double n0 = f.n[0][k], n1 = f.n[1][k], n2 = f.n[2][k];
    rot.c[0][k] = q1*n2 - q2*n1; rot.c[1][k] = q2*n0 - q0*n2; rot.c[2][k] = q0*n1 - q1*n0;
    const double ca = q0*n0 + q1*n1 + q2*n2;
    rot.cosa[k] = ca;
    rot.align[k] = ca > FLIPPED_BOND_COS ? 1.0 : 0.0;
    rot.f_align[k] = ca > FLIPPED_BOND_COS ? 1.0/(1.0 + ca) : 0.0;
    const double ph = (f.wsum[0][k]*n0 + f.wsum[1][k]*n1 + f.wsum[2][k]*n2)*0.5*dt;
    phi[k] = ph;
    const double p2h = ph*ph;
    rot.cs[k] = 1.0 - p2h*(0.5 - p2h*(1.0/24 - p2h*(1.0/720 - p2h*(1.0/40320))));
    rot.sn[k] = ph*(1.0 - p2h*(1.0/6 - p2h*(1.0/120 - p2h*(1.0/5040 - p2h*(1.0/362880)))));
  }
  for (int k = 0; k < nb; k++)
    if (std::fabs(phi[k]) > SMALL_SPIN_ANGLE) { rot.cs[k] = std::cos(phi[k]); rot.sn[k] = std::sin(phi[k]); }
}

// apply X <- R_spin R_align X (the scalar apply_rotation) to one stored vector
inline void batch_rotate(double (*X)[BATCH_SIZE], const BatchRotation &rot,
                         const BatchFrame &f)
{
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double x0 = X[0][k], x1 = X[1][k], x2 = X[2][k];
    const double c0 = rot.c[0][k], c1 = rot.c[1][k], c2 = rot.c[2][k];
    // alignment (skipped for a flipped bond, as in the scalar kernel)
    const double fa = (c0*x0 + c1*x1 + c2*x2)*rot.f_align[k];
    const double a0 = x0*rot.cosa[k] + (c1*x2 - c2*x1) + fa*c0;
    const double a1 = x1*rot.cosa[k] + (c2*x0 - c0*x2) + fa*c1;
    const double a2 = x2*rot.cosa[k] + (c0*x1 - c1*x0) + fa*c2;
    const bool al = rot.align[k] != 0.0;
    const double y0 = al ? a0 : x0, y1 = al ? a1 : x1, y2 = al ? a2 : x2;
    // spin about n by phi (cs = 1, sn = 0 leaves y as it is)
    const double n0 = f.n[0][k], n1 = f.n[1][k], n2 = f.n[2][k];
    const double cs = rot.cs[k], sn = rot.sn[k];
    const double nX = (n0*y0 + n1*y1 + n2*y2)*(1.0 - cs);
    X[0][k] = y0*cs + (n1*y2 - n2*y1)*sn + n0*nX;
    X[1][k] = y1*cs + (n2*y0 - n0*y2)*sn + n1*nX;
    X[2][k] = y2*cs + (n0*y1 - n1*y0)*sn + n2*nX;
  }
}

// rotation musen (MUSEN 1.74's arithmetic) lane by lane with the scalar
// kernel's rotate_musen: t = d_prev x d, Phi = n (n.(w_i+w_j)) dt/2
inline void batch_rotate_musen(double (*X)[BATCH_SIZE], const BondBatch &b,
                               const BatchFrame &f, double dt)
{
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double d[3] = {b.d[0][k], b.d[1][k], b.d[2][k]};
    const double dp[3] = {b.dprev[0][k], b.dprev[1][k], b.dprev[2][k]};
    const double n[3] = {f.n[0][k], f.n[1][k], f.n[2][k]};
    const double ws[3] = {f.wsum[0][k], f.wsum[1][k], f.wsum[2][k]};
    double t[3], Phi[3], x[3] = {X[0][k], X[1][k], X[2][k]};
    cross3(dp, d, t);
    const double phi = dot3(n, ws)*0.5*dt;
    for (int a = 0; a < 3; a++) Phi[a] = n[a]*phi;
    rotate_musen(x, t, Phi);
    X[0][k] = x[0]; X[1][k] = x[1]; X[2][k] = x[2];
  }
}

// the stored vectors of one arm rotated with the bond, either mode
inline void batch_rotate_arm(const BondBatch &b, const BatchFrame &f, const BondOptions &opt,
                             const BatchRotation &rot, double dt,
                             double (*Ft)[BATCH_SIZE], double (*Mt)[BATCH_SIZE],
                             double (*Mn)[BATCH_SIZE])
{
  if (opt.rotation_mode == ROTATION_OBJECTIVE) {
    batch_rotate(Ft, rot, f);
    batch_rotate(Mt, rot, f);
    batch_rotate(Mn, rot, f);
  } else {
    batch_rotate_musen(Ft, b, f, dt);
    batch_rotate_musen(Mt, b, f, dt);
    batch_rotate_musen(Mn, b, f, dt);
  }
}

// eq. (4): increments of F_t, M_t, M_n with the stiffnesses of moduli E, G
// times scale[k] (dt for an elastic arm); objective mode keeps F_t, M_t
// normal to the bond and M_n along it
inline void batch_increment(const BatchFrame &f, const double *E, const double *G,
                            const double *scale, bool project, double (*Ft)[BATCH_SIZE],
                            double (*Mt)[BATCH_SIZE], double (*Mn)[BATCH_SIZE])
{
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double ct = scale[k]*G[k]*f.inv_L0[k]*f.A[k];
    const double cb = scale[k]*E[k]*f.inv_L0[k]*f.I[k];
    const double ctor = scale[k]*G[k]*f.inv_L0[k]*f.J[k];
    const double n0 = f.n[0][k], n1 = f.n[1][k], n2 = f.n[2][k];
    double f0 = Ft[0][k] - f.vt[0][k]*ct, f1 = Ft[1][k] - f.vt[1][k]*ct,
           f2 = Ft[2][k] - f.vt[2][k]*ct;
    double m0 = Mt[0][k] - f.wt[0][k]*cb, m1 = Mt[1][k] - f.wt[1][k]*cb,
           m2 = Mt[2][k] - f.wt[2][k]*cb;
    double t0 = Mn[0][k] - f.wnv[0][k]*ctor, t1 = Mn[1][k] - f.wnv[1][k]*ctor,
           t2 = Mn[2][k] - f.wnv[2][k]*ctor;
    if (project) {
      const double fn = f0*n0 + f1*n1 + f2*n2;
      f0 -= fn*n0; f1 -= fn*n1; f2 -= fn*n2;
      const double mn = m0*n0 + m1*n1 + m2*n2;
      m0 -= mn*n0; m1 -= mn*n1; m2 -= mn*n2;
      const double tn = t0*n0 + t1*n1 + t2*n2;
      t0 = tn*n0; t1 = tn*n1; t2 = tn*n2;
    }
    Ft[0][k] = f0; Ft[1][k] = f1; Ft[2][k] = f2;
    Mt[0][k] = m0; Mt[1][k] = m1; Mt[2][k] = m2;
    Mn[0][k] = t0; Mn[1][k] = t1; Mn[2][k] = t2;
  }
}

// the bond vector of this update becomes d_prev of the next
inline void batch_advance(BondBatch &b)
{
  for (int a = 0; a < 3; a++)
    for (int k = 0; k < BATCH_SIZE; k++) b.dprev[a][k] = b.d[a][k];
}

inline double lane_norm(const double (*X)[BATCH_SIZE], int k)
{
  return std::sqrt(X[0][k]*X[0][k] + X[1][k]*X[1][k] + X[2][k]*X[2][k]);
}

// eq. (5): breakage stresses from the total normal force Fn and the total
// stored loads; with `test` a bond breaks at sigma >= sigma_n or tau >= sigma_t
inline void batch_stresses(BondBatch &b, BatchFrame &f, const double *Fn,
                           const double (*Ft)[BATCH_SIZE], const double (*Mt)[BATCH_SIZE],
                           const double (*Mn)[BATCH_SIZE], bool report, bool test)
{
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double Ft_abs = lane_norm(Ft, k), Mt_abs = lane_norm(Mt, k), Mn_abs = lane_norm(Mn, k);
    const double sign = (f.L[k] < b.L0[k]) ? -1.0 : 1.0;
    const double sigma = sign*std::fabs(Fn[k])/f.A[k] + Mt_abs*f.R[k]/f.I[k];
    const double tau = Ft_abs/f.A[k] + Mn_abs*f.R[k]/f.J[k];
    if (test) f.dead[k] = (sigma >= b.sigma_n[k] || tau >= b.sigma_t[k]) ? 1.0 : 0.0;
    if (report) {
      b.sigma[k] = sigma; b.tau[k] = tau;
      b.Ft_abs[k] = Ft_abs; b.Mt_abs[k] = Mt_abs; b.Mn_abs[k] = Mn_abs;
      b.stretch[k] = f.L[k]*f.inv_L0[k];
      b.normal_force[k] = -Fn[k];
    }
  }
}

// elastic energy of an arm: 0.5 F^2/k per mode (the normal mode as
// 0.5 k dL^2 when Fn is NULL), with the stiffnesses of moduli E, G;
// an arm of zero modulus holds none
inline void batch_arm_energy(const BondBatch &b, const BatchFrame &f, const double *E,
                             const double *G, const double *Fn,
                             const double (*Ft)[BATCH_SIZE], const double (*Mt)[BATCH_SIZE],
                             const double (*Mn)[BATCH_SIZE], double *energy)
{
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double L0 = b.L0[k], dL = f.L[k] - L0;
    const double kn = E[k]*f.A[k]/L0;
    const double kt = G[k]*f.A[k]/L0, kb = E[k]*f.I[k]/L0, ktor = G[k]*f.J[k]/L0;
    double ft2 = 0.0, mt2 = 0.0, mn2 = 0.0;
    for (int a = 0; a < 3; a++) {
      ft2 += Ft[a][k]*Ft[a][k]; mt2 += Mt[a][k]*Mt[a][k]; mn2 += Mn[a][k]*Mn[a][k];
    }
    const double normal = Fn ? (kn > 0.0 ? 0.5*Fn[k]*Fn[k]/kn : 0.0) : 0.5*(kn*dL*dL);
    const double e = kt > 0.0 ? normal + 0.5*ft2/kt + 0.5*mt2/kb + 0.5*mn2/ktor : normal;
    energy[k] = f.dead[k] != 0.0 ? 0.0 : e;
  }
}

// BETA x critical damping 2 sqrt(k m_red) per mode, with the stiffnesses
// of the batch's (instantaneous) moduli: c_n, c_t (reduced mass), c_b, c_r
// (reduced moment of inertia of the two spheres)
inline void batch_damping_coefficients(BondBatch &b, const BatchFrame &f, const BondOptions &opt)
{
  const double beta2 = 2.0*opt.damping;
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double L0 = b.L0[k];
    const double kn = b.E[k]*f.A[k]/L0;
    const double m_red = b.mi[k]*b.mj[k]/(b.mi[k] + b.mj[k]);
    const double Ii = SPHERE_INERTIA*b.mi[k]*b.ri[k]*b.ri[k], Ij = SPHERE_INERTIA*b.mj[k]*b.rj[k]*b.rj[k];
    const double I_red = Ii*Ij/(Ii + Ij);
    b.c_n[k] = beta2*std::sqrt(kn*m_red);
    b.c_t[k] = beta2*std::sqrt(b.G[k]*f.A[k]/L0*m_red);
    b.c_b[k] = beta2*std::sqrt(b.E[k]*f.I[k]/L0*I_red);
    b.c_r[k] = beta2*std::sqrt(b.G[k]*f.J[k]/L0*I_red);
  }
}

// optional damping forces and moments from the coefficients (computed here
// unless the caller gave them: damp_known)
inline void batch_damping(BondBatch &b, const BatchFrame &f, const BondOptions &opt,
                          double (*Fd)[BATCH_SIZE], double (*Md)[BATCH_SIZE])
{
  if (opt.damping > 0.0) {
    if (!b.damp_known) batch_damping_coefficients(b, f, opt);
    for (int k = 0; k < BATCH_SIZE; k++)
      for (int a = 0; a < 3; a++) {
        Fd[a][k] = -b.c_n[k]*f.vn[k]*f.n[a][k] - b.c_t[k]*f.vt[a][k];
        Md[a][k] = -b.c_b[k]*f.wt[a][k] - b.c_r[k]*f.wnv[a][k];
      }
  } else {
    for (int a = 0; a < 3; a++)
      for (int k = 0; k < BATCH_SIZE; k++) Fd[a][k] = Md[a][k] = 0.0;
  }
}

// forces on i (on j: the negative) from the total loads; F_t acts at the
// bond midpoint, -d/2 from x_i; a bond broken in this update gives none
inline void batch_forces(BondBatch &b, const BatchFrame &f, const double *Fn,
                         const double (*Ft)[BATCH_SIZE], const double (*Mt)[BATCH_SIZE],
                         const double (*Mn)[BATCH_SIZE], const double (*Fd)[BATCH_SIZE],
                         const double (*Md)[BATCH_SIZE])
{
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double live = 1.0 - f.dead[k];
    const double s0 = Ft[0][k] + Fd[0][k], s1 = Ft[1][k] + Fd[1][k], s2 = Ft[2][k] + Fd[2][k];
    b.F[0][k] = (Fn[k]*f.n[0][k] + s0)*live;
    b.F[1][k] = (Fn[k]*f.n[1][k] + s1)*live;
    b.F[2][k] = (Fn[k]*f.n[2][k] + s2)*live;
    const double h0 = f.half_d[0][k], h1 = f.half_d[1][k], h2 = f.half_d[2][k];
    const double l0 = h1*s2 - h2*s1, l1 = h2*s0 - h0*s2, l2 = h0*s1 - h1*s0;
    const double M0 = Mn[0][k] + Mt[0][k] + Md[0][k];
    const double M1 = Mn[1][k] + Mt[1][k] + Md[1][k];
    const double M2 = Mn[2][k] + Mt[2][k] + Md[2][k];
    b.Ti[0][k] = (M0 - l0)*live; b.Ti[1][k] = (M1 - l1)*live; b.Ti[2][k] = (M2 - l2)*live;
    b.Tj[0][k] = (-M0 - l0)*live; b.Tj[1][k] = (-M1 - l1)*live; b.Tj[2][k] = (-M2 - l2)*live;
    b.broke[k] = f.dead[k] != 0.0;
  }
}

#if defined(__GNUC__)
#define BPM_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define BPM_ALWAYS_INLINE inline
#endif

/* ---------------------------------------------------------------------
   the elastic step every law starts from: the frame, the spring normal
   force F_n = E A (L - L0)/L0 and, with increment, the rotated and
   incremented shear force and moments (history advanced); the caller
   pads the batch first (its own pad(): a law's lanes too)
------------------------------------------------------------------------ */
BPM_ALWAYS_INLINE void batch_elastic_step(BondBatch &b, const BondOptions &opt, double dt,
                                          bool increment, BatchFrame &f, double *Fn)
{
  batch_frame(b, opt, f);
  batch_normal_force(f, b.E, Fn);
  if (increment) {
    alignas(64) BatchRotation rot;
    if (opt.rotation_mode == ROTATION_OBJECTIVE) batch_rotation(b, f, dt, rot);
    batch_rotate_arm(b, f, opt, rot, dt, b.Ft, b.Mt, b.Mn);
    alignas(64) Lanes step;
    for (int k = 0; k < BATCH_SIZE; k++) step[k] = dt;
    batch_increment(f, b.E, b.G, step, opt.rotation_mode == ROTATION_OBJECTIVE,
                    b.Ft, b.Mt, b.Mn);
    batch_advance(b);
  }
}

/* ---------------------------------------------------------------------
   the rest of a step from the total loads (Fn, Ft, Mt, Mn): breakage test
   and stresses, the springs' energy, damping, forces and torques
------------------------------------------------------------------------ */
BPM_ALWAYS_INLINE void batch_finish(BondBatch &b, const BondOptions &opt, unsigned want,
                                    bool increment, BatchFrame &f, const double *Fn,
                                    const double (*Ft)[BATCH_SIZE], const double (*Mt)[BATCH_SIZE],
                                    const double (*Mn)[BATCH_SIZE])
{
  const bool report = (want & WANT_STRESS) != 0, test = increment && opt.breakable;
  if (report || test) batch_stresses(b, f, Fn, Ft, Mt, Mn, report, test);
  if (want & WANT_ENERGY) batch_arm_energy(b, f, b.E, b.G, NULL, b.Ft, b.Mt, b.Mn, b.energy);

  alignas(64) Lanes3 Fd, Md;
  batch_damping(b, f, opt, Fd, Md);
  batch_forces(b, f, Fn, Ft, Mt, Mn, Fd, Md);
}

/* ---------------------------------------------------------------------
   update_bond for bonds 0..n-1 (musen/elastic).
   increment = true:  rotate and increment the stored loads, test breakage;
                      a bond broken in this update gets broke = 1 and zero
                      forces, its history updated as in the scalar kernel
                      (the caller stores it with the flag).
   increment = false: forces from the stored history as it is (setup calls,
                      fresh bonds, reports); the history is not changed.
------------------------------------------------------------------------ */
inline void update_batch(BondBatch &b, const BondOptions &opt, double dt, unsigned want,
                         bool increment = true)
{
  if (b.n < 1) return;
  if (b.n < BATCH_SIZE) b.pad();
  alignas(64) BatchFrame f;
  alignas(64) Lanes Fn;
  batch_elastic_step(b, opt, dt, increment, f, Fn);
  batch_finish(b, opt, want, increment, f, Fn, b.Ft, b.Mt, b.Mn);
}

} // namespace BPM

#endif
