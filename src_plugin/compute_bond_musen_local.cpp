/* ----------------------------------------------------------------------
   liggghts-bpm: compute bond/musen/local (see compute_bond_musen_local.h)
------------------------------------------------------------------------- */

#include "compute_bond_musen_local.h"
#include "bond_bpm.h"
#include "atom.h"
#include "error.h"
#include "memory.h"
#include "update.h"

using namespace LAMMPS_NS;

ComputeBondMusenLocal::ComputeBondMusenLocal(LAMMPS *lmp, int &iarg, int narg,
                                             char **arg) :
  Compute(lmp, iarg, narg, arg), bond(NULL), nmax(0), array(NULL)
{
  if (narg != iarg)
    error->all(FLERR,"Illegal compute bond/musen/local command: it takes no arguments");
  if (atom->molecular == 0)
    error->all(FLERR,"Compute bond/musen/local requires an atom style with bonds");
  local_flag = 1;
  size_local_cols = NCOLUMNS;
  size_local_rows = 0;
}

ComputeBondMusenLocal::~ComputeBondMusenLocal()
{
  memory->destroy(array);
}

void ComputeBondMusenLocal::init()
{
  bond = bpm_bond_style_or_error(lmp,"Compute bond/musen/local");
}

void ComputeBondMusenLocal::compute_local()
{
  invoked_local = update->ntimestep;
  const int n = bond->local_bond_count();
  const BondBPM::LocalBond *list = bond->local_bonds();
  if (n > nmax) {
    nmax = n;
    memory->destroy(array);
    memory->create(array,nmax,NCOLUMNS,"bond/musen/local:array");
  }
  array_local = array;
  size_local_rows = n;

  int *tag = atom->tag;
  const int CHUNK = 256;
  BondReport r[CHUNK];
  for (int first = 0; first < n; first += CHUNK) {
    const int m = n - first < CHUNK ? n - first : CHUNK;
    bond->report_bonds(list + first,m,r);
    for (int k = 0; k < m; k++) {
      const BondBPM::LocalBond &b = list[first + k];
      const BondReport &q = r[k];
      double *row = array[first + k];
      row[0] = tag[b.i];
      row[1] = tag[b.j];
      row[2] = b.type;
      row[3] = q.broken ? 0.0 : q.stretch;
      row[4] = q.normal_force;
      row[5] = q.Ft_abs;
      row[6] = q.Mn_abs;
      row[7] = q.Mt_abs;
      row[8] = q.sigma;
      row[9] = q.tau;
      row[10] = q.broken ? 1.0 : 0.0;
    }
  }
}

double ComputeBondMusenLocal::memory_usage()
{
  return static_cast<double>(nmax)*NCOLUMNS*sizeof(double);
}
