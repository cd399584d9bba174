// Micro-benchmark: does building a bond law from the shared stages of
// bpm_bond_batch.h (batch_elastic_step, batch_finish, always inline) cost
// anything against writing the stages out in the law's own function?
// Four kernels on the same 50k random bonds, no LIGGGHTS, interleaved pass
// by pass (the machine may be shared), fastest pass in CPU time:
//   elastic/shared   BPM::update_batch (production)
//   elastic/written  the same stages called one by one in one function
//   kelvin/shared    BPM::update_batch_kelvin (production)
//   kelvin/written   musen/kelvin with the elastic step written out (the
//                    form the law had before it shared the stages)
// Both forms of a law must give the same forces bit for bit (checked).
//   g++ -O3 -march=native -fno-math-errno -I src_plugin bench/stage_bench.cpp -o /tmp/sb && /tmp/sb 15
#include "bpm_bond_kelvin.h"
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <vector>

namespace written {
using namespace BPM;

void elastic(BondBatch &b, const BondOptions &opt, double dt, unsigned want, bool increment = true)
{
  if (b.n < 1) return;
  if (b.n < BATCH_SIZE) b.pad();
  alignas(64) BatchFrame f;
  batch_frame(b, opt, f);
  alignas(64) Lanes Fn;
  batch_normal_force(f, b.E, Fn);
  if (increment) {
    alignas(64) BatchRotation rot;
    if (opt.rotation_mode == ROTATION_OBJECTIVE) batch_rotation(b, f, dt, rot);
    batch_rotate_arm(b, f, opt, rot, dt, b.Ft, b.Mt, b.Mn);
    alignas(64) Lanes step;
    for (int k = 0; k < BATCH_SIZE; k++) step[k] = dt;
    batch_increment(f, b.E, b.G, step, opt.rotation_mode == ROTATION_OBJECTIVE, b.Ft, b.Mt, b.Mn);
    batch_advance(b);
  }
  const bool report = (want & WANT_STRESS) != 0, test = increment && opt.breakable;
  if (report || test) batch_stresses(b, f, Fn, b.Ft, b.Mt, b.Mn, report, test);
  if (want & WANT_ENERGY) batch_arm_energy(b, f, b.E, b.G, NULL, b.Ft, b.Mt, b.Mn, b.energy);
  alignas(64) Lanes3 Fd, Md;
  batch_damping(b, f, opt, Fd, Md);
  batch_forces(b, f, Fn, b.Ft, b.Mt, b.Mn, Fd, Md);
}

void kelvin(KelvinBatch &b, const BondOptions &opt, double dt, unsigned want, bool increment = true)
{
  if (b.n < 1) return;
  if (b.n < BATCH_SIZE) b.pad();
  alignas(64) BatchFrame f;
  batch_frame(b, opt, f);
  alignas(64) Lanes Fn;
  batch_normal_force(f, b.E, Fn);
  if (increment) {
    alignas(64) BatchRotation rot;
    if (opt.rotation_mode == ROTATION_OBJECTIVE) batch_rotation(b, f, dt, rot);
    batch_rotate_arm(b, f, opt, rot, dt, b.Ft, b.Mt, b.Mn);
    alignas(64) Lanes step;
    for (int k = 0; k < BATCH_SIZE; k++) step[k] = dt;
    batch_increment(f, b.E, b.G, step, opt.rotation_mode == ROTATION_OBJECTIVE, b.Ft, b.Mt, b.Mn);
    batch_advance(b);
  }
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
  const bool report = (want & WANT_STRESS) != 0, test = increment && opt.breakable;
  if (report || test) batch_stresses(b, f, Fn, Ft, Mt, Mn, report, test);
  if (want & WANT_ENERGY) batch_arm_energy(b, f, b.E, b.G, NULL, b.Ft, b.Mt, b.Mn, b.energy);
  alignas(64) Lanes3 Fd, Md;
  batch_damping(b, f, opt, Fd, Md);
  batch_forces(b, f, Fn, Ft, Mt, Mn, Fd, Md);
}
} // namespace written

struct Bonds {
  int nb;
  std::vector<double> d, dv, wi, wj, h0;
  explicit Bonds(int n) : nb(n), d(3*n), dv(3*n), wi(3*n), wj(3*n), h0(BPM::HISTORY_SIZE*n)
  {
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const BPM::BondType t = {6e9, 0.3, 6e9/2.6, 1e12, 1e12, 20e-6};
    for (int b = 0; b < nb; b++) {
      for (int k = 0; k < 3; k++) {
        d[3*b+k] = 30e-6*(k == 0) + 1e-6*u(rng);
        dv[3*b+k] = 1e-3*u(rng); wi[3*b+k] = 10*u(rng); wj[3*b+k] = 10*u(rng);
      }
      BPM::init_history(&h0[BPM::HISTORY_SIZE*b], BPM::LENGTH_SURFACE, &d[3*b], 15e-6, 15e-6, t);
    }
  }
};

// one pass of `steps` updates of every bond; returns CPU seconds, forces summed into sink, history in h
template <class Batch, class Type, class Kernel>
double pass(const Bonds &s, const Type &t, Kernel kernel, int steps, std::vector<double> &h, double &sink)
{
  const BPM::BondOptions o = {BPM::LENGTH_SURFACE, BPM::ROTATION_OBJECTIVE, true, 0.0};
  const int B = BPM::BATCH_SIZE;
  Batch batch;
  h = s.h0;
  const std::clock_t c0 = std::clock();
  for (int st = 0; st < steps; st++)
    for (int b0 = 0; b0 < s.nb; b0 += B) {
      const int n = s.nb - b0 < B ? s.nb - b0 : B;
      for (int k = 0; k < n; k++) {
        const int b = b0 + k;
        for (int a = 0; a < 3; a++) {
          batch.d[a][k] = s.d[3*b+a]; batch.dv[a][k] = s.dv[3*b+a];
          batch.wi[a][k] = s.wi[3*b+a]; batch.wj[a][k] = s.wj[3*b+a];
        }
        batch.load(k, t, 15e-6, 15e-6, &h[BPM::HISTORY_SIZE*b]);
      }
      batch.n = n;
      kernel(batch, o, 1e-9, 0u);
      for (int k = 0; k < n; k++) {
        batch.store(k, &h[BPM::HISTORY_SIZE*(b0 + k)]);
        sink += batch.F[0][k] + batch.Ti[1][k];
      }
    }
  return double(std::clock() - c0)/CLOCKS_PER_SEC;
}

int main(int argc, char **argv)
{
  const int passes = argc > 1 ? atoi(argv[1]) : 9, steps = 100;
  const Bonds s(50000);
  const BPM::BondType te = {6e9, 0.3, 6e9/2.6, 1e12, 1e12, 20e-6};
  const BPM::KelvinType tk = {te, 2e-8};
  const char *name[4] = {"elastic/shared ", "elastic/written", "kelvin/shared  ", "kelvin/written "};
  double best[4] = {1e300, 1e300, 1e300, 1e300}, sink[4] = {0, 0, 0, 0};
  std::vector<double> h[4];
  for (int p = 0; p < passes; p++) {
    // the order rotates from pass to pass, so no kernel always runs first
    for (int q = 0; q < 4; q++) {
      const int k = (p + q) % 4;
      double sec = 0.0, sk = 0.0;
      if (k == 0) sec = pass<BPM::BondBatch>(s, te, [](BPM::BondBatch &b, const BPM::BondOptions &o, double dt, unsigned w) { BPM::update_batch(b, o, dt, w); }, steps, h[0], sk);
      if (k == 1) sec = pass<BPM::BondBatch>(s, te, [](BPM::BondBatch &b, const BPM::BondOptions &o, double dt, unsigned w) { written::elastic(b, o, dt, w); }, steps, h[1], sk);
      if (k == 2) sec = pass<BPM::KelvinBatch>(s, tk, [](BPM::KelvinBatch &b, const BPM::BondOptions &o, double dt, unsigned w) { BPM::update_batch_kelvin(b, o, dt, w); }, steps, h[2], sk);
      if (k == 3) sec = pass<BPM::KelvinBatch>(s, tk, [](BPM::KelvinBatch &b, const BPM::BondOptions &o, double dt, unsigned w) { written::kelvin(b, o, dt, w); }, steps, h[3], sk);
      if (sec < best[k]) best[k] = sec;
      sink[k] = sk;
    }
  }
  const bool same_e = sink[0] == sink[1] && !memcmp(h[0].data(), h[1].data(), h[0].size()*sizeof(double));
  const bool same_k = sink[2] == sink[3] && !memcmp(h[2].data(), h[3].data(), h[2].size()*sizeof(double));
  for (int k = 0; k < 4; k++)
    printf("%s %.2f ns per bond update (fastest of %d passes, CPU time)\n", name[k],
           1e9*best[k]/(50000.0*steps), passes);
  printf("written/shared - 1: elastic %+.1f %%, kelvin %+.1f %%; kelvin/elastic (shared) %.3f\n",
         100*(best[1]/best[0] - 1), 100*(best[3]/best[2] - 1), best[2]/best[0]);
  printf("same forces and history bit for bit: elastic %s, kelvin %s\n", same_e ? "yes" : "NO", same_k ? "yes" : "NO");
  return same_e && same_k ? 0 : 1;
}
