/* ----------------------------------------------------------------------
   liggghts-bpm: fix bond/create/musen

   One-shot creation of bonds between neighbouring particles of a group at
   the setup of the next run (or minimisation): pairs whose surface gap
   |x_i - x_j| - r_i - r_j lies in [GMIN, GMAX], either all of them or the
   closest ones (smallest gap first, ties by atom IDs) until the mean
   coordination 2 N_bonds / N_atoms reaches a target. The selection is
   global over the MPI ranks, so any number of ranks gives the same bonds.
   Each bond is stored once, on its owner (newton_bond on): the smaller
   particle, for equal radii the lower or higher ID by the parity of
   ID_i + ID_j; its bond/history/bpm slot is reset so L0 is taken at the
   first use. 'connect yes' adds the minimum spanning tree of the candidate
   network (in the order of increasing gap), so the bonds join every atom
   of the group into one connected network.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(bond/create/musen,FixBondCreateMusen)

#else

#ifndef LMP_FIX_BOND_CREATE_MUSEN_H
#define LMP_FIX_BOND_CREATE_MUSEN_H

#include "fix.h"
#include "lmptype.h"
#include "bpm_bond_select.h"
#include <stdint.h>
#include <utility>
#include <vector>

namespace LAMMPS_NS {

class FixBondCreateMusen : public Fix {
 public:
  FixBondCreateMusen(class LAMMPS *, int, char **);
  ~FixBondCreateMusen();
  int setmask();
  void init();
  void setup_pre_neighbor();
  void min_setup_pre_neighbor() { setup_pre_neighbor(); }
  void pre_neighbor() {}
  void min_pre_neighbor() {}
  double compute_vector(int);
  int pack_reverse_comm(int, int, double *);
  void unpack_reverse_comm(int, int *, double *);

  // one candidate pair: i local and its owner (see owns()), j local or ghost
  typedef BPM::PairCandidate Candidate;

 private:
  int btype;
  double gap_min, gap_max;
  bool coordination_flag;
  double coordination_target;
  int diameter_mode;          // 0 none, 1 min D_b, 2 ratio
  double diameter_value;
  bool connect_flag;          // 'connect yes': spanning tree of the candidates
  bool done;
  bigint ncandidates;         // pairs in the gap window (all ranks)
  int slots_used;             // most bond slots used on one atom

  // connectivity (all ranks): see connect_and_count()
  bigint njoin;               // tree bonds not among the smallest gaps
  bigint nparts;              // connected parts of the group after bonding
  bigint largest_part;        // atoms in the largest part
  bigint nisolated_greedy;    // 'connect yes': atoms without a bond in the
  bigint nparts_greedy;       //   smallest-gap selection, and its parts

  double stats[5];            // [0] bonds created, [1] mean coordination,
                              // [2] most new bonds on one atom, [3] joining
                              // bonds, [4] connected parts
  double *coord;              // per-atom (local + ghost) count of new bonds

  void create_bonds();
  void find_candidates(std::vector<Candidate> &, double rmax);
  bool already_bonded(int i, int j) const;
  bool owns(int i, int j) const;
  void select_by_coordination(std::vector<Candidate> &, bigint ntarget);
  void connect_and_count(std::vector<Candidate> &, bigint ntarget, bigint natoms);
  bigint existing_bonds(std::vector<uint64_t> &existing, BPM::UnionFind &pre);
  void greedy_statistics(const std::vector<std::pair<uint64_t,uint64_t> > &all, size_t ngreedy,
                         const std::vector<uint64_t> &existing, BPM::UnionFind greedy,
                         bigint unions, bigint natoms);
  void error_disconnected(BPM::UnionFind &tree, bigint parts, bigint natoms);
  std::vector<double> size_classes;   // distinct radii ('diameter ratio')
  void find_size_classes();
  int type_for_pair(int i, int j) const;
  void apply_diameter_rule();
  void report(const std::vector<Candidate> &, bigint natoms, bigint ncreated,
              double seconds);
};

}

#endif
#endif
