/* ----------------------------------------------------------------------
   liggghts-bpm: compute bond/musen (see compute_bond_musen.h)
------------------------------------------------------------------------- */

#include "compute_bond_musen.h"
#include "bond_musen_elastic.h"
#include "fix_bond_history_musen.h"
#include "atom.h"
#include "error.h"
#include "force.h"
#include "update.h"
#include "lammps.h"
#include <cstdio>

using namespace LAMMPS_NS;

BondMusenElastic *LAMMPS_NS::bond_musen_elastic_or_error(LAMMPS *lmp, const char *who)
{
  BondMusenElastic *b = dynamic_cast<BondMusenElastic *>(lmp->force->bond);
  if (!b) {
    char str[256];
    sprintf(str,"Compute %s requires bond_style musen/elastic",who);
    lmp->error->all(FLERR,str);
  }
  return b;
}

ComputeBondMusen::ComputeBondMusen(LAMMPS *lmp, int &iarg, int narg, char **arg) :
  Compute(lmp, iarg, narg, arg), bond(NULL)
{
  if (narg != iarg)
    error->all(FLERR,"Illegal compute bond/musen command: it takes no arguments");
  if (atom->molecular == 0)
    error->all(FLERR,"Compute bond/musen requires an atom style with bonds");
  vector_flag = 1;
  size_vector = 3;
  extvector = 0;
  vector = new double[3];
}

ComputeBondMusen::~ComputeBondMusen()
{
  delete [] vector;
}

void ComputeBondMusen::init()
{
  bond = bond_musen_elastic_or_error(lmp,"bond/musen");
}

void ComputeBondMusen::compute_vector()
{
  invoked_vector = update->ntimestep;
  const int n = bond->local_bond_count();
  const BondMusenElastic::LocalBond *list = bond->local_bonds();
  double local[3] = {0.0, 0.0, 0.0};
  BPM::BondResult r;
  for (int k = 0; k < n; k++) {
    bool broken;
    bond->evaluate(list[k],r,broken);
    if (broken) local[1] += 1.0;
    else local[0] += 1.0;
    local[2] += r.energy;
  }
  MPI_Allreduce(local,vector,3,MPI_DOUBLE,MPI_SUM,world);
  // plus the broken bonds already removed from the topology at reneighboring
  vector[1] += static_cast<double>(bond->history_fix()->nbroken_removed);
}
