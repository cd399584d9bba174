/* ----------------------------------------------------------------------
   liggghts-bpm: bond_style musen/elastic (see bond_musen_elastic.h)

   bond_coeff N E_b nu_b sigma_n sigma_t D_b
------------------------------------------------------------------------- */

#include "bond_musen_elastic.h"
#include "bpm_error.h"
#include "atom.h"

using namespace LAMMPS_NS;

namespace {

enum { C_E, C_NU, C_SIGMA_N, C_SIGMA_T, C_D, NCOEFF };

const BondLaw MUSEN_ELASTIC = {
  "musen/elastic", NCOEFF, "E_b nu_b sigma_n sigma_t D_b", C_D, BPM::HISTORY_SIZE, BPM::H_BROKEN,
  "L0, F_t(3), M_t(3), M_n(3), d_prev(3), broken"
};

}

BondMusenElastic::BondMusenElastic(LAMMPS *lmp) : BondBPM(lmp), params(NULL) {}

BondMusenElastic::~BondMusenElastic()
{
  delete [] params;
}

const BondLaw &BondMusenElastic::law() const { return MUSEN_ELASTIC; }

// the checks every MUSEN solid-bond law shares (E_b, nu_b, strengths, D_b)
void BondMusenElastic::check_coeff(const double *c)
{
  const char *name = law().name;
  if (!(c[C_E] > 0.0)) bpm_error_all(lmp,FLERR,"Bond coeff %s: E_b must be > 0",name);
  if (!(c[C_NU] > -1.0 && c[C_NU] < 0.5))
    bpm_error_all(lmp,FLERR,"Bond coeff %s: nu_b must lie in (-1, 0.5)",name);
  if (!(c[C_SIGMA_N] > 0.0))
    bpm_error_all(lmp,FLERR,"Bond coeff %s: sigma_n must be > 0",name);
  if (!(c[C_SIGMA_T] > 0.0))
    bpm_error_all(lmp,FLERR,"Bond coeff %s: sigma_t must be > 0",name);
  if (!(c[C_D] > 0.0))
    bpm_error_all(lmp,FLERR,"Bond coeff %s: bond diameter D_b must be > 0",name);
}

void BondMusenElastic::set_type(int type, const double *c)
{
  if (!params) params = new BPM::BondType[atom->nbondtypes + 1];
  BPM::BondType &t = params[type];
  t.E = c[C_E];
  t.nu = c[C_NU];
  t.G = c[C_E]/(2.0*(1.0 + c[C_NU]));
  t.sigma_n = c[C_SIGMA_N];
  t.sigma_t = c[C_SIGMA_T];
  t.diameter = c[C_D];
}

double BondMusenElastic::init_row(double *h, const double *d, double ri, double rj, int type)
{
  return BPM::init_history(h,options.length_mode,d,ri,rj,params[type]);
}

void BondMusenElastic::compute_bonds(bool increment, unsigned want)
{
  run_batches<BPM::BondBatch,BPM::BondType,BPM::update_batch>(params,increment,want);
}

void BondMusenElastic::report_bonds(const LocalBond *bonds, int n, BondReport *out)
{
  report_batches<BPM::BondBatch,BPM::BondType,BPM::update_batch>(params,bonds,n,out);
}

// instantaneous moduli (the stiffest response, which limits the time step); also
// musen/kelvin's and musen/viscoelastic's, whose per-type records copy params[type]
void BondMusenElastic::type_moduli(int type, double &E, double &G) const
{
  E = params[type].E; G = params[type].G;
}
