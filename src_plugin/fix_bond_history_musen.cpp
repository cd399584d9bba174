/* ----------------------------------------------------------------------
   liggghts-bpm: per-bond history of bond_style musen/elastic
------------------------------------------------------------------------- */

#include "fix_bond_history_musen.h"
#include "atom.h"
#include "bpm_error.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "memory.h"
#include "update.h"
#include <cstdio>
#include <cstring>
#include <cmath>

using namespace LAMMPS_NS;
using namespace FixConst;

/* ---------------------------------------------------------------------- */

FixBondHistoryMusen::FixBondHistoryMusen(LAMMPS *lmp, int narg, char **arg) :
  Fix(lmp, narg, arg), layout_version(0), slots_per_atom(0),
  last_increment_step(-1), nbroken_removed(0), nmax(0), first_row(NULL),
  nrows_atom(NULL), pool(NULL), nrows(0), maxrows(0)
{
  if (narg != 3) error->all(FLERR,"Illegal fix bond/history/musen command: "
                            "it takes no arguments (created by bond_style musen/elastic)");
  if (atom->molecular == 0)
    error->all(FLERR,"Fix bond/history/musen requires an atom style with bonds");
  slots_per_atom = atom->bond_per_atom;
  if (slots_per_atom < 1) slots_per_atom = 1;

  restart_global = 1;
  restart_peratom = 1;

  grow_arrays(atom->nmax);
  atom->add_callback(0);
  atom->add_callback(1);
}

FixBondHistoryMusen::~FixBondHistoryMusen()
{
  atom->delete_callback(id,0);
  atom->delete_callback(id,1);
  memory->destroy(first_row);
  memory->destroy(nrows_atom);
  memory->sfree(pool);
}

int FixBondHistoryMusen::setmask()
{
  int mask = 0;
  mask |= PRE_NEIGHBOR;
  mask |= MIN_PRE_NEIGHBOR;
  return mask;
}

/* ----------------------------------------------------------------------
   bond partners must be present as ghosts before neighbor->build() is asked
   for them: give a message that names the communication cutoff
------------------------------------------------------------------------- */

void FixBondHistoryMusen::check_bond_partners(bool check_length)
{
  const int nlocal = atom->nlocal;
  int *num_bond = atom->num_bond;
  int **bond_atom = atom->bond_atom;
  int **bond_type = atom->bond_type;
  double **x = atom->x;
  const double cutghost = comm->cutghost[0];
  double longest = 0.0;
  for (int i = 0; i < nlocal; i++)
    for (int m = 0; m < num_bond[i]; m++) {
      if (bond_type[i][m] <= 0) continue;
      int j = atom->map(bond_atom[i][m]);
      if (j < 0) {
        char str[512];
        sprintf(str,"Bond style musen/elastic: atom %d of the bond %d-%d is not "
                "known on proc %d at step " BIGINT_FORMAT ": the communication "
                "cutoff (%g) is shorter than this bond; use 'communicate single "
                "cutoff X vel yes' with X above the longest bond's center distance",
                bond_atom[i][m],atom->tag[i],bond_atom[i][m],comm->me,
                update->ntimestep,cutghost);
        bpm_error_one(lmp,FLERR,str);
      }
      if (!check_length) continue;
      j = domain->closest_image(i,j);
      const double dx = x[i][0]-x[j][0], dy = x[i][1]-x[j][1], dz = x[i][2]-x[j][2];
      const double L = sqrt(dx*dx + dy*dy + dz*dz);
      if (L > longest) longest = L;
    }
  if (!check_length) return;
  double longest_all;
  MPI_Allreduce(&longest,&longest_all,1,MPI_DOUBLE,MPI_MAX,world);
  if (longest_all > cutghost) {
    char str[512];
    sprintf(str,"Bond style musen/elastic: the communication cutoff (%g) is "
            "shorter than the longest bond (center distance %g): bond partners "
            "would be missing on other MPI ranks; use 'communicate single cutoff "
            "X vel yes' with X > %g",cutghost,longest_all,longest_all);
    error->all(FLERR,str);
  }
}

void FixBondHistoryMusen::setup_pre_neighbor()
{
  remove_broken_bonds();
  compact();
  check_bond_partners(true);
}

void FixBondHistoryMusen::pre_neighbor()
{
  remove_broken_bonds();
  compact();
  check_bond_partners(false);
}

/* ----------------------------------------------------------------------
   broken bonds leave the topology at the next reneighboring (their atoms
   may then drift apart beyond the ghost cutoff): the last slot of the atom
   moves into the broken one, with its history. Bond types are never negated.
------------------------------------------------------------------------- */

void FixBondHistoryMusen::remove_broken_bonds()
{
  const int nlocal = atom->nlocal;
  int *num_bond = atom->num_bond;
  int **bond_atom = atom->bond_atom;
  int **bond_type = atom->bond_type;
  bigint removed = 0;
  for (int i = 0; i < nlocal; i++)
    for (int m = num_bond[i] - 1; m >= 0; m--) {
      if (m >= nrows_atom[i] || !BPM::history_broken(slot(i,m))) continue;
      const int last = num_bond[i] - 1;
      if (m != last) {
        bond_atom[i][m] = bond_atom[i][last];
        bond_type[i][m] = bond_type[i][last];
        if (last < nrows_atom[i])
          memcpy(slot(i,m),slot(i,last),sizeof(double)*BPM::HISTORY_SIZE);
        else reset_slot(i,m);
      }
      if (last < nrows_atom[i]) reset_slot(i,last);
      num_bond[i]--;
      removed++;
    }
  bigint removed_all = 0;
  MPI_Allreduce(&removed,&removed_all,1,MPI_LMP_BIGINT,MPI_SUM,world);
  if (removed_all == 0) return;
  atom->nbonds -= removed_all;
  nbroken_removed += removed_all;
}

/* ----------------------------------------------------------------------
   the row pool: atom i's bonds are rows first_row[i] .. first_row[i] +
   nrows_atom[i] - 1; migrated-in atoms and outgrown blocks get new rows at
   the end, compact() rebuilds the pool in local atom order
------------------------------------------------------------------------- */

int FixBondHistoryMusen::new_block(int n)
{
  if (n <= 0) return -1;
  if (nrows + n > maxrows) {
    bigint want = (bigint) (nrows + n) + (nrows + n)/4 + 1024;
    if (want > MAXSMALLINT/BPM::HISTORY_SIZE)
      bpm_error_one(lmp,FLERR,"Fix bond/history/musen: too many bonds on one proc");
    maxrows = (int) want;
    pool = (double *) memory->srealloc(pool,(bigint) maxrows*BPM::HISTORY_SIZE*sizeof(double),
                                       "bond/history/musen:pool");
    layout_version++;
  }
  const int first = nrows;
  memset(row_ptr(first),0,sizeof(double)*n*BPM::HISTORY_SIZE);
  nrows += n;
  return first;
}

void FixBondHistoryMusen::ensure_rows(int i, int n)
{
  if (nrows_atom[i] >= n) return;
  const int old_first = first_row[i], old_n = nrows_atom[i];
  const int first = new_block(n);           // may move the pool
  if (old_n > 0)
    memcpy(row_ptr(first),row_ptr(old_first),sizeof(double)*old_n*BPM::HISTORY_SIZE);
  first_row[i] = first;
  nrows_atom[i] = n;
  layout_version++;
}

void FixBondHistoryMusen::compact()
{
  const int nlocal = atom->nlocal;
  int *num_bond = atom->num_bond;
  bigint total = 0;
  for (int i = 0; i < nlocal; i++) total += num_bond[i];
  if (total > MAXSMALLINT/BPM::HISTORY_SIZE)
    bpm_error_one(lmp,FLERR,"Fix bond/history/musen: too many bonds on one proc");
  const int ntotal = (int) total;
  const int newmax = ntotal + ntotal/16 + 256;
  double *fresh = (double *) memory->smalloc((bigint) newmax*BPM::HISTORY_SIZE*sizeof(double),
                                             "bond/history/musen:pool");
  int r = 0;
  for (int i = 0; i < nlocal; i++) {
    const int n = num_bond[i];
    const int keep = n < nrows_atom[i] ? n : nrows_atom[i];
    double *dst = fresh + (bigint) r*BPM::HISTORY_SIZE;
    if (keep > 0) memcpy(dst,row_ptr(first_row[i]),sizeof(double)*keep*BPM::HISTORY_SIZE);
    if (n > keep) memset(dst + keep*BPM::HISTORY_SIZE,0,sizeof(double)*(n-keep)*BPM::HISTORY_SIZE);
    first_row[i] = n > 0 ? r : -1;
    nrows_atom[i] = n;
    r += n;
  }
  memory->sfree(pool);
  pool = fresh;
  nrows = r;
  maxrows = newmax;
  layout_version++;
}

/* ---------------------------------------------------------------------- */

void FixBondHistoryMusen::grow_arrays(int nmax_new)
{
  memory->grow(first_row,nmax_new,"bond/history/musen:first_row");
  memory->grow(nrows_atom,nmax_new,"bond/history/musen:nrows_atom");
  for (int i = nmax; i < nmax_new; i++) { first_row[i] = -1; nrows_atom[i] = 0; }
  if (nmax_new > nmax) nmax = nmax_new;
}

// atom i's data moves to j (atom deletion, sorting): the block goes with it
void FixBondHistoryMusen::copy_arrays(int i, int j, int /*delflag*/)
{
  first_row[j] = first_row[i];
  nrows_atom[j] = nrows_atom[i];
}

void FixBondHistoryMusen::set_arrays(int i)
{
  first_row[i] = -1;
  nrows_atom[i] = 0;
}

void FixBondHistoryMusen::reset_slot(int i, int m)
{
  ensure_rows(i,m+1);
  memset(slot(i,m),0,sizeof(double)*BPM::HISTORY_SIZE);
}

/* ----------------------------------------------------------------------
   exchange and restart carry the used rows only: [count, rows...]
------------------------------------------------------------------------- */

int FixBondHistoryMusen::pack_exchange(int i, double *buf)
{
  int nslots = atom->num_bond[i];
  if (nslots > nrows_atom[i]) nslots = nrows_atom[i];
  const int n = nslots*BPM::HISTORY_SIZE;
  buf[0] = nslots;
  if (n > 0) memcpy(&buf[1],slot(i,0),sizeof(double)*n);
  return n + 1;
}

int FixBondHistoryMusen::unpack_exchange(int nlocal, double *buf)
{
  const int nslots = static_cast<int>(buf[0]);
  const int n = nslots*BPM::HISTORY_SIZE;
  first_row[nlocal] = new_block(nslots);
  nrows_atom[nlocal] = nslots;
  if (n > 0) memcpy(slot(nlocal,0),&buf[1],sizeof(double)*n);
  return n + 1;
}

int FixBondHistoryMusen::pack_restart(int i, double *buf)
{
  int nslots = atom->num_bond[i];
  if (nslots > nrows_atom[i]) nslots = nrows_atom[i];
  const int n = nslots*BPM::HISTORY_SIZE;
  buf[0] = n + 2;        // LAMMPS convention: first value = size of this block
  buf[1] = nslots;
  if (n > 0) memcpy(&buf[2],slot(i,0),sizeof(double)*n);
  return n + 2;
}

void FixBondHistoryMusen::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int i = 0; i < nth; i++) m += static_cast<int>(extra[nlocal][m]);
  m++;
  int nslots = static_cast<int>(extra[nlocal][m++]);
  if (nslots > slots_per_atom)
    bpm_error_one(lmp,FLERR,"Fix bond/history/musen: restart file has more bond slots "
               "per atom than this run ('extra bond per atom' changed?)");
  first_row[nlocal] = new_block(nslots);
  nrows_atom[nlocal] = nslots;
  if (nslots > 0)
    memcpy(slot(nlocal,0),&extra[nlocal][m],sizeof(double)*nslots*BPM::HISTORY_SIZE);
}

int FixBondHistoryMusen::size_restart(int i)
{
  int nslots = atom->num_bond[i];
  if (nslots > nrows_atom[i]) nslots = nrows_atom[i];
  return nslots*BPM::HISTORY_SIZE + 2;
}

int FixBondHistoryMusen::maxsize_restart()
{
  return slots_per_atom*BPM::HISTORY_SIZE + 2;
}

/* ----------------------------------------------------------------------
   global state: the step whose increments the history holds, so a second
   run (or a restarted one) never increments the same step twice
------------------------------------------------------------------------- */

void FixBondHistoryMusen::write_restart(FILE *fp)
{
  if (comm->me != 0) return;
  double list[3] = {static_cast<double>(last_increment_step),
                    static_cast<double>(slots_per_atom),
                    static_cast<double>(nbroken_removed)};
  int size = 3*sizeof(double);
  fwrite(&size,sizeof(int),1,fp);
  fwrite(list,sizeof(double),3,fp);
}

void FixBondHistoryMusen::restart(char *buf)
{
  double *list = (double *) buf;
  last_increment_step = static_cast<bigint>(list[0]);
  nbroken_removed = static_cast<bigint>(list[2]);
}

double FixBondHistoryMusen::memory_usage()
{
  return static_cast<double>(maxrows)*BPM::HISTORY_SIZE*sizeof(double) +
    static_cast<double>(nmax)*2*sizeof(int);
}
