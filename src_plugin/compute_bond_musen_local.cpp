/* ----------------------------------------------------------------------
   liggghts-bpm: compute bond/musen/local (see compute_bond_musen_local.h)
------------------------------------------------------------------------- */

#include "compute_bond_musen_local.h"
#include "compute_bond_musen.h"
#include "bond_musen_elastic.h"
#include "fix_bond_history_musen.h"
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
  bond = bond_musen_elastic_or_error(lmp,"bond/musen/local");
}

void ComputeBondMusenLocal::compute_local()
{
  invoked_local = update->ntimestep;
  const int n = bond->local_bond_count();
  const BondMusenElastic::LocalBond *list = bond->local_bonds();
  if (n > nmax) {
    nmax = n;
    memory->destroy(array);
    memory->create(array,nmax,NCOLUMNS,"bond/musen/local:array");
  }
  array_local = array;
  size_local_rows = n;

  int *tag = atom->tag;
  BPM::BondResult r;
  for (int k = 0; k < n; k++) {
    const BondMusenElastic::LocalBond &b = list[k];
    bool broken;
    bond->evaluate(b,r,broken);
    const double *h = bond->history_fix()->row_ptr(b.row);
    double *row = array[k];
    row[0] = tag[b.i];
    row[1] = tag[b.j];
    row[2] = b.type;
    row[3] = broken ? 0.0 : r.strain;
    row[4] = r.normal_force;
    row[5] = BPM::norm3(h + BPM::H_FT);
    row[6] = BPM::norm3(h + BPM::H_MN);
    row[7] = BPM::norm3(h + BPM::H_MT);
    row[8] = r.sigma;
    row[9] = r.tau;
    row[10] = broken ? 1.0 : 0.0;
    if (broken) row[5] = row[6] = row[7] = 0.0;
  }
}

double ComputeBondMusenLocal::memory_usage()
{
  return static_cast<double>(nmax)*NCOLUMNS*sizeof(double);
}
