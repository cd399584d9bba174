/* ----------------------------------------------------------------------
   liggghts-bpm: BondBPM, the law-neutral base of the bond styles
   (see bond_bpm.h)
------------------------------------------------------------------------- */

#include "bond_bpm.h"
#include "fix_bond_history_bpm.h"
#include "atom.h"
#include "bpm_error.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "lammps.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"
#include "update.h"
#include <cmath>
#include <cfloat>
#include <cstdlib>
#include <cstring>

using namespace LAMMPS_NS;

// first int of the bond style's restart block (the unversioned block of
// liggghts-bpm 0.1 began with the length mode, 0 or 1)
static const int BOND_RESTART_VERSION = 0x42504d02;   // "BPM" 2

/* ---------------------------------------------------------------------- */

BondBPM::BondBPM(LAMMPS *lmp) : Bond(lmp),
  coeffs(NULL), fix_history(NULL), list(NULL), nlist(0),
  maxlist(0), list_ncalls(-1), list_layout(-1), rest_lengths_stale(false), nreach(0)
{
  options.length_mode = BPM::LENGTH_SURFACE;
  options.rotation_mode = BPM::ROTATION_OBJECTIVE;
  options.breakable = true;
  options.damping = 0.0;
}

BondBPM::~BondBPM()
{
  if (allocated) {
    memory->destroy(setflag);
    delete [] coeffs;
  }
  memory->sfree(list);
}

void BondBPM::allocate()
{
  allocated = 1;
  const int n = atom->nbondtypes;
  coeffs = new double[n+1][MAXCOEFF];
  memset(coeffs,0,sizeof(double)*MAXCOEFF*(n+1));
  memory->create(setflag,n+1,"bond:setflag");
  for (int i = 1; i <= n; i++) setflag[i] = 0;
}

/* ----------------------------------------------------------------------
   bond_style NAME [length surface|center] [rotation objective|musen]
                   [break yes|no] [damping BETA]
------------------------------------------------------------------------- */

void BondBPM::settings(int narg, char **arg)
{
  const char *name = law().name;
  int iarg = 0;
  while (iarg < narg) {
    if (iarg + 1 >= narg)
      bpm_error_all(lmp,FLERR,"Bond style %s: keyword '%s' needs a value",name,arg[iarg]);
    const char *key = arg[iarg], *val = arg[iarg+1];
    if (strcmp(key,"length") == 0) {
      if (strcmp(val,"surface") == 0) options.length_mode = BPM::LENGTH_SURFACE;
      else if (strcmp(val,"center") == 0) options.length_mode = BPM::LENGTH_CENTER;
      else bpm_error_all(lmp,FLERR,"Bond style %s: 'length' must be 'surface' or 'center'",
                         name);
    } else if (strcmp(key,"rotation") == 0) {
      if (strcmp(val,"objective") == 0) options.rotation_mode = BPM::ROTATION_OBJECTIVE;
      else if (strcmp(val,"musen") == 0) options.rotation_mode = BPM::ROTATION_MUSEN;
      else bpm_error_all(lmp,FLERR,"Bond style %s: 'rotation' must be 'objective' or "
                         "'musen'",name);
    } else if (strcmp(key,"break") == 0) {
      if (strcmp(val,"yes") == 0) options.breakable = true;
      else if (strcmp(val,"no") == 0) options.breakable = false;
      else bpm_error_all(lmp,FLERR,"Bond style %s: 'break' must be 'yes' or 'no'",name);
    } else if (strcmp(key,"damping") == 0) {
      options.damping = force->numeric(FLERR,val);
      if (!(options.damping >= 0.0))
        bpm_error_all(lmp,FLERR,"Bond style %s: 'damping' must be >= 0",name);
    } else {
      bpm_error_all(lmp,FLERR,"Bond style %s: unknown keyword '%s' "
                    "(expected length, rotation, break or damping)",name,key);
    }
    iarg += 2;
  }
}

/* ----------------------------------------------------------------------
   bond_coeff N c_1 .. c_ncoeff (the law's coefficients)
------------------------------------------------------------------------- */

void BondBPM::coeff(int narg, char **arg)
{
  const BondLaw &L = law();
  if (narg != L.ncoeff + 1)
    bpm_error_all(lmp,FLERR,"Bond coeff for %s needs %d values: N %s",L.name,
                  L.ncoeff + 1,L.coeff_usage);
  if (!allocated) allocate();

  int ilo,ihi;
  force->bounds(arg[0],atom->nbondtypes,ilo,ihi);
  double c[MAXCOEFF];
  for (int k = 0; k < L.ncoeff; k++) c[k] = force->numeric(FLERR,arg[k+1]);
  check_coeff(c);

  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    if (setflag[i] && coeffs[i][L.diameter_coeff] != c[L.diameter_coeff])
      rest_lengths_stale = true;
    for (int k = 0; k < L.ncoeff; k++) coeffs[i][k] = c[k];
    set_type(i,c);
    setflag[i] = 1;
    count++;
  }
  if (count == 0) error->all(FLERR,"Incorrect args for bond coefficients");
  list_ncalls = -1;
}

double BondBPM::bond_diameter(int type) const
{
  return coeffs[type][law().diameter_coeff];
}

void BondBPM::set_bond_diameter(int type, double D, int from)
{
  const BondLaw &L = law();
  if (!allocated || type < 1 || type > atom->nbondtypes || from < 1 ||
      from > atom->nbondtypes || !setflag[from])
    bpm_error_all(lmp,FLERR,"Bond style %s: cannot set the diameter of bond type %d "
                  "from type %d (coefficients not set?)",L.name,type,from);
  double c[MAXCOEFF];
  for (int k = 0; k < L.ncoeff; k++) c[k] = coeffs[from][k];
  c[L.diameter_coeff] = D;
  check_coeff(c);
  if (setflag[type] && coeffs[type][L.diameter_coeff] != D) rest_lengths_stale = true;
  for (int k = 0; k < L.ncoeff; k++) coeffs[type][k] = c[k];
  set_type(type,c);
  setflag[type] = 1;
}

/* ---------------------------------------------------------------------- */

void BondBPM::init_style()
{
  const char *name = law().name;
  // masses, D_b or the damping may have changed since the last run
  for (int n = 0; n < nlist; n++) list[n].damp_known = 0;
  if (force->bond != this)
    bpm_error_all(lmp,FLERR,"Bond style %s cannot be a sub-style of bond_style hybrid: "
                  "the musen/* styles keep a per-bond history of their own and cannot "
                  "be combined with other bond styles in bond_style hybrid; use one "
                  "musen/* style for all bond types",name);
  if (!atom->molecular || !atom->radius_flag || !atom->rmass_flag ||
      !atom->omega_flag || !atom->torque_flag)
    bpm_error_all(lmp,FLERR,"Bond style %s requires atom_style hybrid sphere "
                  "molecular (atoms with radius, mass, omega, torque and bonds)",name);
  if (!force->newton_bond)
    bpm_error_all(lmp,FLERR,"Bond style %s requires newton_bond on: use 'newton off on'",
                  name);
  if (!comm->ghost_velocity)
    bpm_error_all(lmp,FLERR,"Bond style %s needs ghost velocities and spins: "
                  "use 'communicate single vel yes'",name);
  if (atom->map_style == 0)
    bpm_error_all(lmp,FLERR,"Bond style %s requires an atom map: "
                  "use 'atom_modify map array'",name);
  find_or_create_history_fix();
}

void BondBPM::find_or_create_history_fix()
{
  const BondLaw &L = law();
  const int broken_column = L.history_broken;
  int ifix = modify->find_fix(FixBondHistoryBPM::ID);
  if (ifix < 0) {
    char width[16], column[16];
    snprintf(width,sizeof(width),"%d",row_width());
    snprintf(column,sizeof(column),"%d",broken_column);
    char *fixarg[5];
    fixarg[0] = (char *) FixBondHistoryBPM::ID;
    fixarg[1] = (char *) "all";
    fixarg[2] = (char *) "bond/history/bpm";
    fixarg[3] = width;
    fixarg[4] = column;
    modify->add_fix(5,fixarg);
    ifix = modify->find_fix(FixBondHistoryBPM::ID);
  }
  if (ifix < 0 || strcmp(modify->fix[ifix]->style,"bond/history/bpm") != 0)
    bpm_error_all(lmp,FLERR,"Bond style %s could not create its history fix "
                  "(fix style bond/history/bpm not registered?)",L.name);
  fix_history = static_cast<FixBondHistoryBPM *>(modify->fix[ifix]);
  fix_history->partner_column = base_column(BASE_PARTNER);
  if (fix_history->width != row_width() || fix_history->broken_column != broken_column)
    bpm_error_all(lmp,FLERR,"Bond style %s needs history rows of %d doubles (%s), but "
                  "its history fix %s holds rows of %d: the bond style changed after "
                  "bonds were used; start from a data file instead",L.name,
                  row_width(),L.history_layout,FixBondHistoryBPM::ID,
                  fix_history->width);
  if (fix_history->slots_per_atom < atom->bond_per_atom)
    bpm_error_all(lmp,FLERR,"Bond style %s: more bond slots per atom than its history "
                  "fix holds",L.name);
  list_ncalls = -1;
}

/* ----------------------------------------------------------------------
   local bond list (owner, partner image, slot, history row), rebuilt after
   reneighboring or when the history rows move
------------------------------------------------------------------------- */

bool BondBPM::list_stale() const
{
  return list_ncalls != neighbor->ncalls || list_layout != fix_history->layout_version;
}

void BondBPM::build_local_list()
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
      int j = fix_history->partner_index(bond_atom[i][m]);
      if (j < 0) {
        // partners that no longer exist leave the topology at reneighboring
        // (fix bond/history/bpm): a partner missing here is out of reach
        fix_history->check_bond_partners(false);   // errors with the cutoff message
        bpm_error_one(lmp,FLERR,"Bond style %s: bond partner missing",law().name);
      }
      j = domain->closest_image(i,j);
      // a row used by another partner (a topology edit moved the slots): re-match
      const double partner = fix_history->slot(i,m)[base_column(BASE_PARTNER)];
      if (partner != 0.0 && partner != (double) bond_atom[i][m]) {
        fix_history->compact();
        build_local_list();
        return;
      }
      if (nlist == maxlist) {
        maxlist += 4096;
        list = (LocalBond *) memory->srealloc(list,maxlist*sizeof(LocalBond),
                                              "bond:bpm_list");
      }
      LocalBond &b = list[nlist++];
      b.i = i; b.j = j; b.slot = m; b.type = bond_type[i][m]; b.row = fix_history->row(i,m);
      b.damp_known = 0;
    }
  list_ncalls = neighbor->ncalls;
  list_layout = fix_history->layout_version;
  if (rest_lengths_stale) update_rest_lengths();
}

/* ----------------------------------------------------------------------
   a bond's rest length follows from its centre distance at first use
   (kept in the row): a new D_b gives each used bond of the type the L0 of
   that distance, so L - L0 = |d| - |d0| whatever D_b
------------------------------------------------------------------------- */

void BondBPM::update_rest_lengths()
{
  rest_lengths_stale = false;
  double *radius = atom->radius;
  const int c0 = base_column(BASE_CENTER0);
  for (int n = 0; n < nlist; n++) {
    const LocalBond &b = list[n];
    double *h = fix_history->row_ptr(b.row);
    if (!BPM::history_initialised(h) || BPM::history_broken(h) || !(h[c0] > 0.0)) continue;
    const double ri = radius[b.i], rj = radius[b.j];
    const BPM::BondSection sec = BPM::bond_section(bond_diameter(b.type),ri,rj);
    const double L0 = BPM::bond_length(options.length_mode,h[c0],ri,rj,sec.R);
    if (!(L0 > 0.0))
      bpm_error_one(lmp,FLERR,"Bond style %s: bond %d-%d (type %d): with the new "
                    "D_b = %g its rest length would be %g <= 0 in 'length surface' "
                    "(centre distance at first use %g)",law().name,atom->tag[b.i],
                    atom->tag[b.j],b.type,bond_diameter(b.type),L0,h[c0]);
    h[BPM::H_L0] = L0;
  }
}

int BondBPM::local_bond_count()
{
  if (list_stale()) build_local_list();
  return nlist;
}

const BondBPM::LocalBond *BondBPM::local_bonds()
{
  if (list_stale()) build_local_list();
  return list;
}

void BondBPM::reset_bond_history(int i, int m)
{
  if (!fix_history) find_or_create_history_fix();
  fix_history->reset_slot(i,m);
  // the row belongs to this partner from now on; not used yet (L0 = 0). A
  // bond made in the run joins the nearest image (no image-flag check)
  fix_history->slot(i,m)[base_column(BASE_PARTNER)] = (double) atom->bond_atom[i][m];
}

bigint BondBPM::lost_bonds() const
{
  return fix_history ? fix_history->nlost : 0;
}

bigint BondBPM::broken_bonds_removed() const
{
  return fix_history ? fix_history->nbroken_removed : 0;
}

void BondBPM::count_bonds(double &intact, double &broken, double &energy)
{
  intact = broken = energy = 0.0;
  const int n = local_bond_count();
  const int CHUNK = 256;
  BondReport r[CHUNK];
  for (int first = 0; first < n; first += CHUNK) {
    const int m = n - first < CHUNK ? n - first : CHUNK;
    report_bonds(list + first,m,r);
    for (int k = 0; k < m; k++) {
      if (r[k].broken) broken += 1.0;
      else intact += 1.0;
      energy += r[k].energy;
    }
  }
}

/* ----------------------------------------------------------------------
   first use of a bond: L0 at the current configuration (kept in history)
------------------------------------------------------------------------- */

void BondBPM::init_bond(const LocalBond &b, double *hist)
{
  double **x = atom->x;
  double *radius = atom->radius;
  const double ri = radius[b.i], rj = radius[b.j];
  const double D = bond_diameter(b.type);
  const double d[3] = {x[b.i][0]-x[b.j][0], x[b.i][1]-x[b.j][1], x[b.i][2]-x[b.j][2]};
  if (options.length_mode == BPM::LENGTH_SURFACE && D > 2.0*ri && D > 2.0*rj)
    bpm_error_one(lmp,FLERR,"Bond style %s: bond %d-%d (type %d) has diameter "
                  "D_b = %g larger than both particles (d = %g, %g): in 'length "
                  "surface' the bond length sqrt(r^2 - R_b^2) would be undefined",
                  law().name,atom->tag[b.i],atom->tag[b.j],b.type,D,2.0*ri,2.0*rj);
  const int periodic[3] = {domain->xperiodic, domain->yperiodic, domain->zperiodic};
  for (int a = 0; a < 3; a++)
    if (periodic[a] && fabs(d[a]) > image_reach(a))
      bpm_error_one(lmp,FLERR,"Bond style %s: bond %d-%d at its first use: its centre "
                    "distance along %c (%g, nearest image) is within %g %% of half the "
                    "periodic box length %g (limit %g): the bond's length is ambiguous in "
                    "this box; enlarge the box along %c to more than %g",law().name,
                    atom->tag[b.i],atom->tag[b.j],"xyz"[a],fabs(d[a]),100.0*IMAGE_MARGIN,
                    domain->prd[a],image_reach(a),"xyz"[a],
                    2.0*fabs(d[a])/(1.0 - IMAGE_MARGIN));
  const double L0 = init_row(hist,d,ri,rj,b.type);
  const double center = sqrt(d[0]*d[0] + d[1]*d[1] + d[2]*d[2]);
  if (!(L0 > 0.0)) {
    if (options.length_mode == BPM::LENGTH_CENTER)
      bpm_error_one(lmp,FLERR,"Bond style %s: bond %d-%d has initial length "
                    "L0 = %g <= 0: in 'length center' this means the two atoms "
                    "coincide (centre distance %g); separate them",
                    law().name,atom->tag[b.i],atom->tag[b.j],L0,center);
    bpm_error_one(lmp,FLERR,"Bond style %s: bond %d-%d has initial length "
                  "L0 = %g <= 0 (particles overlap more than 'length surface' allows; "
                  "use 'length center' or separate them)",
                  law().name,atom->tag[b.i],atom->tag[b.j],L0);
  }
  hist[base_column(BASE_PARTNER)] = (double) atom->tag[b.j];
  hist[base_column(BASE_CENTER0)] = center;
}

/* ---------------------------------------------------------------------- */

void BondBPM::compute(int eflag, int vflag)
{
  if (eflag || vflag) ev_setup(eflag,vflag);
  else evflag = eflag_global = vflag_global = eflag_atom = vflag_atom = 0;

  if (list_stale()) build_local_list();
  if (update->setupflag) setup_checks();

  // increments once per timestep, never in setup (velocity Verlet's setup
  // force call happens at a step already incremented, or at the start)
  const bool increment = !update->setupflag &&
                         update->ntimestep != fix_history->last_increment_step;
  const unsigned want = eflag_global ? BPM::WANT_ENERGY : 0;
  set_image_reach();
  compute_bonds(increment,want);
  if (increment) fix_history->last_increment_step = update->ntimestep;
  check_finite_loads();
}

/* ----------------------------------------------------------------------
   a non-finite force or torque after the bond loop stops the run naming a
   bond and the step: one scan of the atoms' loads per step (a vectorised
   AND of |x| <= DBL_MAX, false for NaN and inf), the bonds only when it fails
------------------------------------------------------------------------- */

void BondBPM::check_finite_loads()
{
  const int nall = atom->nlocal + atom->nghost;
  if (nall == 0) return;
  const double *f = atom->f[0], *t = atom->torque[0];
  int finite = 1;
  for (int k = 0; k < 3*nall; k++)
    finite &= (std::fabs(f[k]) <= DBL_MAX) & (std::fabs(t[k]) <= DBL_MAX);
  if (finite) return;
  double **ff = atom->f, **tt = atom->torque;
  for (int n = 0; n < nlist; n++) {
    const LocalBond &b = list[n];
    const int ends[2] = {b.i, b.j};
    for (int e = 0; e < 2; e++) {
      const int i = ends[e];
      bool ok = true;
      for (int a = 0; a < 3; a++)
        ok = ok && std::fabs(ff[i][a]) <= DBL_MAX && std::fabs(tt[i][a]) <= DBL_MAX;
      if (!ok) nonfinite_bond_error(b,ff[i],tt[i],tt[i],0.0);
    }
  }
  bpm_error_one(lmp,FLERR,"Bond style %s: a non-finite force or torque at step "
                BIGINT_FORMAT " on an atom without bonds on this proc: the run is "
                "unstable or the input is invalid",law().name,update->ntimestep);
}

/* ---------------------------------------------------------------------- */

double BondBPM::equilibrium_distance(int /*type*/)
{
  return 0.0;  // depends on the bonded particles: L0 is taken per bond
}

// [version, ncoeff, length, rotation, break] [damping] [coefficients per type]
void BondBPM::write_restart(FILE *fp)
{
  const int ncoeff = law().ncoeff;
  int head[5] = {BOND_RESTART_VERSION,ncoeff,options.length_mode,options.rotation_mode,
                 options.breakable ? 1 : 0};
  fwrite(head,sizeof(int),5,fp);
  fwrite(&options.damping,sizeof(double),1,fp);
  for (int i = 1; i <= atom->nbondtypes; i++) fwrite(coeffs[i],sizeof(double),ncoeff,fp);
}

void BondBPM::read_restart(FILE *fp)
{
  const BondLaw &L = law();
  allocate();
  int head[5] = {0,0,0,0,0};
  if (comm->me == 0 && fread(head,sizeof(int),2,fp) != 2)
    bpm_error_one(lmp,FLERR,"Bond style %s: restart file is truncated",L.name);
  MPI_Bcast(head,2,MPI_INT,0,world);
  if (head[0] != BOND_RESTART_VERSION)
    bpm_error_all(lmp,FLERR,"Bond style %s: the restart file's bond block has no "
                  "version tag (found %d, expected %d): it was written by an older "
                  "liggghts-bpm; rerun the deck that wrote it with this version",
                  L.name,head[0],BOND_RESTART_VERSION);
  if (head[1] != L.ncoeff)
    bpm_error_all(lmp,FLERR,"Bond style %s: the restart file holds %d coefficients "
                  "per bond type, this law has %d (%s)",L.name,head[1],L.ncoeff,
                  L.coeff_usage);
  const int n = atom->nbondtypes, nc = L.ncoeff;
  double damping = 0.0;
  double *p = new double[nc*n + 1];
  if (comm->me == 0) {
    if (fread(head + 2,sizeof(int),3,fp) != 3 || fread(&damping,sizeof(double),1,fp) != 1 ||
        fread(p,sizeof(double),nc*n,fp) != (size_t) nc*n)
      bpm_error_one(lmp,FLERR,"Bond style %s: restart file is truncated",L.name);
  }
  MPI_Bcast(head,5,MPI_INT,0,world);
  MPI_Bcast(&damping,1,MPI_DOUBLE,0,world);
  MPI_Bcast(p,nc*n,MPI_DOUBLE,0,world);
  options.length_mode = head[2];
  options.rotation_mode = head[3];
  options.breakable = head[4] != 0;
  options.damping = damping;
  for (int i = 1; i <= n; i++) {
    for (int k = 0; k < nc; k++) coeffs[i][k] = p[nc*(i-1) + k];
    set_type(i,coeffs[i]);
    setflag[i] = 1;
  }
  delete [] p;
}

void BondBPM::write_data(FILE *fp)
{
  const int nc = law().ncoeff;
  for (int i = 1; i <= atom->nbondtypes; i++) {
    fprintf(fp,"%d",i);
    for (int k = 0; k < nc; k++) fprintf(fp," %g",coeffs[i][k]);
    fprintf(fp,"\n");
  }
}

/* ----------------------------------------------------------------------
   energy of the bond between local atoms i and j (compute bond/local);
   fbond is the normal force magnitude over the center distance. The bond
   is looked up among the slots of its owner (either atom).
------------------------------------------------------------------------- */

bool BondBPM::find_bond(int i, int j, LocalBond &b)
{
  const int *tag = atom->tag;
  for (int pass = 0; pass < 2; pass++) {
    const int owner = pass == 0 ? i : j, other = pass == 0 ? j : i;
    if (owner < 0 || owner >= atom->nlocal) continue;
    const int nrows = fix_history->rows_of(owner);
    for (int m = 0; m < atom->num_bond[owner] && m < nrows; m++) {
      if (atom->bond_atom[owner][m] != tag[other] || atom->bond_type[owner][m] <= 0) continue;
      b.i = owner;
      b.j = domain->closest_image(owner,other);
      b.slot = m;
      b.type = atom->bond_type[owner][m];
      b.row = fix_history->row(owner,m);
      return true;
    }
  }
  return false;
}

double BondBPM::single(int /*type*/, double rsq, int i, int j, double &fbond)
{
  fbond = 0.0;
  if (!fix_history) return 0.0;
  LocalBond b;
  if (!find_bond(i,j,b)) return 0.0;
  BondReport r;
  report_bonds(&b,1,&r);
  if (r.broken) return 0.0;
  fbond = -r.normal_force/std::sqrt(rsq);
  return r.energy;
}

double BondBPM::memory_usage()
{
  return Bond::memory_usage() + maxlist*sizeof(LocalBond);
}

/* ---------------------------------------------------------------------- */

BondBPM *LAMMPS_NS::bpm_bond_style(LAMMPS *lmp)
{
  return dynamic_cast<BondBPM *>(lmp->force->bond);
}

BondBPM *LAMMPS_NS::bpm_bond_style_or_error(LAMMPS *lmp, const char *who)
{
  BondBPM *b = bpm_bond_style(lmp);
  if (!b)
    bpm_error_all(lmp,FLERR,"%s requires bond_style musen/elastic or another "
                  "liggghts-bpm bond style",who);
  return b;
}

/* ----------------------------------------------------------------------
   checks at the setup of a run (every rank calls compute() in setup)
------------------------------------------------------------------------- */

void BondBPM::setup_checks()
{
  // a timestep reset to an earlier step: the history holds this state, and
  // the next step must increment it (never "already incremented")
  if (fix_history->last_increment_step > update->ntimestep)
    fix_history->last_increment_step = update->ntimestep;
  check_radii();
  check_periodic_images();
  check_time_step();
}

// a bonded atom without a positive radius has no bond cross-section
void BondBPM::check_radii()
{
  double *radius = atom->radius;
  for (int n = 0; n < nlist; n++) {
    const LocalBond &b = list[n];
    const int ends[2] = {b.i, b.j};
    for (int e = 0; e < 2; e++)
      if (!(radius[ends[e]] > 0.0))
        bpm_error_one(lmp,FLERR,"Bond style %s: atom %d of bond %d-%d has diameter "
                      "%g: a bonded atom needs a diameter > 0 (radius <= 0 gives no "
                      "bond cross-section; set it in the data file or with 'set atom "
                      "%d diameter D')",law().name,atom->tag[ends[e]],atom->tag[b.i],
                      atom->tag[b.j],2.0*radius[ends[e]],atom->tag[ends[e]]);
  }
}

/* a bond takes the nearest image of its partner, as stock bond styles do;
   init_bond() refuses one whose length is ambiguous in the box. Bonds read
   in (data file, create commands) whose atoms' image flags (x + image * L)
   give another vector get one warning for all of them, naming one; bonds
   made by fix bond/create/musen join the nearest image by design */
void BondBPM::check_periodic_images()
{
  if (!domain->xperiodic && !domain->yperiodic && !domain->zperiodic) return;
  int fresh = 0;
  for (int n = 0; n < nlist && !fresh; n++) {
    const double *h = fix_history->row_ptr(list[n].row);
    if (!BPM::history_initialised(h) && h[base_column(BASE_PARTNER)] == 0.0) fresh = 1;
  }
  int fresh_all = 0;
  MPI_Allreduce(&fresh,&fresh_all,1,MPI_INT,MPI_MAX,world);
  if (!fresh_all) return;

  // every atom's unwrapped position, by tag (once per setup with new bonds)
  const int nlocal = atom->nlocal;
  int nprocs;
  MPI_Comm_size(world,&nprocs);
  double *mine = new double[4*(nlocal > 0 ? nlocal : 1)];
  for (int i = 0; i < nlocal; i++) {
    mine[4*i] = atom->tag[i];
    domain->unmap(atom->x[i],atom->image[i],&mine[4*i+1]);
  }
  int count = 4*nlocal;
  int *counts = new int[nprocs], *displs = new int[nprocs];
  MPI_Allgather(&count,1,MPI_INT,counts,1,MPI_INT,world);
  int total = 0;
  for (int p = 0; p < nprocs; p++) { displs[p] = total; total += counts[p]; }
  double *all = new double[total > 0 ? total : 1];
  MPI_Allgatherv(mine,count,MPI_DOUBLE,all,counts,displs,MPI_DOUBLE,world);
  int maxtag = 0;
  for (int k = 0; k < total; k += 4) if ((int) all[k] > maxtag) maxtag = (int) all[k];
  int *where = new int[maxtag + 1];
  for (int t = 0; t <= maxtag; t++) where[t] = -1;
  for (int k = 0; k < total; k += 4) where[(int) all[k]] = k;

  double **x = atom->x;
  const double *prd = domain->prd;
  const int periodic[3] = {domain->xperiodic, domain->yperiodic, domain->zperiodic};
  int nwrong = 0;
  double first[5] = {0.0, 0.0, 0.0, 0.0, 0.0};   // tags, axis, nearest, unwrapped
  for (int n = 0; n < nlist; n++) {
    const LocalBond &b = list[n];
    const double *h = fix_history->row_ptr(b.row);
    // used already, or made in the run by nearest image (fix bond/create/musen)
    if (BPM::history_initialised(h) || h[base_column(BASE_PARTNER)] != 0.0) continue;
    const int ti = atom->tag[b.i], tj = atom->tag[b.j];
    if (ti > maxtag || tj > maxtag || where[ti] < 0 || where[tj] < 0) continue;
    for (int a = 0; a < 3; a++) {
      if (!periodic[a]) continue;
      const double nearest = x[b.i][a] - x[b.j][a];
      const double unwrapped = all[where[ti]+1+a] - all[where[tj]+1+a];
      if (fabs(nearest - unwrapped) <= 1e-9*prd[a]) continue;
      if (nwrong++ == 0) {
        first[0] = ti; first[1] = tj; first[2] = a;
        first[3] = nearest; first[4] = unwrapped;
      }
      break;
    }
  }
  delete [] where; delete [] all; delete [] counts; delete [] displs; delete [] mine;

  int nwrong_all = 0;
  MPI_Allreduce(&nwrong,&nwrong_all,1,MPI_INT,MPI_SUM,world);
  if (nwrong_all == 0) return;
  int me = comm->me, from = nwrong ? me : nprocs, from_all;
  MPI_Allreduce(&from,&from_all,1,MPI_INT,MPI_MIN,world);
  MPI_Bcast(first,5,MPI_DOUBLE,from_all,world);
  if (me != 0) return;
  const int a = (int) first[2];
  char msg[512];
  snprintf(msg,sizeof(msg),"Bond style %s: %d bond(s) read in join the nearest image of "
           "their partner, not the one the atoms' image flags give (e.g. bond %d-%d: %g "
           "along %c by the nearest image, %g by x + image*L, box length %g): they use the "
           "nearest image, as stock bond styles do; if a bond is meant otherwise, enlarge "
           "the box",law().name,nwrong_all,(int) first[0],(int) first[1],first[3],"xyz"[a],
           first[4],prd[a]);
  error->warning(FLERR,msg);
}

// the largest centre distance along periodic dimension dim a bond may have
double BondBPM::image_reach(int dim) const
{
  return 0.5*(1.0 - IMAGE_MARGIN)*domain->prd[dim];
}

// the box may change between force calls (fix deform, a barostat)
void BondBPM::set_image_reach()
{
  const int periodic[3] = {domain->xperiodic, domain->yperiodic, domain->zperiodic};
  nreach = 0;
  for (int a = 0; a < 3; a++)
    if (periodic[a]) {
      reach_dim[nreach] = a;
      reach_limit[nreach++] = image_reach(a);
    }
}

void BondBPM::image_reach_error(const LocalBond &b, int dim, double value)
{
  bpm_error_one(lmp,FLERR,"Bond style %s: bond %d-%d (type %d) has stretched to a "
                "centre distance of %.9g along %c at step " BIGINT_FORMAT ", within %g %% "
                "of half the periodic box length %g (limit %.9g): nearer to L/2 the "
                "nearest image of its partner flips and its force with it; enlarge the "
                "box along %c",law().name,atom->tag[b.i],atom->tag[b.j],b.type,
                std::fabs(value),"xyz"[dim],update->ntimestep,100.0*IMAGE_MARGIN,
                domain->prd[dim],image_reach(dim),"xyz"[dim]);
  std::abort();   // bpm_error_one does not return
}

/* ----------------------------------------------------------------------
   critical time step of velocity Verlet for the stiffest bond mode:
   dt_crit = 2/omega_max, with (m_red = m_i m_j/(m_i+m_j), I = 2/5 m r^2)
     axial           omega^2 = k_n/m_red,                       k_n = E A/L0
     shear-bending   omega^2 = k_t (1/m_red + d^2/4 (1/I_i+1/I_j)), k_t = G A/L0
     bending         omega^2 = k_b (1/I_i + 1/I_j),             k_b = E I/L0
     torsion         omega^2 = k_tor (1/I_i + 1/I_j),           k_tor = G J/L0
------------------------------------------------------------------------- */

namespace {

const char *const BOND_MODE_NAMES[4] = {"axial", "shear-bending", "bending", "torsion"};

struct BondModes { double omega2[4]; };

BondModes bond_mode_frequencies(double E, double G, const BPM::BondSection &s, double L0,
                                double center, double mi, double mj, double ri, double rj)
{
  const double m_red = mi*mj/(mi + mj);
  const double Ii = BPM::SPHERE_INERTIA*mi*ri*ri, Ij = BPM::SPHERE_INERTIA*mj*rj*rj;
  const double inv_I = 1.0/Ii + 1.0/Ij;
  BondModes m;
  m.omega2[0] = E*s.A/L0/m_red;
  m.omega2[1] = G*s.A/L0*(1.0/m_red + 0.25*center*center*inv_I);
  m.omega2[2] = E*s.I/L0*inv_I;
  m.omega2[3] = G*s.J/L0*inv_I;
  return m;
}

}

void BondBPM::check_time_step()
{
  double *radius = atom->radius, *rmass = atom->rmass;
  double **x = atom->x;
  struct { double value; int rank; } worst = {1e300, comm->me}, worst_all;
  int info[3] = {0, 0, 0};   // mode, tags of the bond
  for (int n = 0; n < nlist; n++) {
    const LocalBond &b = list[n];
    const double *h = fix_history->row_ptr(b.row);
    if (BPM::history_broken(h)) continue;
    const double ri = radius[b.i], rj = radius[b.j];
    const BPM::BondSection s = BPM::bond_section(bond_diameter(b.type),ri,rj);
    const double d[3] = {x[b.i][0]-x[b.j][0], x[b.i][1]-x[b.j][1], x[b.i][2]-x[b.j][2]};
    const double center = sqrt(d[0]*d[0] + d[1]*d[1] + d[2]*d[2]);
    const double L0 = BPM::history_initialised(h) ? h[BPM::H_L0] :
      BPM::bond_length(options.length_mode,center,ri,rj,s.R);
    if (!(L0 > 0.0)) continue;          // init_bond names it
    double E, G;
    type_moduli(b.type,E,G);
    const BondModes m = bond_mode_frequencies(E,G,s,L0,center,rmass[b.i],rmass[b.j],ri,rj);
    for (int k = 0; k < 4; k++) {
      const double dt_crit = 2.0/sqrt(m.omega2[k]);
      if (dt_crit < worst.value) {
        worst.value = dt_crit;
        info[0] = k; info[1] = atom->tag[b.i]; info[2] = atom->tag[b.j];
      }
    }
  }
  MPI_Allreduce(&worst,&worst_all,1,MPI_DOUBLE_INT,MPI_MINLOC,world);
  if (!(worst_all.value < 1e300)) return;
  MPI_Bcast(info,3,MPI_INT,worst_all.rank,world);
  const double dt = update->dt, dt_crit = worst_all.value;
  if (dt > dt_crit)
    bpm_error_all(lmp,FLERR,"Bond style %s: time step %g is above the critical step "
                  "%g of the stiffest bond mode (%s, bond %d-%d; dt_crit = 2/omega of "
                  "velocity Verlet): the run would be unstable; use timestep %g "
                  "(0.2 dt_crit) or less",law().name,dt,dt_crit,BOND_MODE_NAMES[info[0]],
                  info[1],info[2],0.2*dt_crit);
  if (dt > 0.5*dt_crit && comm->me == 0) {
    char msg[512];
    snprintf(msg,sizeof(msg),"Bond style %s: time step %g is %.2f of the critical step "
             "%g of the stiffest bond mode (%s, bond %d-%d): close to unstable; "
             "timestep %g (0.2 dt_crit) is safe",law().name,dt,dt/dt_crit,dt_crit,
             BOND_MODE_NAMES[info[0]],info[1],info[2],0.2*dt_crit);
    error->warning(FLERR,msg);
  }
}

void BondBPM::nonfinite_bond_error(const LocalBond &b, const double *F, const double *Ti,
                                   const double *Tj, double e)
{
  (void) Tj; (void) e;
  bpm_error_one(lmp,FLERR,"Bond style %s: bond %d-%d (type %d) carries a non-finite load "
                "at step " BIGINT_FORMAT " (force %g %g %g, torque %g %g %g on one of its "
                "atoms): the run is unstable (time step above the bonds' critical "
                "step?) or the input is invalid",law().name,atom->tag[b.i],atom->tag[b.j],
                b.type,update->ntimestep,F[0],F[1],F[2],Ti[0],Ti[1],Ti[2]);
}

/* ----------------------------------------------------------------------
   write_data (all ranks, before the file is written): a data file has no
   bond history, so broken bonds leave the topology now (never written as
   intact) and used bonds that carry load get a warning
------------------------------------------------------------------------- */

void BondBPM::prepare_write_data()
{
  if (!fix_history) return;
  fix_history->remove_lost_bonds();
  fix_history->remove_broken_bonds();
  list_ncalls = -1;
  const int n = local_bond_count();
  const int CHUNK = 256;
  BondReport r[CHUNK];
  double loaded = 0.0, loaded_all = 0.0;
  for (int first = 0; first < n; first += CHUNK) {
    const int m = n - first < CHUNK ? n - first : CHUNK;
    report_bonds(list + first,m,r);
    for (int k = 0; k < m; k++)
      if (!r[k].broken && r[k].energy > 0.0) loaded += 1.0;
  }
  MPI_Allreduce(&loaded,&loaded_all,1,MPI_DOUBLE,MPI_SUM,world);
  if (loaded_all > 0.0 && comm->me == 0) {
    char msg[512];
    snprintf(msg,sizeof(msg),"Bond style %s: write_data: %.0f bonds carry load, but a "
             "data file holds no bond history (rest length, stored shear force and "
             "moments): read back, every bond restarts stress-free at the written "
             "positions; use write_restart to keep the history",law().name,loaded_all);
    error->warning(FLERR,msg);
  }
}
