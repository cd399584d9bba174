/* ----------------------------------------------------------------------
   liggghts-bpm: MUSEN-style elastic solid-bond kernel (no LIGGGHTS needed)

   What every bond law's kernel shares, following the seed paper eqs.
   (1)-(5): the per-bond history layout, the material and section records,
   the bond length, history start-up and rotation musen. Everything here is
   pure and header-only so it is unit-tested without LIGGGHTS and compiled
   inline into the bond loop (bpm_bond_batch.h); the scalar one-bond update
   that the batch is tested against is tests/kernel/bpm_bond_scalar.h.

   Sign conventions: i is the bond's first atom, d = x_i - x_j, n = d/|d|.
   Forces/torques are the ones acting on i (force on j = -force_i).
------------------------------------------------------------------------- */

#ifndef LMP_BPM_BOND_KERNEL_H
#define LMP_BPM_BOND_KERNEL_H

#include <cmath>

namespace BPM {

enum LengthMode { LENGTH_SURFACE = 0, LENGTH_CENTER = 1 };
enum RotationMode { ROTATION_OBJECTIVE = 0, ROTATION_MUSEN = 1 };

// Per-bond history, 14 doubles, stored per owning atom and bond slot.
enum HistoryIndex {
  H_L0 = 0,      // initial bond length (<= 0: not yet initialised)
  H_FT = 1,      // tangential force F_t (3)
  H_MT = 4,      // bending moment M_t (3)
  H_MN = 7,      // torsion moment M_n (3)
  H_DPREV = 10,  // bond vector d at the last update (3)
  H_BROKEN = 13, // 1.0 once broken
  HISTORY_SIZE = 14
};

static const double BPM_PI = 3.14159265358979323846;

// matrix T, rotation objective: the alignment n_prev -> n (Rodrigues, 1/(1+cos)) is skipped at cos <= this (flipped bond)
static const double FLIPPED_BOND_COS = -0.999999;
// damping's reduced moment of inertia: a solid sphere's I = (2/5) m r^2
static const double SPHERE_INERTIA = 0.4;

// what a bond kernel reports besides the forces (the bond loop asks only for
// what it needs: stresses to test breakage, energy when it is tallied)
enum { WANT_STRESS = 1, WANT_ENERGY = 2, WANT_ALL = 3 };

// Per-type material constants, precomputed once by the bond style.
struct BondType {
  double E;        // Young's modulus of the bond material
  double nu;       // Poisson ratio
  double G;        // shear modulus E/(2(1+nu))
  double sigma_n;  // normal (tensile/compressive) strength
  double sigma_t;  // shear strength
  double diameter; // nominal bond diameter D_b
};

struct BondOptions {
  int length_mode;    // LengthMode
  int rotation_mode;  // RotationMode
  bool breakable;
  double damping;     // BETA, fraction of critical damping, 0 = off
};

// Cross-section of a bond: D = min(D_b, 2 r_i, 2 r_j).
struct BondSection {
  double R, A, I, J;
};

// ---------------------------------------------------------------------
// small vector helpers

inline double dot3(const double *a, const double *b)
{ return a[0]*b[0] + a[1]*b[1] + a[2]*b[2]; }

inline void cross3(const double *a, const double *b, double *c)
{
  c[0] = a[1]*b[2] - a[2]*b[1];
  c[1] = a[2]*b[0] - a[0]*b[2];
  c[2] = a[0]*b[1] - a[1]*b[0];
}

inline double norm3(const double *a) { return std::sqrt(dot3(a, a)); }

// ---------------------------------------------------------------------
// geometry

inline BondSection bond_section(double nominal_diameter, double ri, double rj)
{
  double D = nominal_diameter;
  if (2.0*ri < D) D = 2.0*ri;
  if (2.0*rj < D) D = 2.0*rj;
  BondSection s;
  s.R = 0.5*D;
  s.A = BPM_PI*s.R*s.R;
  s.I = 0.25*BPM_PI*s.R*s.R*s.R*s.R;
  s.J = 2.0*s.I;
  return s;
}

// Seed eq. (3): surface length L = L_c - sqrt(r_i^2 - R_b^2) - sqrt(r_j^2 - R_b^2)
inline double bond_length(int length_mode, double center_distance,
                          double ri, double rj, double Rb)
{
  if (length_mode == LENGTH_CENTER) return center_distance;
  // (r - R)(r + R), not r^2 - R^2: exactly 0 when the bond is as wide as the
  // particle, even where the compiler fuses r*r - R*R into an FMA
  const double ci = (ri - Rb)*(ri + Rb), cj = (rj - Rb)*(rj + Rb);
  return center_distance - std::sqrt(ci > 0.0 ? ci : 0.0)
                         - std::sqrt(cj > 0.0 ? cj : 0.0);
}

inline bool history_initialised(const double *h) { return h[H_L0] > 0.0; }
inline bool history_broken(const double *h) { return h[H_BROKEN] != 0.0; }

// Start a bond at the current configuration: L0 = L, no stored loads.
// Returns L0 (the caller rejects L0 <= 0).
inline double init_history(double *h, int length_mode, const double *d,
                           double ri, double rj, const BondType &t)
{
  const BondSection s = bond_section(t.diameter, ri, rj);
  const double L0 = bond_length(length_mode, norm3(d), ri, rj, s.R);
  for (int k = 0; k < HISTORY_SIZE; k++) h[k] = 0.0;
  h[H_L0] = L0;
  h[H_DPREV+0] = d[0]; h[H_DPREV+1] = d[1]; h[H_DPREV+2] = d[2];
  return L0;
}

// ---------------------------------------------------------------------
// rotation of stored vectors with the bond (the transformation matrix T)

// rotation musen: MUSEN 1.74's arithmetic, X <- (I + [t]x)(I - [Phi]x) X,
// t = d_prev x d (not normalised), Phi = n (n.(w_i+w_j)) dt/2.
inline void rotate_musen(double *X, const double *t, const double *Phi)
{
  double px[3], y[3], ty[3];
  cross3(Phi, X, px);
  for (int k = 0; k < 3; k++) y[k] = X[k] - px[k];
  cross3(t, y, ty);
  for (int k = 0; k < 3; k++) X[k] = y[k] + ty[k];
}

} // namespace BPM

#endif
