/* ----------------------------------------------------------------------
   Unit tests of the musen/viscoelastic kernel src_plugin/bpm_bond_viscoelastic.h
   (standard linear solid per mode: elastic arm E_inf = (1 - ratio) E_b in
   parallel with a Maxwell arm E_1 = ratio E_b, relaxation time tau).

   Expected values are closed forms of the SLS, derived by hand here:
   - relaxation after a strain ramp of duration t_r (rate r = eps0/t_r):
       sigma(t) = E_inf eps(t) + sigma_M(t),
       sigma_M(t_r) = E_1 r tau (1 - exp(-t_r/tau)),
       sigma_M(t > t_r) = sigma_M(t_r) exp(-(t - t_r)/tau)
     (t_r -> 0: the relaxation modulus E(t) = E_inf + E_1 exp(-t/tau));
   - creep under a constant stress sigma0 applied at t = 0:
       eps(t) = sigma0 [1/E_inf - E_1/(E_inf E_b) exp(-t/tau_c)],
       tau_c = tau E_b/E_inf (the retardation time);
   - energy dissipated per cycle of eps = eps0 sin(w t) in steady state:
       W = pi E'' eps0^2 (A L0),  E''(w) = E_1 w tau/(1 + w^2 tau^2);
   - the elastic limits: ratio = 0 is musen/elastic bit for bit, tau -> inf
     is musen/elastic with the instantaneous modulus E_b.
------------------------------------------------------------------------- */

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "bpm_bond_batch.h"
#include "bpm_bond_viscoelastic.h"

using namespace BPM;

namespace {

const double PI = 3.14159265358979323846;
const double E_B = 6.0e9, NU = 0.3, DB = 20.0e-6, DT = 1.0e-9;
const double STRONG = 1.0e300;
const double R_I = 15e-6, R_J = 15e-6;   // bond section: D = D_b = 20 um

double section_A() { return PI*0.25*DB*DB; }
double section_J() { return PI*std::pow(0.5*DB, 4)/2.0; }

BondType elastic_type(double E = E_B, double sn = STRONG, double st = STRONG)
{
  BondType t;
  t.E = E; t.nu = NU; t.G = E/(2.0*(1.0 + NU));
  t.sigma_n = sn; t.sigma_t = st; t.diameter = DB;
  return t;
}

ViscoType visco_type(double tau, double ratio, double sn = STRONG, double st = STRONG)
{
  ViscoType v;
  v.elastic = elastic_type(E_B, sn, st);
  v.tau = tau; v.ratio = ratio;
  return v;
}

BondOptions options(int length_mode = LENGTH_CENTER, int rotation = ROTATION_OBJECTIVE,
                    bool breakable = false, double damping = 0.0)
{
  BondOptions o;
  o.length_mode = length_mode; o.rotation_mode = rotation;
  o.breakable = breakable; o.damping = damping;
  return o;
}

// one bond in lane 0 of a batch; kinematics of particle i, j at rest at the origin
struct ViscoPair {
  ViscoType t;
  BondOptions o;
  double h[VISCO_HISTORY_SIZE];
  ViscoBatch B;
  ViscoPair(const ViscoType &tt, const BondOptions &oo, double L) : t(tt), o(oo)
  {
    const double d[3] = {L, 0.0, 0.0};
    init_visco_history(h, o.length_mode, d, R_I, R_J, t);
  }
  // i at (x, 0, 0) moving with vx, spins wi, wj; one update with increment
  void step(double x, double vx, const double *wi, const double *wj)
  {
    B.n = 1;
    for (int a = 0; a < 3; a++) {
      B.d[a][0] = a == 0 ? x : 0.0;
      B.dv[a][0] = a == 0 ? vx : 0.0;
      B.wi[a][0] = wi ? wi[a] : 0.0;
      B.wj[a][0] = wj ? wj[a] : 0.0;
    }
    B.load(0, t, R_I, R_J, h);
    B.mi[0] = B.mj[0] = 1e-10;
    update_batch_visco(B, o, DT, WANT_ALL, true);
    B.store(0, h);
  }
  double tension() const { return B.normal_force[0]; }   // > 0 in tension
  double torsion_x() const { return B.Ti[0][0]; }        // moment on i about the bond axis
};

} // namespace

// =====================================================================
// elastic limits
// =====================================================================

// random kinematics, both rotation modes, damping, breakage: ratio = 0 gives
// exactly the numbers of musen/elastic's kernel
TEST(ViscoElasticLimit, RatioZeroIsMusenElasticBitForBit)
{
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int mode = 0; mode < 4; mode++) {
    const BondOptions o = options(mode % 2 ? LENGTH_SURFACE : LENGTH_CENTER,
                                  mode / 2 ? ROTATION_MUSEN : ROTATION_OBJECTIVE, true,
                                  mode == 1 ? 0.2 : 0.0);
    const ViscoType vt = visco_type(3e-7, 0.0, 2e6, 1.5e6);
    const int nb = BATCH_SIZE - 2;
    double He[BATCH_SIZE][HISTORY_SIZE], Hv[BATCH_SIZE][VISCO_HISTORY_SIZE];
    double xi[BATCH_SIZE][3];
    for (int k = 0; k < nb; k++) {
      double dir[3] = {1.0, 0.2*u(rng), 0.2*u(rng)};
      const double l = std::sqrt(dir[0]*dir[0] + dir[1]*dir[1] + dir[2]*dir[2]);
      for (int a = 0; a < 3; a++) xi[k][a] = 31e-6*dir[a]/l;
      init_history(He[k], o.length_mode, xi[k], R_I, R_J, vt.elastic);
      init_visco_history(Hv[k], o.length_mode, xi[k], R_I, R_J, vt);
    }
    int broke = 0;
    for (int step = 0; step < 300; step++) {
      BondBatch Be;
      ViscoBatch Bv;
      Be.n = Bv.n = nb;
      for (int k = 0; k < nb; k++) {
        double v[3], wi[3], wj[3];
        for (int a = 0; a < 3; a++) {
          v[a] = 0.05*u(rng) + (k % 3 == 0 ? 0.03 : 0.0);
          wi[a] = 3e4*u(rng); wj[a] = 3e4*u(rng);
          xi[k][a] += DT*v[a];
        }
        for (int a = 0; a < 3; a++) {
          Be.d[a][k] = Bv.d[a][k] = xi[k][a];
          Be.dv[a][k] = Bv.dv[a][k] = v[a];
          Be.wi[a][k] = Bv.wi[a][k] = wi[a];
          Be.wj[a][k] = Bv.wj[a][k] = wj[a];
        }
        Be.mi[k] = Bv.mi[k] = 2e-11; Be.mj[k] = Bv.mj[k] = 3e-11;
        Be.load(k, vt.elastic, R_I, R_J, He[k]);
        Bv.load(k, vt, R_I, R_J, Hv[k]);
      }
      update_batch(Be, o, DT, WANT_ALL, step % 7 != 3);       // some steps without increment
      update_batch_visco(Bv, o, DT, WANT_ALL, step % 7 != 3);
      for (int k = 0; k < nb; k++) {
        if (history_broken(He[k])) continue;
        ASSERT_EQ(Be.broke[k], Bv.broke[k]) << "bond " << k << " step " << step;
        for (int a = 0; a < 3; a++) {
          EXPECT_EQ(Be.F[a][k], Bv.F[a][k]);
          EXPECT_EQ(Be.Ti[a][k], Bv.Ti[a][k]);
          EXPECT_EQ(Be.Tj[a][k], Bv.Tj[a][k]);
        }
        EXPECT_EQ(Be.energy[k], Bv.energy[k]);
        EXPECT_EQ(Be.sigma[k], Bv.sigma[k]);
        EXPECT_EQ(Be.tau[k], Bv.tau[k]);
        Be.store(k, He[k]);
        Bv.store(k, Hv[k]);
        for (int c = 0; c < HISTORY_SIZE; c++) EXPECT_EQ(He[k][c], Hv[k][c]);
        if (Be.broke[k]) broke++;
      }
      if (HasFailure()) return;
    }
    if (o.breakable && mode == 0) { EXPECT_GT(broke, 0) << "breakage not exercised"; }
  }
}

// tau far above the time scale of the motion: the Maxwell arm does not
// relax, and the bond is musen/elastic with E_b = E_inf + E_1
TEST(ViscoElasticLimit, LongTauIsElasticWithInstantaneousModulus)
{
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const BondOptions o = options(LENGTH_SURFACE);
  const ViscoType vt = visco_type(1.0e9, 0.6);
  const BondType et = elastic_type();
  double He[HISTORY_SIZE], Hv[VISCO_HISTORY_SIZE];
  double xi[3] = {30.5e-6, 1e-6, -2e-6};
  init_history(He, o.length_mode, xi, R_I, R_J, et);
  init_visco_history(Hv, o.length_mode, xi, R_I, R_J, vt);
  for (int step = 0; step < 500; step++) {
    BondBatch Be;
    ViscoBatch Bv;
    Be.n = Bv.n = 1;
    for (int a = 0; a < 3; a++) {
      const double v = 0.1*u(rng) + 0.05;
      xi[a] += DT*v;
      Be.d[a][0] = Bv.d[a][0] = xi[a];
      Be.dv[a][0] = Bv.dv[a][0] = v;
      Be.wi[a][0] = Bv.wi[a][0] = 5e4*u(rng);
      Be.wj[a][0] = Bv.wj[a][0] = 5e4*u(rng);
    }
    Be.load(0, et, R_I, R_J, He);
    Bv.load(0, vt, R_I, R_J, Hv);
    update_batch(Be, o, DT, WANT_ALL);
    update_batch_visco(Bv, o, DT, WANT_ALL);
    Be.store(0, He);
    Bv.store(0, Hv);
    const double Fs = std::sqrt(Be.F[0][0]*Be.F[0][0] + Be.F[1][0]*Be.F[1][0] +
                                Be.F[2][0]*Be.F[2][0]);
    const double Ms = std::sqrt(Be.Ti[0][0]*Be.Ti[0][0] + Be.Ti[1][0]*Be.Ti[1][0] +
                                Be.Ti[2][0]*Be.Ti[2][0]);
    for (int a = 0; a < 3; a++) {
      EXPECT_NEAR(Bv.F[a][0], Be.F[a][0], 1e-12*Fs);
      EXPECT_NEAR(Bv.Ti[a][0], Be.Ti[a][0], 1e-12*Ms);
    }
    EXPECT_NEAR(Bv.energy[0], Be.energy[0], 1e-12*Be.energy[0]);
  }
}

// =====================================================================
// stress relaxation: normal mode and torsion
// =====================================================================

// a strain ramp over n_ramp steps, then held: the tension follows the SLS
// closed form, for tau well above, near and below the time step
TEST(ViscoRelaxation, NormalForceAfterStrainRamp)
{
  const double ratios[2] = {0.4, 0.9};
  const double taus[3] = {5e-7, 3e-9, 3e-10};    // tau/dt = 500, 3, 0.3
  const int ramps[2] = {1, 20};
  const double L0 = 31e-6, eps0 = 1e-4, A = section_A();
  for (double ratio : ratios)
    for (double tau : taus)
      for (int n_ramp : ramps) {
        ViscoPair p(visco_type(tau, ratio), options(), L0);
        const double Einf = (1.0 - ratio)*E_B, E1 = ratio*E_B;
        const double t_r = n_ramp*DT, rate = eps0/t_r;
        const double sM_r = E1*rate*tau*(1.0 - std::exp(-t_r/tau));
        const int n_hold = std::max(2000, (int) (40.0*tau/DT));   // to full relaxation
        for (int n = 1; n <= n_ramp + n_hold; n++) {
          const double t = n*DT;
          const bool ramping = n <= n_ramp;
          const double eps = ramping ? rate*t : eps0;
          p.step(L0*(1.0 + eps), ramping ? rate*L0 : 0.0, NULL, NULL);
          const double sM = ramping ? E1*rate*tau*(1.0 - std::exp(-t/tau))
                                    : sM_r*std::exp(-(t - t_r)/tau);
          const double expected = A*(Einf*eps + sM);
          ASSERT_NEAR(p.tension(), expected, 1e-9*A*E_B*eps0)
            << "ratio " << ratio << " tau " << tau << " ramp " << n_ramp << " step " << n;
        }
        // fully relaxed: the elastic arm alone
        EXPECT_NEAR(p.tension(), A*Einf*eps0, 1e-6*A*E_B*eps0);
      }
}

// a one-step ramp is a step strain: E(t) = E_inf + E_1 exp(-t/tau), t from
// the middle of the ramp step, to O((dt/tau)^2)
TEST(ViscoRelaxation, StepStrainFollowsTheRelaxationModulus)
{
  const double tau = 2e-7, ratio = 0.7, L0 = 31e-6, eps0 = 2e-4, A = section_A();
  ViscoPair p(visco_type(tau, ratio), options(), L0);
  const double Einf = (1.0 - ratio)*E_B, E1 = ratio*E_B;
  p.step(L0*(1.0 + eps0), eps0*L0/DT, NULL, NULL);
  for (int n = 1; n < 2000; n++) {
    const double t = (n - 0.5)*DT;
    const double E_t = Einf + E1*std::exp(-t/tau);
    EXPECT_NEAR(p.tension()/(A*eps0), E_t, 0.1*E_B*(DT/tau)*(DT/tau)) << "step " << n;
    p.step(L0*(1.0 + eps0), 0.0, NULL, NULL);
  }
}

// twist about the bond axis (w_i = -w_j along n, no tangential motion) for
// n_ramp steps, then held: the torsion moment relaxes as G_inf + G_1 e^{-t/tau}
TEST(ViscoRelaxation, TorsionMomentAfterTwistRamp)
{
  const double tau = 4e-8, ratio = 0.5, L0 = 31e-6, J = section_J();
  const double G = E_B/(2.0*(1.0 + NU)), Ginf = (1.0 - ratio)*G, G1 = ratio*G;
  const double theta0 = 1e-4;
  for (int n_ramp : {1, 10}) {
    ViscoPair p(visco_type(tau, ratio), options(), L0);
    const double t_r = n_ramp*DT, rate = theta0/t_r;   // twist rate w_i - w_j
    const double wi[3] = {0.5*rate, 0, 0}, wj[3] = {-0.5*rate, 0, 0}, still[3] = {0, 0, 0};
    const double MM_r = G1*J/L0*rate*tau*(1.0 - std::exp(-t_r/tau));
    for (int n = 1; n <= n_ramp + 1000; n++) {
      const double t = n*DT;
      const bool ramping = n <= n_ramp;
      p.step(L0, 0.0, ramping ? wi : still, ramping ? wj : still);
      const double theta = ramping ? rate*t : theta0;
      const double MM = ramping ? G1*J/L0*rate*tau*(1.0 - std::exp(-t/tau))
                                : MM_r*std::exp(-(t - t_r)/tau);
      // the moment on i resists the twist: -(k_inf theta + M_Maxwell)
      const double expected = -(Ginf*J/L0*theta + MM);
      ASSERT_NEAR(p.torsion_x(), expected, 1e-9*G*J/L0*theta0) << "step " << n;
      EXPECT_NEAR(p.B.Mn_abs[0], std::fabs(expected), 1e-9*G*J/L0*theta0);
    }
    EXPECT_NEAR(p.torsion_x(), -Ginf*J/L0*theta0, 1e-6*G*J/L0*theta0);
  }
}

// =====================================================================
// creep under a constant tensile force
// =====================================================================

// each step the pair's length is the one whose tension equals F0 (found
// with the kernel itself: the tension is affine in the length within a
// step, so two trial updates on copies of the history give it exactly)
TEST(ViscoCreep, ConstantLoadFollowsTheCreepCompliance)
{
  const double tau = 1e-7, ratio = 0.6, L0 = 31e-6, A = section_A();
  const double Einf = (1.0 - ratio)*E_B, E1 = ratio*E_B;
  const double sigma0 = 2e5, F0 = sigma0*A;
  const double tau_c = tau*E_B/Einf;
  ViscoPair p(visco_type(tau, ratio), options(), L0);
  double L = L0;
  const int nsteps = 6000;     // 2.4 tau_c
  double max_dev = 0.0;
  for (int n = 1; n <= nsteps; n++) {
    double trial[2] = {L, L*(1.0 + 1e-5)}, tension[2];
    for (int k = 0; k < 2; k++) {
      ViscoPair q = p;
      q.step(trial[k], (trial[k] - L)/DT, NULL, NULL);
      tension[k] = q.tension();
    }
    const double Ln = trial[0] + (F0 - tension[0])*(trial[1] - trial[0])/(tension[1] - tension[0]);
    p.step(Ln, (Ln - L)/DT, NULL, NULL);
    ASSERT_NEAR(p.tension(), F0, 1e-9*F0);
    L = Ln;
    // the load is applied during the first step: t from its middle
    const double t = (n - 0.5)*DT;
    const double eps_closed = sigma0*(1.0/Einf - E1/(Einf*E_B)*std::exp(-t/tau_c));
    const double eps = (L - L0)/L0;
    const double dev = std::fabs(eps - eps_closed)/(sigma0*E1/(Einf*E_B));
    if (dev > max_dev) max_dev = dev;
  }
  // O(dt/tau) discretisation of the load step; the creep itself is ~1
  EXPECT_LT(max_dev, 2.0*DT/tau);
  // almost fully crept at 2.4 tau_c: well beyond the instantaneous strain
  EXPECT_GT((L - L0)/L0, 0.9*sigma0/Einf);
}

// =====================================================================
// dissipation per cycle = pi E'' eps0^2 (A L0)
// =====================================================================

TEST(ViscoDissipation, NormalCycleLossModulus)
{
  const double tau = 2e-7, ratio = 0.5, L0 = 31e-6, eps0 = 1e-4, A = section_A();
  const double E1 = ratio*E_B;
  for (double wtau : {0.3, 1.0, 3.0}) {
    const double w = wtau/tau, period = 2.0*PI/w;
    const int per_cycle = (int) std::lround(period/DT);
    const double wd = 2.0*PI/(per_cycle*DT);    // an integer number of steps per cycle
    ViscoPair p(visco_type(tau, ratio), options(), L0);
    const int ncycles = 8;
    double W = 0.0, N_prev = 0.0, L_prev = L0;
    for (int n = 1; n <= ncycles*per_cycle; n++) {
      const double t = n*DT;
      const double L = L0*(1.0 + eps0*std::sin(wd*t));
      p.step(L, L0*eps0*wd*std::cos(wd*t), NULL, NULL);
      const double N = p.tension();
      if (n > (ncycles - 1)*per_cycle) W += 0.5*(N + N_prev)*(L - L_prev);   // last cycle
      N_prev = N; L_prev = L;
    }
    const double wt = wd*tau;
    const double E2 = E1*wt/(1.0 + wt*wt);
    EXPECT_NEAR(W, PI*E2*eps0*eps0*A*L0, 1e-4*PI*E2*eps0*eps0*A*L0) << "w tau " << wtau;
  }
}

TEST(ViscoDissipation, TorsionCycleLossModulus)
{
  const double tau = 1e-7, ratio = 0.8, L0 = 31e-6, theta0 = 2e-4, J = section_J();
  const double G1 = ratio*E_B/(2.0*(1.0 + NU)), k1 = G1*J/L0;
  const double wtau = 1.0, w = wtau/tau;
  const int per_cycle = (int) std::lround(2.0*PI/w/DT);
  const double wd = 2.0*PI/(per_cycle*DT);
  ViscoPair p(visco_type(tau, ratio), options(), L0);
  const int ncycles = 8;
  double W = 0.0;
  for (int n = 1; n <= ncycles*per_cycle; n++) {
    const double t = (n - 0.5)*DT;     // the twist rate of step n, at its middle
    const double rate = theta0*wd*std::cos(wd*t);
    const double M_prev = p.torsion_x();
    const double wi[3] = {0.5*rate, 0, 0}, wj[3] = {-0.5*rate, 0, 0};
    p.step(L0, 0.0, wi, wj);
    // work done on the bond: -(moment on i) dtheta, the moment averaged over the step
    if (n > (ncycles - 1)*per_cycle) W -= 0.5*(p.torsion_x() + M_prev)*rate*DT;
  }
  const double wt = wd*tau;
  const double expected = PI*k1*wt/(1.0 + wt*wt)*theta0*theta0;
  EXPECT_NEAR(W, expected, 1e-4*expected);
}

// =====================================================================
// breakage on the total stresses
// =====================================================================

// a fast stretch loads both arms: the bond breaks at sigma_n on the total
// (instantaneous) stress, earlier than the elastic arm alone would
TEST(ViscoBreakage, TotalStressDecides)
{
  const double tau = 1e-3, ratio = 0.75, L0 = 31e-6, sn = 3e6;
  ViscoPair p(visco_type(tau, ratio, sn, STRONG), options(LENGTH_CENTER, ROTATION_OBJECTIVE,
                                                          true), L0);
  const double rate = 1e-4/DT;     // strain per second
  int broke_at = -1;
  for (int n = 1; n <= 200 && broke_at < 0; n++) {
    p.step(L0*(1.0 + rate*n*DT), rate*L0, NULL, NULL);
    if (p.B.broke[0]) broke_at = n;
  }
  // tau >> test duration: the total modulus is ~E_b, the strain at break sn/E_b
  const double eps_break = sn/E_B;
  ASSERT_GT(broke_at, 0);
  EXPECT_NEAR(broke_at*rate*DT, eps_break, 1.5*rate*DT);
  EXPECT_TRUE(history_broken(p.h));
  EXPECT_EQ(p.B.F[0][0], 0.0);
}
