/* ----------------------------------------------------------------------
   liggghts-bpm: bond_style musen/kelvin

   The MUSEN solid bond as a Kelvin-Voigt solid in each mode: the
   musen/elastic spring in parallel with a dashpot of coefficient
   (stiffness x t_d). The law is the batched kernel BPM::update_batch_kelvin
   (bpm_bond_kelvin.h); the history row is musen/elastic's.
------------------------------------------------------------------------- */

#ifdef BOND_CLASS

BondStyle(musen/kelvin,BondMusenKelvin)

#else

#ifndef LMP_BOND_MUSEN_KELVIN_H
#define LMP_BOND_MUSEN_KELVIN_H

#include "bond_musen_elastic.h"
#include "bpm_bond_kelvin.h"

namespace LAMMPS_NS {

class BondMusenKelvin : public BondMusenElastic {
 public:
  BondMusenKelvin(class LAMMPS *);
  virtual ~BondMusenKelvin();
  virtual const BondLaw &law() const;
  // type_moduli: musen/elastic's (the springs' E_b, G_b: kelvin[t].elastic is params[t])
  virtual void report_bonds(const LocalBond *bonds, int n, BondReport *out);

 protected:
  BPM::KelvinType *kelvin;     // [ntypes+1]
  virtual void check_coeff(const double *c);
  virtual void set_type(int type, const double *c);
  virtual void compute_bonds(bool increment, unsigned want);
};

}

#endif
#endif
