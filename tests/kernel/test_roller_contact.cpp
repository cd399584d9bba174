/* ----------------------------------------------------------------------
   Unit tests of fix bend/roller's contact law src_plugin/bpm_roller_contact.h
   against the closed forms of a Hertzian sphere-cylinder contact:
     F_n = 4/3 E* R_e^(1/2) delta^(3/2),  R_e = sqrt(r R'),  R' = r R/(r + R),
     1/E* = (1 - nu_p^2)/E_p + (1 - nu_r^2)/E_r,
   the normal stiffness dF_n/d delta, Mindlin's tangential stiffness
   k_t = 8 G* sqrt(R_e delta), the Coulomb cap and the torque lever.
------------------------------------------------------------------------- */

#include <gtest/gtest.h>

#include <cmath>

#include "bpm_roller_contact.h"

using namespace BPM;

namespace {

const double R_ROLL = 2e-4, R_P = 15e-6;
const double E_P = 120e9, NU_P = 0.34, E_R = 200e9, NU_R = 0.3;
const double MASS = 1.2e-10, DT = 1e-9;

RollerContactLaw law(double mu = 0.0, double beta = 0.0)
{
  RollerContactLaw l;
  l.roller_radius = R_ROLL; l.E_r = E_R; l.nu_r = NU_R; l.mu = mu; l.beta = beta;
  return l;
}

double e_star() { return 1.0/((1 - NU_P*NU_P)/E_P + (1 - NU_R*NU_R)/E_R); }
double r_eff() { return std::sqrt(R_P*(R_P*R_ROLL/(R_P + R_ROLL))); }
double hertz(double delta) { return 4.0/3.0*e_star()*std::sqrt(r_eff())*std::pow(delta, 1.5); }
double g_star()
{
  const double Gp = E_P/(2*(1 + NU_P)), Gr = E_R/(2*(1 + NU_R));
  return 1.0/((2 - NU_P)/Gp + (2 - NU_R)/Gr);
}

// particle center at distance R_ROLL + R_P - delta from the axis, along dir (unit, normal to y)
void place(double delta, const double *dir, double *d)
{
  for (int k = 0; k < 3; k++) d[k] = (R_ROLL + R_P - delta)*dir[k];
}

} // namespace

TEST(RollerContact, HertzNormalForceAlongTheNormal)
{
  const double dir[3] = {0.6, 0.0, -0.8};
  const double zero[3] = {0, 0, 0};
  for (double delta : {1e-9, 5e-8, 3e-7}) {
    double d[3], s[3] = {0, 0, 0};
    place(delta, dir, d);
    const RollerContactResult c = roller_contact(law(), d, R_P, E_P, NU_P, MASS, zero, NULL,
                                                 DT, true, s);
    ASSERT_TRUE(c.touching);
    for (int k = 0; k < 3; k++) {
      EXPECT_NEAR(c.F[k], hertz(delta)*dir[k], 1e-9*hertz(delta));
      EXPECT_EQ(c.T[k], 0.0);
    }
  }
}

TEST(RollerContact, NoOverlapNoForceAndSpringReset)
{
  const double dir[3] = {0, 0, 1}, zero[3] = {0, 0, 0};
  double d[3], s[3] = {1e-9, 2e-9, 0};
  place(-1e-9, dir, d);
  const RollerContactResult c = roller_contact(law(0.5), d, R_P, E_P, NU_P, MASS, zero, NULL,
                                               DT, true, s);
  EXPECT_FALSE(c.touching);
  for (int k = 0; k < 3; k++) { EXPECT_EQ(c.F[k], 0.0); EXPECT_EQ(s[k], 0.0); }
}

// damping: BETA times the critical damping 2 sqrt(k_n m) of the tangent
// stiffness k_n = dF_n/d delta (here by a central difference of the closed form)
TEST(RollerContact, DampingUsesTheTangentStiffness)
{
  const double dir[3] = {0, 0, 1}, beta = 0.2, delta = 1e-7, vn = -0.01;   // approaching
  const double v[3] = {0, 0, vn};
  double d[3], s[3] = {0, 0, 0};
  place(delta, dir, d);
  const RollerContactResult c = roller_contact(law(0.0, beta), d, R_P, E_P, NU_P, MASS, v,
                                               NULL, DT, true, s);
  const double h = 1e-4*delta;
  const double kn = (hertz(delta + h) - hertz(delta - h))/(2*h);
  EXPECT_NEAR(c.F[2], hertz(delta) - beta*2*std::sqrt(kn*MASS)*vn, 1e-6*hertz(delta));
  // separating fast: the normal force never pulls
  const double away[3] = {0, 0, 1e3};
  const RollerContactResult c2 = roller_contact(law(0.0, beta), d, R_P, E_P, NU_P, MASS, away,
                                                NULL, DT, true, s);
  EXPECT_EQ(c2.F[2], 0.0);
}

// a small tangential slip: F_t = -k_t v_t dt, torque (-(r - delta/2) n) x F_t
TEST(RollerContact, TangentialSpringAndLever)
{
  const double dir[3] = {0, 0, 1}, delta = 2e-7, vt = 1e-3;
  const double v[3] = {vt, 0, 0};
  double d[3], s[3] = {0, 0, 0};
  place(delta, dir, d);
  const RollerContactResult c = roller_contact(law(0.5), d, R_P, E_P, NU_P, MASS, v, NULL,
                                               DT, true, s);
  const double kt = 8*g_star()*std::sqrt(r_eff()*delta);
  const double Ft = -kt*vt*DT;
  EXPECT_NEAR(c.F[0], Ft, 1e-9*std::fabs(Ft));
  EXPECT_NEAR(c.F[2], hertz(delta), 1e-9*hertz(delta));
  // lever -(r - delta/2) e_z  x  (Ft e_x) = -(r - delta/2) Ft e_y
  EXPECT_NEAR(c.T[1], -(R_P - 0.5*delta)*Ft, 1e-9*std::fabs(R_P*Ft));
  EXPECT_EQ(c.T[0], 0.0);
  EXPECT_EQ(c.T[2], 0.0);
  // without increment (setup) the spring is unchanged and gives the same force
  const double s_before = s[0];
  const RollerContactResult c2 = roller_contact(law(0.5), d, R_P, E_P, NU_P, MASS, v, NULL,
                                                DT, false, s);
  EXPECT_EQ(s[0], s_before);
  EXPECT_EQ(c2.F[0], c.F[0]);
}

// a large slip is capped at mu F_n (Coulomb), the spring shortened to match
TEST(RollerContact, CoulombCap)
{
  const double dir[3] = {0, 0, 1}, delta = 1e-8, mu = 0.3;
  const double v[3] = {0, 50.0, 0};
  double d[3], s[3] = {0, 0, 0};
  place(delta, dir, d);
  const RollerContactResult c = roller_contact(law(mu), d, R_P, E_P, NU_P, MASS, v, NULL,
                                               DT, true, s);
  EXPECT_NEAR(c.F[1], -mu*hertz(delta), 1e-9*hertz(delta));
  const double kt = 8*g_star()*std::sqrt(r_eff()*delta);
  EXPECT_NEAR(s[1], mu*hertz(delta)/kt, 1e-9*mu*hertz(delta)/kt);
}

// rolling without slip (contact point at rest: v = omega x (r - delta/2) n)
// loads no tangential spring
TEST(RollerContact, RollingWithoutSlipHasNoFriction)
{
  const double dir[3] = {0, 0, 1}, delta = 1e-7;
  const double w[3] = {0, 2e3, 0};
  const double cri = R_P - 0.5*delta;
  // omega x (cri n) with n = e_z: (w_y cri, 0, 0)
  const double v[3] = {w[1]*cri, 0, 0};
  double d[3], s[3] = {0, 0, 0};
  place(delta, dir, d);
  const RollerContactResult c = roller_contact(law(0.5), d, R_P, E_P, NU_P, MASS, v, w,
                                               DT, true, s);
  EXPECT_NEAR(c.F[0], 0.0, 1e-12*hertz(delta));
  EXPECT_NEAR(s[0], 0.0, 1e-25);
}
