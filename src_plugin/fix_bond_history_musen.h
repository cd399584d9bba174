/* ----------------------------------------------------------------------
   liggghts-bpm: per-bond history of bond_style musen/elastic

   Companion fix created by the bond style (ID BPM_BOND_HISTORY). It keeps
   BPM::HISTORY_SIZE doubles per bond slot of each owning atom, and grows,
   copies, migrates (exchange) and restarts them with the atom.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(bond/history/musen,FixBondHistoryMusen)

#else

#ifndef LMP_FIX_BOND_HISTORY_MUSEN_H
#define LMP_FIX_BOND_HISTORY_MUSEN_H

#include "fix.h"
#include "bpm_bond_kernel.h"

namespace LAMMPS_NS {

class FixBondHistoryMusen : public Fix {
 public:
  FixBondHistoryMusen(class LAMMPS *, int, char **);
  ~FixBondHistoryMusen();
  int setmask();
  void setup_pre_neighbor();
  void pre_neighbor();
  void min_setup_pre_neighbor() { setup_pre_neighbor(); }
  void min_pre_neighbor() { pre_neighbor(); }

  void grow_arrays(int);
  void copy_arrays(int, int, int);
  void set_arrays(int);
  int pack_exchange(int, double *);
  int unpack_exchange(int, double *);
  int pack_restart(int, double *);
  void unpack_restart(int, int);
  int size_restart(int);
  int maxsize_restart();
  void write_restart(FILE *);
  void restart(char *);
  double memory_usage();

  // history of bond slot m of local atom i
  double *slot(int i, int m) { return history[i] + m*BPM::HISTORY_SIZE; }
  // reset one slot so the bond is initialised (L0 taken) at its next use
  void reset_slot(int i, int m);
  // error if a bond partner is no ghost, or (check_length) a bond is longer
  // than the communication cutoff
  void check_bond_partners(bool check_length);

  double **history;         // [nmax][slots*HISTORY_SIZE]
  int slots_per_atom;       // atom->bond_per_atom at creation
  bigint last_increment_step; // step whose increments are in the history
  bigint nbroken_removed;     // broken bonds already removed from the topology
  void remove_broken_bonds();

 private:
  int nmax;
};

}

#endif
#endif
