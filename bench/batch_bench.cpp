// Micro-benchmark of the production bond kernel BPM::update_batch
// (bpm_bond_batch.h) on 50k random bonds, no LIGGGHTS; reports the fastest
// of several passes in CPU time (the machine may be shared). Compile it
// against two trees to compare them:
//   g++ -O3 -march=native -fno-math-errno -I src_plugin bench/batch_bench.cpp -o /tmp/bb && /tmp/bb
#include "bpm_bond_batch.h"
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

int main(int argc, char **argv)
{
  const int nb = 50000, steps = 100, passes = argc > 1 ? atoi(argv[1]) : 5;
  const int B = BPM::BATCH_SIZE;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> d(3*nb), dv(3*nb), wi(3*nb), wj(3*nb), h(BPM::HISTORY_SIZE*nb);
  const BPM::BondType t = {6e9, 0.3, 6e9/2.6, 1e12, 1e12, 20e-6};
  const BPM::BondOptions o = {BPM::LENGTH_SURFACE, BPM::ROTATION_OBJECTIVE, true, 0.0};
  for (int b = 0; b < nb; b++) {
    for (int k = 0; k < 3; k++) {
      d[3*b+k] = 30e-6*(k == 0) + 1e-6*u(rng);
      dv[3*b+k] = 1e-3*u(rng); wi[3*b+k] = 10*u(rng); wj[3*b+k] = 10*u(rng);
    }
    BPM::init_history(&h[BPM::HISTORY_SIZE*b], BPM::LENGTH_SURFACE, &d[3*b], 15e-6, 15e-6, t);
  }
  double best = 1e300, sink = 0.0;
  BPM::BondBatch batch;
  for (int p = 0; p < passes; p++) {
    const std::clock_t c0 = std::clock();
    for (int s = 0; s < steps; s++)
      for (int b0 = 0; b0 < nb; b0 += B) {
        const int n = nb - b0 < B ? nb - b0 : B;
        for (int k = 0; k < n; k++) {
          const int b = b0 + k;
          for (int a = 0; a < 3; a++) {
            batch.d[a][k] = d[3*b+a]; batch.dv[a][k] = dv[3*b+a];
            batch.wi[a][k] = wi[3*b+a]; batch.wj[a][k] = wj[3*b+a];
          }
          batch.load(k, t, 15e-6, 15e-6, &h[BPM::HISTORY_SIZE*b]);
        }
        batch.n = n;
        BPM::update_batch(batch, o, 1e-9, 0);
        for (int k = 0; k < n; k++) {
          batch.store(k, &h[BPM::HISTORY_SIZE*(b0 + k)]);
          sink += batch.F[0][k];
        }
      }
    const double sec = double(std::clock() - c0)/CLOCKS_PER_SEC;
    if (sec < best) best = sec;
  }
  printf("%.2f ns per bond update (fastest of %d passes, CPU time; sink %g)\n",
         1e9*best/(double(nb)*steps), passes, sink);
}
