/* ----------------------------------------------------------------------
   Unit tests of the one-bond kernel (src_plugin/bpm_bond_kernel.h and the
   scalar update_bond of tests/kernel/bpm_bond_scalar.h; MUSEN
   ModelSBElastic, seed paper eqs. 1-5).

   Every expected value is derived by hand from the model's formulas
   (written out next to each check), never copied from the kernel's output.
   Scales are realistic: r ~ 15 um, E = 6 GPa, D_b = 20 um, dt = 1 ns.
   Conventions: i is the first particle, d = x_i - x_j, n = d/|d|;
   the kernel returns the force on i (force on j = -force).
------------------------------------------------------------------------- */

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "bpm_bond_kernel.h"
#include "bpm_bond_batch.h"
#include "bpm_bond_scalar.h"

using namespace BPM;

namespace {

const double PI = 3.14159265358979323846;
const double E_MOD = 6.0e9;                    // Pa
const double NU = 0.3;
const double G_MOD = E_MOD/(2.0*(1.0 + NU));   // shear modulus
const double DB = 20.0e-6;                     // nominal bond diameter
const double RHO = 2500.0;                     // particle density
const double DT = 1.0e-9;
const double STRONG = 1.0e300;                 // "unbreakable" strength

// ---- hand-written vector helpers (independent of the kernel's) -------
void set3(double *a, double x, double y, double z) { a[0] = x; a[1] = y; a[2] = z; }
void copy3(const double *a, double *b) { b[0] = a[0]; b[1] = a[1]; b[2] = a[2]; }
double vdot(const double *a, const double *b) { return a[0]*b[0] + a[1]*b[1] + a[2]*b[2]; }
double vnorm(const double *a) { return std::sqrt(vdot(a, a)); }
void vcross(const double *a, const double *b, double *c)
{
  const double c0 = a[1]*b[2] - a[2]*b[1];
  const double c1 = a[2]*b[0] - a[0]*b[2];
  const double c2 = a[0]*b[1] - a[1]*b[0];
  c[0] = c0; c[1] = c1; c[2] = c2;
}
void normalize(double *a) { const double l = vnorm(a); a[0] /= l; a[1] /= l; a[2] /= l; }
// rotation of X about unit axis k by angle a (Rodrigues), written into Y
void rodrigues(const double *k, double a, const double *X, double *Y)
{
  double kx[3];
  vcross(k, X, kx);
  const double kX = vdot(k, X), c = std::cos(a), s = std::sin(a);
  for (int m = 0; m < 3; m++) Y[m] = X[m]*c + kx[m]*s + k[m]*kX*(1.0 - c);
}
double vdist(const double *a, const double *b)
{
  const double e[3] = {a[0]-b[0], a[1]-b[1], a[2]-b[2]};
  return vnorm(e);
}

// ---- hand-written section formulas (for checking, not from the kernel) --
double sec_R(double Db, double ri, double rj) { return 0.5*std::min(Db, std::min(2*ri, 2*rj)); }
double sec_A(double R) { return PI*R*R; }
double sec_I(double R) { return PI*R*R*R*R/4.0; }
double sec_J(double R) { return PI*R*R*R*R/2.0; }

#define EXPECT_REL(got, expected, rel)                                       \
  do {                                                                       \
    const double e_ = (expected);                                            \
    EXPECT_NEAR((got), e_, (rel)*std::fabs(e_)) << "relative tol " << (rel); \
  } while (0)

// vector comparison with an absolute tolerance
#define EXPECT_VEC_NEAR(got, expected, tol)                                  \
  do {                                                                       \
    for (int c_ = 0; c_ < 3; c_++)                                           \
      EXPECT_NEAR((got)[c_], (expected)[c_], (tol)) << "component " << c_;   \
  } while (0)

#define EXPECT_VEC_ZERO(got)                                                 \
  do {                                                                       \
    for (int c_ = 0; c_ < 3; c_++) EXPECT_EQ((got)[c_], 0.0) << "component " << c_; \
  } while (0)

BondType make_type(double sigma_n = STRONG, double sigma_t = STRONG,
                   double D = DB, double E = E_MOD, double nu = NU)
{
  BondType t;
  t.E = E; t.nu = nu; t.G = E/(2.0*(1.0 + nu));
  t.sigma_n = sigma_n; t.sigma_t = sigma_t; t.diameter = D;
  return t;
}

BondOptions make_opt(int length_mode, int rotation_mode = ROTATION_OBJECTIVE,
                     bool breakable = false, double damping = 0.0)
{
  BondOptions o;
  o.length_mode = length_mode; o.rotation_mode = rotation_mode;
  o.breakable = breakable; o.damping = damping;
  return o;
}

struct Particle {
  double x[3], v[3], w[3];
  double r, m;
  explicit Particle(double radius) : r(radius), m(RHO*4.0/3.0*PI*radius*radius*radius)
  { set3(x, 0, 0, 0); set3(v, 0, 0, 0); set3(w, 0, 0, 0); }
  ParticleState state() const
  { ParticleState s; s.x = x; s.v = v; s.omega = w; s.radius = r; s.mass = m; return s; }
};

struct Bond {
  BondType t;
  BondOptions o;
  double h[HISTORY_SIZE];
  Bond(const BondType &tt, const BondOptions &oo) : t(tt), o(oo)
  { for (int k = 0; k < HISTORY_SIZE; k++) h[k] = -12345.0; }
  double init(const Particle &a, const Particle &b)
  {
    const double d[3] = {a.x[0]-b.x[0], a.x[1]-b.x[1], a.x[2]-b.x[2]};
    return init_history(h, o.length_mode, d, a.r, b.r, t);
  }
  // the scalar kernel (the test oracle); every update of a live bond, with
  // or without increment, in both rotation modes, is also run through the
  // batched production kernel of the bond loop, which must agree
  bool update(const Particle &a, const Particle &b, double dt, bool inc, BondResult &r)
  {
    const double d[3] = {a.x[0]-b.x[0], a.x[1]-b.x[1], a.x[2]-b.x[2]};
    const bool batch_applies = history_initialised(h) && !history_broken(h);
    double hb[HISTORY_SIZE];
    for (int k = 0; k < HISTORY_SIZE; k++) hb[k] = h[k];
    const bool ok = update_bond(t, o, a.state(), b.state(), d, dt, inc, h, r);
    if (batch_applies) check_batch_agrees(a, b, d, dt, inc, hb, ok, r);
    return ok;
  }
  void check_batch_agrees(const Particle &a, const Particle &b, const double *d, double dt,
                          bool inc, double *hb, bool ok, const BondResult &r);
  double *Ft() { return h + H_FT; }
  double *Mt() { return h + H_MT; }
  double *Mn() { return h + H_MN; }
};

// bond in column `col` of a batch whose other columns hold an unrelated bond
void run_in_batch(const BondType &t, const BondOptions &o, const Particle &a, const Particle &b,
                  const double *d, double dt, double *h, int col, int nfill, BondBatch &B,
                  bool inc = true)
{
  B.n = nfill;
  for (int k = 0; k < nfill; k++) {
    for (int m = 0; m < 3; m++) {
      B.d[m][k] = k == col ? d[m] : (m == 0 ? 2.5e-5 : 1e-7*m);
      B.dv[m][k] = k == col ? a.v[m] - b.v[m] : 1e-3*(m + 1);
      B.wi[m][k] = k == col ? a.w[m] : 10.0*m;
      B.wj[m][k] = k == col ? b.w[m] : -3.0*m;
    }
    double hk[HISTORY_SIZE];
    const double dk[3] = {2.5e-5, 0.0, 0.0};
    init_history(hk, o.length_mode, dk, 10e-6, 12e-6, t);
    B.load(k, t, k == col ? a.r : 10e-6, k == col ? b.r : 12e-6, k == col ? h : hk);
    B.mi[k] = k == col ? a.m : 1e-11; B.mj[k] = k == col ? b.m : 2e-11;
  }
  update_batch(B, o, dt, WANT_ALL, inc);
  B.store(col, h);
}

// |got - want| within 1e-10 of the vector's size, or of a floor of ~30 ulps of
// the bond length in force (moment) units
void expect_vec_agree(const double *got, const double *want, double floor, const char *what)
{
  const double scale = 1e-10*(std::sqrt(vdot(got, got)) + std::sqrt(vdot(want, want))) + floor;
  for (int c = 0; c < 3; c++) EXPECT_NEAR(got[c], want[c], scale) << what << " component " << c;
}

// forces, torques and energy of batch column `col` against the scalar result
void expect_outputs_agree(const BondBatch &B, int col, const BondResult &r,
                          double Ffloor, double Mfloor)
{
  const double F[3] = {B.F[0][col], B.F[1][col], B.F[2][col]};
  const double Ti[3] = {B.Ti[0][col], B.Ti[1][col], B.Ti[2][col]};
  const double Tj[3] = {B.Tj[0][col], B.Tj[1][col], B.Tj[2][col]};
  expect_vec_agree(F, r.force, Ffloor, "force");
  expect_vec_agree(Ti, r.torque_i, Mfloor, "torque_i");
  expect_vec_agree(Tj, r.torque_j, Mfloor, "torque_j");
  EXPECT_NEAR(B.energy[col], r.energy, 1e-10*std::fabs(r.energy) + 1e-300);
}

void Bond::check_batch_agrees(const Particle &a, const Particle &b, const double *d, double dt,
                              bool inc, double *hb, bool ok, const BondResult &r)
{
  static int call = 0;
  const int col = call % BATCH_SIZE, nfill = 1 + (call*7) % BATCH_SIZE > col ?
                  1 + (call*7) % BATCH_SIZE : col + 1;
  call++;
  BondBatch B;
  run_in_batch(t, o, a, b, d, dt, hb, col, nfill, B, inc);
  const BondSection s = bond_section(t.diameter, a.r, b.r);
  const double Ffloor = 1e-14*t.E*s.A, Mfloor = Ffloor*s.R;
  EXPECT_EQ(B.broke[col] != 0, !ok) << "breakage decision";
  EXPECT_EQ(history_broken(hb), history_broken(h));
  expect_vec_agree(hb + H_FT, h + H_FT, Ffloor, "history F_t");
  expect_vec_agree(hb + H_MT, h + H_MT, Mfloor, "history M_t");
  expect_vec_agree(hb + H_MN, h + H_MN, Mfloor, "history M_n");
  for (int m = 0; m < 3; m++) EXPECT_EQ(hb[H_DPREV+m], h[H_DPREV+m]);
  EXPECT_EQ(hb[H_L0], h[H_L0]);
  if (ok) expect_outputs_agree(B, col, r, Ffloor, Mfloor);
  if (ok) {   // the reported quantities (computes, single())
    EXPECT_NEAR(B.sigma[col], r.sigma, 1e-10*std::fabs(r.sigma) + 1e-14*t.E);
    EXPECT_NEAR(B.tau[col], r.tau, 1e-10*std::fabs(r.tau) + 1e-14*t.E);
    EXPECT_NEAR(B.normal_force[col], r.normal_force, 1e-10*std::fabs(r.normal_force) + Ffloor);
    EXPECT_NEAR(B.stretch[col], r.strain, 1e-14);
    // |F_t|, |M_n|, |M_t| (compute bond/musen/local): norms of the oracle's stored loads
    const double Ft_abs = std::sqrt(vdot(h + H_FT, h + H_FT));
    const double Mn_abs = std::sqrt(vdot(h + H_MN, h + H_MN));
    const double Mt_abs = std::sqrt(vdot(h + H_MT, h + H_MT));
    EXPECT_NEAR(B.Ft_abs[col], Ft_abs, 1e-10*Ft_abs + Ffloor) << "|F_t|";
    EXPECT_NEAR(B.Mn_abs[col], Mn_abs, 1e-10*Mn_abs + Mfloor) << "|M_n|";
    EXPECT_NEAR(B.Mt_abs[col], Mt_abs, 1e-10*Mt_abs + Mfloor) << "|M_t|";
  }
}

// pair along +x: j at the origin, i at (Lc, 0, 0): d = (Lc, 0, 0), n = +x
void place_along_x(Particle &pi, Particle &pj, double Lc)
{
  set3(pj.x, 0, 0, 0);
  set3(pi.x, Lc, 0, 0);
}

} // namespace

// =====================================================================
// 8. bond_section: D = min(D_b, 2 r_i, 2 r_j), A = pi R^2, I = pi R^4/4, J = 2I
// =====================================================================
TEST(BondSection, ClampsDiameterToSmallestParticle)
{
  struct Case { double Db, ri, rj, Dexp; };
  const Case cases[] = {
    {20e-6, 15e-6, 15e-6, 20e-6},   // D_b smallest
    {20e-6,  8e-6, 15e-6, 16e-6},   // 2 r_i smallest
    {20e-6, 15e-6,  7e-6, 14e-6},   // 2 r_j smallest
    {40e-6, 15e-6, 12e-6, 24e-6},   // D_b larger than both particles
  };
  for (const Case &c : cases) {
    const BondSection s = bond_section(c.Db, c.ri, c.rj);
    const double R = 0.5*c.Dexp;
    ASSERT_GT(R, 0.0);
    EXPECT_REL(s.R, R, 1e-15);
    EXPECT_REL(s.A, PI*R*R, 1e-14);
    EXPECT_REL(s.I, PI*R*R*R*R/4.0, 1e-14);
    EXPECT_REL(s.J, PI*R*R*R*R/2.0, 1e-14);
  }
  // literal numbers for the default case: R = 10 um
  const BondSection s = bond_section(20e-6, 15e-6, 15e-6);
  EXPECT_REL(s.A, 3.14159265358979323846e-10, 1e-14);
  EXPECT_REL(s.I, 7.85398163397448309616e-21, 1e-14);
  EXPECT_REL(s.J, 1.57079632679489661923e-20, 1e-14);
}

TEST(BondSection, SurfaceLengthUsesClampedRadius)
{
  // r_j = 8 um < D_b/2 = 10 um: R_b = 8 um, so sqrt(r_j^2 - R_b^2) = 0
  const double ri = 15e-6, rj = 8e-6, Lc = 22e-6;
  const double Rb = 8e-6;
  const double Lexp = Lc - std::sqrt(ri*ri - Rb*Rb) - 0.0;   // 22 - sqrt(161) um
  ASSERT_GT(Lexp, 0.0);
  const BondSection s = bond_section(DB, ri, rj);
  EXPECT_REL(bond_length(LENGTH_SURFACE, Lc, ri, rj, s.R), Lexp, 1e-13);
  EXPECT_REL(bond_length(LENGTH_CENTER, Lc, ri, rj, s.R), Lc, 1e-15);

  Particle pi(ri), pj(rj);
  place_along_x(pi, pj, Lc);
  Bond b(make_type(), make_opt(LENGTH_SURFACE));
  EXPECT_REL(b.init(pi, pj), Lexp, 1e-13);
  EXPECT_REL(b.h[H_L0], Lexp, 1e-13);
}

// =====================================================================
// init_history: L0 = L, everything else zero, d_prev = d
// =====================================================================
TEST(InitHistory, StartsUnloaded)
{
  Particle pi(15e-6), pj(15e-6);
  set3(pj.x, 1e-5, -2e-5, 3e-5);
  set3(pi.x, 1e-5 + 12e-6, -2e-5 + 16e-6, 3e-5);   // |d| = 20 um
  Bond b(make_type(), make_opt(LENGTH_CENTER));
  EXPECT_FALSE(history_initialised(b.h));
  const double L0 = b.init(pi, pj);
  EXPECT_REL(L0, 20e-6, 1e-14);
  EXPECT_TRUE(history_initialised(b.h));
  EXPECT_FALSE(history_broken(b.h));
  for (int k = H_FT; k < H_DPREV; k++) EXPECT_EQ(b.h[k], 0.0) << k;
  EXPECT_EQ(b.h[H_BROKEN], 0.0);
  EXPECT_NEAR(b.h[H_DPREV+0], 12e-6, 1e-20);
  EXPECT_NEAR(b.h[H_DPREV+1], 16e-6, 1e-20);
  EXPECT_EQ(b.h[H_DPREV+2], 0.0);

  // unloaded at init: no force, no torque, no energy, strain L/L0 = 1
  BondResult r;
  EXPECT_TRUE(b.update(pi, pj, DT, true, r));
  EXPECT_VEC_ZERO(r.force);
  EXPECT_VEC_ZERO(r.torque_i);
  EXPECT_VEC_ZERO(r.torque_j);
  EXPECT_EQ(r.energy, 0.0);
  EXPECT_EQ(r.strain, 1.0);
  EXPECT_FALSE(r.broke);
}

// =====================================================================
// 1. Pure stretch: F_n = -E A (L - L0)/L0 n on i; energy 1/2 k_n delta^2
// =====================================================================
TEST(PureStretch, CenterLengthAlongX)
{
  const double r0 = 15e-6, Lc0 = 30e-6, delta = 3e-7;
  const BondType t = make_type();
  const double R = sec_R(DB, r0, r0), A = sec_A(R);
  ASSERT_EQ(R, 10e-6);
  const double L0 = Lc0;                      // center mode: L0 = |d0|
  const double kn = E_MOD*A/L0;               // = 6e9 * pi e-10 / 3e-5 = 2e4 pi N/m
  EXPECT_REL(kn, 2.0e4*PI, 1e-14);

  for (int sgn = -1; sgn <= 1; sgn += 2) {     // tension (+) and compression (-)
    const double dl = sgn*delta;
    Particle pi(r0), pj(r0);
    place_along_x(pi, pj, Lc0);
    Bond b(t, make_opt(LENGTH_CENTER));
    EXPECT_EQ(b.init(pi, pj), L0);

    pi.x[0] = Lc0 + dl;                        // stretch by dl
    BondResult r;
    ASSERT_TRUE(b.update(pi, pj, DT, true, r));

    const double Fmag = kn*delta;              // |F_n| = 2e4 pi * 3e-7 N
    ASSERT_GT(Fmag, 0.0);
    // on i: -E A dl/L0 along n = +x  (tension pulls i back toward j at -x)
    const double Fexp[3] = {-kn*dl, 0.0, 0.0};
    EXPECT_VEC_NEAR(r.force, Fexp, 1e-12*Fmag);
    EXPECT_LT(sgn*r.force[0], 0.0);
    EXPECT_REL(r.normal_force, kn*dl, 1e-12);    // > 0 in tension, < 0 in compression
    EXPECT_REL(r.strain, (L0 + dl)/L0, 1e-14);   // strain reported as L/L0
    EXPECT_REL(r.energy, 0.5*kn*delta*delta, 1e-12);
    EXPECT_REL(r.sigma, sgn*E_MOD*delta/L0, 1e-12);  // sigma = s |F_n|/A
    EXPECT_EQ(r.tau, 0.0);
    EXPECT_VEC_ZERO(r.torque_i);
    EXPECT_VEC_ZERO(r.torque_j);
    for (int k = H_FT; k < H_DPREV; k++) EXPECT_EQ(b.h[k], 0.0);
  }
}

TEST(PureStretch, SurfaceLengthOblique)
{
  // r_i = 15 um, r_j = 12 um, D_b = 20 um -> D = 20 um, R_b = 10 um
  const double ri = 15e-6, rj = 12e-6, Lc0 = 26e-6, delta = 2e-7;
  const double R = 10e-6;
  ASSERT_EQ(sec_R(DB, ri, rj), R);
  const double A = sec_A(R);
  // seed eq. (3): L0 = Lc - sqrt(r_i^2 - R^2) - sqrt(r_j^2 - R^2)
  //                  = (26 - sqrt(125) - sqrt(44)) um = 8.18641053... um
  const double L0 = 26e-6 - std::sqrt(125.0)*1e-6 - std::sqrt(44.0)*1e-6;
  EXPECT_NEAR(L0, 8.18641053e-6, 1e-14);

  const double u[3] = {2.0/7.0, -3.0/7.0, 6.0/7.0};   // unit direction j -> i
  const double c0[3] = {-4e-5, 7e-5, 1e-5};
  Particle pi(ri), pj(rj);
  for (int k = 0; k < 3; k++) { pj.x[k] = c0[k]; pi.x[k] = c0[k] + Lc0*u[k]; }
  Bond b(make_type(), make_opt(LENGTH_SURFACE));
  EXPECT_REL(b.init(pi, pj), L0, 1e-12);
  EXPECT_REL(b.h[H_L0], L0, 1e-12);

  for (int k = 0; k < 3; k++) pi.x[k] = c0[k] + (Lc0 + delta)*u[k];
  BondResult r;
  ASSERT_TRUE(b.update(pi, pj, DT, true, r));
  // the surface offsets are constant, so L - L0 = delta
  const double kn = E_MOD*A/L0;
  const double Fmag = kn*delta;
  ASSERT_GT(Fmag, 0.0);
  const double Fexp[3] = {-Fmag*u[0], -Fmag*u[1], -Fmag*u[2]};
  EXPECT_VEC_NEAR(r.force, Fexp, 1e-11*Fmag);
  EXPECT_REL(r.normal_force, Fmag, 1e-11);
  EXPECT_REL(r.strain, (L0 + delta)/L0, 1e-12);
  EXPECT_REL(r.energy, 0.5*kn*delta*delta, 1e-11);
  EXPECT_REL(r.sigma, E_MOD*delta/L0, 1e-11);
  // in surface mode the stiffness is larger than in center mode (L0 < Lc0)
  EXPECT_GT(kn, E_MOD*A/Lc0*3.0);
}

// =====================================================================
// 2. Pure shear: F_t = -k_t v dt k, k_t = G A/L0, lever -(d/2) x F_t on both
// =====================================================================
TEST(PureShear, FixedGeometryBothRotationModes)
{
  const double r0 = 15e-6, Lc = 30e-6, v = 0.05;
  const int nsteps = 1000;
  const double A = sec_A(sec_R(DB, r0, r0));
  const double L0 = Lc, kt = G_MOD*A/L0;
  const double F = kt*v*DT*nsteps;              // |F_t| after nsteps
  ASSERT_GT(F, 0.0);

  for (int mode = ROTATION_OBJECTIVE; mode <= ROTATION_MUSEN; mode++) {
    for (int axis = 1; axis <= 2; axis++) {     // shear along y, then z
      Particle pi(r0), pj(r0);
      place_along_x(pi, pj, Lc);
      Bond b(make_type(), make_opt(LENGTH_CENTER, mode));
      b.init(pi, pj);
      pi.v[axis] = v;                          // v_rel = v e_axis, positions held fixed
      BondResult r;
      for (int s = 0; s < nsteps; s++) ASSERT_TRUE(b.update(pi, pj, DT, true, r));

      double Ftexp[3] = {0, 0, 0};
      Ftexp[axis] = -F;
      EXPECT_VEC_NEAR(b.Ft(), Ftexp, 1e-12*F);
      EXPECT_VEC_NEAR(r.force, Ftexp, 1e-12*F);  // no stretch: force = F_t
      // T = -(d/2) x F_t with d = Lc x:
      //   F_t = -F y -> T = (0, 0, +Lc F/2);  F_t = -F z -> T = (0, -Lc F/2, 0)
      double Texp[3] = {0, 0, 0};
      if (axis == 1) Texp[2] = 0.5*Lc*F; else Texp[1] = -0.5*Lc*F;
      EXPECT_VEC_NEAR(r.torque_i, Texp, 1e-12*Lc*F);
      EXPECT_VEC_NEAR(r.torque_j, Texp, 1e-12*Lc*F);  // same lever on j
      EXPECT_REL(r.tau, F/A, 1e-12);
      EXPECT_EQ(r.sigma, 0.0);
      EXPECT_REL(r.energy, F*F/(2.0*kt), 1e-12);
      for (int k = H_MT; k < H_DPREV; k++) EXPECT_EQ(b.h[k], 0.0);
    }
  }
}

TEST(PureShear, RotationOfOneParticleEntersRelativeVelocity)
{
  // only i spins about z: v_rel = -(w_i + w_j) x d/2 = -(w z) x (Lc/2 x) = -(w Lc/2) y
  // -> F_t = +k_t (w Lc/2) dt k y, and M_t = -k_b w dt k z (omega_rel = w z)
  const double r0 = 15e-6, Lc = 30e-6, w = 200.0;
  const int nsteps = 500;
  const double R = sec_R(DB, r0, r0), A = sec_A(R), I = sec_I(R);
  const double kt = G_MOD*A/Lc, kb = E_MOD*I/Lc;
  Particle pi(r0), pj(r0);
  place_along_x(pi, pj, Lc);
  Bond b(make_type(), make_opt(LENGTH_CENTER));
  b.init(pi, pj);
  pi.w[2] = w;
  BondResult r;
  for (int s = 0; s < nsteps; s++) ASSERT_TRUE(b.update(pi, pj, DT, true, r));
  const double F = kt*w*0.5*Lc*DT*nsteps, M = kb*w*DT*nsteps;
  ASSERT_GT(F, 0.0); ASSERT_GT(M, 0.0);
  const double Ftexp[3] = {0, F, 0}, Mtexp[3] = {0, 0, -M};
  EXPECT_VEC_NEAR(b.Ft(), Ftexp, 1e-12*F);
  EXPECT_VEC_NEAR(b.Mt(), Mtexp, 1e-12*M);
  // T_i = M_t - (d/2) x F_t = -M z - (Lc/2 x) x (F y) = (-M - Lc F/2) z
  // T_j = -M_t - (d/2) x F_t = (M - Lc F/2) z
  const double Ti[3] = {0, 0, -M - 0.5*Lc*F}, Tj[3] = {0, 0, M - 0.5*Lc*F};
  EXPECT_VEC_NEAR(r.torque_i, Ti, 1e-12*(M + Lc*F));
  EXPECT_VEC_NEAR(r.torque_j, Tj, 1e-12*(M + Lc*F));
  EXPECT_REL(r.energy, F*F/(2*kt) + M*M/(2*kb), 1e-12);
}

TEST(PureShear, IntegratedMotionStaysTangential)
{
  // i moves with v y and the positions are integrated: the bond tilts by
  // alpha_m = atan(v m dt/Lc) (< 2e-3 rad); the stored F_t is carried with the
  // bond and grows by k_t v cos(alpha) dt per step: |F_t| = k_t v dt k (1 - O(alpha^2)).
  const double r0 = 15e-6, Lc = 30e-6, v = 0.05;
  const int nsteps = 1000;
  const double A = sec_A(sec_R(DB, r0, r0)), kt = G_MOD*A/Lc;
  Particle pi(r0), pj(r0);
  place_along_x(pi, pj, Lc);
  Bond b(make_type(), make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE));
  b.init(pi, pj);
  pi.v[1] = v;
  BondResult r;
  for (int s = 0; s < nsteps; s++) {
    pi.x[1] += v*DT;
    ASSERT_TRUE(b.update(pi, pj, DT, true, r));
  }
  const double F = kt*v*DT*nsteps;
  double n[3] = {pi.x[0], pi.x[1], 0.0};
  normalize(n);
  const double tdir[3] = {-n[1], n[0], 0.0};   // tangent in the xy plane
  EXPECT_NEAR(vdot(b.Ft(), n), 0.0, 1e-12*F);
  EXPECT_NEAR(b.Ft()[2], 0.0, 1e-12*F);
  EXPECT_REL(vdot(b.Ft(), tdir), -F, 1e-5);
  // torques on both: -(d/2) x F_t (no moments loaded)
  double lever[3];
  const double half_d[3] = {0.5*pi.x[0], 0.5*pi.x[1], 0.0};
  vcross(half_d, b.Ft(), lever);
  const double Texp[3] = {-lever[0], -lever[1], -lever[2]};
  ASSERT_GT(vnorm(Texp), 0.0);
  EXPECT_VEC_NEAR(r.torque_i, Texp, 1e-12*Lc*F);
  EXPECT_VEC_NEAR(r.torque_j, Texp, 1e-12*Lc*F);
}

// =====================================================================
// 3. Bending and torsion: M_t = -k_b w dt k (k_b = E I/L0),
//                         M_n = -k_tor w dt k (k_tor = G J/L0)
// =====================================================================
TEST(BendingTorsion, BendingAboutYandZ)
{
  const double r0 = 15e-6, Lc = 30e-6, w = 100.0;
  const int nsteps = 1000;
  const double R = sec_R(DB, r0, r0), I = sec_I(R);
  const double kb = E_MOD*I/Lc;
  const double M = kb*w*DT*nsteps;
  ASSERT_GT(M, 0.0);
  for (int mode = ROTATION_OBJECTIVE; mode <= ROTATION_MUSEN; mode++) {
    for (int axis = 1; axis <= 2; axis++) {
      Particle pi(r0), pj(r0);
      place_along_x(pi, pj, Lc);
      Bond b(make_type(), make_opt(LENGTH_CENTER, mode));
      b.init(pi, pj);
      // omega_rel = w e_axis, omega_i + omega_j = 0: no v_rel, no spin
      pi.w[axis] = 0.5*w; pj.w[axis] = -0.5*w;
      BondResult r;
      for (int s = 0; s < nsteps; s++) ASSERT_TRUE(b.update(pi, pj, DT, true, r));
      double Mexp[3] = {0, 0, 0}, Mneg[3] = {0, 0, 0};
      Mexp[axis] = -M; Mneg[axis] = M;
      EXPECT_VEC_NEAR(b.Mt(), Mexp, 1e-12*M);
      EXPECT_VEC_NEAR(r.torque_i, Mexp, 1e-12*M);   // T_i = M_t
      EXPECT_VEC_NEAR(r.torque_j, Mneg, 1e-12*M);   // T_j = -M_t
      EXPECT_VEC_ZERO(r.force);
      EXPECT_REL(r.sigma, M*R/I, 1e-12);           // = E w dt k R/L0
      EXPECT_REL(r.sigma, E_MOD*w*DT*nsteps*R/Lc, 1e-12);
      EXPECT_EQ(r.tau, 0.0);
      EXPECT_REL(r.energy, M*M/(2.0*kb), 1e-12);
      for (int k = H_FT; k < H_FT + 3; k++) EXPECT_EQ(b.h[k], 0.0);
      for (int k = H_MN; k < H_MN + 3; k++) EXPECT_EQ(b.h[k], 0.0);
    }
  }
}

TEST(BendingTorsion, TorsionAboutBondAxis)
{
  const double r0 = 15e-6, Lc = 30e-6, w = 100.0;
  const int nsteps = 1000;
  const double R = sec_R(DB, r0, r0), J = sec_J(R);
  const double ktor = G_MOD*J/Lc;
  const double M = ktor*w*DT*nsteps;
  ASSERT_GT(M, 0.0);
  for (int mode = ROTATION_OBJECTIVE; mode <= ROTATION_MUSEN; mode++) {
    Particle pi(r0), pj(r0);
    place_along_x(pi, pj, Lc);
    Bond b(make_type(), make_opt(LENGTH_CENTER, mode));
    b.init(pi, pj);
    pi.w[0] = 0.5*w; pj.w[0] = -0.5*w;     // omega_n = w x, no spin of the pair
    BondResult r;
    for (int s = 0; s < nsteps; s++) ASSERT_TRUE(b.update(pi, pj, DT, true, r));
    const double Mexp[3] = {-M, 0, 0}, Mneg[3] = {M, 0, 0};
    EXPECT_VEC_NEAR(b.Mn(), Mexp, 1e-12*M);
    EXPECT_VEC_NEAR(r.torque_i, Mexp, 1e-12*M);
    EXPECT_VEC_NEAR(r.torque_j, Mneg, 1e-12*M);
    EXPECT_VEC_ZERO(r.force);
    EXPECT_REL(r.tau, M*R/J, 1e-12);               // = G w dt k R/L0
    EXPECT_REL(r.tau, G_MOD*w*DT*nsteps*R/Lc, 1e-12);
    EXPECT_EQ(r.sigma, 0.0);
    EXPECT_REL(r.energy, M*M/(2.0*ktor), 1e-12);
    for (int k = H_FT; k < H_MN; k++) EXPECT_EQ(b.h[k], 0.0);
  }
}

TEST(BendingTorsion, EnergyOfAllFourModes)
{
  // stretch + shear + bend + twist on a fixed geometry, then the energy is
  // 1/2 k_n delta^2 + F_t^2/(2 k_t) + M_t^2/(2 k_b) + M_n^2/(2 k_tor)
  const double r0 = 15e-6, Lc0 = 30e-6, delta = 1e-7;
  const double v = 0.02, wb = 50.0, wt = 80.0;
  const int nsteps = 300;
  const double R = sec_R(DB, r0, r0), A = sec_A(R), I = sec_I(R), J = sec_J(R);
  const double L0 = Lc0;
  const double kn = E_MOD*A/L0, kt = G_MOD*A/L0, kb = E_MOD*I/L0, ktor = G_MOD*J/L0;
  Particle pi(r0), pj(r0);
  place_along_x(pi, pj, Lc0);
  Bond b(make_type(), make_opt(LENGTH_CENTER));
  b.init(pi, pj);
  pi.x[0] += delta;
  pi.v[2] = v;                                 // shear along z
  pi.w[1] = 0.5*wb; pj.w[1] = -0.5*wb;         // bend about y
  pi.w[0] = 0.5*wt; pj.w[0] = -0.5*wt;         // twist about x
  BondResult r;
  for (int s = 0; s < nsteps; s++) ASSERT_TRUE(b.update(pi, pj, DT, true, r));
  const double F = kt*v*DT*nsteps, Mb = kb*wb*DT*nsteps, Mt = ktor*wt*DT*nsteps;
  const double U = 0.5*kn*delta*delta + F*F/(2*kt) + Mb*Mb/(2*kb) + Mt*Mt/(2*ktor);
  ASSERT_GT(F*Mb*Mt, 0.0);
  EXPECT_REL(r.energy, U, 1e-11);
  EXPECT_REL(r.sigma, E_MOD*delta/L0 + Mb*R/I, 1e-11);
  EXPECT_REL(r.tau, F/A + Mt*R/J, 1e-11);
  // force on i: -k_n delta x - F z
  const double Fexp[3] = {-kn*delta, 0, -F};
  EXPECT_VEC_NEAR(r.force, Fexp, 1e-11*kn*delta);
}

// =====================================================================
// 4. Balance: sum F = 0 and total torque about the origin vanishes
//    x_i x F_i + x_j x F_j + T_i + T_j = d x F_i - d x F_t(+damp) = 0
// =====================================================================
namespace {
void check_balance(const Particle &pi, const Particle &pj, const BondResult &r,
                   double rel, const char *what, int step)
{
  const double Fi[3] = {r.force[0], r.force[1], r.force[2]};
  const double Fj[3] = {-r.force[0], -r.force[1], -r.force[2]};   // Newton 3
  double ci[3], cj[3], tot[3];
  vcross(pi.x, Fi, ci);
  vcross(pj.x, Fj, cj);
  for (int k = 0; k < 3; k++) tot[k] = ci[k] + cj[k] + r.torque_i[k] + r.torque_j[k];
  const double scale = (vnorm(pi.x) + vnorm(pj.x))*vnorm(Fi)
                     + vnorm(r.torque_i) + vnorm(r.torque_j);
  for (int k = 0; k < 3; k++) {
    EXPECT_EQ(Fi[k] + Fj[k], 0.0);
    EXPECT_NEAR(tot[k], 0.0, rel*scale) << what << " step " << step << " comp " << k;
  }
}
}

TEST(Balance, IntegratedRandomKinematics)
{
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const double dt = 1e-8;
  const int nsteps = 3000;
  for (int lm = LENGTH_SURFACE; lm <= LENGTH_CENTER; lm++)
  for (int rm = ROTATION_OBJECTIVE; rm <= ROTATION_MUSEN; rm++)
  for (int idamp = 0; idamp < 2; idamp++) {
    const double ri = 12e-6 + 6e-6*(0.5 + 0.5*U(rng)), rj = 12e-6 + 6e-6*(0.5 + 0.5*U(rng));
    Particle pi(ri), pj(rj);
    double u[3] = {U(rng), U(rng), U(rng)};
    normalize(u);
    const double c[3] = {1e-4*U(rng), 1e-4*U(rng), 1e-4*U(rng)};
    const double Lc = 0.97*(ri + rj);
    for (int k = 0; k < 3; k++) { pi.x[k] = c[k] + 0.5*Lc*u[k]; pj.x[k] = c[k] - 0.5*Lc*u[k]; }
    Bond b(make_type(), make_opt(lm, rm, false, idamp ? 0.3 : 0.0));
    ASSERT_GT(b.init(pi, pj), 0.0);
    for (int k = 0; k < 3; k++) {
      pi.v[k] = 0.05*U(rng); pj.v[k] = 0.05*U(rng);
      pi.w[k] = 2e3*U(rng); pj.w[k] = 2e3*U(rng);
    }
    BondResult r;
    for (int s = 0; s < nsteps; s++) {
      for (int k = 0; k < 3; k++) {             // random walk of the kinematics
        pi.v[k] += 0.002*U(rng); pj.v[k] += 0.002*U(rng);
        pi.w[k] += 2e2*U(rng);  pj.w[k] += 2e2*U(rng);
        pi.x[k] += pi.v[k]*dt;  pj.x[k] += pj.v[k]*dt;
      }
      ASSERT_TRUE(b.update(pi, pj, dt, true, r));
      check_balance(pi, pj, r, 1e-12, "integrated", s);
      if (HasFailure()) return;
    }
    // the loads must be non-trivial for the check to mean anything
    EXPECT_GT(vnorm(b.Ft()), 1e-6);
    EXPECT_GT(vnorm(b.Mt()), 1e-13);
    EXPECT_GT(vnorm(b.Mn()), 1e-13);
    EXPECT_GT(std::fabs(r.normal_force), 1e-6);
  }
}

TEST(Balance, RandomStatesAndHistories)
{
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int trial = 0; trial < 4000; trial++) {
    const int lm = trial % 2, rm = (trial/2) % 2;
    const bool inc = (trial/4) % 2;
    const double ri = 10e-6 + 8e-6*(0.5 + 0.5*U(rng)), rj = 10e-6 + 8e-6*(0.5 + 0.5*U(rng));
    Particle pi(ri), pj(rj);
    double u[3] = {U(rng), U(rng), U(rng)};
    normalize(u);
    const double Lc = (ri + rj)*(1.0 + 0.05*U(rng));
    for (int k = 0; k < 3; k++) {
      pj.x[k] = 2e-4*U(rng);
      pi.x[k] = pj.x[k] + Lc*u[k];
      pi.v[k] = U(rng); pj.v[k] = U(rng);
      pi.w[k] = 1e4*U(rng); pj.w[k] = 1e4*U(rng);
    }
    Bond b(make_type(), make_opt(lm, rm, false, (trial % 3)*0.25));
    // history: L0 from an unstretched reference, arbitrary stored loads
    // (not perpendicular to n: what a musen-mode bond may hold), d_prev near d
    const double L0 = Lc*(1.0 + 0.01*U(rng));
    for (int k = 0; k < HISTORY_SIZE; k++) b.h[k] = 0.0;
    b.h[H_L0] = (lm == LENGTH_CENTER) ? L0 : 0.5*L0;
    for (int k = 0; k < 3; k++) {
      b.h[H_FT + k] = 1e-3*U(rng);
      b.h[H_MT + k] = 1e-8*U(rng);
      b.h[H_MN + k] = 1e-8*U(rng);
      b.h[H_DPREV + k] = (pi.x[k] - pj.x[k]) + 1e-7*U(rng);
    }
    BondResult r;
    ASSERT_TRUE(b.update(pi, pj, 1e-9, inc, r));
    ASSERT_GT(vnorm(r.force), 0.0);
    check_balance(pi, pj, r, 1e-12, "random", trial);
    if (HasFailure()) return;
  }
}

// =====================================================================
// 5. Objectivity (rotation objective) and the musen arithmetic
// =====================================================================
namespace {
// load a pair with stretch + shear + bend + twist while integrating positions
void load_pair(Particle &pi, Particle &pj, Bond &b, const double *u, int nsteps)
{
  double e1[3] = {u[1], -u[0], 0.0};       // a tangent
  normalize(e1);
  double e2[3];
  vcross(u, e1, e2);                        // the other tangent
  for (int k = 0; k < 3; k++) {
    pi.v[k] = 0.01*u[k] + 0.04*e1[k];       // stretch rate + shear
    pj.v[k] = -0.01*u[k] - 0.02*e2[k];
    pi.w[k] = 300.0*e2[k] + 400.0*u[k];     // bend + twist (relative)
    pj.w[k] = -150.0*e1[k] - 200.0*u[k];
  }
  BondResult r;
  for (int s = 0; s < nsteps; s++) {
    for (int k = 0; k < 3; k++) { pi.x[k] += pi.v[k]*DT; pj.x[k] += pj.v[k]*DT; }
    ASSERT_TRUE(b.update(pi, pj, DT, true, r));
  }
}
}

TEST(Objectivity, RigidRotationCarriesStoredLoads)
{
  const double ri = 15e-6, rj = 13e-6, Lc0 = 27e-6;
  for (int lm = LENGTH_SURFACE; lm <= LENGTH_CENTER; lm++) {
    Particle pi(ri), pj(rj);
    const double u[3] = {1.0/3.0, 2.0/3.0, -2.0/3.0};
    const double c0[3] = {2e-5, -1e-5, 3e-5};
    for (int k = 0; k < 3; k++) { pi.x[k] = c0[k] + 0.5*Lc0*u[k]; pj.x[k] = c0[k] - 0.5*Lc0*u[k]; }
    Bond b(make_type(), make_opt(lm, ROTATION_OBJECTIVE));
    b.init(pi, pj);
    load_pair(pi, pj, b, u, 500);
    if (HasFatalFailure()) return;

    double Ft0[3], Mt0[3], Mn0[3], xi0[3], xj0[3], c[3];
    copy3(b.Ft(), Ft0); copy3(b.Mt(), Mt0); copy3(b.Mn(), Mn0);
    copy3(pi.x, xi0); copy3(pj.x, xj0);
    for (int k = 0; k < 3; k++) c[k] = 0.5*(xi0[k] + xj0[k]);
    const double nFt = vnorm(Ft0), nMt = vnorm(Mt0), nMn = vnorm(Mn0);
    ASSERT_GT(nFt, 1e-4); ASSERT_GT(nMt, 1e-11); ASSERT_GT(nMn, 1e-11);

    // reference result at the loaded state (no increment)
    for (int k = 0; k < 3; k++) { pi.v[k] = pj.v[k] = pi.w[k] = pj.w[k] = 0.0; }
    BondResult r0;
    ASSERT_TRUE(b.update(pi, pj, DT, false, r0));
    ASSERT_GT(std::fabs(r0.normal_force), 1e-4);

    // rigid rotation about the midpoint: Omega = 1e5 rad/s along a generic
    // axis (not perpendicular to n), theta = 1e-4 rad per step, 1 rad in all
    double ax[3] = {0.3, -0.5, 0.8};
    normalize(ax);
    const double Om = 1e5, th = Om*DT;
    const int nsteps = 10000;
    const double Omega[3] = {Om*ax[0], Om*ax[1], Om*ax[2]};
    BondResult r;
    for (int s = 1; s <= nsteps; s++) {
      double ri_[3] = {xi0[0]-c[0], xi0[1]-c[1], xi0[2]-c[2]};
      double rj_[3] = {xj0[0]-c[0], xj0[1]-c[1], xj0[2]-c[2]};
      double qi[3], qj[3];
      rodrigues(ax, s*th, ri_, qi);
      rodrigues(ax, s*th, rj_, qj);
      for (int k = 0; k < 3; k++) { pi.x[k] = c[k] + qi[k]; pj.x[k] = c[k] + qj[k]; }
      vcross(Omega, qi, pi.v);              // v = Omega x (x - c)
      vcross(Omega, qj, pj.v);
      copy3(Omega, pi.w); copy3(Omega, pj.w);
      ASSERT_TRUE(b.update(pi, pj, DT, true, r));
      EXPECT_NEAR(vnorm(b.Ft()), nFt, 1e-11*nFt) << "step " << s;
      EXPECT_NEAR(vnorm(b.Mt()), nMt, 1e-11*nMt) << "step " << s;
      EXPECT_NEAR(vnorm(b.Mn()), nMn, 1e-11*nMn) << "step " << s;
      EXPECT_NEAR(r.normal_force, r0.normal_force, 1e-10*std::fabs(r0.normal_force));
      EXPECT_NEAR(r.energy, r0.energy, 1e-10*r0.energy);
      if (s % 1000 == 0) {
        // stored vectors rotated with the body: X = Rot(ax, s th) X0
        double e[3];
        rodrigues(ax, s*th, Ft0, e); EXPECT_VEC_NEAR(b.Ft(), e, 1e-8*nFt);
        rodrigues(ax, s*th, Mt0, e); EXPECT_VEC_NEAR(b.Mt(), e, 1e-8*nMt);
        rodrigues(ax, s*th, Mn0, e); EXPECT_VEC_NEAR(b.Mn(), e, 1e-8*nMn);
        rodrigues(ax, s*th, r0.force, e);
        EXPECT_VEC_NEAR(r.force, e, 1e-8*vnorm(r0.force));
        rodrigues(ax, s*th, r0.torque_i, e);
        EXPECT_VEC_NEAR(r.torque_i, e, 1e-8*vnorm(r0.torque_i));
        rodrigues(ax, s*th, r0.torque_j, e);
        EXPECT_VEC_NEAR(r.torque_j, e, 1e-8*vnorm(r0.torque_j));
      }
      if (HasFailure()) return;
    }
    // 1 rad in all: the vectors really moved
    EXPECT_GT(vdist(b.Ft(), Ft0), 0.5*nFt);
  }
}

TEST(Objectivity, SpinAboutBondAxisRotatesTangentialLoads)
{
  // both particles spin with Omega n, centres on the axis (v = 0, d fixed):
  // stored F_t, M_t rotate about n by (w_i + w_j).n dt/2 = Omega dt per step,
  // M_n (parallel to n) is unchanged.
  const double r0 = 15e-6, Lc = 30e-6;
  Particle pi(r0), pj(r0);
  const double u[3] = {2.0/7.0, 6.0/7.0, -3.0/7.0};
  for (int k = 0; k < 3; k++) { pj.x[k] = 1e-5; pi.x[k] = 1e-5 + Lc*u[k]; }
  Bond b(make_type(), make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE));
  b.init(pi, pj);
  // load at fixed geometry: shear, bending, twist
  double e1[3] = {u[1], -u[0], 0.0};
  normalize(e1);
  for (int k = 0; k < 3; k++) {
    pi.v[k] = 0.05*e1[k];
    pi.w[k] = 200.0*e1[k] + 100.0*u[k];
    pj.w[k] = -200.0*e1[k] - 100.0*u[k];     // sum 0: no spin while loading
  }
  BondResult r;
  for (int s = 0; s < 200; s++) ASSERT_TRUE(b.update(pi, pj, DT, true, r));
  double Ft0[3], Mt0[3], Mn0[3];
  copy3(b.Ft(), Ft0); copy3(b.Mt(), Mt0); copy3(b.Mn(), Mn0);
  ASSERT_GT(vnorm(Ft0), 0.0); ASSERT_GT(vnorm(Mt0), 0.0); ASSERT_GT(vnorm(Mn0), 0.0);

  const double Om = 1e6;                        // 1e-3 rad per step
  for (int k = 0; k < 3; k++) { pi.v[k] = 0.0; pi.w[k] = pj.w[k] = Om*u[k]; }
  const int nsteps = 1000;
  for (int s = 0; s < nsteps; s++) ASSERT_TRUE(b.update(pi, pj, DT, true, r));
  double e[3];
  rodrigues(u, Om*DT*nsteps, Ft0, e);
  EXPECT_VEC_NEAR(b.Ft(), e, 1e-11*vnorm(Ft0));
  EXPECT_GT(vdist(e, Ft0), 0.5*vnorm(Ft0));    // rotated by 1 rad (counter-clockwise about n)
  rodrigues(u, Om*DT*nsteps, Mt0, e);
  EXPECT_VEC_NEAR(b.Mt(), e, 1e-11*vnorm(Mt0));
  EXPECT_VEC_NEAR(b.Mn(), Mn0, 1e-11*vnorm(Mn0));
}

TEST(Objectivity, RigidRotationWithoutHistoryGivesNoForce)
{
  const double ri = 14e-6, rj = 16e-6, Lc0 = 29e-6;
  for (int lm = LENGTH_SURFACE; lm <= LENGTH_CENTER; lm++)
  for (int rm = ROTATION_OBJECTIVE; rm <= ROTATION_MUSEN; rm++) {
    Particle pi(ri), pj(rj);
    const double u[3] = {-6.0/11.0, 2.0/11.0, 9.0/11.0};
    const double c[3] = {-3e-5, 5e-5, 1e-5};
    double qi0[3], qj0[3];
    for (int k = 0; k < 3; k++) {
      qi0[k] = 0.5*Lc0*u[k]; qj0[k] = -0.5*Lc0*u[k];
      pi.x[k] = c[k] + qi0[k]; pj.x[k] = c[k] + qj0[k];
    }
    Bond b(make_type(), make_opt(lm, rm));
    const double L0 = b.init(pi, pj);
    const double A = sec_A(sec_R(DB, ri, rj));
    const double Fref = E_MOD*A;                // force at unit strain
    double ax[3] = {0.7, 0.2, -0.4};
    normalize(ax);
    const double Om = 1e5;
    const double Omega[3] = {Om*ax[0], Om*ax[1], Om*ax[2]};
    BondResult r;
    for (int s = 1; s <= 5000; s++) {
      double qi[3], qj[3];
      rodrigues(ax, s*Om*DT, qi0, qi);
      rodrigues(ax, s*Om*DT, qj0, qj);
      for (int k = 0; k < 3; k++) { pi.x[k] = c[k] + qi[k]; pj.x[k] = c[k] + qj[k]; }
      vcross(Omega, qi, pi.v); vcross(Omega, qj, pj.v);
      copy3(Omega, pi.w); copy3(Omega, pj.w);
      ASSERT_TRUE(b.update(pi, pj, DT, true, r));
      EXPECT_LT(vnorm(r.force), 1e-12*Fref) << "step " << s;
      EXPECT_LT(vnorm(r.torque_i), 1e-12*Fref*Lc0) << "step " << s;
      EXPECT_LT(vnorm(r.torque_j), 1e-12*Fref*Lc0) << "step " << s;
      EXPECT_LT(vnorm(b.Ft()), 1e-12*Fref);
      EXPECT_LT(vnorm(b.Mt()), 1e-12*Fref*L0);
      EXPECT_LT(vnorm(b.Mn()), 1e-12*Fref*L0);
      if (HasFailure()) return;
    }
    // the pair did turn (by 0.5 rad)
    double dnow[3] = {pi.x[0]-pj.x[0], pi.x[1]-pj.x[1], pi.x[2]-pj.x[2]};
    const double dpos[3] = {Lc0*u[0], Lc0*u[1], Lc0*u[2]};
    EXPECT_GT(vdist(dnow, dpos), 0.2*Lc0);
  }
}

TEST(Objectivity, MusenArithmeticOneStep)
{
  // unit-scale numbers so the arithmetic is visible:
  //   d_prev = (2, 0, 0), d = (0.6, 0.8, 0), n = d
  //   t = d_prev x d = (0, 0, 1.6)   (not normalised)
  //   w_i = w_j = (0.3, 0.4, 1.0): n.(w_i+w_j) = 1.0, dt = 0.2
  //   Phi = n * 1.0 * 0.2/2 = (0.06, 0.08, 0)
  //   X' = (I + [t]x)(I - [Phi]x) X:  y = X - Phi x X,  X' = y + t x y
  //   F_t = (1, 2, 3):      Phi x X = (0.24, -0.18, 0.04),  y = (0.76, 2.18, 2.96)
  //                         t x y = (-3.488, 1.216, 0),     X' = (-2.728, 3.396, 2.96)
  //   M_t = (-1, 0.5, 2):   Phi x X = (0.16, -0.12, 0.11),  y = (-1.16, 0.62, 1.89)
  //                         t x y = (-0.992, -1.856, 0),    X' = (-2.152, -1.236, 1.89)
  //   M_n = (0.3,-0.2,0.1): Phi x X = (0.008, -0.006, -0.036), y = (0.292, -0.194, 0.136)
  //                         t x y = (0.3104, 0.4672, 0),    X' = (0.6024, 0.2732, 0.136)
  // v_rel = v_i - v_j - (w_i+w_j) x d/2 = 0 with v_i = w x d = (-0.8, 0.6, 0),
  // w_rel = 0: no increments; musen mode does not re-project.
  const BondType t = make_type(STRONG, STRONG, 0.2, 1.0, 0.25);
  const BondOptions o = make_opt(LENGTH_CENTER, ROTATION_MUSEN);
  double h[HISTORY_SIZE];
  for (int k = 0; k < HISTORY_SIZE; k++) h[k] = 0.0;
  h[H_L0] = 1.0;
  set3(h + H_FT, 1.0, 2.0, 3.0);
  set3(h + H_MT, -1.0, 0.5, 2.0);
  set3(h + H_MN, 0.3, -0.2, 0.1);
  set3(h + H_DPREV, 2.0, 0.0, 0.0);
  const double xi[3] = {0.6, 0.8, 0.0}, xj[3] = {0.0, 0.0, 0.0};
  const double vi[3] = {-0.8, 0.6, 0.0}, vj[3] = {0.0, 0.0, 0.0};
  const double w[3] = {0.3, 0.4, 1.0};
  ParticleState pi, pj;
  pi.x = xi; pi.v = vi; pi.omega = w; pi.radius = 0.5; pi.mass = 1.0;
  pj.x = xj; pj.v = vj; pj.omega = w; pj.radius = 0.5; pj.mass = 1.0;
  const double d[3] = {0.6, 0.8, 0.0};
  BondResult r;
  ASSERT_TRUE(update_bond(t, o, pi, pj, d, 0.2, true, h, r));
  const double Ft[3] = {-2.728, 3.396, 2.96};
  const double Mt[3] = {-2.152, -1.236, 1.89};
  const double Mn[3] = {0.6024, 0.2732, 0.136};
  EXPECT_VEC_NEAR(h + H_FT, Ft, 1e-12);
  EXPECT_VEC_NEAR(h + H_MT, Mt, 1e-12);
  EXPECT_VEC_NEAR(h + H_MN, Mn, 1e-12);
  EXPECT_VEC_NEAR(h + H_DPREV, d, 0.0);
  // not re-projected: F_t keeps a component along n (= 1.08)
  EXPECT_NEAR(vdot(h + H_FT, d), 1.08, 1e-12);
}

TEST(Objectivity, ObjectiveModeReprojectsStoredLoads)
{
  // a stored state off its subspaces (e.g. written by another mode) is
  // re-projected after the update: F_t, M_t perpendicular to n, M_n along n.
  // d = d_prev = Lc x, no motion: T = identity, no increments, so
  // F_t = (0, Fy, Fz), M_t = (0, My, Mz), M_n = (Mx, 0, 0) of the stored ones.
  const double r0 = 15e-6, Lc = 30e-6;
  Particle pi(r0), pj(r0);
  place_along_x(pi, pj, Lc);
  for (int mode = ROTATION_OBJECTIVE; mode <= ROTATION_MUSEN; mode++) {
    Bond b(make_type(), make_opt(LENGTH_CENTER, mode));
    b.init(pi, pj);
    set3(b.Ft(), 1e-4, -2e-4, 3e-4);
    set3(b.Mt(), 4e-10, 5e-10, -6e-10);
    set3(b.Mn(), -7e-10, 8e-10, 9e-10);
    BondResult r;
    ASSERT_TRUE(b.update(pi, pj, DT, true, r));
    if (mode == ROTATION_OBJECTIVE) {
      const double Ft[3] = {0.0, -2e-4, 3e-4}, Mt[3] = {0.0, 5e-10, -6e-10},
                   Mn[3] = {-7e-10, 0.0, 0.0};
      EXPECT_VEC_NEAR(b.Ft(), Ft, 1e-12*3e-4);
      EXPECT_VEC_NEAR(b.Mt(), Mt, 1e-12*6e-10);
      EXPECT_VEC_NEAR(b.Mn(), Mn, 1e-12*9e-10);
    } else {                                   // musen: kept as they are
      const double Ft[3] = {1e-4, -2e-4, 3e-4}, Mt[3] = {4e-10, 5e-10, -6e-10},
                   Mn[3] = {-7e-10, 8e-10, 9e-10};
      EXPECT_VEC_NEAR(b.Ft(), Ft, 1e-12*3e-4);
      EXPECT_VEC_NEAR(b.Mt(), Mt, 1e-12*6e-10);
      EXPECT_VEC_NEAR(b.Mn(), Mn, 1e-12*9e-10);
    }
  }
}

// =====================================================================
// 6. Breakage
// =====================================================================
namespace {
struct StretchCase {
  Particle pi, pj;
  Bond b;
  StretchCase(const BondType &t, const BondOptions &o, double Lc0)
    : pi(15e-6), pj(15e-6), b(t, o)
  { place_along_x(pi, pj, Lc0); b.init(pi, pj); }
};
void expect_zero_result(const BondResult &r)
{
  EXPECT_VEC_ZERO(r.force);
  EXPECT_VEC_ZERO(r.torque_i);
  EXPECT_VEC_ZERO(r.torque_j);
  EXPECT_EQ(r.energy, 0.0);
}
}

TEST(Breakage, TensileThreshold)
{
  const double Lc0 = 30e-6, sn = 1e7;          // sigma = E (L - L0)/L0
  const double delta_c = sn/E_MOD*Lc0;          // critical stretch = 5e-8 m
  ASSERT_GT(delta_c, 0.0);
  const BondType t = make_type(sn, STRONG);
  BondResult r;
  {  // just below: holds
    StretchCase c(t, make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, true), Lc0);
    c.pi.x[0] = Lc0 + delta_c*(1.0 - 1e-6);
    EXPECT_TRUE(c.b.update(c.pi, c.pj, DT, true, r));
    EXPECT_FALSE(r.broke);
    EXPECT_FALSE(history_broken(c.b.h));
    EXPECT_REL(r.sigma, sn*(1.0 - 1e-6), 1e-10);
    EXPECT_LT(r.sigma, sn);
    EXPECT_GT(vnorm(r.force), 0.0);
  }
  {  // just above: breaks, zero forces, stays broken
    StretchCase c(t, make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, true), Lc0);
    c.pi.x[0] = Lc0 + delta_c*(1.0 + 1e-6);
    EXPECT_FALSE(c.b.update(c.pi, c.pj, DT, true, r));
    EXPECT_TRUE(r.broke);
    EXPECT_TRUE(history_broken(c.b.h));
    EXPECT_EQ(c.b.h[H_BROKEN], 1.0);
    expect_zero_result(r);
    // relax back to L0 and load with velocities: still broken, no force
    c.pi.x[0] = Lc0;
    c.pi.v[1] = 1.0; c.pi.w[2] = 1e4;
    for (int s = 0; s < 3; s++) {
      EXPECT_FALSE(c.b.update(c.pi, c.pj, DT, true, r));
      EXPECT_FALSE(r.broke);                     // broke earlier, not now
      expect_zero_result(r);
      EXPECT_FALSE(c.b.update(c.pi, c.pj, DT, false, r));
      expect_zero_result(r);
      EXPECT_TRUE(history_broken(c.b.h));
    }
  }
  {  // above, but increment = false: no breakage test, forces from history
    StretchCase c(t, make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, true), Lc0);
    c.pi.x[0] = Lc0 + 2.0*delta_c;
    EXPECT_TRUE(c.b.update(c.pi, c.pj, DT, false, r));
    EXPECT_FALSE(r.broke);
    EXPECT_FALSE(history_broken(c.b.h));
    EXPECT_REL(r.sigma, 2.0*sn, 1e-10);
    EXPECT_REL(r.force[0], -E_MOD*sec_A(10e-6)*2.0*delta_c/Lc0, 1e-10);
  }
  {  // above, but not breakable
    StretchCase c(t, make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, false), Lc0);
    c.pi.x[0] = Lc0 + 2.0*delta_c;
    EXPECT_TRUE(c.b.update(c.pi, c.pj, DT, true, r));
    EXPECT_FALSE(r.broke);
    EXPECT_FALSE(history_broken(c.b.h));
    EXPECT_GT(r.sigma, sn);
  }
}

TEST(Breakage, ShearDrivenByTau)
{
  // tau = |F_t|/A = G v dt k/L0; put sigma_t halfway between steps m-1 and m
  const double Lc0 = 30e-6, v = 0.05;
  const int m = 50;
  const double dtau = G_MOD*v*DT/Lc0;           // tau per step
  const double st = dtau*(m - 0.5);
  ASSERT_GT(st, 0.0);
  StretchCase c(make_type(STRONG, st), make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, true), Lc0);
  c.pi.v[2] = v;
  BondResult r;
  for (int k = 1; k < m; k++) {
    ASSERT_TRUE(c.b.update(c.pi, c.pj, DT, true, r)) << "broke early at step " << k;
    EXPECT_REL(r.tau, dtau*k, 1e-11);
    EXPECT_EQ(r.sigma, 0.0);
  }
  EXPECT_FALSE(c.b.update(c.pi, c.pj, DT, true, r));
  EXPECT_TRUE(r.broke);
  EXPECT_TRUE(history_broken(c.b.h));
  expect_zero_result(r);
  EXPECT_FALSE(c.b.update(c.pi, c.pj, DT, true, r));
  expect_zero_result(r);
}

TEST(Breakage, TorsionDrivenByTau)
{
  // tau = |M_n| R/J = G w dt k R/L0
  const double Lc0 = 30e-6, w = 500.0, R = 10e-6;
  const int m = 40;
  const double dtau = G_MOD*w*DT*R/Lc0;
  StretchCase c(make_type(STRONG, dtau*(m - 0.5)),
                make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, true), Lc0);
  c.pi.w[0] = 0.5*w; c.pj.w[0] = -0.5*w;
  BondResult r;
  for (int k = 1; k < m; k++) {
    ASSERT_TRUE(c.b.update(c.pi, c.pj, DT, true, r)) << "broke early at step " << k;
    EXPECT_REL(r.tau, dtau*k, 1e-11);
  }
  EXPECT_FALSE(c.b.update(c.pi, c.pj, DT, true, r));
  EXPECT_TRUE(r.broke);
  expect_zero_result(r);
}

TEST(Breakage, BendingDrivenBySigma)
{
  // sigma = |M_t| R/I = E w dt k R/L0 (no normal force)
  const double Lc0 = 30e-6, w = 500.0, R = 10e-6;
  const int m = 40;
  const double dsig = E_MOD*w*DT*R/Lc0;
  StretchCase c(make_type(dsig*(m - 0.5), STRONG),
                make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, true), Lc0);
  c.pi.w[1] = 0.5*w; c.pj.w[1] = -0.5*w;
  BondResult r;
  for (int k = 1; k < m; k++) {
    ASSERT_TRUE(c.b.update(c.pi, c.pj, DT, true, r)) << "broke early at step " << k;
    EXPECT_REL(r.sigma, dsig*k, 1e-11);
    EXPECT_EQ(r.tau, 0.0);
  }
  EXPECT_FALSE(c.b.update(c.pi, c.pj, DT, true, r));
  EXPECT_TRUE(r.broke);
  EXPECT_TRUE(history_broken(c.b.h));
  expect_zero_result(r);
}

TEST(Breakage, CompressionGivesNegativeSigma)
{
  // 1 % compression: sigma = -|F_n|/A = -E * 0.01 = -6e7 Pa, |sigma| >> sigma_n
  const double Lc0 = 30e-6, sn = 1e7;
  StretchCase c(make_type(sn, STRONG), make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, true), Lc0);
  c.pi.x[0] = Lc0*0.99;
  BondResult r;
  EXPECT_TRUE(c.b.update(c.pi, c.pj, DT, true, r));
  EXPECT_FALSE(r.broke);
  EXPECT_FALSE(history_broken(c.b.h));
  EXPECT_REL(r.sigma, -E_MOD*0.01, 1e-10);
  EXPECT_LT(r.sigma, 0.0);
  EXPECT_LT(r.normal_force, 0.0);
  EXPECT_GT(r.force[0], 0.0);                    // pushes i away from j (+x)

  // compression + bending: sigma = -|F_n|/A + |M_t| R/I
  const double R = 10e-6, I = sec_I(R);
  const double M = 3.0*sn*I/R;                    // bending stress 3 sigma_n
  c.b.h[H_MT + 2] = M;
  EXPECT_TRUE(c.b.update(c.pi, c.pj, DT, false, r));
  EXPECT_REL(r.sigma, -E_MOD*0.01 + 3.0*sn, 1e-10);
  // a small compression no longer compensates the bending: sigma >= sigma_n breaks
  c.pi.x[0] = Lc0*(1.0 - 0.5*sn/E_MOD);           // compressive stress sigma_n/2
  EXPECT_FALSE(c.b.update(c.pi, c.pj, DT, true, r));
  EXPECT_TRUE(r.broke);
}

// =====================================================================
// 7. Damping: -2 beta sqrt(k m_red) per mode, never in sigma or tau
// =====================================================================
TEST(Damping, NormalTangentialBendingTorsion)
{
  const double ri = 15e-6, rj = 12e-6, Lc = 27e-6, beta = 0.2;
  const double R = 10e-6, A = sec_A(R), I = sec_I(R), J = sec_J(R);
  ASSERT_EQ(sec_R(DB, ri, rj), R);
  const double L0 = Lc;
  const double mi = RHO*4.0/3.0*PI*ri*ri*ri, mj = RHO*4.0/3.0*PI*rj*rj*rj;
  const double mred = mi*mj/(mi + mj);
  const double Ii = 0.4*mi*ri*ri, Ij = 0.4*mj*rj*rj, Ired = Ii*Ij/(Ii + Ij);
  const double kn = E_MOD*A/L0, kt = G_MOD*A/L0, kb = E_MOD*I/L0, ktor = G_MOD*J/L0;
  const double cn = 2*beta*std::sqrt(kn*mred), ct = 2*beta*std::sqrt(kt*mred);
  const double cb = 2*beta*std::sqrt(kb*Ired), ctor = 2*beta*std::sqrt(ktor*Ired);
  ASSERT_GT(cn*ct*cb*ctor, 0.0);
  const double vn = 0.1, vt = 0.07, wb = 300.0, wt = 400.0;

  for (int idamp = 0; idamp < 2; idamp++) {
    const double bb = idamp ? beta : 0.0;
    const BondOptions o = make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, true, bb);
    // strengths just above the elastic-only stresses used below: damping
    // must not push sigma/tau over them
    const BondType t = make_type(1.0, 1.0);
    Particle pi(ri), pj(rj);
    EXPECT_REL(pi.m, mi, 1e-15);
    place_along_x(pi, pj, Lc);
    Bond b(t, o);
    b.init(pi, pj);
    BondResult r;

    // normal: v_i - v_j = v_n x at L = L0
    pi.v[0] = 0.6*vn; pj.v[0] = -0.4*vn;
    ASSERT_TRUE(b.update(pi, pj, DT, true, r));
    const double Fn_exp[3] = {-cn*vn*idamp, 0, 0};
    if (idamp) EXPECT_VEC_NEAR(r.force, Fn_exp, 1e-12*cn*vn);
    else       EXPECT_VEC_ZERO(r.force);
    EXPECT_EQ(r.sigma, 0.0);
    EXPECT_EQ(r.tau, 0.0);
    EXPECT_EQ(r.normal_force, 0.0);             // elastic normal force only
    EXPECT_VEC_ZERO(r.torque_i);
    EXPECT_VEC_ZERO(r.torque_j);
    EXPECT_EQ(r.energy, 0.0);
    pi.v[0] = pj.v[0] = 0.0;

    // tangential: v_rel = v_t y; increment = false keeps F_t = 0 (damping only)
    pi.v[1] = vt;
    ASSERT_TRUE(b.update(pi, pj, DT, false, r));
    const double Ftd[3] = {0, -ct*vt*idamp, 0};
    // lever -(d/2) x F_d = -(Lc/2 x) x (-c v y) = (0, 0, Lc c v/2) on both
    const double Tl[3] = {0, 0, 0.5*Lc*ct*vt*idamp};
    EXPECT_VEC_NEAR(r.force, Ftd, 1e-12*ct*vt);
    EXPECT_VEC_NEAR(r.torque_i, Tl, 1e-12*Lc*ct*vt);
    EXPECT_VEC_NEAR(r.torque_j, Tl, 1e-12*Lc*ct*vt);
    EXPECT_EQ(r.tau, 0.0);
    pi.v[1] = 0.0;

    // bending + torsion rates: omega_rel = wb z + wt x, omega_i + omega_j = 0
    pi.w[2] = 0.5*wb; pj.w[2] = -0.5*wb;
    pi.w[0] = 0.5*wt; pj.w[0] = -0.5*wt;
    ASSERT_TRUE(b.update(pi, pj, DT, false, r));
    const double Md[3] = {-ctor*wt*idamp, 0, -cb*wb*idamp};
    const double Mdn[3] = {-Md[0], 0, -Md[2]};
    const double Mscale = cb*wb + ctor*wt;
    EXPECT_VEC_NEAR(r.torque_i, Md, 1e-12*Mscale);
    EXPECT_VEC_NEAR(r.torque_j, Mdn, 1e-12*Mscale);
    EXPECT_VEC_ZERO(r.force);
    EXPECT_EQ(r.sigma, 0.0);
    EXPECT_EQ(r.tau, 0.0);
    for (int k = 0; k < 3; k++) pi.w[k] = pj.w[k] = 0.0;
    EXPECT_FALSE(history_broken(b.h));
  }
}

TEST(Damping, StretchedAndDampedStressesUnchanged)
{
  // stretched by delta while separating at v_n: force = -(k_n delta + c_n v_n) x,
  // sigma = E delta/L0 as without damping; a strength between the elastic and
  // the elastic+damping stress must not break the bond
  const double r0 = 15e-6, Lc0 = 30e-6, delta = 1e-8, vn = 5.0, beta = 1.0;
  const double A = sec_A(10e-6), kn = E_MOD*A/Lc0;
  const double m = RHO*4.0/3.0*PI*r0*r0*r0, mred = 0.5*m;
  const double cn = 2*beta*std::sqrt(kn*mred);
  const double sig_el = E_MOD*delta/Lc0;
  const double sig_damped = (kn*delta + cn*vn)/A;
  ASSERT_GT(sig_damped, 1.5*sig_el);             // damping is a large part
  const double sn = 0.5*(sig_el + sig_damped);
  Particle pi(r0), pj(r0);
  place_along_x(pi, pj, Lc0);
  Bond b(make_type(sn, STRONG), make_opt(LENGTH_CENTER, ROTATION_OBJECTIVE, true, beta));
  b.init(pi, pj);
  pi.x[0] += delta;
  pi.v[0] = vn;
  BondResult r;
  ASSERT_TRUE(b.update(pi, pj, DT, true, r));
  EXPECT_FALSE(r.broke);
  EXPECT_REL(r.sigma, sig_el, 1e-9);
  EXPECT_REL(r.normal_force, kn*delta, 1e-9);
  EXPECT_REL(r.force[0], -(kn*delta + cn*vn), 1e-9);
  EXPECT_REL(r.energy, 0.5*kn*delta*delta, 1e-8);
}

// =====================================================================
// the batched kernel of the bond loop against the scalar kernel
// =====================================================================

// full batches of unrelated random bonds (two types, polydisperse, some
// breaking, damping, a flipped bond, large spin angles): bond by bond equal
// to BPM::update_bond within rounding, over many steps of random kinematics.
// With damping, the coefficients computed at the first step are given back
// (damp_known) from then on, as the bond style caches them, with the masses
// NaN: the cached path must not need them
TEST(Batch, RandomBondsAgreeWithScalarKernel)
{
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.0, 1.0);
  for (int damping = 0; damping < 2; damping++)
    for (int mode = 0; mode < 2; mode++) {
      const BondOptions o = make_opt(mode == 0 ? LENGTH_SURFACE : LENGTH_CENTER,
                                     ROTATION_OBJECTIVE, true, damping ? 0.3 : 0.0);
      const BondType types[2] = {make_type(3e6, 2e6), make_type(STRONG, STRONG, 12e-6, 2e9, 0.25)};
      const int nb = BATCH_SIZE - 3;          // a partly filled batch
      Particle P[2*BATCH_SIZE] = {
        Particle(8e-6), Particle(15e-6), Particle(11e-6), Particle(20e-6), Particle(6e-6),
        Particle(9e-6), Particle(13e-6), Particle(18e-6), Particle(7e-6), Particle(16e-6),
        Particle(10e-6), Particle(12e-6), Particle(14e-6), Particle(19e-6), Particle(8.5e-6),
        Particle(17e-6), Particle(9.5e-6), Particle(11.5e-6), Particle(13.5e-6), Particle(15.5e-6),
        Particle(6.5e-6), Particle(7.5e-6), Particle(20e-6), Particle(10.5e-6), Particle(12.5e-6),
        Particle(14.5e-6), Particle(16.5e-6), Particle(18.5e-6), Particle(19.5e-6), Particle(9e-6),
        Particle(11e-6), Particle(13e-6)};
      double H[BATCH_SIZE][HISTORY_SIZE], Hs[BATCH_SIZE][HISTORY_SIZE];
      for (int k = 0; k < nb; k++) {
        Particle &a = P[2*k], &b = P[2*k+1];
        const double gap = 1.02*(a.r + b.r) + 4e-6*pos(rng);
        double dir[3] = {u(rng), u(rng), u(rng)};
        normalize(dir);
        for (int m = 0; m < 3; m++) { b.x[m] = 1e-4*u(rng); a.x[m] = b.x[m] + gap*dir[m]; }
        const double d[3] = {a.x[0]-b.x[0], a.x[1]-b.x[1], a.x[2]-b.x[2]};
        init_history(H[k], o.length_mode, d, a.r, b.r, types[k % 2]);
        for (int m = 0; m < HISTORY_SIZE; m++) Hs[k][m] = H[k][m];
      }
      int broke = 0, large_spin = 0;
      double C[BATCH_SIZE][4];
      for (int step = 0; step < 400; step++) {
        BondBatch B;
        B.n = nb;
        const bool cached = damping && step > 0;
        for (int k = 0; k < nb; k++) {
          Particle &a = P[2*k], &b = P[2*k+1];
          const bool wild = (k == 3 && step % 50 == 7);     // spin angles ~ 1 rad (std::cos/sin path)
          for (int m = 0; m < 3; m++) {
            a.v[m] = 0.05*u(rng) + (k % 2 == 0 ? 0.02 : 0.0); b.v[m] = 0.05*u(rng);
            a.w[m] = (wild ? 4e9 : 2e4)*u(rng); b.w[m] = 2e4*u(rng);
          }
          if (wild) large_spin++;
          if (k == 5 && step == 200) {                       // the bond flips
            for (int m = 0; m < 3; m++) a.x[m] = 2*b.x[m] - a.x[m];
          }
          for (int m = 0; m < 3; m++) { a.x[m] += 1e-9*a.v[m]; b.x[m] += 1e-9*b.v[m]; }
          for (int m = 0; m < 3; m++) {
            B.d[m][k] = a.x[m] - b.x[m]; B.dv[m][k] = a.v[m] - b.v[m];
            B.wi[m][k] = a.w[m]; B.wj[m][k] = b.w[m];
          }
          B.load(k, types[k % 2], a.r, b.r, H[k]);
          B.mi[k] = a.m; B.mj[k] = b.m;
          if (cached) {
            B.c_n[k] = C[k][0]; B.c_t[k] = C[k][1]; B.c_b[k] = C[k][2]; B.c_r[k] = C[k][3];
            B.mi[k] = B.mj[k] = std::nan("");
          }
        }
        B.damp_known = cached;
        update_batch(B, o, 1e-9, WANT_ALL);
        if (damping && step == 0)
          for (int k = 0; k < nb; k++) {
            C[k][0] = B.c_n[k]; C[k][1] = B.c_t[k]; C[k][2] = B.c_b[k]; C[k][3] = B.c_r[k];
            ASSERT_GT(C[k][0], 0.0);
          }
        for (int k = 0; k < nb; k++) {
          Particle &a = P[2*k], &b = P[2*k+1];
          if (history_broken(Hs[k])) continue;
          const double d[3] = {a.x[0]-b.x[0], a.x[1]-b.x[1], a.x[2]-b.x[2]};
          BondResult r;
          const bool ok = update_bond(types[k % 2], o, a.state(), b.state(), d, 1e-9, true, Hs[k], r);
          B.store(k, H[k]);
          ASSERT_EQ(B.broke[k] != 0, !ok) << "bond " << k << " step " << step;
          if (!ok) { broke++; continue; }
          const BondSection s = bond_section(types[k % 2].diameter, a.r, b.r);
          const double Ff = 1e-14*types[k % 2].E*s.A, Mf = Ff*s.R;
          expect_outputs_agree(B, k, r, Ff, Mf);
          expect_vec_agree(H[k] + H_FT, Hs[k] + H_FT, Ff, "F_t");
          expect_vec_agree(H[k] + H_MT, Hs[k] + H_MT, Mf, "M_t");
          expect_vec_agree(H[k] + H_MN, Hs[k] + H_MN, Mf, "M_n");
          // keep the two histories identical so rounding does not accumulate
          for (int m = 0; m < HISTORY_SIZE; m++) H[k][m] = Hs[k][m];
        }
        if (HasFailure()) return;
      }
      EXPECT_GT(broke, 0) << "no bond broke: the breakage branch was not exercised";
      EXPECT_GT(large_spin, 0);
    }
}

// a bond that sits still in every column position of a partly filled batch
// gives the same numbers whatever fills the other columns
TEST(Batch, ColumnAndFillDoNotMatter)
{
  Particle pi(12e-6), pj(9e-6);
  set3(pi.x, 24e-6, 3e-6, -2e-6);
  set3(pi.v, 0.01, -0.02, 0.03); set3(pi.w, 100.0, -50.0, 20.0); set3(pj.w, -30.0, 10.0, 5.0);
  const BondType t = make_type();
  const BondOptions o = make_opt(LENGTH_SURFACE);
  const double d[3] = {pi.x[0]-pj.x[0], pi.x[1]-pj.x[1], pi.x[2]-pj.x[2]};
  double h0[HISTORY_SIZE];
  init_history(h0, o.length_mode, d, pi.r, pj.r, t);
  h0[H_FT+1] = 1e-4; h0[H_MT+2] = 2e-10;
  double ref[HISTORY_SIZE];
  double Fref[3] = {0, 0, 0};
  for (int col = 0; col < BATCH_SIZE; col++)
    for (int fill = col + 1; fill <= BATCH_SIZE; fill += 5) {
      double h[HISTORY_SIZE];
      for (int k = 0; k < HISTORY_SIZE; k++) h[k] = h0[k];
      BondBatch B;
      run_in_batch(t, o, pi, pj, d, DT, h, col, fill, B);
      if (col == 0 && fill == 1) {
        for (int k = 0; k < HISTORY_SIZE; k++) ref[k] = h[k];
        for (int m = 0; m < 3; m++) Fref[m] = B.F[m][col];
        continue;
      }
      for (int k = 0; k < HISTORY_SIZE; k++) EXPECT_EQ(h[k], ref[k]) << col << " " << fill;
      for (int m = 0; m < 3; m++) EXPECT_EQ(B.F[m][col], Fref[m]);
    }
}
