/* ----------------------------------------------------------------------
   liggghts-bpm: bond_style musen/elastic

   MUSEN-style elastic solid bond between spheres (seed paper eqs. 1-5):
   total normal force from the bond's length change, incremental tangential
   force, bending and torsion moments rotated with the bond every step,
   breakage on normal or shear stress. The law is the batched kernel
   BPM::update_batch (bpm_bond_batch.h); the one-bond update_bond of
   tests/kernel/bpm_bond_scalar.h is its test oracle. Everything else is in BondBPM.
------------------------------------------------------------------------- */

#ifdef BOND_CLASS

BondStyle(musen/elastic,BondMusenElastic)

#else

#ifndef LMP_BOND_MUSEN_ELASTIC_H
#define LMP_BOND_MUSEN_ELASTIC_H

#include "bond_bpm.h"

namespace LAMMPS_NS {

class BondMusenElastic : public BondBPM {
 public:
  BondMusenElastic(class LAMMPS *);
  virtual ~BondMusenElastic();
  virtual const BondLaw &law() const;
  virtual void type_moduli(int type, double &E, double &G) const;
  virtual void report_bonds(const LocalBond *bonds, int n, BondReport *out);

 protected:
  BPM::BondType *params;     // [ntypes+1]
  virtual void check_coeff(const double *c);
  virtual void set_type(int type, const double *c);
  virtual double init_row(double *h, const double *d, double ri, double rj, int type);
  virtual void compute_bonds(bool increment, unsigned want);
};

}

#endif
#endif
