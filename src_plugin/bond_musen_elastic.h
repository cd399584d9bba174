/* ----------------------------------------------------------------------
   liggghts-bpm: bond_style musen/elastic

   MUSEN-style elastic solid bond between spheres (seed paper eqs. 1-5):
   total normal force from the bond's length change, incremental tangential
   force, bending and torsion moments rotated with the bond every step,
   breakage on normal or shear stress. The physics is in bpm_bond_kernel.h.
------------------------------------------------------------------------- */

#ifdef BOND_CLASS

BondStyle(musen/elastic,BondMusenElastic)

#else

#ifndef LMP_BOND_MUSEN_ELASTIC_H
#define LMP_BOND_MUSEN_ELASTIC_H

#include "bond.h"
#include "bpm_bond_kernel.h"
#include "bpm_bond_batch.h"
#include <cstdio>

namespace LAMMPS_NS {

class BondMusenElastic : public Bond {
 public:
  BondMusenElastic(class LAMMPS *);
  virtual ~BondMusenElastic();
  virtual void compute(int, int);
  virtual void settings(int, char **);
  virtual void coeff(int, char **);
  virtual void init_style();
  virtual double equilibrium_distance(int);
  virtual void write_restart(FILE *);
  virtual void read_restart(FILE *);
  virtual void write_data(FILE *);
  virtual double single(int, double, int, int, double &);
  virtual double memory_usage();

  // one local bond: owner i (local), partner j (local or ghost), slot m of i,
  // its row in the history pool
  struct LocalBond { int i, j, slot, type, row; };

  // walk the local bonds; used by compute bond/musen and bond/musen/local
  int local_bond_count();
  const LocalBond *local_bonds();
  // forces/stresses of a local bond from the history as it is (no increment)
  bool evaluate(const LocalBond &, BPM::BondResult &, bool &broken);
  class FixBondHistoryMusen *history_fix() { return fix_history; }
  const BPM::BondType &bond_type_params(int t) const { return params[t]; }

  // the caller changed the bond topology: rebuild the local list
  void topology_changed() { list_ncalls = -1; }

 protected:
  BPM::BondOptions options;
  BPM::BondType *params;     // [ntypes+1]
  class FixBondHistoryMusen *fix_history;
  LocalBond *list;
  int nlist, maxlist;
  bigint list_ncalls, list_layout;
  bool list_stale() const;
  bool scalar_update(const LocalBond &b, double *hist, bool increment, unsigned want,
                     BPM::BondResult &r, double *d);
  void compute_scalar(bool increment, unsigned want);   // reference path
  void compute_batched(unsigned want);                  // increments, rotation objective
  void accumulate(const LocalBond &b, const double *F, const double *Ti,
                  const double *Tj, double energy_bond, const double *d);

  void allocate();
  void find_or_create_history_fix();
  void build_local_list();
  void init_bond(const LocalBond &, double *hist);   // L0 at first use, checked
};

}

#endif
#endif
