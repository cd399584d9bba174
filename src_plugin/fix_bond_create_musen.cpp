/* ----------------------------------------------------------------------
   liggghts-bpm: fix bond/create/musen (see fix_bond_create_musen.h)

   fix ID group bond/create/musen btype T gap GMIN GMAX
       [coordination Z] [diameter min D_b | diameter ratio R] [connect yes|no]
------------------------------------------------------------------------- */

#include "fix_bond_create_musen.h"
#include "bond_bpm.h"
#include "bpm_error.h"
#include "atom.h"
#include "atom_vec.h"
#include "bond.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "group.h"
#include "modify.h"
#include "update.h"
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {

enum { DIAMETER_NONE = 0, DIAMETER_MIN = 1, DIAMETER_RATIO = 2 };

using BPM::ordered_key;
using BPM::pair_id;
using BPM::pair_first;
using BPM::pair_second;
using BPM::UnionFind;

// every rank's values, concatenated in rank order
void allgather_u64(const std::vector<uint64_t> &mine, std::vector<uint64_t> &all,
                   MPI_Comm world, int nprocs)
{
  int n = (int) mine.size();
  std::vector<int> counts(nprocs), displs(nprocs);
  MPI_Allgather(&n,1,MPI_INT,&counts[0],1,MPI_INT,world);
  int ntot = 0;
  for (int p = 0; p < nprocs; p++) { displs[p] = ntot; ntot += counts[p]; }
  all.assign(ntot > 0 ? ntot : 1,0);
  MPI_Allgatherv(n > 0 ? const_cast<uint64_t *>(&mine[0]) : NULL,n,MPI_UINT64_T,
                 &all[0],&counts[0],&displs[0],MPI_UINT64_T,world);
  all.resize(ntot);
}

}

/* ---------------------------------------------------------------------- */

FixBondCreateMusen::FixBondCreateMusen(LAMMPS *lmp, int narg, char **arg) :
  Fix(lmp, narg, arg), btype(0), gap_min(0.0), gap_max(0.0),
  coordination_flag(false), coordination_target(0.0),
  diameter_mode(DIAMETER_NONE), diameter_value(0.0), connect_flag(false),
  done(false), ncandidates(0), slots_used(0), njoin(0), nparts(0),
  largest_part(0), nisolated_greedy(0), nparts_greedy(0), coord(NULL)
{
  if (atom->molecular == 0 || !atom->avec->bonds_allow)
    error->all(FLERR,"Fix bond/create/musen requires an atom style with bonds: "
               "use atom_style hybrid sphere molecular");
  if (!atom->radius_flag)
    error->all(FLERR,"Fix bond/create/musen requires atoms with a radius: "
               "use atom_style hybrid sphere molecular");

  bool have_btype = false, have_gap = false;
  int iarg = 3;
  while (iarg < narg) {
    const char *key = arg[iarg];
    if (strcmp(key,"btype") == 0) {
      if (iarg + 2 > narg)
        error->all(FLERR,"Fix bond/create/musen: keyword 'btype' needs a value");
      btype = force->inumeric(FLERR,arg[iarg+1]);
      have_btype = true;
      iarg += 2;
    } else if (strcmp(key,"gap") == 0) {
      if (iarg + 3 > narg)
        error->all(FLERR,"Fix bond/create/musen: keyword 'gap' needs two values GMIN GMAX");
      gap_min = force->numeric(FLERR,arg[iarg+1]);
      gap_max = force->numeric(FLERR,arg[iarg+2]);
      have_gap = true;
      iarg += 3;
    } else if (strcmp(key,"coordination") == 0) {
      if (iarg + 2 > narg)
        error->all(FLERR,"Fix bond/create/musen: keyword 'coordination' needs a value");
      coordination_target = force->numeric(FLERR,arg[iarg+1]);
      coordination_flag = true;
      if (!(coordination_target > 0.0))
        error->all(FLERR,"Fix bond/create/musen: 'coordination' must be > 0");
      iarg += 2;
    } else if (strcmp(key,"diameter") == 0) {
      if (iarg + 3 > narg)
        error->all(FLERR,"Fix bond/create/musen: keyword 'diameter' needs two values: "
                   "'min D_b' or 'ratio R'");
      diameter_value = force->numeric(FLERR,arg[iarg+2]);
      if (strcmp(arg[iarg+1],"min") == 0) {
        diameter_mode = DIAMETER_MIN;
        if (!(diameter_value > 0.0))
          error->all(FLERR,"Fix bond/create/musen: 'diameter min D_b' needs D_b > 0");
      } else if (strcmp(arg[iarg+1],"ratio") == 0) {
        diameter_mode = DIAMETER_RATIO;
        if (!(diameter_value > 0.0 && diameter_value <= 2.0))
          error->all(FLERR,"Fix bond/create/musen: 'diameter ratio R' needs 0 < R <= 2 "
                     "(D = R r_min: a bond is at most as wide as its smaller particle)");
      } else {
        error->all(FLERR,"Fix bond/create/musen: 'diameter' must be followed by "
                   "'min D_b' or 'ratio R'");
      }
      iarg += 3;
    } else if (strcmp(key,"connect") == 0) {
      if (iarg + 2 > narg)
        error->all(FLERR,"Fix bond/create/musen: keyword 'connect' needs a value: yes or no");
      if (strcmp(arg[iarg+1],"yes") == 0) connect_flag = true;
      else if (strcmp(arg[iarg+1],"no") == 0) connect_flag = false;
      else error->all(FLERR,"Fix bond/create/musen: 'connect' must be followed by yes or no");
      iarg += 2;
    } else {
      bpm_error_all(lmp,FLERR,"Fix bond/create/musen: unknown keyword '%s' "
              "(expected btype, gap, coordination, diameter or connect)",key);
    }
  }
  if (!have_btype) error->all(FLERR,"Fix bond/create/musen: keyword 'btype T' is required");
  if (!have_gap) error->all(FLERR,"Fix bond/create/musen: keyword 'gap GMIN GMAX' is required");
  if (btype < 1 || btype > atom->nbondtypes) {
    bpm_error_all(lmp,FLERR,"Fix bond/create/musen: bond type %d is out of range: the data file "
            "declares %d bond types",btype,atom->nbondtypes);
  }
  if (gap_min > gap_max) {
    bpm_error_all(lmp,FLERR,"Fix bond/create/musen: GMIN = %g is larger than GMAX = %g",
            gap_min,gap_max);
  }

  vector_flag = 1;
  size_vector = 5;
  global_freq = 1;
  extvector = 0;
  comm_reverse = 1;
  for (int k = 0; k < 5; k++) stats[k] = 0.0;
}

FixBondCreateMusen::~FixBondCreateMusen()
{
  delete [] coord;
}

int FixBondCreateMusen::setmask()
{
  int mask = 0;
  mask |= PRE_NEIGHBOR;
  mask |= MIN_PRE_NEIGHBOR;
  return mask;
}

void FixBondCreateMusen::init()
{
  if (domain->triclinic)
    error->all(FLERR,"Fix bond/create/musen does not support triclinic boxes");
  if (!force->newton_bond)
    error->all(FLERR,"Fix bond/create/musen requires newton_bond on (each bond is "
               "stored once, on one of its atoms): use 'newton off on'");
}

void FixBondCreateMusen::setup_pre_neighbor()
{
  if (done) return;
  done = true;
  create_bonds();
}

double FixBondCreateMusen::compute_vector(int n)
{
  return stats[n];
}

/* ----------------------------------------------------------------------
   ghost contributions to the per-atom count of new bonds go to the owner
------------------------------------------------------------------------- */

int FixBondCreateMusen::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++) buf[m++] = coord[i];
  return 1;          // LIGGGHTS 3.8's Comm::reverse_comm_fix: values per atom
}

void FixBondCreateMusen::unpack_reverse_comm(int n, int *list, double *buf)
{
  for (int k = 0; k < n; k++) coord[list[k]] += buf[k];
}

/* ----------------------------------------------------------------------
   is the pair already bonded? (own bonds, the partner's if it is local,
   and the 1-2 special list, which holds bonds stored on either atom when
   they were read from a data file)
------------------------------------------------------------------------- */

bool FixBondCreateMusen::already_bonded(int i, int j) const
{
  const int *tag = atom->tag;
  int *num_bond = atom->num_bond;
  int **bond_atom = atom->bond_atom;
  for (int m = 0; m < num_bond[i]; m++)
    if (bond_atom[i][m] == tag[j]) return true;
  if (j < atom->nlocal)
    for (int m = 0; m < num_bond[j]; m++)
      if (bond_atom[j][m] == tag[i]) return true;
  if (atom->nspecial && atom->special && atom->maxspecial > 0)
    for (int k = 0; k < atom->nspecial[i][0]; k++)
      if (atom->special[i][k] == tag[j]) return true;
  return false;
}

/* ----------------------------------------------------------------------
   the atom that stores a bond (its first atom): the smaller particle, so
   large particles with many small neighbours do not need many slots; for
   equal radii the lower ID if ID_i + ID_j is even, else the higher ID, which
   halves the slots an atom needs in a monodisperse packing. Depends only on
   the pair, never on the MPI decomposition.
------------------------------------------------------------------------- */

bool FixBondCreateMusen::owns(int i, int j) const
{
  const double ri = atom->radius[i], rj = atom->radius[j];
  if (ri < rj) return true;
  if (ri > rj) return false;
  const int ti = atom->tag[i], tj = atom->tag[j];
  if (ti == tj) return false;
  const bool even = ((ti ^ tj) & 1) == 0;
  return even ? (ti < tj) : (ti > tj);
}

/* ----------------------------------------------------------------------
   candidate pairs from local + ghost atoms binned in cells at least as
   large as the longest candidate center distance 2 r_max + GMAX
------------------------------------------------------------------------- */

void FixBondCreateMusen::find_candidates(std::vector<Candidate> &cand, double rmax)
{
  const int nall = atom->nlocal + atom->nghost;
  std::vector<char> in_group(nall > 0 ? nall : 1);
  for (int i = 0; i < nall; i++) in_group[i] = (atom->mask[i] & groupbit) ? 1 : 0;
  BPM::PairSearchAtoms atoms;
  atoms.n_all = nall;
  atoms.n_owned = atom->nlocal;
  atoms.x = atom->x;
  atoms.radius = atom->radius;
  atoms.in_group = &in_group[0];
  atoms.tag = atom->tag;
  // the owner decides (and stores the bond); pairs bonded already are skipped
  struct Rule {
    const FixBondCreateMusen *fix;
    bool owns(int i, int j) const { return fix->owns(i,j); }
    bool allowed(int i, int j) const { return !fix->already_bonded(i,j); }
  } rule = {this};
  BPM::find_gap_pairs(atoms,rmax,gap_min,gap_max,rule,cand);
}

/* ----------------------------------------------------------------------
   the ntarget globally smallest (gap, ID_i, ID_j): bisection on the gap
   (as an ordered integer, so it ends at an exact candidate gap) with
   global counts, then the ties at the threshold gap ordered by atom IDs
------------------------------------------------------------------------- */

void FixBondCreateMusen::select_by_coordination(std::vector<Candidate> &cand,
                                                bigint ntarget)
{
  if (ntarget <= 0) return;
  // global count of the candidates with a gap key <= K
  struct GlobalCount {
    const std::vector<Candidate> *cand;
    MPI_Comm world;
    long long operator()(uint64_t K) const {
      bigint c = BPM::count_keys_upto(*cand,K), call = 0;
      MPI_Allreduce(&c,&call,1,MPI_LMP_BIGINT,MPI_SUM,world);
      return call;
    }
  } count = {&cand,world};
  // count(key <= ordered_key(gap_min) - 1) = 0, count(key <= ordered_key(gap_max)) >= ntarget
  const uint64_t K = BPM::smallest_key_reaching(ordered_key(gap_min) - 1,ordered_key(gap_max),
                                                ntarget,count);
  const size_t first_tie = std::lower_bound(cand.begin(),cand.end(),K,BPM::key_less) - cand.begin();
  const size_t end_tie = std::upper_bound(cand.begin(),cand.end(),K,BPM::less_key) - cand.begin();
  bigint nless = first_tie, nless_all = 0;
  MPI_Allreduce(&nless,&nless_all,1,MPI_LMP_BIGINT,MPI_SUM,world);
  const bigint need = ntarget - nless_all;

  for (size_t k = 0; k < first_tie; k++) cand[k].selected = true;

  // ties at gap K: gather their pair IDs, the lowest 'need' of them win
  int nt = (int) (end_tie - first_tie);
  std::vector<uint64_t> mine(nt);
  for (int k = 0; k < nt; k++)
    mine[k] = pair_id(cand[first_tie+k].tag_i,cand[first_tie+k].tag_j);
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs);
  MPI_Allgather(&nt,1,MPI_INT,&counts[0],1,MPI_INT,world);
  int ntot = 0;
  for (int p = 0; p < comm->nprocs; p++) { displs[p] = ntot; ntot += counts[p]; }
  std::vector<uint64_t> all(ntot > 0 ? ntot : 1);
  MPI_Allgatherv(nt > 0 ? &mine[0] : NULL,nt,MPI_UINT64_T,&all[0],&counts[0],
                 &displs[0],MPI_UINT64_T,world);
  all.resize(ntot);
  std::sort(all.begin(),all.end());
  if (need < (bigint) all.size()) all.resize(need);
  for (int k = 0; k < nt; k++)
    if (std::binary_search(all.begin(),all.end(),mine[k]))
      cand[first_tie+k].selected = true;
}

/* ----------------------------------------------------------------------
   connectivity of the group through its bonds (the existing ones between
   group atoms plus the selected candidates), on every rank from the
   gathered pairs. With 'connect yes' first the minimum spanning tree of the
   candidate network in the global order (gap, ID_i, ID_j), i.e. Kruskal's
   algorithm in the order the selection takes the pairs (as
   tools/bpm generate does): its edges that are not among the ntarget
   smallest gaps ("joining bonds") are added and as many of the largest-gap
   selected pairs outside the tree are dropped, so the bond count stays
   ntarget (unless the tree alone needs more). Every atom of the group then
   belongs to one connected network; if the candidates cannot connect it,
   an error says how many parts and unbondable atoms there are.
------------------------------------------------------------------------- */

// existing bonds between atoms of the group (all ranks), joined in `pre`
bigint FixBondCreateMusen::existing_bonds(std::vector<uint64_t> &existing, UnionFind &pre)
{
  const int *tag = atom->tag;
  const int *mask = atom->mask;
  std::vector<uint64_t> mine;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    for (int m = 0; m < atom->num_bond[i]; m++) {
      const int tj = atom->bond_atom[i][m];
      const int j = atom->map(tj);
      if (j >= 0 && (mask[j] & groupbit)) mine.push_back(pair_id(tag[i],tj));
    }
  }
  allgather_u64(mine,existing,world,comm->nprocs);
  bigint unions = 0;
  for (size_t k = 0; k < existing.size(); k++)
    if (pre.unite(pair_first(existing[k]),pair_second(existing[k]))) unions++;
  return unions;
}

// the smallest-gap selection alone (for the report): atoms without a bond, parts
void FixBondCreateMusen::greedy_statistics(const std::vector<std::pair<uint64_t,uint64_t> > &all,
                                           size_t ngreedy, const std::vector<uint64_t> &existing,
                                           UnionFind greedy, bigint unions, bigint natoms)
{
  const int *tag = atom->tag;
  std::vector<int> degree(greedy.parent.size(),0);
  for (size_t k = 0; k < existing.size(); k++) {
    degree[pair_first(existing[k])]++;
    degree[pair_second(existing[k])]++;
  }
  for (size_t k = 0; k < ngreedy; k++) {
    const int a = pair_first(all[k].second), b = pair_second(all[k].second);
    degree[a]++; degree[b]++;
    if (greedy.unite(a,b)) unions++;
  }
  bigint iso = 0;
  for (int i = 0; i < atom->nlocal; i++)
    if ((atom->mask[i] & groupbit) && degree[tag[i]] == 0) iso++;
  MPI_Allreduce(&iso,&nisolated_greedy,1,MPI_LMP_BIGINT,MPI_SUM,world);
  nparts_greedy = natoms - unions;
}

// 'connect yes' with candidates that leave parts apart: say how many and why
void FixBondCreateMusen::error_disconnected(UnionFind &tree, bigint parts, bigint natoms)
{
  bigint single = 0, largest = 0;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) continue;
    const int s = tree.size[tree.find(atom->tag[i])];
    if (s == 1) single++;
    if (s > largest) largest = s;
  }
  bigint single_all = 0, largest_all = 0;
  MPI_Allreduce(&single,&single_all,1,MPI_LMP_BIGINT,MPI_SUM,world);
  MPI_Allreduce(&largest,&largest_all,1,MPI_LMP_BIGINT,MPI_MAX,world);
  bpm_error_all(lmp,FLERR,"Fix bond/create/musen: 'connect yes': the pairs with a surface gap "
                "in [%g, %g] do not connect the " BIGINT_FORMAT " atoms of the group: they "
                "form " BIGINT_FORMAT " separate parts (the largest with " BIGINT_FORMAT
                " atoms), " BIGINT_FORMAT " atoms have no partner in the window; raise "
                "GMAX (the ghost cutoff must stay >= 2 r_max + GMAX) or delete the atoms "
                "that cannot be bonded",gap_min,gap_max,natoms,parts,largest_all,single_all);
}

void FixBondCreateMusen::connect_and_count(std::vector<Candidate> &cand, bigint ntarget,
                                           bigint natoms)
{
  const int *tag = atom->tag;
  int maxtag_local = 0, maxtag = 0;
  for (int i = 0; i < atom->nlocal; i++) if (tag[i] > maxtag_local) maxtag_local = tag[i];
  MPI_Allreduce(&maxtag_local,&maxtag,1,MPI_INT,MPI_MAX,world);

  std::vector<uint64_t> existing;
  UnionFind pre(maxtag + 1);
  const bigint unions_pre = existing_bonds(existing,pre);

  if (connect_flag) {
    // all candidates in the global order (gap key, ID_i, ID_j)
    std::vector<uint64_t> mine, flat;
    for (size_t k = 0; k < cand.size(); k++) {
      mine.push_back(cand[k].key);
      mine.push_back(pair_id(cand[k].tag_i,cand[k].tag_j));
    }
    allgather_u64(mine,flat,world,comm->nprocs);
    const size_t nall = flat.size()/2;
    std::vector<std::pair<uint64_t,uint64_t> > all(nall);
    for (size_t k = 0; k < nall; k++) all[k] = std::make_pair(flat[2*k],flat[2*k+1]);
    std::vector<uint64_t>().swap(flat);
    std::sort(all.begin(),all.end());
    const size_t ngreedy = std::min((size_t) (ntarget > 0 ? ntarget : 0),nall);
    greedy_statistics(all,ngreedy,existing,pre,unions_pre,natoms);

    // Kruskal in the same order; its edges beyond the smallest gaps replace
    // the largest-gap others
    UnionFind tree = pre;
    std::vector<char> in_tree, take;
    const bigint parts_all = natoms - unions_pre - BPM::spanning_forest(all,tree,in_tree);
    if (parts_all > 1) error_disconnected(tree,parts_all,natoms);
    njoin = BPM::connected_selection(in_tree,ngreedy,take);
    std::vector<uint64_t> chosen;   // sorted pair IDs to select
    for (size_t k = 0; k < nall; k++) if (take[k]) chosen.push_back(all[k].second);
    std::sort(chosen.begin(),chosen.end());
    for (size_t k = 0; k < cand.size(); k++)
      cand[k].selected = std::binary_search(chosen.begin(),chosen.end(),
                                            pair_id(cand[k].tag_i,cand[k].tag_j));
  }

  // the final bond set: parts and the largest part
  std::vector<uint64_t> mine, sel;
  for (size_t k = 0; k < cand.size(); k++)
    if (cand[k].selected) mine.push_back(pair_id(cand[k].tag_i,cand[k].tag_j));
  allgather_u64(mine,sel,world,comm->nprocs);
  UnionFind fin = pre;
  bigint unions = unions_pre;
  for (size_t k = 0; k < sel.size(); k++)
    if (fin.unite(pair_first(sel[k]),pair_second(sel[k]))) unions++;
  nparts = natoms - unions;
  bigint largest = 0;
  for (int i = 0; i < atom->nlocal; i++)
    if ((atom->mask[i] & groupbit) && fin.size[fin.find(tag[i])] > largest)
      largest = fin.size[fin.find(tag[i])];
  MPI_Allreduce(&largest,&largest_part,1,MPI_LMP_BIGINT,MPI_MAX,world);
}

/* ----------------------------------------------------------------------
   distinct radii of the group (all ranks), for 'diameter ratio'
------------------------------------------------------------------------- */

static void unique_radii(std::vector<double> &r)
{
  std::sort(r.begin(),r.end());
  size_t n = 0;
  for (size_t k = 0; k < r.size(); k++) {
    if (n > 0 && r[k] - r[n-1] <= 1.0e-9*r[k]) continue;
    r[n++] = r[k];
  }
  r.resize(n);
}

void FixBondCreateMusen::find_size_classes()
{
  const int MAXCLASSES = 64;
  size_classes.clear();
  std::vector<double> mine;
  for (int i = 0; i < atom->nlocal; i++)
    if (atom->mask[i] & groupbit) mine.push_back(atom->radius[i]);
  unique_radii(mine);
  int n = (int) mine.size(), too_many = n > MAXCLASSES, too_many_all = 0;
  MPI_Allreduce(&too_many,&too_many_all,1,MPI_INT,MPI_MAX,world);
  if (!too_many_all) {
    std::vector<int> counts(comm->nprocs), displs(comm->nprocs);
    MPI_Allgather(&n,1,MPI_INT,&counts[0],1,MPI_INT,world);
    int ntot = 0;
    for (int p = 0; p < comm->nprocs; p++) { displs[p] = ntot; ntot += counts[p]; }
    std::vector<double> all(ntot > 0 ? ntot : 1);
    MPI_Allgatherv(n > 0 ? &mine[0] : NULL,n,MPI_DOUBLE,&all[0],&counts[0],&displs[0],
                   MPI_DOUBLE,world);
    all.resize(ntot);
    unique_radii(all);
    size_classes = all;
    if ((int) size_classes.size() > MAXCLASSES) too_many_all = 1;
  }
  if (too_many_all) {
    bpm_error_all(lmp,FLERR,"Fix bond/create/musen: 'diameter ratio' makes one bond type per "
            "particle size, but the group has more than %d different radii; use "
            "'diameter min D_b'",MAXCLASSES);
  }
  const int ntypes = (int) size_classes.size();
  if (btype + ntypes - 1 > atom->nbondtypes) {
    bpm_error_all(lmp,FLERR,"Fix bond/create/musen: 'diameter ratio' needs one bond type per "
            "particle size of the group (%d sizes: bond types %d..%d), but the data "
            "file declares %d bond types; declare %d bond types (the coefficients "
            "of type %d are copied to the others)",ntypes,btype,btype + ntypes - 1,
            atom->nbondtypes,btype + ntypes - 1,btype);
  }
}

int FixBondCreateMusen::type_for_pair(int i, int j) const
{
  if (diameter_mode != DIAMETER_RATIO) return btype;
  const double r = std::min(atom->radius[i],atom->radius[j]);
  size_t k = std::lower_bound(size_classes.begin(),size_classes.end(),
                              r*(1.0 - 1.0e-9)) - size_classes.begin();
  if (k >= size_classes.size()) k = size_classes.size() - 1;
  return btype + (int) k;
}

/* ----------------------------------------------------------------------
   diameter rule, through the bond style's D_b per type (the laws use
   D = min(D_b, 2 r_i, 2 r_j) with one D_b per bond type):
     min D_b:   D_b of type T
     ratio R:   type T + k for the bonds whose smaller particle has the k-th
                smallest radius r_k of the group, D_b = R r_k (E, nu and
                strengths copied from type T)
------------------------------------------------------------------------- */

void FixBondCreateMusen::apply_diameter_rule()
{
  if (diameter_mode == DIAMETER_NONE) return;
  BondBPM *b = bpm_bond_style(lmp);
  if (!b)
    error->all(FLERR,"Fix bond/create/musen: keyword 'diameter' requires "
               "bond_style musen/elastic or another liggghts-bpm bond style");
  const int ntypes = diameter_mode == DIAMETER_RATIO ? (int) size_classes.size() : 1;
  std::string text;
  char line[256];
  for (int k = 0; k < ntypes; k++) {
    const int t = btype + k;
    const double D = diameter_mode == DIAMETER_RATIO ?
      diameter_value*size_classes[k] : diameter_value;
    b->set_bond_diameter(t,D,btype);
    if (diameter_mode == DIAMETER_RATIO)
      bpm_format_line(line,sizeof(line),"  bond type %d: smaller particle r = %g, D_b = %g\n",
                      t,size_classes[k],D);
    else bpm_format_line(line,sizeof(line),"  bond type %d: D_b = %g\n",t,D);
    text += line;
  }
  if (comm->me == 0) {
    std::string head = "fix bond/create/musen: bond diameters (D = min(D_b, 2 r_i, 2 r_j))\n";
    if (screen) { fputs(head.c_str(),screen); fputs(text.c_str(),screen); }
    if (logfile) { fputs(head.c_str(),logfile); fputs(text.c_str(),logfile); }
  }
}

/* ---------------------------------------------------------------------- */

void FixBondCreateMusen::create_bonds()
{
  const double t0 = MPI_Wtime();
  const int nlocal = atom->nlocal;
  double *radius = atom->radius;
  int *mask = atom->mask;

  bigint natoms = group->count(igroup);
  double rmax_local = 0.0;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    if (radius[i] > rmax_local) rmax_local = radius[i];
  }
  double rmax = 0.0;
  MPI_Allreduce(&rmax_local,&rmax,1,MPI_DOUBLE,MPI_MAX,world);

  // every candidate partner must be a ghost here
  double cutghost = comm->cutghost[0];
  if (comm->cutghost[1] < cutghost) cutghost = comm->cutghost[1];
  if (comm->cutghost[2] < cutghost) cutghost = comm->cutghost[2];
  const double longest = 2.0*rmax + gap_max;
  if (natoms > 1 && longest > cutghost) {
    bpm_error_all(lmp,FLERR,"Fix bond/create/musen: the ghost cutoff (%g) is shorter than "
            "2 r_max + GMAX = %g, the longest center distance of a bond it may "
            "create: partners on other MPI ranks would be missed; use 'communicate "
            "single cutoff X vel yes' with X >= %g",cutghost,longest,longest);
  }

  if (diameter_mode == DIAMETER_RATIO) find_size_classes();

  std::vector<Candidate> cand;
  find_candidates(cand,rmax);
  bigint nc = cand.size(), nc_all = 0;
  MPI_Allreduce(&nc,&nc_all,1,MPI_LMP_BIGINT,MPI_SUM,world);

  bigint ntarget = nc_all;
  if (coordination_flag) {
    ntarget = (bigint) ceil(0.5*coordination_target*(double) natoms - 1.0e-9);
    if (ntarget > nc_all) {
      const double zmax = natoms > 0 ? 2.0*nc_all/(double) natoms : 0.0;
      bpm_error_all(lmp,FLERR,"Fix bond/create/musen: target coordination %g is not reachable "
              "with gaps in [%g, %g]: the window holds " BIGINT_FORMAT " pairs of the "
              BIGINT_FORMAT " atoms, i.e. a mean coordination of at most %g; raise "
              "GMAX (or lower the target)",coordination_target,gap_min,gap_max,
              nc_all,natoms,zmax);
    }
    select_by_coordination(cand,ntarget);
  } else {
    for (size_t k = 0; k < cand.size(); k++) cand[k].selected = true;
  }
  connect_and_count(cand,ntarget,natoms);

  // free slots on the owners (first atoms)
  int *num_bond = atom->num_bond;
  std::vector<int> add(nlocal,0);
  for (size_t k = 0; k < cand.size(); k++) if (cand[k].selected) add[cand[k].i]++;
  int need_local = 0;
  for (int i = 0; i < nlocal; i++)
    if (add[i] > 0 && num_bond[i] + add[i] > need_local) need_local = num_bond[i] + add[i];
  int need = 0;
  MPI_Allreduce(&need_local,&need,1,MPI_INT,MPI_MAX,world);
  if (need > atom->bond_per_atom) {
    bpm_error_all(lmp,FLERR,"Fix bond/create/musen: no free bond slots: an atom needs %d bond "
            "slots (it stores its bonds to larger neighbours and half of those to "
            "equal ones), %d per atom are "
            "reserved; reserve them with 'N extra bond per atom' in the header of the "
            "data file read by read_data (LIGGGHTS 3.8's create_box cannot reserve "
            "bond slots: a deck that inserts its particles first reads a data file "
            "with 0 atoms and that header line)",need,atom->bond_per_atom);
  }
  slots_used = need;

  apply_diameter_rule();

  // history slots of a liggghts-bpm bond style, reset so L0 is taken at the first use
  BondBPM *bpm = bpm_bond_style(lmp);

  int **bond_atom = atom->bond_atom;
  int **bond_type = atom->bond_type;
  bigint created = 0;
  for (size_t k = 0; k < cand.size(); k++) {
    if (!cand[k].selected) continue;
    const int i = cand[k].i;
    const int m = num_bond[i];
    bond_atom[i][m] = cand[k].tag_j;
    bond_type[i][m] = type_for_pair(i,cand[k].j);
    num_bond[i]++;
    if (bpm) bpm->reset_bond_history(i,m);
    created++;
  }
  bigint created_all = 0;
  MPI_Allreduce(&created,&created_all,1,MPI_LMP_BIGINT,MPI_SUM,world);
  atom->nbonds += created_all;
  if (bpm) bpm->topology_changed();

  stats[0] = (double) created_all;
  stats[1] = natoms > 0 ? 2.0*created_all/(double) natoms : 0.0;
  stats[3] = (double) njoin;
  stats[4] = (double) nparts;

  ncandidates = nc_all;
  report(cand,natoms,created_all,MPI_Wtime() - t0);
}

/* ----------------------------------------------------------------------
   bonds created, mean coordination, histogram, gap range (rank 0 prints)
------------------------------------------------------------------------- */

void FixBondCreateMusen::report(const std::vector<Candidate> &cand, bigint natoms,
                                bigint ncreated, double seconds)
{
  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  delete [] coord;
  coord = new double[nall > 0 ? nall : 1];
  for (int i = 0; i < nall; i++) coord[i] = 0.0;
  double gmin_local = 1e300, gmax_local = -1e300;
  for (size_t k = 0; k < cand.size(); k++) {
    if (!cand[k].selected) continue;
    coord[cand[k].i] += 1.0;
    coord[cand[k].j] += 1.0;
    if (cand[k].gap < gmin_local) gmin_local = cand[k].gap;
    if (cand[k].gap > gmax_local) gmax_local = cand[k].gap;
  }
  comm->reverse_comm_fix(this);
  double gmin = 0.0, gmax = 0.0;
  MPI_Allreduce(&gmin_local,&gmin,1,MPI_DOUBLE,MPI_MIN,world);
  MPI_Allreduce(&gmax_local,&gmax,1,MPI_DOUBLE,MPI_MAX,world);

  int *mask = atom->mask;
  int cmax_local = 0;
  for (int i = 0; i < nlocal; i++)
    if ((mask[i] & groupbit) && (int) coord[i] > cmax_local) cmax_local = (int) coord[i];
  int cmax = 0;
  MPI_Allreduce(&cmax_local,&cmax,1,MPI_INT,MPI_MAX,world);
  stats[2] = (double) cmax;
  std::vector<bigint> h(cmax + 1,0), hall(cmax + 1,0);
  for (int i = 0; i < nlocal; i++)
    if (mask[i] & groupbit) h[(int) coord[i]]++;
  MPI_Allreduce(&h[0],&hall[0],cmax + 1,MPI_LMP_BIGINT,MPI_SUM,world);
  delete [] coord;
  coord = NULL;

  if (comm->me != 0) return;
  std::string text;
  char line[512];
  char types[64];
  if (diameter_mode == DIAMETER_RATIO && size_classes.size() > 1)
    snprintf(types,sizeof(types),"types %d..%d",btype,btype + (int) size_classes.size() - 1);
  else snprintf(types,sizeof(types),"type %d",btype);
  snprintf(line,sizeof(line),"fix bond/create/musen: " BIGINT_FORMAT " bonds of %s created "
          "between " BIGINT_FORMAT " atoms of group %s (%.3f s)\n",ncreated,types,
          natoms,group->names[igroup],seconds);
  text += line;
  snprintf(line,sizeof(line),"  " BIGINT_FORMAT " candidate pairs (not yet bonded) with a surface gap "
          "in [%g, %g]\n",
          ncandidates,gap_min,gap_max);
  text += line;
  snprintf(line,sizeof(line),"  bond slots: at most %d used on one atom, %d per atom reserved\n",
          slots_used,atom->bond_per_atom);
  text += line;
  snprintf(line,sizeof(line),"  mean coordination %.4f",stats[1]);
  text += line;
  if (coordination_flag) {
    snprintf(line,sizeof(line)," (target %g)",coordination_target);
    text += line;
  }
  text += "\n  coordination histogram (bonds per atom: atoms):";
  for (int c = 0; c <= cmax; c++) {
    snprintf(line,sizeof(line)," %d:" BIGINT_FORMAT,c,hall[c]);
    text += line;
  }
  text += "\n";
  if (ncreated > 0) snprintf(line,sizeof(line),"  surface gap of the bonded pairs: min %g, max %g "
                            "(window [%g, %g])\n",gmin,gmax,gap_min,gap_max);
  else snprintf(line,sizeof(line),"  no pair in the gap window [%g, %g]\n",gap_min,gap_max);
  text += line;
  if (connect_flag) {
    snprintf(line,sizeof(line),"  connect yes: " BIGINT_FORMAT " bonds of the spanning tree were not "
            "among the smallest gaps and replace the largest-gap ones (the smallest "
            "gaps alone: " BIGINT_FORMAT " atoms without a bond, " BIGINT_FORMAT
            " connected parts)\n",njoin,nisolated_greedy,nparts_greedy);
    text += line;
  }
  if (nparts == 1)
    snprintf(line,sizeof(line),"  bonded network: 1 connected part, all " BIGINT_FORMAT " atoms of "
            "the group\n",natoms);
  else
    snprintf(line,sizeof(line),"  bonded network: " BIGINT_FORMAT " connected parts, the largest "
            "with " BIGINT_FORMAT " of the " BIGINT_FORMAT " atoms (bonds made here and "
            "existing ones)\n",nparts,largest_part,natoms);
  text += line;
  if (screen) fputs(text.c_str(),screen);
  if (logfile) fputs(text.c_str(),logfile);
}
