/* ----------------------------------------------------------------------
   liggghts-bpm: per-bond history of the plugin's bond styles
   (see fix_bond_history_bpm.h)
------------------------------------------------------------------------- */

#include "fix_bond_history_bpm.h"
#include "atom.h"
#include "bpm_error.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "neighbor.h"
#include "update.h"
#include <cstdio>
#include <cstring>
#include <cmath>
#include <vector>

using namespace LAMMPS_NS;
using namespace FixConst;

/* ---------------------------------------------------------------------- */

const char FixBondHistoryBPM::ID[] = "BPM_BOND_HISTORY";
const int FixBondHistoryBPM::RESTART_VERSION = 3;

// the global restart block starts with this tag (below -1, which the old,
// unversioned block began with: its last increment step, >= -1)
static double version_tag(int version) { return -1000.0 - version; }

FixBondHistoryBPM::FixBondHistoryBPM(LAMMPS *lmp, int narg, char **arg) :
  Fix(lmp, narg, arg), layout_version(0), cutoff_warned(false), width(0), broken_column(0), slots_per_atom(0),
  last_increment_step(-1), nbroken_removed(0), nlost(0), partner_column(-1), nmax(0), first_row(NULL),
  nrows_atom(NULL), pool(NULL), nrows(0), maxrows(0)
{
  if (narg != 5) error->all(FLERR,"Illegal fix bond/history/bpm command: it takes the "
                            "row width and the broken flag's column (it is created by "
                            "the bond style)");
  width = force->inumeric(FLERR,arg[3]);
  broken_column = force->inumeric(FLERR,arg[4]);
  if (width < 2 || width > 1024 || broken_column < 1 || broken_column >= width)
    bpm_error_all(lmp,FLERR,"Fix bond/history/bpm: row width %d / broken column %d out "
                  "of range (width 2..1024, column 1..width-1)",width,broken_column);
  if (atom->molecular == 0)
    error->all(FLERR,"Fix bond/history/bpm requires an atom style with bonds");
  slots_per_atom = atom->bond_per_atom;
  if (slots_per_atom < 1) slots_per_atom = 1;

  restart_global = 1;
  restart_peratom = 1;

  grow_arrays(atom->nmax);
  atom->add_callback(0);
  atom->add_callback(1);
}

FixBondHistoryBPM::~FixBondHistoryBPM()
{
  atom->delete_callback(id,0);
  atom->delete_callback(id,1);
  memory->destroy(first_row);
  memory->destroy(nrows_atom);
  memory->sfree(pool);
}

int FixBondHistoryBPM::setmask()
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

void FixBondHistoryBPM::check_bond_partners(bool check_length, bool warn_length)
{
  const int nlocal = atom->nlocal;
  int *num_bond = atom->num_bond;
  int **bond_atom = atom->bond_atom;
  int **bond_type = atom->bond_type;
  double **x = atom->x;
  double *radius = atom->radius;
  const double cutghost = comm->cutghost[0];
  // LIGGGHTS 3.8 takes a granular atom j as a ghost within cut/2 + skin/2 + r_j
  // of a subdomain: a longer bond loses its partner when its atoms lie on
  // different ranks
  const double shell = 0.5*cutghost + 0.5*neighbor->skin;
  double longest = 0.0;
  struct { double value; int rank; } worst = {-1e300, comm->me}, worst_all;
  double info[4] = {0.0, 0.0, 0.0, 0.0};   // tags, centre distance, partner radius
  for (int i = 0; i < nlocal; i++)
    for (int m = 0; m < num_bond[i]; m++) {
      if (bond_type[i][m] <= 0) continue;
      int j = partner_index(bond_atom[i][m]);
      if (j < 0) {
        bpm_error_one(lmp,FLERR,"Bond style %s: atom %d of the bond %d-%d is not "
                      "known on proc %d at step " BIGINT_FORMAT ": the communication "
                      "cutoff (%g) is shorter than this bond; use 'communicate single "
                      "cutoff X vel yes' with X above the longest bond's center distance",
                      force->bond_style,bond_atom[i][m],atom->tag[i],bond_atom[i][m],
                      comm->me,update->ntimestep,cutghost);
      }
      if (!check_length && !warn_length) continue;
      j = domain->closest_image(i,j);
      const double dx = x[i][0]-x[j][0], dy = x[i][1]-x[j][1], dz = x[i][2]-x[j][2];
      const double L = sqrt(dx*dx + dy*dy + dz*dz);
      if (L > longest) longest = L;
      const double rj = radius ? radius[j] : 0.0;
      if (L - (shell + rj) > worst.value) {
        worst.value = L - (shell + rj);
        info[0] = atom->tag[i]; info[1] = bond_atom[i][m]; info[2] = L; info[3] = rj;
      }
    }
  if (!check_length && !warn_length) return;
  if (check_length) {
    double longest_all;
    MPI_Allreduce(&longest,&longest_all,1,MPI_DOUBLE,MPI_MAX,world);
    if (longest_all > cutghost)
      bpm_error_all(lmp,FLERR,"Bond style %s: the communication cutoff (%g) is "
                    "shorter than the longest bond (center distance %g): bond partners "
                    "would be missing on other MPI ranks; use 'communicate single cutoff "
                    "X vel yes' with X > %g",force->bond_style,cutghost,longest_all,
                    longest_all);
  }
  if (!warn_length) return;
  MPI_Allreduce(&worst,&worst_all,1,MPI_DOUBLE_INT,MPI_MAXLOC,world);
  if (!(worst_all.value > 0.0)) return;
  // it runs on while its atoms are on one rank (always at np 1): say so once
  MPI_Bcast(info,4,MPI_DOUBLE,worst_all.rank,world);
  cutoff_warned = true;
  if (comm->me != 0) return;
  char msg[640];
  snprintf(msg,sizeof(msg),"Bond style %s: bond %d-%d has a centre distance of %g at "
           "step " BIGINT_FORMAT ", longer than the communication cutoff's ghost reach %g "
           "(cut/2 + skin/2 + partner radius: cutoff %g, skin %g): it runs on while its "
           "atoms are on one MPI rank (always at np 1), but stops with an error where "
           "they are not (more ranks); use 'communicate single cutoff X vel yes' with X "
           "> %g (warned once per run)",force->bond_style,(int) info[0],(int) info[1],
           info[2],update->ntimestep,shell + info[3],cutghost,neighbor->skin,
           2.0*(info[2] - info[3]) - neighbor->skin);
  error->warning(FLERR,msg);
}

void FixBondHistoryBPM::setup_pre_neighbor()
{
  remove_lost_bonds();
  remove_broken_bonds();
  compact();
  cutoff_warned = false;
  check_bond_partners(true,true);
}

void FixBondHistoryBPM::pre_neighbor()
{
  remove_lost_bonds();
  remove_broken_bonds();
  compact();
  check_bond_partners(false,!cutoff_warned);
}

/* ----------------------------------------------------------------------
   broken bonds leave the topology at the next reneighboring (their atoms
   may then drift apart beyond the ghost cutoff): the last slot of the atom
   moves into the broken one, with its history. Bond types are never negated.
------------------------------------------------------------------------- */

// slot m of atom i leaves: the last slot moves into it, with its history
void FixBondHistoryBPM::remove_slot(int i, int m)
{
  int *num_bond = atom->num_bond;
  int **bond_atom = atom->bond_atom;
  int **bond_type = atom->bond_type;
  const int last = num_bond[i] - 1;
  if (m != last) {
    bond_atom[i][m] = bond_atom[i][last];
    bond_type[i][m] = bond_type[i][last];
    if (last < nrows_atom[i])
      memcpy(slot(i,m),slot(i,last),sizeof(double)*width);
    else if (m < nrows_atom[i]) reset_slot(i,m);
  }
  if (last < nrows_atom[i]) reset_slot(i,last);
  num_bond[i]--;
}

void FixBondHistoryBPM::remove_broken_bonds()
{
  const int nlocal = atom->nlocal;
  int *num_bond = atom->num_bond;
  bigint removed = 0;
  for (int i = 0; i < nlocal; i++)
    for (int m = num_bond[i] - 1; m >= 0; m--) {
      if (m >= nrows_atom[i] || !broken(slot(i,m))) continue;
      remove_slot(i,m);
      removed++;
    }
  bigint removed_all = 0;
  MPI_Allreduce(&removed,&removed_all,1,MPI_LMP_BIGINT,MPI_SUM,world);
  if (removed_all == 0) return;
  atom->nbonds -= removed_all;
  nbroken_removed += removed_all;
}

/* ----------------------------------------------------------------------
   a bond partner that is not known on the owner's rank either still exists
   (farther than the communication cutoff: check_bond_partners() errors) or
   is gone (delete_atoms, lost through an 'f' boundary, flung away): the
   ranks decide together; gone partners' bonds leave the topology as lost
------------------------------------------------------------------------- */

void FixBondHistoryBPM::remove_lost_bonds()
{
  const int nlocal = atom->nlocal;
  int *num_bond = atom->num_bond;
  int **bond_atom = atom->bond_atom;
  int nmissing = 0;
  for (int i = 0; i < nlocal; i++)
    for (int m = 0; m < num_bond[i]; m++)
      if (partner_index(bond_atom[i][m]) < 0) nmissing++;
  int nmissing_all = 0;
  MPI_Allreduce(&nmissing,&nmissing_all,1,MPI_INT,MPI_SUM,world);
  if (nmissing_all == 0) return;

  int nprocs;
  MPI_Comm_size(world,&nprocs);
  int *missing = new int[nmissing > 0 ? nmissing : 1];
  int k = 0;
  for (int i = 0; i < nlocal; i++)
    for (int m = 0; m < num_bond[i]; m++)
      if (partner_index(bond_atom[i][m]) < 0) missing[k++] = bond_atom[i][m];
  int *counts = new int[nprocs], *displs = new int[nprocs];
  MPI_Allgather(&nmissing,1,MPI_INT,counts,1,MPI_INT,world);
  int total = 0;
  for (int p = 0; p < nprocs; p++) { displs[p] = total; total += counts[p]; }
  int *all = new int[total], *owned = new int[total], *exists = new int[total];
  MPI_Allgatherv(missing,nmissing,MPI_INT,all,counts,displs,MPI_INT,world);
  for (int t = 0; t < total; t++) {
    const int j = partner_index(all[t]);
    owned[t] = (j >= 0 && j < nlocal) ? 1 : 0;
  }
  MPI_Allreduce(owned,exists,total,MPI_INT,MPI_MAX,world);

  // this rank's part of the answers, in the order of its own missing list
  const int *mine = exists + displs[comm->me];
  bigint lost = 0;
  k = 0;
  for (int i = 0; i < nlocal; i++) {
    // collect the decisions of atom i's missing slots first, then remove
    // from the back (removal moves the last slot forward)
    const int nb = num_bond[i];
    std::vector<char> gone(nb > 0 ? nb : 1, 0);
    for (int m = 0; m < nb; m++)
      if (partner_index(bond_atom[i][m]) < 0) gone[m] = !mine[k++];
    for (int m = nb - 1; m >= 0; m--)
      if (gone[m]) { remove_slot(i,m); lost++; }
  }
  delete [] missing; delete [] counts; delete [] displs;
  delete [] all; delete [] owned; delete [] exists;

  bigint lost_all = 0;
  MPI_Allreduce(&lost,&lost_all,1,MPI_LMP_BIGINT,MPI_SUM,world);
  if (lost_all == 0) return;
  atom->nbonds -= lost_all;
  nlost += lost_all;
  if (comm->me == 0) {
    char msg[512];
    snprintf(msg,sizeof(msg),"Bond style %s: " BIGINT_FORMAT " bonds lost at step "
             BIGINT_FORMAT ": their partner atom no longer exists (deleted or lost); "
             "they are removed from the topology and counted as lost by compute "
             "bond/musen",force->bond_style,lost_all,update->ntimestep);
    error->warning(FLERR,msg);
  }
}

/* ----------------------------------------------------------------------
   the row pool: atom i's bonds are rows first_row[i] .. first_row[i] +
   nrows_atom[i] - 1; migrated-in atoms and outgrown blocks get new rows at
   the end, compact() rebuilds the pool in local atom order
------------------------------------------------------------------------- */

int FixBondHistoryBPM::new_block(int n)
{
  if (n <= 0) return -1;
  if (nrows + n > maxrows) {
    bigint want = (bigint) (nrows + n) + (nrows + n)/4 + 1024;
    if (want > MAXSMALLINT/width)
      bpm_error_one(lmp,FLERR,"Fix bond/history/bpm: too many bonds on one proc");
    maxrows = (int) want;
    pool = (double *) memory->srealloc(pool,(bigint) maxrows*width*sizeof(double),
                                       "bond/history/bpm:pool");
    layout_version++;
  }
  const int first = nrows;
  memset(row_ptr(first),0,sizeof(double)*n*width);
  nrows += n;
  return first;
}

void FixBondHistoryBPM::ensure_rows(int i, int n)
{
  if (nrows_atom[i] >= n) return;
  const int old_first = first_row[i], old_n = nrows_atom[i];
  const int first = new_block(n);           // may move the pool
  if (old_n > 0)
    memcpy(row_ptr(first),row_ptr(old_first),sizeof(double)*old_n*width);
  first_row[i] = first;
  nrows_atom[i] = n;
  layout_version++;
}

void FixBondHistoryBPM::compact()
{
  const int nlocal = atom->nlocal;
  int *num_bond = atom->num_bond;
  bigint total = 0;
  for (int i = 0; i < nlocal; i++) total += num_bond[i];
  if (total > MAXSMALLINT/width)
    bpm_error_one(lmp,FLERR,"Fix bond/history/bpm: too many bonds on one proc");
  const int ntotal = (int) total;
  const int newmax = ntotal + ntotal/16 + 256;
  double *fresh = (double *) memory->smalloc((bigint) newmax*width*sizeof(double),
                                             "bond/history/bpm:pool");
  int r = 0;
  for (int i = 0; i < nlocal; i++) {
    const int n = num_bond[i];
    const int keep = n < nrows_atom[i] ? n : nrows_atom[i];
    double *dst = fresh + (bigint) r*width;
    if (keep > 0) memcpy(dst,row_ptr(first_row[i]),sizeof(double)*keep*width);
    if (n > keep) memset(dst + keep*width,0,sizeof(double)*(n-keep)*width);
    if (partner_column >= 0) match_rows(i,dst);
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

/* the rows of atom i (copied to dst) follow its bonds: a row used with
   another partner than its slot's (delete_bonds remove moved the slots, a
   bond was replaced) goes to the slot of that partner or is dropped; a slot
   without its row starts fresh (L0 at first use) */
void FixBondHistoryBPM::match_rows(int i, double *dst)
{
  const int n = atom->num_bond[i], nold = nrows_atom[i];
  const int *partner = atom->bond_atom[i];
  bool matched = true;
  for (int m = 0; m < n && matched; m++) {
    const double p = dst[(bigint) m*width + partner_column];
    if (p != 0.0 && p != (double) partner[m]) matched = false;
  }
  if (matched) return;
  double *taken = new double[nold > 0 ? nold : 1];
  const double *old = row_ptr(first_row[i]);
  for (int k = 0; k < nold; k++) taken[k] = 0.0;
  for (int m = 0; m < n; m++) {
    double *row = dst + (bigint) m*width;
    memset(row,0,sizeof(double)*width);
    for (int k = 0; k < nold; k++)
      if (!taken[k] && old[(bigint) k*width + partner_column] == (double) partner[m]) {
        memcpy(row,old + (bigint) k*width,sizeof(double)*width);
        taken[k] = 1.0;
        break;
      }
  }
  delete [] taken;
}

/* ---------------------------------------------------------------------- */

void FixBondHistoryBPM::grow_arrays(int nmax_new)
{
  memory->grow(first_row,nmax_new,"bond/history/bpm:first_row");
  memory->grow(nrows_atom,nmax_new,"bond/history/bpm:nrows_atom");
  for (int i = nmax; i < nmax_new; i++) { first_row[i] = -1; nrows_atom[i] = 0; }
  if (nmax_new > nmax) nmax = nmax_new;
}

// atom i's data moves to j (atom deletion, sorting): the block goes with it
void FixBondHistoryBPM::copy_arrays(int i, int j, int /*delflag*/)
{
  first_row[j] = first_row[i];
  nrows_atom[j] = nrows_atom[i];
}

void FixBondHistoryBPM::set_arrays(int i)
{
  first_row[i] = -1;
  nrows_atom[i] = 0;
}

void FixBondHistoryBPM::reset_slot(int i, int m)
{
  ensure_rows(i,m+1);
  memset(slot(i,m),0,sizeof(double)*width);
}

/* ----------------------------------------------------------------------
   exchange and restart carry the used rows only: [count, rows...]
------------------------------------------------------------------------- */

int FixBondHistoryBPM::pack_exchange(int i, double *buf)
{
  int nslots = atom->num_bond[i];
  if (nslots > nrows_atom[i]) nslots = nrows_atom[i];
  const int n = nslots*width;
  buf[0] = nslots;
  if (n > 0) memcpy(&buf[1],slot(i,0),sizeof(double)*n);
  return n + 1;
}

int FixBondHistoryBPM::unpack_exchange(int nlocal, double *buf)
{
  const int nslots = static_cast<int>(buf[0]);
  const int n = nslots*width;
  first_row[nlocal] = new_block(nslots);
  nrows_atom[nlocal] = nslots;
  if (n > 0) memcpy(slot(nlocal,0),&buf[1],sizeof(double)*n);
  return n + 1;
}

int FixBondHistoryBPM::pack_restart(int i, double *buf)
{
  int nslots = atom->num_bond[i];
  if (nslots > nrows_atom[i]) nslots = nrows_atom[i];
  const int n = nslots*width;
  buf[0] = n + 2;        // LAMMPS convention: first value = size of this block
  buf[1] = nslots;
  if (n > 0) memcpy(&buf[2],slot(i,0),sizeof(double)*n);
  return n + 2;
}

void FixBondHistoryBPM::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int i = 0; i < nth; i++) m += static_cast<int>(extra[nlocal][m]);
  const int size = static_cast<int>(extra[nlocal][m]);
  m++;
  int nslots = static_cast<int>(extra[nlocal][m++]);
  if (nslots > slots_per_atom)
    bpm_error_one(lmp,FLERR,"Fix bond/history/bpm: restart file has more bond slots "
               "per atom than this run ('extra bond per atom' changed?)");
  if (size != nslots*width + 2)
    bpm_error_one(lmp,FLERR,"Fix bond/history/bpm: a per-atom block of the restart "
                  "file holds %d values for %d bonds, expected %d (rows of %d doubles)",
                  size - 2,nslots,nslots*width,width);
  first_row[nlocal] = new_block(nslots);
  nrows_atom[nlocal] = nslots;
  if (nslots > 0)
    memcpy(slot(nlocal,0),&extra[nlocal][m],sizeof(double)*nslots*width);
}

int FixBondHistoryBPM::size_restart(int i)
{
  int nslots = atom->num_bond[i];
  if (nslots > nrows_atom[i]) nslots = nrows_atom[i];
  return nslots*width + 2;
}

int FixBondHistoryBPM::maxsize_restart()
{
  return slots_per_atom*width + 2;
}

/* ----------------------------------------------------------------------
   global state: the step whose increments the history holds, so a second
   run (or a restarted one) never increments the same step twice
------------------------------------------------------------------------- */

void FixBondHistoryBPM::write_restart(FILE *fp)
{
  if (comm->me != 0) return;
  double list[7] = {version_tag(RESTART_VERSION),
                    static_cast<double>(width),
                    static_cast<double>(broken_column),
                    static_cast<double>(last_increment_step),
                    static_cast<double>(slots_per_atom),
                    static_cast<double>(nbroken_removed),
                    static_cast<double>(nlost)};
  int size = 7*sizeof(double);
  fwrite(&size,sizeof(int),1,fp);
  fwrite(list,sizeof(double),7,fp);
}

void FixBondHistoryBPM::restart(char *buf)
{
  double *list = (double *) buf;
  if (list[0] != version_tag(RESTART_VERSION)) {
    // tag -1000 - v: version v; an unversioned block began with a step >= -1
    const double v = -1000.0 - list[0];
    char found[64];
    if (list[0] >= -1.0) snprintf(found,sizeof(found),"an unversioned block");
    else if (v >= 1.0 && v < RESTART_VERSION && v == std::floor(v))
      snprintf(found,sizeof(found),"version %d",static_cast<int>(v));
    else snprintf(found,sizeof(found),"an unknown tag %g",list[0]);
    bpm_error_all(lmp,FLERR,"Fix bond/history/bpm: the restart file's bond history "
                  "has no version %d block (found %s): it was written by an older "
                  "liggghts-bpm; rerun the deck that wrote it with this version",
                  RESTART_VERSION,found);
  }
  const int w = static_cast<int>(list[1]), col = static_cast<int>(list[2]);
  if (w != width || col != broken_column)
    bpm_error_all(lmp,FLERR,"Fix bond/history/bpm: the restart file's bond history "
                  "has rows of %d doubles (broken flag in column %d), bond style %s "
                  "expects %d (column %d): the restart was written with another bond "
                  "law",w,col,force->bond_style,width,broken_column);
  // per-atom blocks hold up to the writer's slots per atom; more than this
  // run has do not fit
  const int slots = static_cast<int>(list[4]);
  if (slots != list[4] || slots < 1 || slots > slots_per_atom)
    bpm_error_all(lmp,FLERR,"Fix bond/history/bpm: the restart file's bond history "
                  "has %g bond slots per atom, this run has %d: the file is damaged or "
                  "was written with another bond count per atom",list[4],slots_per_atom);
  last_increment_step = static_cast<bigint>(list[3]);
  nbroken_removed = static_cast<bigint>(list[5]);
  nlost = static_cast<bigint>(list[6]);
}

double FixBondHistoryBPM::memory_usage()
{
  return static_cast<double>(maxrows)*width*sizeof(double) +
    static_cast<double>(nmax)*2*sizeof(int);
}

int FixBondHistoryBPM::partner_index(int tag) const
{
  if (tag < 1 || tag > atom->map_tag_max) return -1;
  return atom->map(tag);
}
