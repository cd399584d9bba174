/* ----------------------------------------------------------------------
   liggghts-bpm: the production kernel of bond_style musen/viscoelastic
   (no LIGGGHTS needed), built from the stages of bpm_bond_batch.h.

   A standard linear solid in each of the four modes of the MUSEN bond
   (normal force, tangential force, bending moment, torsion moment): an
   elastic arm of modulus E_inf = (1 - ratio) E_b in parallel with a Maxwell
   arm (spring of modulus E_1 = ratio E_b in series with a dashpot,
   relaxation time tau). E_b is the instantaneous (glassy) modulus, so
   ratio = 0 is musen/elastic bit for bit; shear moduli G = E/(2(1+nu)) of
   the same split. The elastic arm is the musen/elastic law with E_inf.

   The Maxwell arm's load X (stiffness k_1 = E_1 A/L0, G_1 A/L0, E_1 I/L0,
   G_1 J/L0) obeys dX/dt = -k_1 u' - X/tau, u' the mode's deformation rate
   (normal: dL/dt, tangential: v_t, bending: w_t, torsion: w_n). Over a step
   of constant rate the exact solution is
       X(t+dt) = a X(t) - k_1 u' w,   a = exp(-dt/tau),
       w = tau (1 - a) = -tau expm1(-dt/tau)
   (unconditionally stable; w -> dt for tau >> dt, w -> tau for tau << dt).
   Breakage uses the total loads of both arms (seed eq. 5).
------------------------------------------------------------------------- */

#ifndef LMP_BPM_BOND_VISCOELASTIC_H
#define LMP_BPM_BOND_VISCOELASTIC_H

#include "bpm_bond_batch.h"
#include <cmath>

namespace BPM {

// musen/viscoelastic's history row: the musen/elastic row (elastic arm,
// L0, d_prev, broken flag) followed by the Maxwell arm's loads
enum ViscoHistoryIndex {
  H_FN_M = HISTORY_SIZE,   // Maxwell normal force along n, on i (1)
  H_FT_M = H_FN_M + 1,     // Maxwell tangential force (3)
  H_MT_M = H_FT_M + 3,     // Maxwell bending moment (3)
  H_MN_M = H_MT_M + 3,     // Maxwell torsion moment (3)
  VISCO_HISTORY_SIZE = H_MN_M + 3
};

struct ViscoType {
  BondType elastic;   // E = E_b (instantaneous), nu, strengths, D_b
  double tau;         // relaxation time of the Maxwell arms (> 0)
  double ratio;       // E_1/E_b in [0, 1)
};

// history of a fresh bond: the elastic row, Maxwell arms unloaded
inline double init_visco_history(double *h, int length_mode, const double *d,
                                 double ri, double rj, const ViscoType &t)
{
  const double L0 = init_history(h, length_mode, d, ri, rj, t.elastic);
  for (int k = HISTORY_SIZE; k < VISCO_HISTORY_SIZE; k++) h[k] = 0.0;
  return L0;
}

struct ViscoBatch : BondBatch {
  alignas(64) Lanes Einf, Ginf, E1, G1, t_relax;   // moduli of the arms, relaxation time
  alignas(64) Lanes Fn_m;
  alignas(64) Lanes3 Ft_m, Mt_m, Mn_m;

  void load(int k, const ViscoType &t, double r_i, double r_j, const double *h)
  {
    BondBatch::load(k, t.elastic, r_i, r_j, h);
    Einf[k] = t.elastic.E*(1.0 - t.ratio); E1[k] = t.elastic.E*t.ratio;
    Ginf[k] = t.elastic.G*(1.0 - t.ratio); G1[k] = t.elastic.G*t.ratio;
    t_relax[k] = t.tau;
    Fn_m[k] = h[H_FN_M];
    for (int a = 0; a < 3; a++) {
      Ft_m[a][k] = h[H_FT_M+a]; Mt_m[a][k] = h[H_MT_M+a]; Mn_m[a][k] = h[H_MN_M+a];
    }
  }
  void pad()
  {
    BondBatch::pad();
    for (int k = n; k < BATCH_SIZE; k++) {
      Einf[k] = Einf[0]; Ginf[k] = Ginf[0]; E1[k] = E1[0]; G1[k] = G1[0]; t_relax[k] = t_relax[0];
      Fn_m[k] = Fn_m[0];
      for (int a = 0; a < 3; a++) {
        Ft_m[a][k] = Ft_m[a][0]; Mt_m[a][k] = Mt_m[a][0]; Mn_m[a][k] = Mn_m[a][0];
      }
    }
  }
  void store(int k, double *h) const
  {
    BondBatch::store(k, h);
    h[H_FN_M] = Fn_m[k];
    for (int a = 0; a < 3; a++) {
      h[H_FT_M+a] = Ft_m[a][k]; h[H_MT_M+a] = Mt_m[a][k]; h[H_MN_M+a] = Mn_m[a][k];
    }
  }
};

// one step of the Maxwell arms (exact for a constant rate over the step);
// before batch_advance: the length change is |d| - |d_prev|
inline void batch_maxwell_step(ViscoBatch &b, const BatchFrame &f, bool project, double dt)
{
  alignas(64) Lanes decay, w;
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double x = dt/b.t_relax[k];
    decay[k] = std::exp(-x);
    w[k] = -b.t_relax[k]*std::expm1(-x);
  }
  for (int k = 0; k < BATCH_SIZE; k++) {
    const double p0 = b.dprev[0][k], p1 = b.dprev[1][k], p2 = b.dprev[2][k];
    const double d0 = b.d[0][k], d1 = b.d[1][k], d2 = b.d[2][k];
    const double dL = std::sqrt(d0*d0 + d1*d1 + d2*d2) - std::sqrt(p0*p0 + p1*p1 + p2*p2);
    const double strain_rate = dL*f.inv_L0[k]/dt;
    b.Fn_m[k] = decay[k]*b.Fn_m[k] - b.E1[k]*f.A[k]*strain_rate*w[k];
    for (int a = 0; a < 3; a++) {
      b.Ft_m[a][k] *= decay[k]; b.Mt_m[a][k] *= decay[k]; b.Mn_m[a][k] *= decay[k];
    }
  }
  batch_increment(f, b.E1, b.G1, w, project, b.Ft_m, b.Mt_m, b.Mn_m);
}

/* ---------------------------------------------------------------------
   musen/viscoelastic for bonds 0..n-1; increment as in update_batch
------------------------------------------------------------------------ */
inline void update_batch_visco(ViscoBatch &b, const BondOptions &opt, double dt,
                               unsigned want, bool increment = true)
{
  if (b.n < 1) return;
  if (b.n < BATCH_SIZE) b.pad();
  alignas(64) BatchFrame f;
  batch_frame(b, opt, f);
  alignas(64) Lanes Fn_e;
  batch_normal_force(f, b.Einf, Fn_e);

  if (increment) {
    const bool objective = opt.rotation_mode == ROTATION_OBJECTIVE;
    alignas(64) BatchRotation rot;
    if (objective) batch_rotation(b, f, dt, rot);
    batch_rotate_arm(b, f, opt, rot, dt, b.Ft, b.Mt, b.Mn);
    batch_rotate_arm(b, f, opt, rot, dt, b.Ft_m, b.Mt_m, b.Mn_m);
    alignas(64) Lanes step;
    for (int k = 0; k < BATCH_SIZE; k++) step[k] = dt;
    batch_increment(f, b.Einf, b.Ginf, step, objective, b.Ft, b.Mt, b.Mn);
    batch_maxwell_step(b, f, objective, dt);
    batch_advance(b);
  }

  // total loads of the two arms
  alignas(64) Lanes Fn;
  alignas(64) Lanes3 Ft, Mt, Mn;
  for (int k = 0; k < BATCH_SIZE; k++) Fn[k] = Fn_e[k] + b.Fn_m[k];
  for (int a = 0; a < 3; a++)
    for (int k = 0; k < BATCH_SIZE; k++) {
      Ft[a][k] = b.Ft[a][k] + b.Ft_m[a][k];
      Mt[a][k] = b.Mt[a][k] + b.Mt_m[a][k];
      Mn[a][k] = b.Mn[a][k] + b.Mn_m[a][k];
    }

  const bool report = (want & WANT_STRESS) != 0, test = increment && opt.breakable;
  if (report || test) batch_stresses(b, f, Fn, Ft, Mt, Mn, report, test);
  if (want & WANT_ENERGY) {
    alignas(64) Lanes e_maxwell;
    batch_arm_energy(b, f, b.Einf, b.Ginf, NULL, b.Ft, b.Mt, b.Mn, b.energy);
    batch_arm_energy(b, f, b.E1, b.G1, b.Fn_m, b.Ft_m, b.Mt_m, b.Mn_m, e_maxwell);
    for (int k = 0; k < BATCH_SIZE; k++) b.energy[k] += e_maxwell[k];
  }

  alignas(64) Lanes3 Fd, Md;
  batch_damping(b, f, opt, Fd, Md);
  batch_forces(b, f, Fn, Ft, Mt, Mn, Fd, Md);
}

} // namespace BPM

#endif
