/* ----------------------------------------------------------------------
   Unit tests of the musen/kelvin kernel src_plugin/bpm_bond_kelvin.h
   (Kelvin-Voigt per mode: the musen/elastic spring k in parallel with a
   dashpot k t_d), against closed forms derived by hand:
   - creep under a constant stress sigma0: eps(t) = sigma0/E (1 - e^{-t/t_d});
   - work per cycle of eps0 sin(w t): pi E w t_d eps0^2 (A L0), the loss
     modulus E'' = E w t_d (torsion: pi k w t_d theta0^2);
   - a constant bending rate w_t adds the dashpot moment -(E I/L0) t_d w_t;
   - t_d = 0 is musen/elastic bit for bit.
------------------------------------------------------------------------- */

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "bpm_bond_batch.h"
#include "bpm_bond_kelvin.h"

using namespace BPM;

namespace {

const double PI = 3.14159265358979323846;
const double E_B = 6.0e9, NU = 0.3, DB = 20.0e-6, DT = 1.0e-9, STRONG = 1.0e300;
const double R_P = 15e-6;

double section_A() { return PI*0.25*DB*DB; }
double section_I() { return PI*std::pow(0.5*DB, 4)/4.0; }
double section_J() { return 2.0*section_I(); }

KelvinType kelvin_type(double t_d, double sn = STRONG, double st = STRONG)
{
  KelvinType k;
  k.elastic.E = E_B; k.elastic.nu = NU; k.elastic.G = E_B/(2.0*(1.0 + NU));
  k.elastic.sigma_n = sn; k.elastic.sigma_t = st; k.elastic.diameter = DB;
  k.t_d = t_d;
  return k;
}

BondOptions options(int length_mode = LENGTH_CENTER, int rotation = ROTATION_OBJECTIVE,
                    bool breakable = false, double damping = 0.0)
{
  BondOptions o;
  o.length_mode = length_mode; o.rotation_mode = rotation;
  o.breakable = breakable; o.damping = damping;
  return o;
}

struct KelvinPair {
  KelvinType t;
  BondOptions o;
  double h[HISTORY_SIZE];
  KelvinBatch B;
  KelvinPair(const KelvinType &tt, const BondOptions &oo, double L) : t(tt), o(oo)
  {
    const double d[3] = {L, 0.0, 0.0};
    init_history(h, o.length_mode, d, R_P, R_P, t.elastic);
  }
  void step(double x, double vx, const double *wi, const double *wj)
  {
    B.n = 1;
    for (int a = 0; a < 3; a++) {
      B.d[a][0] = a == 0 ? x : 0.0;
      B.dv[a][0] = a == 0 ? vx : 0.0;
      B.wi[a][0] = wi ? wi[a] : 0.0;
      B.wj[a][0] = wj ? wj[a] : 0.0;
    }
    B.load(0, t, R_P, R_P, h);
    B.mi[0] = B.mj[0] = 1e-10;
    update_batch_kelvin(B, o, DT, WANT_ALL, true);
    B.store(0, h);
  }
  double tension() const { return B.normal_force[0]; }
};

} // namespace

TEST(KelvinElasticLimit, ZeroRetardationIsMusenElasticBitForBit)
{
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int mode = 0; mode < 4; mode++) {
    const BondOptions o = options(mode % 2 ? LENGTH_SURFACE : LENGTH_CENTER,
                                  mode / 2 ? ROTATION_MUSEN : ROTATION_OBJECTIVE, true,
                                  mode == 1 ? 0.2 : 0.0);
    const KelvinType kt = kelvin_type(0.0, 2e6, 1.5e6);
    const int nb = BATCH_SIZE - 1;
    double He[BATCH_SIZE][HISTORY_SIZE], Hk[BATCH_SIZE][HISTORY_SIZE], xi[BATCH_SIZE][3];
    for (int k = 0; k < nb; k++) {
      double dir[3] = {1.0, 0.2*u(rng), 0.2*u(rng)};
      const double l = std::sqrt(dir[0]*dir[0] + dir[1]*dir[1] + dir[2]*dir[2]);
      for (int a = 0; a < 3; a++) xi[k][a] = 31e-6*dir[a]/l;
      init_history(He[k], o.length_mode, xi[k], R_P, R_P, kt.elastic);
      init_history(Hk[k], o.length_mode, xi[k], R_P, R_P, kt.elastic);
    }
    for (int step = 0; step < 300; step++) {
      BondBatch Be;
      KelvinBatch Bk;
      Be.n = Bk.n = nb;
      for (int k = 0; k < nb; k++) {
        double v[3], wi[3], wj[3];
        for (int a = 0; a < 3; a++) {
          v[a] = 0.05*u(rng) + (k % 3 == 0 ? 0.03 : 0.0);
          wi[a] = 3e4*u(rng); wj[a] = 3e4*u(rng);
          xi[k][a] += DT*v[a];
        }
        for (int a = 0; a < 3; a++) {
          Be.d[a][k] = Bk.d[a][k] = xi[k][a];
          Be.dv[a][k] = Bk.dv[a][k] = v[a];
          Be.wi[a][k] = Bk.wi[a][k] = wi[a];
          Be.wj[a][k] = Bk.wj[a][k] = wj[a];
        }
        Be.mi[k] = Bk.mi[k] = 2e-11; Be.mj[k] = Bk.mj[k] = 3e-11;
        Be.load(k, kt.elastic, R_P, R_P, He[k]);
        Bk.load(k, kt, R_P, R_P, Hk[k]);
      }
      update_batch(Be, o, DT, WANT_ALL, step % 5 != 2);
      update_batch_kelvin(Bk, o, DT, WANT_ALL, step % 5 != 2);
      for (int k = 0; k < nb; k++) {
        if (history_broken(He[k])) continue;
        ASSERT_EQ(Be.broke[k], Bk.broke[k]);
        for (int a = 0; a < 3; a++) {
          EXPECT_EQ(Be.F[a][k], Bk.F[a][k]);
          EXPECT_EQ(Be.Ti[a][k], Bk.Ti[a][k]);
          EXPECT_EQ(Be.Tj[a][k], Bk.Tj[a][k]);
        }
        EXPECT_EQ(Be.energy[k], Bk.energy[k]);
        Be.store(k, He[k]);
        Bk.store(k, Hk[k]);
        for (int c = 0; c < HISTORY_SIZE; c++) EXPECT_EQ(He[k][c], Hk[k][c]);
      }
      if (HasFailure()) return;
    }
  }
}

// each step the length whose tension is F0 (two trial updates on copies:
// the tension is affine in the length within a step)
TEST(KelvinCreep, ConstantLoadFollowsTheRetardedResponse)
{
  const double t_d = 1e-7, L0 = 31e-6, A = section_A(), sigma0 = 3e5, F0 = sigma0*A;
  KelvinPair p(kelvin_type(t_d), options(), L0);
  double L = L0, max_dev = 0.0;
  for (int n = 1; n <= 800; n++) {
    double trial[2] = {L, L*(1.0 + 1e-5)}, tension[2];
    for (int k = 0; k < 2; k++) {
      KelvinPair q = p;
      q.step(trial[k], (trial[k] - L)/DT, NULL, NULL);
      tension[k] = q.tension();
    }
    const double Ln = trial[0] + (F0 - tension[0])*(trial[1] - trial[0])/(tension[1] - tension[0]);
    p.step(Ln, (Ln - L)/DT, NULL, NULL);
    ASSERT_NEAR(p.tension(), F0, 1e-9*F0);
    L = Ln;
    const double t = (n - 0.5)*DT;     // the rate of step n is its mean rate: its middle
    const double eps_closed = sigma0/E_B*(1.0 - std::exp(-t/t_d));
    const double dev = std::fabs((L - L0)/L0 - eps_closed)/(sigma0/E_B);
    if (dev > max_dev) max_dev = dev;
  }
  EXPECT_LT(max_dev, DT/t_d);
  EXPECT_NEAR((L - L0)/L0, sigma0/E_B, 1e-3*sigma0/E_B);   // 8 t_d: crept fully
}

TEST(KelvinDissipation, NormalAndTorsionCycles)
{
  const double t_d = 5e-8, L0 = 31e-6, eps0 = 1e-4, theta0 = 2e-4, A = section_A();
  const double w = 2.0*PI/(4000*DT);    // 4000 steps per cycle
  KelvinPair p(kelvin_type(t_d), options(), L0);
  double W = 0.0, N_prev = 0.0, L_prev = L0;
  for (int n = 1; n <= 2*4000; n++) {
    const double t = n*DT;
    const double L = L0*(1.0 + eps0*std::sin(w*t));
    p.step(L, L0*eps0*w*std::cos(w*t), NULL, NULL);
    if (n > 4000) W += 0.5*(p.tension() + N_prev)*(L - L_prev);
    N_prev = p.tension(); L_prev = L;
  }
  const double expected = PI*E_B*w*t_d*eps0*eps0*A*L0;
  EXPECT_NEAR(W, expected, 1e-4*expected);

  KelvinPair q(kelvin_type(t_d), options(), L0);
  const double k_tor = E_B/(2.0*(1.0 + NU))*section_J()/L0;
  double Wt = 0.0;
  for (int n = 1; n <= 2*4000; n++) {
    const double rate = theta0*w*std::cos(w*(n - 0.5)*DT);
    const double M_prev = q.B.Ti[0][0];
    const double wi[3] = {0.5*rate, 0, 0}, wj[3] = {-0.5*rate, 0, 0};
    q.step(L0, 0.0, wi, wj);
    if (n > 4000) Wt -= 0.5*(q.B.Ti[0][0] + M_prev)*rate*DT;
  }
  const double expected_t = PI*k_tor*w*t_d*theta0*theta0;
  EXPECT_NEAR(Wt, expected_t, 2e-3*expected_t);
}

// a steady bending rate: the moment is the spring's k_b theta plus the
// dashpot's k_b t_d w_t (about y, bond along x: M_y = -k_b (theta + t_d w))
TEST(KelvinDashpot, BendingRateAddsTheDashpotMoment)
{
  const double t_d = 3e-8, L0 = 31e-6, w = 50.0;
  const double kb = E_B*section_I()/L0;
  KelvinPair p(kelvin_type(t_d), options(), L0);
  const double wi[3] = {0, 0.5*w, 0}, wj[3] = {0, -0.5*w, 0};
  for (int n = 1; n <= 100; n++) {
    p.step(L0, 0.0, wi, wj);
    const double theta = w*n*DT;
    EXPECT_NEAR(p.B.Ti[1][0], -kb*(theta + t_d*w), 1e-10*kb*(theta + t_d*w)) << n;
  }
}
