/* ----------------------------------------------------------------------
   liggghts-bpm: the contact law of fix bend/roller (no LIGGGHTS needed)

   A sphere (radius r) against a rigid cylinder (radius R_roll):
   overlap delta = r + R_roll - |d|, d the vector from the roller axis to
   the particle center normal to the axis, n = d/|d|.
     Hertz:    F_n = 4/3 E* sqrt(R_e delta) delta,  R_e = sqrt(r R'),
               R' = r R_roll/(r + R_roll) (geometric mean of the two
               principal radii of the sphere-cylinder contact),
               1/E* = (1 - nu_p^2)/E_p + (1 - nu_r^2)/E_r
     damping:  - BETA 2 sqrt(k_n m) v_n, k_n = 2 E* sqrt(R_e delta), F_n >= 0
     friction: tangential spring s (kept in the tangent plane at its
               length, incremented by v_t dt), F_t = -k_t s,
               k_t = 8 G* sqrt(R_e delta), 1/G* = (2 - nu_p)/G_p + (2 - nu_r)/G_r,
               capped at mu F_n (Coulomb; the spring is reset to the cap)
   The force acts on the particle at its contact point, -(r - delta/2) n
   from its center.
------------------------------------------------------------------------- */

#ifndef LMP_BPM_ROLLER_CONTACT_H
#define LMP_BPM_ROLLER_CONTACT_H

#include <cmath>

namespace BPM {

struct RollerContactLaw {
  double roller_radius;
  double E_r, nu_r;     // roller material
  double mu, beta;      // friction coefficient, damping (fraction of critical)
};

struct RollerContactResult {
  double F[3];          // force on the particle
  double T[3];          // torque on the particle about its center
  bool touching;
};

// the contact of one particle; d = axis -> particle center (normal to the
// axis), v_rel = particle velocity - roller velocity, omega may be NULL.
// shear (3) is the particle's tangential spring, updated with `increment`.
inline RollerContactResult roller_contact(const RollerContactLaw &law, const double *d,
                                          double r, double E_p, double nu_p, double mass,
                                          const double *v_rel, const double *omega,
                                          double dt, bool increment, double *s)
{
  RollerContactResult out;
  for (int k = 0; k < 3; k++) out.F[k] = out.T[k] = 0.0;
  out.touching = false;
  const double dist = std::sqrt(d[0]*d[0] + d[1]*d[1] + d[2]*d[2]);
  const double delta = r + law.roller_radius - dist;
  if (delta <= 0.0) {
    s[0] = s[1] = s[2] = 0.0;
    return out;
  }
  out.touching = true;
  const double n[3] = {d[0]/dist, d[1]/dist, d[2]/dist};   // axis -> particle

  const double Estar = 1.0/((1.0 - nu_p*nu_p)/E_p + (1.0 - law.nu_r*law.nu_r)/law.E_r);
  const double Rpp = r*law.roller_radius/(r + law.roller_radius);
  const double Re = std::sqrt(r*Rpp);
  const double sqrtRd = std::sqrt(Re*delta);
  const double Fn_el = 4.0/3.0*Estar*sqrtRd*delta;
  const double cri = r - 0.5*delta;         // center -> contact point

  // velocity of the particle's contact point relative to the roller
  double vc[3] = {v_rel[0], v_rel[1], v_rel[2]};
  if (omega) {
    // omega x (-cri n)
    vc[0] -= cri*(omega[1]*n[2] - omega[2]*n[1]);
    vc[1] -= cri*(omega[2]*n[0] - omega[0]*n[2]);
    vc[2] -= cri*(omega[0]*n[1] - omega[1]*n[0]);
  }
  const double vn = vc[0]*n[0] + vc[1]*n[1] + vc[2]*n[2];

  double Fn = Fn_el;
  if (law.beta > 0.0) {
    const double kn = 2.0*Estar*sqrtRd;
    Fn -= law.beta*2.0*std::sqrt(kn*mass)*vn;
    if (Fn < 0.0) Fn = 0.0;
  }
  for (int k = 0; k < 3; k++) out.F[k] = Fn*n[k];

  if (law.mu > 0.0) {
    if (increment) {
      // keep the spring in the tangent plane, then add v_t dt
      const double sn = s[0]*n[0] + s[1]*n[1] + s[2]*n[2];
      const double old2 = s[0]*s[0] + s[1]*s[1] + s[2]*s[2];
      for (int k = 0; k < 3; k++) s[k] -= sn*n[k];
      const double new2 = s[0]*s[0] + s[1]*s[1] + s[2]*s[2];
      if (new2 > 0.0) {
        const double scale = std::sqrt(old2/new2);
        for (int k = 0; k < 3; k++) s[k] *= scale;
      }
      for (int k = 0; k < 3; k++) s[k] += (vc[k] - vn*n[k])*dt;
    }
    const double G_r = law.E_r/(2.0*(1.0 + law.nu_r));
    const double Gp = E_p/(2.0*(1.0 + nu_p));
    const double Gstar = 1.0/((2.0 - nu_p)/Gp + (2.0 - law.nu_r)/G_r);
    const double kt = 8.0*Gstar*sqrtRd;
    double Ft[3] = {-kt*s[0], -kt*s[1], -kt*s[2]};
    const double Ftmag = std::sqrt(Ft[0]*Ft[0] + Ft[1]*Ft[1] + Ft[2]*Ft[2]);
    const double cap = law.mu*Fn;
    if (Ftmag > cap) {
      const double scale = cap/Ftmag;
      for (int k = 0; k < 3; k++) {
        Ft[k] *= scale;
        s[k] = -Ft[k]/kt;
      }
    }
    for (int k = 0; k < 3; k++) out.F[k] += Ft[k];
    // torque of the tangential force about the center: (-cri n) x Ft
    out.T[0] = -cri*(n[1]*Ft[2] - n[2]*Ft[1]);
    out.T[1] = -cri*(n[2]*Ft[0] - n[0]*Ft[2]);
    out.T[2] = -cri*(n[0]*Ft[1] - n[1]*Ft[0]);
  } else {
    s[0] = s[1] = s[2] = 0.0;
  }
  return out;
}

} // namespace BPM

#endif
