/* ----------------------------------------------------------------------
   liggghts-bpm: per-bond history of the plugin's bond styles (BondBPM)

     fix BPM_BOND_HISTORY all bond/history/bpm WIDTH BROKEN_COLUMN

   Companion fix created by the bond style (ID FixBondHistoryBPM::ID). It
   keeps WIDTH doubles per bond of each owning atom, the row layout of the
   bond law (column 0: L0, > 0 once the bond is used; BROKEN_COLUMN != 0
   once it broke), as rows of one pool (WIDTH doubles each,
   a block of num_bond rows per owned atom; ghosts hold none), and copies,
   migrates (exchange) and restarts them with the atom. At every
   reneighboring the pool is rebuilt in the order of the local bond list, so
   the bond loop reads it sequentially.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(bond/history/bpm,FixBondHistoryBPM)

#else

#ifndef LMP_FIX_BOND_HISTORY_BPM_H
#define LMP_FIX_BOND_HISTORY_BPM_H

#include "fix.h"

namespace LAMMPS_NS {

class FixBondHistoryBPM : public Fix {
 public:
  static const char ID[];            // "BPM_BOND_HISTORY", the one definition
  static const int RESTART_VERSION;  // of the global and per-atom restart blocks

  FixBondHistoryBPM(class LAMMPS *, int, char **);
  ~FixBondHistoryBPM();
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

  // history of bond slot m of local atom i (m < rows_of(i))
  double *slot(int i, int m) { return pool + (bigint) (first_row[i] + m)*width; }
  int row(int i, int m) const { return first_row[i] + m; }
  double *row_ptr(int r) { return pool + (bigint) r*width; }
  int rows_of(int i) const { return nrows_atom[i]; }
  // reset one slot so the bond is initialised (L0 taken) at its next use
  // (gives atom i rows up to m if it has fewer)
  void reset_slot(int i, int m);
  // rows for every bond of every local atom, in local atom order (done at
  // each reneighboring; also by the bond style before it builds its list)
  void compact();
  // changes whenever rows move (compact, a block outgrown, pool regrown)
  bigint layout_version;
  // error if a bond partner is no ghost, or (check_length) a bond is longer
  // than the communication cutoff; warn_length: a warning (once per run) for
  // a bond beyond the ghost reach, which runs on only while its partner is
  // known (always at np 1)
  void check_bond_partners(bool check_length, bool warn_length = false);
  bool cutoff_warned;

  int width;                // doubles per bond (the bond law's row)
  int broken_column;        // column of the broken flag
  bool broken(const double *h) const { return h[broken_column] != 0.0; }
  int slots_per_atom;       // atom->bond_per_atom at creation (restart check)
  bigint last_increment_step; // step whose increments are in the history
  bigint nbroken_removed;     // broken bonds already removed from the topology
  void remove_broken_bonds();
  // bonds whose partner atom no longer exists (deleted, lost through a
  // boundary): removed from the topology and counted, with a warning
  bigint nlost;
  void remove_lost_bonds();
  // column of the partner's tag in a row (set by the bond style; -1 none):
  // compact() re-matches rows to slots by it after topology edits
  int partner_column;
  // local index of atom `tag` (-1: unknown here, or above the map's range)
  int partner_index(int tag) const;

 private:
  int nmax;
  int *first_row;           // [nmax] first pool row of the atom's block, -1 none
  int *nrows_atom;          // [nmax] rows in the atom's block
  double *pool;             // [maxrows][width]: one row of the bond law's width per bond
  int nrows, maxrows;       // rows in use / allocated
  int new_block(int n);     // n zeroed rows at the end of the pool
  void ensure_rows(int i, int n);
  void remove_slot(int i, int m);
  void match_rows(int i, double *dst);
};

}

#endif
#endif
