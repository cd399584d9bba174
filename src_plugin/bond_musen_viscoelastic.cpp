/* ----------------------------------------------------------------------
   liggghts-bpm: bond_style musen/viscoelastic (see bond_musen_viscoelastic.h)

   bond_coeff N E_b nu_b sigma_n sigma_t D_b tau ratio
------------------------------------------------------------------------- */

#include "bond_musen_viscoelastic.h"
#include "bpm_error.h"
#include "atom.h"

using namespace LAMMPS_NS;

namespace {

enum { C_TAU = 5, C_RATIO = 6, NCOEFF = 7 };   // after musen/elastic's five

const BondLaw MUSEN_VISCOELASTIC = {
  "musen/viscoelastic", NCOEFF, "E_b nu_b sigma_n sigma_t D_b tau ratio", 4,
  BPM::VISCO_HISTORY_SIZE, BPM::H_BROKEN,
  "L0, F_t(3), M_t(3), M_n(3), d_prev(3), broken (elastic arm), "
  "F_n(1), F_t(3), M_t(3), M_n(3) (Maxwell arm)"
};

}

BondMusenViscoelastic::BondMusenViscoelastic(LAMMPS *lmp) :
  BondMusenElastic(lmp), visco(NULL) {}

BondMusenViscoelastic::~BondMusenViscoelastic()
{
  delete [] visco;
}

const BondLaw &BondMusenViscoelastic::law() const { return MUSEN_VISCOELASTIC; }

void BondMusenViscoelastic::check_coeff(const double *c)
{
  BondMusenElastic::check_coeff(c);
  if (!(c[C_TAU] > 0.0))
    bpm_error_all(lmp,FLERR,"Bond coeff musen/viscoelastic: relaxation time tau must be "
                  "> 0 (got %g)",c[C_TAU]);
  if (!(c[C_RATIO] >= 0.0 && c[C_RATIO] < 1.0))
    bpm_error_all(lmp,FLERR,"Bond coeff musen/viscoelastic: modulus ratio E_1/E_b must "
                  "lie in [0, 1) (got %g; 1 would leave no elastic arm)",c[C_RATIO]);
}

void BondMusenViscoelastic::set_type(int type, const double *c)
{
  BondMusenElastic::set_type(type,c);
  if (!visco) visco = new BPM::ViscoType[atom->nbondtypes + 1];
  visco[type].elastic = params[type];
  visco[type].tau = c[C_TAU];
  visco[type].ratio = c[C_RATIO];
}

double BondMusenViscoelastic::init_row(double *h, const double *d, double ri, double rj,
                                       int type)
{
  return BPM::init_visco_history(h,options.length_mode,d,ri,rj,visco[type]);
}

void BondMusenViscoelastic::compute_bonds(bool increment, unsigned want)
{
  run_batches<BPM::ViscoBatch,BPM::ViscoType,BPM::update_batch_visco>(visco,increment,want);
}

void BondMusenViscoelastic::report_bonds(const LocalBond *bonds, int n, BondReport *out)
{
  report_batches<BPM::ViscoBatch,BPM::ViscoType,BPM::update_batch_visco>(visco,bonds,n,out);
}
