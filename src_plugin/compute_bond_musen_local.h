/* ----------------------------------------------------------------------
   liggghts-bpm: compute bond/musen/local
   local array, one row per bond:
   atom1 atom2 type L/L0 Fn |Ft| |Mn| |Mt| sigma tau broken
------------------------------------------------------------------------- */

#ifdef COMPUTE_CLASS

ComputeStyle(bond/musen/local,ComputeBondMusenLocal)

#else

#ifndef LMP_COMPUTE_BOND_MUSEN_LOCAL_H
#define LMP_COMPUTE_BOND_MUSEN_LOCAL_H

#include "compute.h"

namespace LAMMPS_NS {

class ComputeBondMusenLocal : public Compute {
 public:
  ComputeBondMusenLocal(class LAMMPS *, int &, int, char **);
  ~ComputeBondMusenLocal();
  void init();
  void compute_local();
  double memory_usage();

  enum { NCOLUMNS = 11 };

 private:
  class BondBPM *bond;
  int nmax;
  double **array;
};

}

#endif
#endif
