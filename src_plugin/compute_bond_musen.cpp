/* ----------------------------------------------------------------------
   liggghts-bpm: compute bond/musen (see compute_bond_musen.h)
------------------------------------------------------------------------- */

#include "compute_bond_musen.h"
#include "bond_bpm.h"
#include "atom.h"
#include "error.h"
#include "update.h"

using namespace LAMMPS_NS;

ComputeBondMusen::ComputeBondMusen(LAMMPS *lmp, int &iarg, int narg, char **arg) :
  Compute(lmp, iarg, narg, arg), bond(NULL)
{
  if (narg != iarg)
    error->all(FLERR,"Illegal compute bond/musen command: it takes no arguments");
  if (atom->molecular == 0)
    error->all(FLERR,"Compute bond/musen requires an atom style with bonds");
  vector_flag = 1;
  size_vector = 4;
  extvector = 0;
  vector = new double[4];
}

ComputeBondMusen::~ComputeBondMusen()
{
  delete [] vector;
}

void ComputeBondMusen::init()
{
  bond = bpm_bond_style_or_error(lmp,"Compute bond/musen");
}

void ComputeBondMusen::compute_vector()
{
  invoked_vector = update->ntimestep;
  double local[3];
  bond->count_bonds(local[0],local[1],local[2]);
  MPI_Allreduce(local,vector,3,MPI_DOUBLE,MPI_SUM,world);
  // plus the broken bonds already removed from the topology at reneighboring
  vector[1] += static_cast<double>(bond->broken_bonds_removed());
  // bonds removed because their partner atom no longer exists
  vector[3] = static_cast<double>(bond->lost_bonds());
}
