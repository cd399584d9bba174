/* ----------------------------------------------------------------------
   liggghts-bpm: the pair selection of fix bond/create/musen (no LIGGGHTS
   or MPI needed; the fix supplies the global counts)

   - candidate pairs by cell binning: every pair whose surface gap
     |x_i - x_j| - r_i - r_j lies in [GMIN, GMAX], found in cells at least
     as large as the longest such center distance 2 r_max + GMAX;
   - gaps as ordered integers (exact comparisons, ties by atom IDs);
   - the ntarget smallest gaps: bisection on the gap key with a (global)
     count of the keys at or below it;
   - 'connect yes': Kruskal's spanning forest over the candidates in the
     order (gap, ID_i, ID_j), and the selection that adds the tree edges
     beyond the ntarget smallest and drops as many of the largest-gap
     non-tree edges among them.
   Unit-tested in tests/kernel/test_bond_select.cpp.
------------------------------------------------------------------------- */

#ifndef LMP_BPM_BOND_SELECT_H
#define LMP_BPM_BOND_SELECT_H

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdint.h>
#include <utility>
#include <vector>

namespace BPM {

// one candidate pair: i (an owned atom, the bond's owner), j local or ghost
struct PairCandidate {
  double gap;
  uint64_t key;     // gap as an ordered integer (exact comparisons)
  int tag_i, tag_j;
  int i, j;
  bool selected;
};

// doubles as unsigned integers in the same order (no NaNs here)
inline uint64_t ordered_key(double g)
{
  uint64_t b;
  memcpy(&b, &g, sizeof(b));
  const uint64_t sign = (uint64_t) 1 << 63;
  return (b & sign) ? ~b : (b | sign);
}

inline bool by_pair_then_key(const PairCandidate &a, const PairCandidate &b)
{
  if (a.tag_i != b.tag_i) return a.tag_i < b.tag_i;
  if (a.tag_j != b.tag_j) return a.tag_j < b.tag_j;
  return a.key < b.key;
}

inline bool by_key_then_pair(const PairCandidate &a, const PairCandidate &b)
{
  if (a.key != b.key) return a.key < b.key;
  if (a.tag_i != b.tag_i) return a.tag_i < b.tag_i;
  return a.tag_j < b.tag_j;
}

inline bool key_less(const PairCandidate &a, uint64_t k) { return a.key < k; }
inline bool less_key(uint64_t k, const PairCandidate &a) { return k < a.key; }

// a pair of atom IDs as one sortable integer
inline uint64_t pair_id(int ti, int tj)
{
  return ((uint64_t) (uint32_t) ti << 32) | (uint64_t) (uint32_t) tj;
}
inline int pair_first(uint64_t p) { return (int) (p >> 32); }
inline int pair_second(uint64_t p) { return (int) (p & 0xffffffffu); }

// union-find over atom IDs
struct UnionFind {
  std::vector<int> parent, size;
  explicit UnionFind(int n) : parent(n), size(n, 1)
  {
    for (int k = 0; k < n; k++) parent[k] = k;
  }
  int find(int a)
  {
    while (parent[a] != a) { parent[a] = parent[parent[a]]; a = parent[a]; }
    return a;
  }
  bool unite(int a, int b)
  {
    a = find(a); b = find(b);
    if (a == b) return false;
    if (size[a] < size[b]) std::swap(a, b);
    parent[b] = a;
    size[a] += size[b];
    return true;
  }
};

// the atoms the search runs over: 0..n_owned-1 may own a bond, all n_all
// may be partners (ghosts included); in_group[i] != 0 for members
struct PairSearchAtoms {
  int n_all, n_owned;
  const double *const *x;
  const double *radius;
  const char *in_group;
  const int *tag;
};

/* ---------------------------------------------------------------------
   candidate pairs (i owned, j any) with gap in [gap_min, gap_max], binned
   in cells of at least 2 r_max + gap_max. Rule has two predicates:
   rule.owns(i, j) (i stores the bond; asked first) and rule.allowed(i, j)
   (e.g. not bonded yet; asked for pairs in the window). Several images of
   one partner (small periodic boxes): the closest. Sorted by (key, IDs).
------------------------------------------------------------------------ */
template <class Rule>
void find_gap_pairs(const PairSearchAtoms &p, double rmax, double gap_min, double gap_max,
                    const Rule &rule, std::vector<PairCandidate> &cand)
{
  cand.clear();
  const int nall = p.n_all;
  const double *const *x = p.x;
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  int nin = 0;
  for (int i = 0; i < nall; i++) {
    if (!p.in_group[i]) continue;
    nin++;
    for (int d = 0; d < 3; d++) {
      if (x[i][d] < lo[d]) lo[d] = x[i][d];
      if (x[i][d] > hi[d]) hi[d] = x[i][d];
    }
  }
  if (nin < 2) return;

  double cut = 2.0*rmax + gap_max;
  if (!(cut > 0.0)) return;        // no pair can have such a gap
  double size[3];
  int nc[3];
  const double limit = 8.0*nin + 1000.0;
  for (int pass = 0; pass < 60; pass++) {
    double total = 1.0;
    for (int d = 0; d < 3; d++) {
      const double ext = hi[d] - lo[d];
      double n = std::floor(ext/cut);
      if (n < 1.0) n = 1.0;
      if (n > 1.0e6) n = 1.0e6;
      nc[d] = (int) n;
      size[d] = (ext > 0.0) ? ext/nc[d] : cut;
      if (size[d] < cut) size[d] = cut;
      total *= nc[d];
    }
    if (total <= limit) break;
    cut *= 1.5;                    // sparse set of atoms: coarser cells
  }
  const int ncells = nc[0]*nc[1]*nc[2];
  std::vector<int> head(ncells, -1), next(nall, -1), cellof(nall, -1);
  for (int i = 0; i < nall; i++) {
    if (!p.in_group[i]) continue;
    int c[3];
    for (int d = 0; d < 3; d++) {
      c[d] = (int) ((x[i][d] - lo[d])/size[d]);
      if (c[d] < 0) c[d] = 0;
      if (c[d] >= nc[d]) c[d] = nc[d] - 1;
    }
    const int id = (c[2]*nc[1] + c[1])*nc[0] + c[0];
    cellof[i] = id;
    next[i] = head[id];
    head[id] = i;
  }

  for (int i = 0; i < p.n_owned; i++) {
    if (!p.in_group[i]) continue;
    const int id = cellof[i];
    const int cx = id % nc[0], cy = (id/nc[0]) % nc[1], cz = id/(nc[0]*nc[1]);
    for (int dz = -1; dz <= 1; dz++) {
      const int z = cz + dz;
      if (z < 0 || z >= nc[2]) continue;
      for (int dy = -1; dy <= 1; dy++) {
        const int y = cy + dy;
        if (y < 0 || y >= nc[1]) continue;
        for (int dx = -1; dx <= 1; dx++) {
          const int xx = cx + dx;
          if (xx < 0 || xx >= nc[0]) continue;
          for (int j = head[(z*nc[1] + y)*nc[0] + xx]; j >= 0; j = next[j]) {
            if (!rule.owns(i, j)) continue;        // the owner decides (and stores it)
            const double dxv = x[i][0] - x[j][0];
            const double dyv = x[i][1] - x[j][1];
            const double dzv = x[i][2] - x[j][2];
            const double gap = std::sqrt(dxv*dxv + dyv*dyv + dzv*dzv) - p.radius[i] - p.radius[j];
            if (gap < gap_min || gap > gap_max) continue;
            if (!rule.allowed(i, j)) continue;
            PairCandidate c;
            c.gap = gap; c.key = ordered_key(gap);
            c.tag_i = p.tag[i]; c.tag_j = p.tag[j];
            c.i = i; c.j = j;
            c.selected = false;
            cand.push_back(c);
          }
        }
      }
    }
  }

  std::sort(cand.begin(), cand.end(), by_pair_then_key);
  size_t n = 0;
  for (size_t k = 0; k < cand.size(); k++) {
    if (n > 0 && cand[n-1].tag_i == cand[k].tag_i && cand[n-1].tag_j == cand[k].tag_j)
      continue;
    cand[n++] = cand[k];
  }
  cand.resize(n);
  std::sort(cand.begin(), cand.end(), by_key_then_pair);
}

/* ---------------------------------------------------------------------
   the smallest gap key K in (lo, hi] with count(K) >= ntarget, for a
   non-decreasing count(K) = number of keys <= K (on all ranks), given
   count(lo) < ntarget <= count(hi): bisection on the integer keys, so it
   ends at an exact candidate gap
------------------------------------------------------------------------ */
template <class Count>
uint64_t smallest_key_reaching(uint64_t lo, uint64_t hi, long long ntarget, const Count &count)
{
  while (hi - lo > 1) {
    const uint64_t mid = lo + (hi - lo)/2;
    if (count(mid) >= ntarget) hi = mid;
    else lo = mid;
  }
  return hi;
}

// candidates (sorted by key) with key <= K
inline long long count_keys_upto(const std::vector<PairCandidate> &cand, uint64_t K)
{
  return std::upper_bound(cand.begin(), cand.end(), K, less_key) - cand.begin();
}

/* ---------------------------------------------------------------------
   Kruskal: the edges (key, pair ID), sorted, that join parts of `forest`
   (which starts with the existing bonds); in_tree[k] = 1 for those.
   Returns the number of unions made.
------------------------------------------------------------------------ */
inline long long spanning_forest(const std::vector<std::pair<uint64_t, uint64_t> > &edges,
                                 UnionFind &forest, std::vector<char> &in_tree)
{
  in_tree.assign(edges.size(), 0);
  long long unions = 0;
  for (size_t k = 0; k < edges.size(); k++)
    if (forest.unite(pair_first(edges[k].second), pair_second(edges[k].second))) {
      in_tree[k] = 1;
      unions++;
    }
  return unions;
}

/* ---------------------------------------------------------------------
   the connected selection over the sorted edges: the ngreedy smallest and
   every tree edge beyond them (the "joining" edges), minus as many of the
   largest-gap non-tree edges among the ngreedy, so the count stays ngreedy
   unless the tree alone needs more. take[k] = 1 for the chosen edges;
   returns the number of joining edges.
------------------------------------------------------------------------ */
inline long long connected_selection(const std::vector<char> &in_tree, size_t ngreedy,
                                     std::vector<char> &take)
{
  const size_t n = in_tree.size();
  if (ngreedy > n) ngreedy = n;
  take.assign(n, 0);
  long long njoin = 0;
  for (size_t k = 0; k < n; k++) {
    take[k] = (k < ngreedy) || in_tree[k];
    if (k >= ngreedy && in_tree[k]) njoin++;
  }
  long long dropped = 0;
  for (size_t k = ngreedy; k > 0 && dropped < njoin; k--)
    if (!in_tree[k-1]) { take[k-1] = 0; dropped++; }
  return njoin;
}

} // namespace BPM

#endif
