/* ----------------------------------------------------------------------
   liggghts-bpm: fix restart/forces (see fix_restart_forces.h and
   doc/fix_restart_forces.txt)
------------------------------------------------------------------------- */

#include "fix_restart_forces.h"
#include "atom.h"
#include "bpm_error.h"
#include "comm.h"
#include "error.h"
#include "memory.h"
#include "modify.h"
#include "update.h"
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

FixRestartForces::FixRestartForces(LAMMPS *lmp, int narg, char **arg) :
  Fix(lmp, narg, arg), saved(NULL), has_saved(NULL), nmax(0), pending(false),
  nvalues(atom->torque_flag ? 6 : 3)
{
  if (narg != 3)
    bpm_error_all(lmp,FLERR,"Fix restart/forces takes no arguments; syntax: "
                  "fix ID group restart/forces (got %d extra)",narg - 3);
  if (strcmp(arg[1],"all") != 0)
    error->all(FLERR,"Fix restart/forces must be applied to group all "
               "(every atom's force is part of the state)");
  restart_peratom = 1;
  grow_arrays(atom->nmax);
  atom->add_callback(0);
  atom->add_callback(1);
}

FixRestartForces::~FixRestartForces()
{
  atom->delete_callback(id,0);
  atom->delete_callback(id,1);
  memory->destroy(saved);
  memory->destroy(has_saved);
}

int FixRestartForces::setmask()
{
  return 0;    // only setup(): Modify calls every fix's setup
}

void FixRestartForces::init()
{
  // the fix must come after every fix whose set-up adds forces
  int me = -1;
  for (int i = 0; i < modify->nfix; i++) if (modify->fix[i] == this) me = i;
  for (int i = me + 1; i < modify->nfix; i++)
    if (modify->fmask[i] & POST_FORCE)
      bpm_error_all(lmp,FLERR,"Fix restart/forces: fix %s (%s) adds forces and is "
                    "defined after it; define fix restart/forces after every "
                    "force-adding fix, so that its set-up runs last",
                    modify->fix[i]->id,modify->fix[i]->style);
}

/* ----------------------------------------------------------------------
   set-up of a run: forces recomputed from x(n), v(n); where the atom
   brought its restart file's f(n), torque(n), those replace them
------------------------------------------------------------------------- */

void FixRestartForces::setup(int /*vflag*/)
{
  int any = pending ? 1 : 0, any_all = 0;
  MPI_Allreduce(&any,&any_all,1,MPI_INT,MPI_MAX,world);
  pending = false;
  if (!any_all) return;
  double **f = atom->f;
  double **torque = atom->torque;
  const int nlocal = atom->nlocal;
  int missing = 0;
  for (int i = 0; i < nlocal; i++) {
    if (!has_saved[i]) { missing++; continue; }
    for (int k = 0; k < 3; k++) f[i][k] = saved[i][k];
    if (nvalues == 6) for (int k = 0; k < 3; k++) torque[i][k] = saved[i][3 + k];
    has_saved[i] = 0;
  }
  int missing_all = 0;
  MPI_Allreduce(&missing,&missing_all,1,MPI_INT,MPI_SUM,world);
  if (missing_all && comm->me == 0) {
    char msg[256];
    snprintf(msg,sizeof(msg),"Fix restart/forces: %d atoms brought no forces from the "
             "restart file (added after it was written); theirs are recomputed",missing_all);
    error->warning(FLERR,msg);
  }
}

/* ----------------------------------------------------------------------
   per-atom storage: grows, copies and migrates with the atoms
------------------------------------------------------------------------- */

void FixRestartForces::grow_arrays(int nmax_new)
{
  memory->grow(saved,nmax_new,6,"restart/forces:saved");
  memory->grow(has_saved,nmax_new,"restart/forces:has_saved");
  for (int i = nmax; i < nmax_new; i++) has_saved[i] = 0;
  if (nmax_new > nmax) nmax = nmax_new;
}

void FixRestartForces::copy_arrays(int i, int j, int /*delflag*/)
{
  for (int k = 0; k < 6; k++) saved[j][k] = saved[i][k];
  has_saved[j] = has_saved[i];
}

int FixRestartForces::pack_exchange(int i, double *buf)
{
  for (int k = 0; k < 6; k++) buf[k] = saved[i][k];
  buf[6] = has_saved[i];
  return 7;
}

int FixRestartForces::unpack_exchange(int nlocal, double *buf)
{
  for (int k = 0; k < 6; k++) saved[nlocal][k] = buf[k];
  has_saved[nlocal] = static_cast<int>(buf[6]);
  return 7;
}

/* ----------------------------------------------------------------------
   restart file: the atom's current force and torque, f(n) of the step
   the file is written at
------------------------------------------------------------------------- */

int FixRestartForces::pack_restart(int i, double *buf)
{
  buf[0] = 7;          // LAMMPS convention: first value = size of this block
  for (int k = 0; k < 3; k++) buf[1 + k] = atom->f[i][k];
  for (int k = 0; k < 3; k++) buf[4 + k] = nvalues == 6 ? atom->torque[i][k] : 0.0;
  return 7;
}

void FixRestartForces::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int i = 0; i < nth; i++) m += static_cast<int>(extra[nlocal][m]);
  m++;
  for (int k = 0; k < 6; k++) saved[nlocal][k] = extra[nlocal][m + k];
  has_saved[nlocal] = 1;
  pending = true;
}

int FixRestartForces::size_restart(int /*i*/)
{
  return 7;
}

int FixRestartForces::maxsize_restart()
{
  return 7;
}

double FixRestartForces::memory_usage()
{
  return static_cast<double>(nmax)*(6*sizeof(double) + sizeof(int));
}
