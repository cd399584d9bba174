// Micro-benchmark of one bond update (the scalar update_bond of tests/kernel/bpm_bond_scalar.h), no LIGGGHTS:
//   g++ -O3 -march=native -I src_plugin bench/kernel_bench.cpp -o /tmp/kb && /tmp/kb
#include "../tests/kernel/bpm_bond_scalar.h"
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

int main()
{
  const int nb = 50000, steps = 200;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> x(6*nb), v(6*nb), w(6*nb), h(BPM::HISTORY_SIZE*nb);
  for (int b = 0; b < nb; b++) {
    for (int k = 0; k < 3; k++) {
      x[6*b+k] = 30e-6*(k == 0) + 1e-6*u(rng); x[6*b+3+k] = 1e-6*u(rng);
      v[6*b+k] = 1e-3*u(rng); v[6*b+3+k] = 1e-3*u(rng);
      w[6*b+k] = 10*u(rng); w[6*b+3+k] = 10*u(rng);
    }
    double d[3] = {x[6*b]-x[6*b+3], x[6*b+1]-x[6*b+4], x[6*b+2]-x[6*b+5]};
    BPM::BondType t = {6e9, 0.3, 6e9/2.6, 1e12, 1e12, 20e-6};
    BPM::init_history(&h[BPM::HISTORY_SIZE*b], BPM::LENGTH_SURFACE, d, 15e-6, 15e-6, t);
  }
  BPM::BondType t = {6e9, 0.3, 6e9/2.6, 1e12, 1e12, 20e-6};
  BPM::BondOptions o = {BPM::LENGTH_SURFACE, BPM::ROTATION_OBJECTIVE, false, 0.0};
  BPM::BondResult r;
  double sink = 0.0;
  auto t0 = std::chrono::steady_clock::now();
  for (int s = 0; s < steps; s++)
    for (int b = 0; b < nb; b++) {
      const double *xi = &x[6*b], *xj = &x[6*b+3];
      const double d[3] = {xi[0]-xj[0], xi[1]-xj[1], xi[2]-xj[2]};
      BPM::ParticleState pi = {xi, &v[6*b], &w[6*b], 15e-6, 1e-10};
      BPM::ParticleState pj = {xj, &v[6*b+3], &w[6*b+3], 15e-6, 1e-10};
      BPM::update_bond(t, o, pi, pj, d, 1e-9, true, &h[BPM::HISTORY_SIZE*b], r, 0);
      sink += r.force[0];
    }
  double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  printf("%.1f ns per bond update, %.1f M bond-updates/s (sink %g)\n",
         1e9*sec/(double(nb)*steps), double(nb)*steps/sec/1e6, sink);
}
