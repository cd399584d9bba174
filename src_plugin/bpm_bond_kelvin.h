/* ----------------------------------------------------------------------
   liggghts-bpm: the production kernel of bond_style musen/kelvin (no
   LIGGGHTS needed), built from the stages of bpm_bond_batch.h.

   A Kelvin-Voigt solid in each of the four modes of the MUSEN bond: the
   musen/elastic spring in parallel with a dashpot whose coefficient is the
   spring's stiffness times a retardation time t_d,
       X_total = X_elastic - k t_d u'
   (k = E_b A/L0, G_b A/L0, E_b I/L0, G_b J/L0; u' = dL/dt, v_t, w_t, w_n).
   The dashpot holds no state: the history row is musen/elastic's.
   Breakage uses the total loads (seed eq. 5); t_d = 0 is musen/elastic
   bit for bit.
------------------------------------------------------------------------- */

#ifndef LMP_BPM_BOND_KELVIN_H
#define LMP_BPM_BOND_KELVIN_H

#include "bpm_bond_batch.h"

namespace BPM {

struct KelvinType {
  BondType elastic;   // E_b, nu_b, strengths, D_b
  double t_d;         // retardation time of the dashpots (>= 0)
};

struct KelvinBatch : BondBatch {
  alignas(64) Lanes t_d;
  void load(int k, const KelvinType &t, double r_i, double r_j, const double *h)
  {
    BondBatch::load(k, t.elastic, r_i, r_j, h);
    t_d[k] = t.t_d;
  }
  void pad()
  {
    BondBatch::pad();
    for (int k = n; k < BATCH_SIZE; k++) t_d[k] = t_d[0];
  }
};

/* ---------------------------------------------------------------------
   musen/kelvin for bonds 0..n-1; increment as in update_batch
------------------------------------------------------------------------ */
inline void update_batch_kelvin(KelvinBatch &b, const BondOptions &opt, double dt,
                                unsigned want, bool increment = true)
{
  if (b.n < 1) return;
  if (b.n < BATCH_SIZE) b.pad();
  alignas(64) BatchFrame f;
  alignas(64) Lanes Fn;
  batch_elastic_step(b, opt, dt, increment, f, Fn);

  // total loads: the springs plus the dashpots -k t_d u' (the normal rate
  // dL/dt = v_n: the surface offsets do not change)
  alignas(64) Lanes3 Ft, Mt, Mn;
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double c = b.t_d[k]*f.inv_L0[k];
    Fn[k] -= b.E[k]*f.A[k]*c*f.vn[k];
    const double ct = b.G[k]*f.A[k]*c, cb = b.E[k]*f.I[k]*c, ctor = b.G[k]*f.J[k]*c;
    for (int a = 0; a < 3; a++) {
      Ft[a][k] = b.Ft[a][k] - ct*f.vt[a][k];
      Mt[a][k] = b.Mt[a][k] - cb*f.wt[a][k];
      Mn[a][k] = b.Mn[a][k] - ctor*f.wnv[a][k];
    }
  }

  batch_finish(b, opt, want, increment, f, Fn, Ft, Mt, Mn);
}

} // namespace BPM

#endif
