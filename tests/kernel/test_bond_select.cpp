/* ----------------------------------------------------------------------
   Unit tests of fix bond/create/musen's pair selection
   src_plugin/bpm_bond_select.h against brute force: all-pairs search for
   the cell binning, a sort for the bisection, Prim's algorithm for the
   spanning tree (its total gap), union-find connectivity for the
   'connect yes' selection.
------------------------------------------------------------------------- */

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <vector>

#include "bpm_bond_select.h"

using namespace BPM;

namespace {

struct Cloud {
  std::vector<double> xyz, r;
  std::vector<double *> x;
  std::vector<char> in_group;
  std::vector<int> tag;
  PairSearchAtoms atoms() const
  {
    PairSearchAtoms a;
    a.n_all = (int) r.size(); a.n_owned = a.n_all;
    a.x = &x[0]; a.radius = &r[0]; a.in_group = &in_group[0]; a.tag = &tag[0];
    return a;
  }
};

Cloud random_cloud(int n, double box, std::mt19937 &rng, double excluded = 0.0)
{
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Cloud c;
  c.xyz.resize(3*n); c.r.resize(n); c.in_group.resize(n); c.tag.resize(n);
  for (int i = 0; i < n; i++) {
    for (int a = 0; a < 3; a++) c.xyz[3*i+a] = box*u(rng);
    c.r[i] = 8e-6 + 10e-6*u(rng);
    c.in_group[i] = u(rng) >= excluded;
    c.tag[i] = i + 1;
  }
  c.x.resize(n);
  for (int i = 0; i < n; i++) c.x[i] = &c.xyz[3*i];
  return c;
}

// the owner rule of the tests: the lower index; nothing is bonded yet
struct LowerIndexOwns {
  bool owns(int i, int j) const { return i < j; }
  bool allowed(int, int) const { return true; }
};

double gap_of(const Cloud &c, int i, int j)
{
  double s = 0.0;
  for (int a = 0; a < 3; a++) s += (c.xyz[3*i+a] - c.xyz[3*j+a])*(c.xyz[3*i+a] - c.xyz[3*j+a]);
  return std::sqrt(s) - c.r[i] - c.r[j];
}

} // namespace

TEST(BondSelect, OrderedKeyKeepsTheOrderOfDoubles)
{
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> g;
  for (int k = 0; k < 2000; k++) g.push_back(u(rng)*std::pow(10.0, 12*u(rng)));
  g.push_back(0.0); g.push_back(-0.0); g.push_back(1e-300); g.push_back(-1e-300);
  for (size_t a = 0; a < g.size(); a++)
    for (size_t b = 0; b < g.size(); b += 37) {
      if (g[a] < g[b]) EXPECT_LT(ordered_key(g[a]), ordered_key(g[b]));
      if (g[a] > g[b]) EXPECT_GT(ordered_key(g[a]), ordered_key(g[b]));
    }
}

// dense and sparse clouds, part of them outside the group: the cells find
// exactly the pairs an all-pairs search finds, sorted by (gap, IDs)
TEST(BondSelect, CellBinningFindsEveryPairInTheWindow)
{
  std::mt19937 rng(17);
  const double boxes[3] = {2e-4, 1e-3, 2e-2};
  for (double box : boxes) {
    const Cloud c = random_cloud(600, box, rng, 0.1);
    const double gmin = -2e-6, gmax = 6e-6;
    double rmax = 0.0;
    for (size_t i = 0; i < c.r.size(); i++) if (c.in_group[i]) rmax = std::max(rmax, c.r[i]);
    std::vector<PairCandidate> cand;
    find_gap_pairs(c.atoms(), rmax, gmin, gmax, LowerIndexOwns(), cand);
    std::set<std::pair<int,int> > found, brute;
    for (size_t k = 0; k < cand.size(); k++) {
      found.insert(std::make_pair(cand[k].tag_i, cand[k].tag_j));
      EXPECT_NEAR(cand[k].gap, gap_of(c, cand[k].i, cand[k].j), 1e-15*box);   // FMA rounding
      if (k > 0) EXPECT_FALSE(by_key_then_pair(cand[k], cand[k-1]));
    }
    const int n = (int) c.r.size();
    for (int i = 0; i < n; i++)
      for (int j = i + 1; j < n; j++) {
        if (!c.in_group[i] || !c.in_group[j]) continue;
        const double g = gap_of(c, i, j);
        if (g >= gmin && g <= gmax) brute.insert(std::make_pair(i + 1, j + 1));
      }
    EXPECT_EQ(found.size(), cand.size()) << "a pair found twice";
    EXPECT_TRUE(found == brute) << "box " << box << ": " << found.size() << " vs "
                                << brute.size() << " pairs";
    if (box == boxes[0]) EXPECT_GT(brute.size(), 100u);
  }
}

// the threshold key is the ntarget-th smallest gap of the sorted list
TEST(BondSelect, BisectionEndsAtTheNthSmallestGap)
{
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double gmin = -1e-6, gmax = 5e-6;
  std::vector<PairCandidate> cand(500);
  for (size_t k = 0; k < cand.size(); k++) {
    // some exact ties
    const double g = gmin + (gmax - gmin)*(k % 7 == 0 ? 0.5 : u(rng));
    cand[k].gap = g; cand[k].key = ordered_key(g);
    cand[k].tag_i = (int) k + 1; cand[k].tag_j = (int) k + 1000;
  }
  std::sort(cand.begin(), cand.end(), by_key_then_pair);
  struct LocalCount {
    const std::vector<PairCandidate> *c;
    long long operator()(uint64_t K) const { return count_keys_upto(*c, K); }
  } count = {&cand};
  for (long long ntarget : {1LL, 37LL, 71LL, 250LL, 499LL, 500LL}) {
    const uint64_t K = smallest_key_reaching(ordered_key(gmin) - 1, ordered_key(gmax),
                                             ntarget, count);
    EXPECT_EQ(K, cand[ntarget - 1].key) << ntarget;
    EXPECT_GE(count_keys_upto(cand, K), ntarget);
    EXPECT_LT(count_keys_upto(cand, K - 1), ntarget);
  }
}

// Kruskal's forest: as many edges as atoms minus parts, no cycle, and the
// total gap of Prim's minimum spanning tree (brute force, O(N^2))
TEST(BondSelect, SpanningForestIsAMinimumSpanningTree)
{
  std::mt19937 rng(29);
  const Cloud c = random_cloud(300, 2.5e-4, rng);
  const int n = (int) c.r.size();
  std::vector<PairCandidate> cand;
  find_gap_pairs(c.atoms(), 18e-6, -1e300, 1e300, LowerIndexOwns(), cand);   // complete graph
  ASSERT_EQ(cand.size(), (size_t) n*(n - 1)/2);
  std::vector<std::pair<uint64_t,uint64_t> > edges;
  for (size_t k = 0; k < cand.size(); k++)
    edges.push_back(std::make_pair(cand[k].key, pair_id(cand[k].tag_i, cand[k].tag_j)));
  std::sort(edges.begin(), edges.end());
  UnionFind uf(n + 1);
  std::vector<char> in_tree;
  const long long unions = spanning_forest(edges, uf, in_tree);
  EXPECT_EQ(unions, n - 1);
  double tree_gap = 0.0;
  UnionFind check(n + 1);
  for (size_t k = 0; k < edges.size(); k++)
    if (in_tree[k]) {
      EXPECT_TRUE(check.unite(pair_first(edges[k].second), pair_second(edges[k].second)));
      tree_gap += gap_of(c, pair_first(edges[k].second) - 1, pair_second(edges[k].second) - 1);
    }
  // Prim
  std::vector<double> best(n, 1e300);
  std::vector<char> done(n, 0);
  best[0] = 0.0;
  double prim = 0.0;
  for (int it = 0; it < n; it++) {
    int u = -1;
    for (int v = 0; v < n; v++) if (!done[v] && (u < 0 || best[v] < best[u])) u = v;
    done[u] = 1;
    prim += best[u];
    for (int v = 0; v < n; v++) if (!done[v]) best[v] = std::min(best[v], gap_of(c, u, v));
  }
  EXPECT_NEAR(tree_gap, prim, 1e-12*std::fabs(prim) + 1e-18);
}

// 'connect yes': the ngreedy smallest plus the joining tree edges, minus as
// many largest-gap non-tree edges: ngreedy edges (if the tree fits), every
// tree edge, one connected network
TEST(BondSelect, ConnectedSelectionKeepsTheCountAndConnects)
{
  std::mt19937 rng(31);
  const Cloud c = random_cloud(400, 4e-4, rng);
  const int n = (int) c.r.size();
  std::vector<PairCandidate> cand;
  find_gap_pairs(c.atoms(), 18e-6, -1e-5, 6e-5, LowerIndexOwns(), cand);
  std::vector<std::pair<uint64_t,uint64_t> > edges;
  for (size_t k = 0; k < cand.size(); k++)
    edges.push_back(std::make_pair(cand[k].key, pair_id(cand[k].tag_i, cand[k].tag_j)));
  std::sort(edges.begin(), edges.end());
  UnionFind uf(n + 1);
  std::vector<char> in_tree;
  ASSERT_EQ(spanning_forest(edges, uf, in_tree), n - 1) << "the window must connect the cloud";
  for (size_t ngreedy : {(size_t) n/4, (size_t) n, (size_t) 3*n}) {
    std::vector<char> take;
    const long long njoin = connected_selection(in_tree, ngreedy, take);
    size_t ntake = 0, ntree_beyond = 0;
    UnionFind net(n + 1);
    long long parts = n;
    for (size_t k = 0; k < edges.size(); k++) {
      if (in_tree[k]) EXPECT_TRUE(take[k]) << "tree edge " << k << " dropped";
      if (in_tree[k] && k >= ngreedy) ntree_beyond++;
      if (!take[k]) continue;
      ntake++;
      if (k >= ngreedy) EXPECT_TRUE(in_tree[k]);
      if (net.unite(pair_first(edges[k].second), pair_second(edges[k].second))) parts--;
    }
    EXPECT_EQ(parts, 1);
    EXPECT_EQ(njoin, (long long) ntree_beyond);
    EXPECT_EQ(ntake, std::max(ngreedy, (size_t) n - 1));
  }
}
