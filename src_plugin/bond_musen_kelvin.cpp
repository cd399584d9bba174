/* ----------------------------------------------------------------------
   liggghts-bpm: bond_style musen/kelvin (see bond_musen_kelvin.h)

   bond_coeff N E_b nu_b sigma_n sigma_t D_b t_d
------------------------------------------------------------------------- */

#include "bond_musen_kelvin.h"
#include "bpm_error.h"
#include "atom.h"

using namespace LAMMPS_NS;

namespace {

enum { C_TD = 5, NCOEFF = 6 };   // after musen/elastic's five

const BondLaw MUSEN_KELVIN = {
  "musen/kelvin", NCOEFF, "E_b nu_b sigma_n sigma_t D_b t_d", 4, BPM::HISTORY_SIZE, BPM::H_BROKEN,
  "L0, F_t(3), M_t(3), M_n(3), d_prev(3), broken (the springs; the dashpots hold no state)"
};

}

BondMusenKelvin::BondMusenKelvin(LAMMPS *lmp) : BondMusenElastic(lmp), kelvin(NULL) {}

BondMusenKelvin::~BondMusenKelvin()
{
  delete [] kelvin;
}

const BondLaw &BondMusenKelvin::law() const { return MUSEN_KELVIN; }

void BondMusenKelvin::check_coeff(const double *c)
{
  BondMusenElastic::check_coeff(c);
  if (!(c[C_TD] >= 0.0))
    bpm_error_all(lmp,FLERR,"Bond coeff musen/kelvin: retardation time t_d must be "
                  ">= 0 (got %g)",c[C_TD]);
}

void BondMusenKelvin::set_type(int type, const double *c)
{
  BondMusenElastic::set_type(type,c);
  if (!kelvin) kelvin = new BPM::KelvinType[atom->nbondtypes + 1];
  kelvin[type].elastic = params[type];
  kelvin[type].t_d = c[C_TD];
}

void BondMusenKelvin::compute_bonds(bool increment, unsigned want)
{
  run_batches<BPM::KelvinBatch,BPM::KelvinType,BPM::update_batch_kelvin>(kelvin,increment,want);
}

void BondMusenKelvin::report_bonds(const LocalBond *bonds, int n, BondReport *out)
{
  report_batches<BPM::KelvinBatch,BPM::KelvinType,BPM::update_batch_kelvin>(kelvin,bonds,n,
                                                                           out);
}
