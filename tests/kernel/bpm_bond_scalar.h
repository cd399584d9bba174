/* ----------------------------------------------------------------------
   liggghts-bpm: the scalar one-bond update of musen/elastic (test side)

   One bond's state update from the two particles' kinematics, following
   the seed paper eqs. (1)-(5), written bond by bond. No bond style calls
   it: the production kernel is the batch of src_plugin/bpm_bond_batch.h
   (same equations and operation order), and this is its test oracle
   (tests/kernel/test_bond_kernel.cpp) and bench/kernel_bench.cpp's subject.

   Sign conventions: i is the bond's first atom, d = x_i - x_j, n = d/|d|.
   Forces/torques returned are the ones acting on i (force on j = -force_i).
------------------------------------------------------------------------- */

#ifndef BPM_TEST_BOND_SCALAR_H
#define BPM_TEST_BOND_SCALAR_H

#include <cmath>

#include "bpm_bond_kernel.h"

namespace BPM {

// The two particles' state; x, v, omega point at 3-vectors.
struct ParticleState {
  const double *x, *v, *omega;
  double radius, mass;
};

// what update_bond returns besides the history
struct BondResult {
  double force[3];     // on i: F_n + F_t (+ damping)
  double torque_i[3];  // M_n + M_t - (d/2) x F_t
  double torque_j[3];  // -(M_n + M_t) - (d/2) x F_t
  double normal_force; // signed |F_n|: > 0 in tension
  double sigma, tau;   // breakage stresses
  double strain;       // L/L0
  double energy;       // elastic energy stored in the bond
  bool broke;          // broke in this update
};

// ---------------------------------------------------------------------
// small vector helper

// remove the component of a along unit vector n
inline void project_out(double *a, const double *n)
{
  const double an = dot3(a, n);
  a[0] -= an*n[0]; a[1] -= an*n[1]; a[2] -= an*n[2];
}

// ---------------------------------------------------------------------
// rotation of stored vectors with the bond (the transformation matrix T)

// rotation objective: X <- R_spin(n, phi) R_align(n_prev -> n) X,
// with the Rodrigues form R X = X cos + c x X + (c.X) c/(1+cos), c = n_prev x n.
// Built once per bond, applied to F_t, M_t and M_n.
struct ObjectiveRotation {
  double c[3], cosa, f_align; // alignment: c = n_prev x n, f = 1/(1+cos)
  double n[3], cs, sn;        // spin about n by phi: cos phi, sin phi
  bool align, spin;
};

inline ObjectiveRotation objective_rotation(const double *n_prev, const double *n,
                                            double spin_angle)
{
  ObjectiveRotation R;
  cross3(n_prev, n, R.c);
  R.cosa = dot3(n_prev, n);
  R.align = R.cosa > FLIPPED_BOND_COS;   // a flipped bond (cos = -1) has no unique rotation
  R.f_align = R.align ? 1.0/(1.0 + R.cosa) : 0.0;
  for (int k = 0; k < 3; k++) R.n[k] = n[k];
  R.spin = spin_angle != 0.0;
  R.cs = R.spin ? std::cos(spin_angle) : 1.0;
  R.sn = R.spin ? std::sin(spin_angle) : 0.0;
  return R;
}

inline void apply_rotation(const ObjectiveRotation &R, double *X)
{
  if (R.align) {
    double cx[3];
    cross3(R.c, X, cx);
    const double f = dot3(R.c, X)*R.f_align;
    for (int k = 0; k < 3; k++) X[k] = X[k]*R.cosa + cx[k] + f*R.c[k];
  }
  if (R.spin) {
    double nx[3];
    cross3(R.n, X, nx);
    const double nX = dot3(R.n, X)*(1.0 - R.cs);
    for (int k = 0; k < 3; k++) X[k] = X[k]*R.cs + nx[k]*R.sn + R.n[k]*nX;
  }
}

// ---------------------------------------------------------------------
// Elastic energy stored in a bond: normal + shear + bending + torsion.
inline double bond_energy(double kn_stretch2, const double *h,
                          const BondType &t, const BondSection &s, double L0)
{
  const double kt = t.G*s.A/L0, kb = t.E*s.I/L0, ktor = t.G*s.J/L0;
  return 0.5*kn_stretch2
    + 0.5*dot3(h + H_FT, h + H_FT)/kt
    + 0.5*dot3(h + H_MT, h + H_MT)/kb
    + 0.5*dot3(h + H_MN, h + H_MN)/ktor;
}

/* ---------------------------------------------------------------------
   One bond's update.
   increment = true:  rotate the stored F_t, M_t, M_n with the bond and add
                      this step's increments (seed eq. 4), then test breakage.
   increment = false: forces from the stored history as it is (setup calls,
                      reports); history is not changed.
   Returns false when the bond is (or just became) broken: result forces 0.
------------------------------------------------------------------------ */

inline bool update_bond(const BondType &t, const BondOptions &opt,
                        const ParticleState &pi, const ParticleState &pj,
                        const double *d, double dt, bool increment,
                        double *h, BondResult &r, unsigned want = WANT_ALL)
{
  for (int k = 0; k < 3; k++) r.force[k] = r.torque_i[k] = r.torque_j[k] = 0.0;
  r.normal_force = r.sigma = r.tau = r.energy = 0.0;
  r.strain = 1.0;
  r.broke = false;
  if (history_broken(h)) return false;

  const double Lc = norm3(d);
  const double inv_Lc = 1.0/Lc;
  const double n[3] = {d[0]*inv_Lc, d[1]*inv_Lc, d[2]*inv_Lc};
  const BondSection s = bond_section(t.diameter, pi.radius, pj.radius);
  const double L0 = h[H_L0], inv_L0 = 1.0/L0;
  const double L = bond_length(opt.length_mode, Lc, pi.radius, pj.radius, s.R);
  const double strain = (L - L0)*inv_L0;
  r.strain = L*inv_L0;

  // eq. (1): total normal force, k_n = E_b/L0
  const double Fn_mag = -t.E*s.A*strain;   // along n, on i
  double *Ft = h + H_FT, *Mt = h + H_MT, *Mn = h + H_MN, *dprev = h + H_DPREV;

  // relative velocity at the bond midpoint and relative spin
  double wsum[3], wsum_x_half_d[3], vrel[3], wrel[3];
  for (int k = 0; k < 3; k++) wsum[k] = pi.omega[k] + pj.omega[k];
  const double half_d[3] = {0.5*d[0], 0.5*d[1], 0.5*d[2]};
  cross3(wsum, half_d, wsum_x_half_d);
  for (int k = 0; k < 3; k++) {
    vrel[k] = pi.v[k] - pj.v[k] - wsum_x_half_d[k];
    wrel[k] = pi.omega[k] - pj.omega[k];
  }
  const double vn = dot3(vrel, n), wn = dot3(wrel, n);
  double vt[3], wt[3], wnv[3];
  for (int k = 0; k < 3; k++) {
    vt[k] = vrel[k] - vn*n[k];
    wnv[k] = wn*n[k];
    wt[k] = wrel[k] - wnv[k];
  }

  if (increment) {
    // rotate the stored vectors with the bond (matrix T)
    if (opt.rotation_mode == ROTATION_OBJECTIVE) {
      const double inv_Lp = 1.0/norm3(dprev);
      const double np[3] = {dprev[0]*inv_Lp, dprev[1]*inv_Lp, dprev[2]*inv_Lp};
      const ObjectiveRotation R = objective_rotation(np, n, dot3(wsum, n)*0.5*dt);
      apply_rotation(R, Ft);
      apply_rotation(R, Mt);
      apply_rotation(R, Mn);
    } else {
      double tvec[3], Phi[3];
      cross3(dprev, d, tvec);
      const double phi = dot3(n, wsum)*0.5*dt;
      for (int k = 0; k < 3; k++) Phi[k] = n[k]*phi;
      rotate_musen(Ft, tvec, Phi);
      rotate_musen(Mt, tvec, Phi);
      rotate_musen(Mn, tvec, Phi);
    }
    // eq. (4): incremental tangential force, bending and torsion moments
    const double ct = dt*t.G*inv_L0*s.A, cb = dt*t.E*inv_L0*s.I, ctor = dt*t.G*inv_L0*s.J;
    for (int k = 0; k < 3; k++) {
      Ft[k] -= vt[k]*ct;
      Mt[k] -= wt[k]*cb;
      Mn[k] -= wnv[k]*ctor;
    }
    if (opt.rotation_mode == ROTATION_OBJECTIVE) {
      project_out(Ft, n);
      project_out(Mt, n);
      const double mn = dot3(Mn, n);
      for (int k = 0; k < 3; k++) Mn[k] = mn*n[k];
    }
    dprev[0] = d[0]; dprev[1] = d[1]; dprev[2] = d[2];
  }

  // eq. (5): breakage stresses (never include damping)
  r.normal_force = -Fn_mag;  // > 0 in tension
  if ((want & WANT_STRESS) || opt.breakable) {
    const double Ft_abs = norm3(Ft), Mt_abs = norm3(Mt), Mn_abs = norm3(Mn);
    const double sign = (L < L0) ? -1.0 : 1.0;
    r.sigma = sign*std::fabs(Fn_mag)/s.A + Mt_abs*s.R/s.I;
    r.tau = Ft_abs/s.A + Mn_abs*s.R/s.J;
    if (increment && opt.breakable &&
        (r.sigma >= t.sigma_n || r.tau >= t.sigma_t)) {
      h[H_BROKEN] = 1.0;
      r.broke = true;
      return false;
    }
  }

  const double kn = t.E*s.A/L0;
  if (want & WANT_ENERGY) r.energy = bond_energy(kn*(L - L0)*(L - L0), h, t, s, L0);

  // optional viscous damping, BETA x critical damping 2 sqrt(k m_red) per mode
  double Fd[3] = {0.0, 0.0, 0.0}, Md[3] = {0.0, 0.0, 0.0};
  if (opt.damping > 0.0) {
    const double m_red = pi.mass*pj.mass/(pi.mass + pj.mass);
    const double Ii = SPHERE_INERTIA*pi.mass*pi.radius*pi.radius;
    const double Ij = SPHERE_INERTIA*pj.mass*pj.radius*pj.radius;
    const double I_red = Ii*Ij/(Ii + Ij);
    const double cn = 2.0*opt.damping*std::sqrt(kn*m_red);
    const double ctan = 2.0*opt.damping*std::sqrt(t.G*s.A/L0*m_red);
    const double cbend = 2.0*opt.damping*std::sqrt(t.E*s.I/L0*I_red);
    const double ctors = 2.0*opt.damping*std::sqrt(t.G*s.J/L0*I_red);
    for (int k = 0; k < 3; k++) {
      Fd[k] = -cn*vn*n[k] - ctan*vt[k];
      Md[k] = -cbend*wt[k] - ctors*wnv[k];
    }
  }

  // forces on i (on j: the negative); F_t acts at the bond midpoint, -d/2 from x_i
  // (the normal part of the damping force is parallel to d: no lever)
  double Fsum[3], lever[3];
  for (int k = 0; k < 3; k++) {
    Fsum[k] = Ft[k] + Fd[k];
    r.force[k] = Fn_mag*n[k] + Fsum[k];
  }
  cross3(half_d, Fsum, lever);
  for (int k = 0; k < 3; k++) {
    const double M = Mn[k] + Mt[k] + Md[k];
    r.torque_i[k] = M - lever[k];
    r.torque_j[k] = -M - lever[k];
  }
  return true;
}

} // namespace BPM

#endif
