/* ----------------------------------------------------------------------
   liggghts-bpm: compute bond/musen
   global vector: [1] intact bonds, [2] broken bonds, [3] elastic energy (J),
           [4] bonds lost (partner atom deleted or lost, removed)
------------------------------------------------------------------------- */

#ifdef COMPUTE_CLASS

ComputeStyle(bond/musen,ComputeBondMusen)

#else

#ifndef LMP_COMPUTE_BOND_MUSEN_H
#define LMP_COMPUTE_BOND_MUSEN_H

#include "compute.h"

namespace LAMMPS_NS {

class ComputeBondMusen : public Compute {
 public:
  ComputeBondMusen(class LAMMPS *, int &, int, char **);
  ~ComputeBondMusen();
  void init();
  void compute_vector();

 private:
  class BondBPM *bond;
};

}

#endif
#endif
