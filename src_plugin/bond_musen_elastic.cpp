/* ----------------------------------------------------------------------
   liggghts-bpm: bond_style musen/elastic (see bond_musen_elastic.h)
------------------------------------------------------------------------- */

#include "bond_musen_elastic.h"
#include "fix_bond_history_musen.h"
#include "atom.h"
#include "bpm_error.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"
#include "update.h"
#include <cmath>
#include <cstdlib>
#include <cstring>

using namespace LAMMPS_NS;

static const char HISTORY_FIX_ID[] = "BPM_BOND_HISTORY";
static const int PREFETCH_AHEAD = 8;   // bonds ahead whose history rows are prefetched

/* ---------------------------------------------------------------------- */

BondMusenElastic::BondMusenElastic(LAMMPS *lmp) : Bond(lmp),
  params(NULL), fix_history(NULL), list(NULL), nlist(0),
  maxlist(0), list_ncalls(-1), list_layout(-1)
{
  options.length_mode = BPM::LENGTH_SURFACE;
  options.rotation_mode = BPM::ROTATION_OBJECTIVE;
  options.breakable = true;
  options.damping = 0.0;
}

BondMusenElastic::~BondMusenElastic()
{
  if (allocated) {
    memory->destroy(setflag);
    delete [] params;
  }
  memory->sfree(list);
}

void BondMusenElastic::allocate()
{
  allocated = 1;
  const int n = atom->nbondtypes;
  params = new BPM::BondType[n+1];
  memset(params,0,sizeof(BPM::BondType)*(n+1));
  memory->create(setflag,n+1,"bond:setflag");
  for (int i = 1; i <= n; i++) setflag[i] = 0;
}

/* ----------------------------------------------------------------------
   bond_style musen/elastic [length surface|center] [rotation objective|musen]
                            [break yes|no] [damping BETA]
------------------------------------------------------------------------- */

void BondMusenElastic::settings(int narg, char **arg)
{
  int iarg = 0;
  while (iarg < narg) {
    if (iarg + 1 >= narg) {
      char str[256];
      sprintf(str,"Bond style musen/elastic: keyword '%s' needs a value",arg[iarg]);
      error->all(FLERR,str);
    }
    const char *key = arg[iarg], *val = arg[iarg+1];
    if (strcmp(key,"length") == 0) {
      if (strcmp(val,"surface") == 0) options.length_mode = BPM::LENGTH_SURFACE;
      else if (strcmp(val,"center") == 0) options.length_mode = BPM::LENGTH_CENTER;
      else error->all(FLERR,"Bond style musen/elastic: 'length' must be 'surface' or 'center'");
    } else if (strcmp(key,"rotation") == 0) {
      if (strcmp(val,"objective") == 0) options.rotation_mode = BPM::ROTATION_OBJECTIVE;
      else if (strcmp(val,"musen") == 0) options.rotation_mode = BPM::ROTATION_MUSEN;
      else error->all(FLERR,"Bond style musen/elastic: 'rotation' must be 'objective' or 'musen'");
    } else if (strcmp(key,"break") == 0) {
      if (strcmp(val,"yes") == 0) options.breakable = true;
      else if (strcmp(val,"no") == 0) options.breakable = false;
      else error->all(FLERR,"Bond style musen/elastic: 'break' must be 'yes' or 'no'");
    } else if (strcmp(key,"damping") == 0) {
      options.damping = force->numeric(FLERR,val);
      if (!(options.damping >= 0.0))
        error->all(FLERR,"Bond style musen/elastic: 'damping' must be >= 0");
    } else {
      char str[256];
      sprintf(str,"Bond style musen/elastic: unknown keyword '%s' "
              "(expected length, rotation, break or damping)",key);
      error->all(FLERR,str);
    }
    iarg += 2;
  }
}

/* ----------------------------------------------------------------------
   bond_coeff N E_b nu_b sigma_n sigma_t D_b
------------------------------------------------------------------------- */

void BondMusenElastic::coeff(int narg, char **arg)
{
  if (narg != 6)
    error->all(FLERR,"Bond coeff for musen/elastic needs 6 values: "
               "N E_b nu_b sigma_n sigma_t D_b");
  if (!allocated) allocate();

  int ilo,ihi;
  force->bounds(arg[0],atom->nbondtypes,ilo,ihi);

  const double E = force->numeric(FLERR,arg[1]);
  const double nu = force->numeric(FLERR,arg[2]);
  const double sn = force->numeric(FLERR,arg[3]);
  const double st = force->numeric(FLERR,arg[4]);
  const double D = force->numeric(FLERR,arg[5]);
  if (!(E > 0.0)) error->all(FLERR,"Bond coeff musen/elastic: E_b must be > 0");
  if (!(nu > -1.0 && nu < 0.5))
    error->all(FLERR,"Bond coeff musen/elastic: nu_b must lie in (-1, 0.5)");
  if (!(sn > 0.0)) error->all(FLERR,"Bond coeff musen/elastic: sigma_n must be > 0");
  if (!(st > 0.0)) error->all(FLERR,"Bond coeff musen/elastic: sigma_t must be > 0");
  if (!(D > 0.0)) error->all(FLERR,"Bond coeff musen/elastic: bond diameter D_b must be > 0");

  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    params[i].E = E;
    params[i].nu = nu;
    params[i].G = E/(2.0*(1.0 + nu));
    params[i].sigma_n = sn;
    params[i].sigma_t = st;
    params[i].diameter = D;
    setflag[i] = 1;
    count++;
  }
  if (count == 0) error->all(FLERR,"Incorrect args for bond coefficients");
}

/* ---------------------------------------------------------------------- */

void BondMusenElastic::init_style()
{
  if (!atom->molecular || !atom->radius_flag || !atom->rmass_flag ||
      !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR,"Bond style musen/elastic requires atom_style hybrid sphere "
               "molecular (atoms with radius, mass, omega, torque and bonds)");
  if (!force->newton_bond)
    error->all(FLERR,"Bond style musen/elastic requires newton_bond on: "
               "use 'newton off on'");
  if (!comm->ghost_velocity)
    error->all(FLERR,"Bond style musen/elastic needs ghost velocities and spins: "
               "use 'communicate single vel yes'");
  if (atom->map_style == 0)
    error->all(FLERR,"Bond style musen/elastic requires an atom map: "
               "use 'atom_modify map array'");
  find_or_create_history_fix();
}

void BondMusenElastic::find_or_create_history_fix()
{
  int ifix = modify->find_fix(HISTORY_FIX_ID);
  if (ifix < 0) {
    char *fixarg[3];
    fixarg[0] = (char *) HISTORY_FIX_ID;
    fixarg[1] = (char *) "all";
    fixarg[2] = (char *) "bond/history/musen";
    modify->add_fix(3,fixarg);
    ifix = modify->find_fix(HISTORY_FIX_ID);
  }
  if (ifix < 0 || strcmp(modify->fix[ifix]->style,"bond/history/musen") != 0)
    error->all(FLERR,"Bond style musen/elastic could not create its history fix "
               "(fix style bond/history/musen not registered?)");
  fix_history = static_cast<FixBondHistoryMusen *>(modify->fix[ifix]);
  if (fix_history->slots_per_atom < atom->bond_per_atom)
    error->all(FLERR,"Bond style musen/elastic: more bond slots per atom than "
               "its history fix holds");
  list_ncalls = -1;
}

/* ----------------------------------------------------------------------
   local bond list (owner, partner image, slot, history row), rebuilt after
   reneighboring or when the history rows move
------------------------------------------------------------------------- */

bool BondMusenElastic::list_stale() const
{
  return list_ncalls != neighbor->ncalls || list_layout != fix_history->layout_version;
}

void BondMusenElastic::build_local_list()
{
  const int nlocal = atom->nlocal;
  int *num_bond = atom->num_bond;
  int **bond_atom = atom->bond_atom;
  int **bond_type = atom->bond_type;

  // every local bond needs its history row (bonds added since the last
  // reneighboring, e.g. by read_data before the first run)
  for (int i = 0; i < nlocal; i++)
    if (fix_history->rows_of(i) < num_bond[i]) { fix_history->compact(); break; }

  nlist = 0;
  for (int i = 0; i < nlocal; i++)
    for (int m = 0; m < num_bond[i]; m++) {
      if (bond_type[i][m] <= 0) continue;
      int j = atom->map(bond_atom[i][m]);
      if (j < 0) {
        fix_history->check_bond_partners(false);   // errors with the cutoff message
        bpm_error_one(lmp,FLERR,"Bond style musen/elastic: bond partner missing");
      }
      j = domain->closest_image(i,j);
      if (nlist == maxlist) {
        maxlist += 4096;
        list = (LocalBond *) memory->srealloc(list,maxlist*sizeof(LocalBond),
                                              "bond:musen_list");
      }
      LocalBond &b = list[nlist++];
      b.i = i; b.j = j; b.slot = m; b.type = bond_type[i][m]; b.row = fix_history->row(i,m);
    }
  list_ncalls = neighbor->ncalls;
  list_layout = fix_history->layout_version;
}

int BondMusenElastic::local_bond_count()
{
  if (list_stale()) build_local_list();
  return nlist;
}

const BondMusenElastic::LocalBond *BondMusenElastic::local_bonds()
{
  if (list_stale()) build_local_list();
  return list;
}

/* ----------------------------------------------------------------------
   first use of a bond: L0 at the current configuration (kept in history)
------------------------------------------------------------------------- */

void BondMusenElastic::init_bond(const LocalBond &b, double *hist)
{
  double **x = atom->x;
  double *radius = atom->radius;
  const BPM::BondType &t = params[b.type];
  const double ri = radius[b.i], rj = radius[b.j];
  const double d[3] = {x[b.i][0]-x[b.j][0], x[b.i][1]-x[b.j][1], x[b.i][2]-x[b.j][2]};
  char str[512];
  if (options.length_mode == BPM::LENGTH_SURFACE && t.diameter > 2.0*ri &&
      t.diameter > 2.0*rj) {
    sprintf(str,"Bond style musen/elastic: bond %d-%d (type %d) has diameter "
            "D_b = %g larger than both particles (d = %g, %g): in 'length "
            "surface' the bond length sqrt(r^2 - R_b^2) would be undefined",
            atom->tag[b.i],atom->tag[b.j],b.type,t.diameter,2.0*ri,2.0*rj);
    bpm_error_one(lmp,FLERR,str);
  }
  const double L0 = BPM::init_history(hist,options.length_mode,d,ri,rj,t);
  if (!(L0 > 0.0)) {
    sprintf(str,"Bond style musen/elastic: bond %d-%d has initial length "
            "L0 = %g <= 0 (particles overlap more than 'length surface' allows; "
            "use 'length center' or separate them)",
            atom->tag[b.i],atom->tag[b.j],L0);
    bpm_error_one(lmp,FLERR,str);
  }
}

/* ---------------------------------------------------------------------- */

void BondMusenElastic::compute(int eflag, int vflag)
{
  if (eflag || vflag) ev_setup(eflag,vflag);
  else evflag = eflag_global = vflag_global = eflag_atom = vflag_atom = 0;

  if (list_stale()) build_local_list();

  // increments once per timestep, never in setup (velocity Verlet's setup
  // force call happens at a step already incremented, or at the start)
  const bool increment = !update->setupflag &&
                         update->ntimestep != fix_history->last_increment_step;
  const unsigned want = eflag_global ? BPM::WANT_ENERGY : 0;
  if (increment && options.rotation_mode == BPM::ROTATION_OBJECTIVE) compute_batched(want);
  else compute_scalar(increment,want);
  if (increment) fix_history->last_increment_step = update->ntimestep;
}

// forces of one bond onto its atoms, energy and virial tallies
inline void BondMusenElastic::accumulate(const LocalBond &b, const double *F,
                                         const double *Ti, const double *Tj,
                                         double energy_bond, const double *d)
{
  double **f = atom->f, **torque = atom->torque;
  const int i = b.i, j = b.j;
  f[i][0] += F[0]; f[i][1] += F[1]; f[i][2] += F[2];
  f[j][0] -= F[0]; f[j][1] -= F[1]; f[j][2] -= F[2];
  torque[i][0] += Ti[0]; torque[i][1] += Ti[1]; torque[i][2] += Ti[2];
  torque[j][0] += Tj[0]; torque[j][1] += Tj[1]; torque[j][2] += Tj[2];
  if (evflag) {
    if (eflag_global) energy += energy_bond;
    if (vflag_global) {
      virial[0] += d[0]*F[0];
      virial[1] += d[1]*F[1];
      virial[2] += d[2]*F[2];
      virial[3] += d[0]*F[1];
      virial[4] += d[0]*F[2];
      virial[5] += d[1]*F[2];
    }
  }
}

// one bond through the scalar kernel BPM::update_bond; d = x_i - x_j on return
bool BondMusenElastic::scalar_update(const LocalBond &b, double *hist, bool increment,
                                     unsigned want, BPM::BondResult &r, double *d)
{
  double **x = atom->x, **v = atom->v, **omega = atom->omega;
  double *radius = atom->radius, *rmass = atom->rmass;
  const int i = b.i, j = b.j;
  for (int k = 0; k < 3; k++) d[k] = x[i][k] - x[j][k];
  const BPM::ParticleState pi = {x[i],v[i],omega[i],radius[i],rmass[i]};
  const BPM::ParticleState pj = {x[j],v[j],omega[j],radius[j],rmass[j]};
  return BPM::update_bond(params[b.type],options,pi,pj,d,update->dt,increment,hist,r,want);
}

// every bond through the scalar kernel (setup calls, rotation musen)
void BondMusenElastic::compute_scalar(bool increment, unsigned want)
{
  BPM::BondResult r;
  double d[3];
  for (int n = 0; n < nlist; n++) {
    const LocalBond &b = list[n];
    double *hist = fix_history->row_ptr(b.row);
    if (BPM::history_broken(hist)) continue;
    bool fresh = false;
    if (!BPM::history_initialised(hist)) { init_bond(b,hist); fresh = true; }
    if (scalar_update(b,hist,increment && !fresh,want,r,d))
      accumulate(b,r.force,r.torque_i,r.torque_j,r.energy,d);
  }
}

// the incrementing step in batches of BPM::BATCH_SIZE bonds (bpm_bond_batch.h);
// a bond used for the first time takes L0 and is evaluated without increment
void BondMusenElastic::compute_batched(unsigned want)
{
  double **x = atom->x, **v = atom->v, **omega = atom->omega;
  double *radius = atom->radius, *rmass = atom->rmass;
  const double dt = update->dt;
  const bool damping = options.damping > 0.0;
  BPM::BondBatch batch;
  int which[BPM::BATCH_SIZE];
  BPM::BondResult r;
  int nb = 0;
  for (int n = 0; n <= nlist; n++) {
    if (n < nlist) {
      const LocalBond &b = list[n];
      double *hist = fix_history->row_ptr(b.row);
      if (n + PREFETCH_AHEAD < nlist) {       // rows stream in order: fetch ahead
        const double *ahead = fix_history->row_ptr(list[n + PREFETCH_AHEAD].row);
        __builtin_prefetch(ahead, 1);
        __builtin_prefetch(ahead + BPM::HISTORY_SIZE - 1, 1);
      }
      if (BPM::history_broken(hist)) continue;
      const int i = b.i, j = b.j;
      if (!BPM::history_initialised(hist)) {
        init_bond(b,hist);
        double d[3];
        if (scalar_update(b,hist,false,want,r,d))
          accumulate(b,r.force,r.torque_i,r.torque_j,r.energy,d);
        continue;
      }
      for (int a = 0; a < 3; a++) {
        batch.d[a][nb] = x[i][a] - x[j][a];
        batch.dv[a][nb] = v[i][a] - v[j][a];
        batch.wi[a][nb] = omega[i][a];
        batch.wj[a][nb] = omega[j][a];
      }
      batch.load(nb,params[b.type],radius[i],radius[j],hist);
      if (damping) { batch.mi[nb] = rmass[i]; batch.mj[nb] = rmass[j]; }
      which[nb++] = n;
      if (nb < BPM::BATCH_SIZE) continue;
    }
    if (nb == 0) break;
    batch.n = nb;
    BPM::update_batch(batch,options,dt,want);
    for (int k = 0; k < nb; k++) {
      const LocalBond &b = list[which[k]];
      batch.store(k,fix_history->row_ptr(b.row));
      if (batch.broke[k]) continue;
      const double F[3] = {batch.F[0][k],batch.F[1][k],batch.F[2][k]};
      const double Ti[3] = {batch.Ti[0][k],batch.Ti[1][k],batch.Ti[2][k]};
      const double Tj[3] = {batch.Tj[0][k],batch.Tj[1][k],batch.Tj[2][k]};
      const double d[3] = {batch.d[0][k],batch.d[1][k],batch.d[2][k]};
      accumulate(b,F,Ti,Tj,(want & BPM::WANT_ENERGY) ? batch.energy[k] : 0.0,d);
    }
    nb = 0;
  }
}

/* ----------------------------------------------------------------------
   a bond's forces and stresses from the stored history, no increment
------------------------------------------------------------------------- */

bool BondMusenElastic::evaluate(const LocalBond &b, BPM::BondResult &r, bool &broken)
{
  double *hist = fix_history->row_ptr(b.row);
  broken = BPM::history_broken(hist);
  if (broken || !BPM::history_initialised(hist)) {
    for (int k = 0; k < 3; k++) r.force[k] = r.torque_i[k] = r.torque_j[k] = 0.0;
    r.normal_force = r.sigma = r.tau = r.energy = 0.0;
    r.strain = 1.0;
    r.broke = false;
    return false;
  }
  double d[3];
  return scalar_update(b,hist,false,BPM::WANT_ALL,r,d);
}

/* ---------------------------------------------------------------------- */

double BondMusenElastic::equilibrium_distance(int /*type*/)
{
  return 0.0;  // depends on the bonded particles: L0 is taken per bond
}

void BondMusenElastic::write_restart(FILE *fp)
{
  int opts[3] = {options.length_mode,options.rotation_mode,options.breakable ? 1 : 0};
  fwrite(opts,sizeof(int),3,fp);
  fwrite(&options.damping,sizeof(double),1,fp);
  for (int i = 1; i <= atom->nbondtypes; i++) {
    double p[5] = {params[i].E,params[i].nu,params[i].sigma_n,params[i].sigma_t,
                   params[i].diameter};
    fwrite(p,sizeof(double),5,fp);
  }
}

void BondMusenElastic::read_restart(FILE *fp)
{
  allocate();
  int opts[3];
  double buf[1];
  const int n = atom->nbondtypes;
  double *p = new double[5*n + 1];
  if (comm->me == 0) {
    if (fread(opts,sizeof(int),3,fp) != 3 || fread(buf,sizeof(double),1,fp) != 1 ||
        fread(p,sizeof(double),5*n,fp) != (size_t) 5*n)
      bpm_error_one(lmp,FLERR,"Bond style musen/elastic: restart file is truncated");
  }
  MPI_Bcast(opts,3,MPI_INT,0,world);
  MPI_Bcast(buf,1,MPI_DOUBLE,0,world);
  MPI_Bcast(p,5*n,MPI_DOUBLE,0,world);
  options.length_mode = opts[0];
  options.rotation_mode = opts[1];
  options.breakable = opts[2] != 0;
  options.damping = buf[0];
  for (int i = 1; i <= n; i++) {
    const double *q = p + 5*(i-1);
    params[i].E = q[0]; params[i].nu = q[1];
    params[i].G = q[0]/(2.0*(1.0 + q[1]));
    params[i].sigma_n = q[2]; params[i].sigma_t = q[3]; params[i].diameter = q[4];
    setflag[i] = 1;
  }
  delete [] p;
}

void BondMusenElastic::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->nbondtypes; i++)
    fprintf(fp,"%d %g %g %g %g %g\n",i,params[i].E,params[i].nu,
            params[i].sigma_n,params[i].sigma_t,params[i].diameter);
}

/* ----------------------------------------------------------------------
   energy of the bond between local atoms i and j (compute bond/local);
   fbond is the normal force magnitude over the center distance
------------------------------------------------------------------------- */

double BondMusenElastic::single(int /*type*/, double rsq, int i, int j, double &fbond)
{
  fbond = 0.0;
  if (!fix_history) return 0.0;
  const int n = local_bond_count();
  for (int k = 0; k < n; k++) {
    const LocalBond &b = list[k];
    if (!((b.i == i && b.j == j) || (b.i == j && b.j == i))) continue;
    BPM::BondResult r;
    bool broken;
    if (!evaluate(b,r,broken)) return 0.0;
    fbond = -r.normal_force/std::sqrt(rsq);
    return r.energy;
  }
  return 0.0;
}

double BondMusenElastic::memory_usage()
{
  return Bond::memory_usage() + maxlist*sizeof(LocalBond);
}
