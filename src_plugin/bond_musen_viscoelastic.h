/* ----------------------------------------------------------------------
   liggghts-bpm: bond_style musen/viscoelastic

   The MUSEN solid bond as a standard linear solid in each mode (normal
   force, tangential force, bending and torsion moments): an elastic arm
   of modulus (1 - ratio) E_b in parallel with a Maxwell arm of modulus
   ratio E_b and relaxation time tau; E_b is the instantaneous modulus.
   The Maxwell arms' loads live in the history (a wider row than
   musen/elastic's); breakage on the total stresses. The law is the batched
   kernel BPM::update_batch_visco (bpm_bond_viscoelastic.h).
------------------------------------------------------------------------- */

#ifdef BOND_CLASS

BondStyle(musen/viscoelastic,BondMusenViscoelastic)

#else

#ifndef LMP_BOND_MUSEN_VISCOELASTIC_H
#define LMP_BOND_MUSEN_VISCOELASTIC_H

#include "bond_musen_elastic.h"
#include "bpm_bond_viscoelastic.h"

namespace LAMMPS_NS {

class BondMusenViscoelastic : public BondMusenElastic {
 public:
  BondMusenViscoelastic(class LAMMPS *);
  virtual ~BondMusenViscoelastic();
  virtual const BondLaw &law() const;
  // type_moduli: musen/elastic's (the instantaneous E_b, G_b: visco[t].elastic is params[t])
  virtual void report_bonds(const LocalBond *bonds, int n, BondReport *out);

 protected:
  BPM::ViscoType *visco;     // [ntypes+1]
  virtual void check_coeff(const double *c);
  virtual void set_type(int type, const double *c);
  virtual double init_row(double *h, const double *d, double ri, double rj, int type);
  virtual void compute_bonds(bool increment, unsigned want);
};

}

#endif
#endif
