/* ----------------------------------------------------------------------
   liggghts-bpm: fix bend/roller (see fix_bend_roller.h and
   doc/fix_bend_roller.txt for the contact law)
------------------------------------------------------------------------- */

#include "fix_bend_roller.h"
#include "atom.h"
#include "bpm_error.h"
#include "bpm_roller_contact.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix_property_global.h"
#include "input.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"
#include "update.h"
#include "variable.h"
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
const char *const DIM_NAME[3] = {"x","y","z"};
const int RESTART_GLOBAL_SIZE = 6;
}

/* ---------------------------------------------------------------------- */

double FixBendRoller::read_value(int narg, char **arg, int iarg,
                                 const char *keyword, int k, int need)
{
  if (iarg + need >= narg) {
    bpm_error_all(lmp,FLERR,"Fix bend/roller: keyword '%s' needs %d value%s",
             keyword,need,need == 1 ? "" : "s");
  }
  const char *s = arg[iarg + k];
  char *end = NULL;
  const double v = strtod(s,&end);
  if (end == s || *end != '\0' || !std::isfinite(v)) {
    bpm_error_all(lmp,FLERR,"Fix bend/roller: keyword '%s' expects a number, "
             "got '%s'",keyword,s);
  }
  return v;
}

FixBendRoller::FixBendRoller(LAMMPS *lmp, int narg, char **arg) :
  Fix(lmp, narg, arg), axis(1), radius(0.0), vel_varying(false), E_r(200.0e9), nu_r(0.3),
  E_p_kw(-1.0), nu_p_kw(-2.0), mu(0.0), beta(0.0), E_p(NULL), nu_p(NULL),
  ntypes_alloc(0), last_move_step(0), last_increment_step(-1), force_flag(0),
  shear(NULL), nmax(0), candidates(NULL), ncandidates(0), maxcandidates(0),
  candidates_valid(false), candidates_ncalls(-1), candidates_nlocal(-1)
{
  candidates_p[0] = candidates_p[1] = 0.0;
  for (int k = 0; k < 3; k++) {
    vstr[k] = NULL;
    vvar[k] = -1;
  }
  const char *usage = "fix ID group bend/roller axis x|y|z C1 V1 C2 V2 radius R "
    "[velocity VX VY VZ (numbers or v_name)] [youngs E poisson NU] [particle_youngs E particle_poisson NU] "
    "[friction MU] [damping BETA]";

  if (!atom->radius_flag)
    error->all(FLERR,"Fix bend/roller requires an atom style with a per-atom "
               "radius (atom_style sphere or hybrid sphere ...)");

  // fixed part: axis A  C1 V1  C2 V2  radius R
  if (narg < 11 || strcmp(arg[3],"axis") != 0) {
    bpm_error_all(lmp,FLERR,"Fix bend/roller: missing values; syntax: %s",usage);
  }
  if (strcmp(arg[4],"x") == 0) axis = 0;
  else if (strcmp(arg[4],"y") == 0) axis = 1;
  else if (strcmp(arg[4],"z") == 0) axis = 2;
  else {
    bpm_error_all(lmp,FLERR,"Fix bend/roller: 'axis' must be x, y or z, got '%s'",arg[4]);
  }
  perp[0] = axis == 0 ? 1 : 0;
  perp[1] = axis == 2 ? 1 : 2;
  for (int k = 0; k < 2; k++) {
    const char *name = arg[5 + 2*k];
    if (strcmp(name,DIM_NAME[perp[k]]) != 0) {
      bpm_error_all(lmp,FLERR,"Fix bend/roller: for axis %s the roller position "
               "is given as '%s %s0 %s %s0', expected '%s' but got '%s'",
               DIM_NAME[axis],DIM_NAME[perp[0]],DIM_NAME[perp[0]],
               DIM_NAME[perp[1]],DIM_NAME[perp[1]],DIM_NAME[perp[k]],name);
    }
    c0[k] = read_value(narg,arg,5 + 2*k,name,1,1);
  }
  if (strcmp(arg[9],"radius") != 0) {
    bpm_error_all(lmp,FLERR,"Fix bend/roller: expected 'radius R' after the "
             "roller position, got '%s'",arg[9]);
  }
  radius = read_value(narg,arg,9,"radius",1,1);
  if (radius <= 0.0) error->all(FLERR,"Fix bend/roller: radius must be > 0");

  vel[0] = vel[1] = vel[2] = 0.0;
  bool have_youngs = false, have_poisson = false;
  bool have_pyoungs = false, have_ppoisson = false;
  int iarg = 11;
  while (iarg < narg) {
    const char *kw = arg[iarg];
    if (strcmp(kw,"velocity") == 0) {
      if (iarg + 3 >= narg)
        bpm_error_all(lmp,FLERR,"Fix bend/roller: keyword 'velocity' needs 3 values");
      for (int k = 0; k < 3; k++) {
        const char *s = arg[iarg + 1 + k];
        if (strncmp(s,"v_",2) == 0 && s[2] != '\0') {   // an equal-style variable, evaluated every step
          delete [] vstr[k];
          vstr[k] = new char[strlen(s + 2) + 1];
          strcpy(vstr[k],s + 2);
          vel[k] = 0.0;
          vel_varying = true;
        } else {
          vel[k] = read_value(narg,arg,iarg,kw,k + 1,3);
        }
      }
      iarg += 4;
    } else if (strcmp(kw,"youngs") == 0) {
      E_r = read_value(narg,arg,iarg,kw,1,1);
      have_youngs = true;
      iarg += 2;
    } else if (strcmp(kw,"poisson") == 0) {
      nu_r = read_value(narg,arg,iarg,kw,1,1);
      have_poisson = true;
      iarg += 2;
    } else if (strcmp(kw,"particle_youngs") == 0) {
      E_p_kw = read_value(narg,arg,iarg,kw,1,1);
      have_pyoungs = true;
      iarg += 2;
    } else if (strcmp(kw,"particle_poisson") == 0) {
      nu_p_kw = read_value(narg,arg,iarg,kw,1,1);
      have_ppoisson = true;
      iarg += 2;
    } else if (strcmp(kw,"friction") == 0) {
      mu = read_value(narg,arg,iarg,kw,1,1);
      iarg += 2;
    } else if (strcmp(kw,"damping") == 0) {
      beta = read_value(narg,arg,iarg,kw,1,1);
      iarg += 2;
    } else {
      bpm_error_all(lmp,FLERR,"Fix bend/roller: unknown keyword '%s'; syntax: %s",
               kw,usage);
    }
  }
  if (have_youngs != have_poisson)
    error->all(FLERR,"Fix bend/roller: 'youngs' and 'poisson' must be given together");
  if (have_pyoungs != have_ppoisson)
    error->all(FLERR,"Fix bend/roller: 'particle_youngs' and 'particle_poisson' "
               "must be given together");
  if (E_r <= 0.0) error->all(FLERR,"Fix bend/roller: youngs E must be > 0");
  if (!(nu_r > -1.0 && nu_r < 0.5))
    error->all(FLERR,"Fix bend/roller: poisson NU must lie in (-1, 0.5)");
  if (have_pyoungs && E_p_kw <= 0.0)
    error->all(FLERR,"Fix bend/roller: particle_youngs E must be > 0");
  if (have_ppoisson && !(nu_p_kw > -1.0 && nu_p_kw < 0.5))
    error->all(FLERR,"Fix bend/roller: particle_poisson NU must lie in (-1, 0.5)");
  if (mu < 0.0) error->all(FLERR,"Fix bend/roller: friction MU must be >= 0");
  if (beta < 0.0) error->all(FLERR,"Fix bend/roller: damping BETA must be >= 0");
  if (mu > 0.0 && (!atom->omega_flag || !atom->torque_flag))
    error->all(FLERR,"Fix bend/roller: friction requires an atom style with "
               "omega and torque (atom_style sphere)");
  if (beta > 0.0 && !atom->rmass_flag && !atom->mass)
    error->all(FLERR,"Fix bend/roller: damping requires per-atom or per-type masses");

  disp[0] = disp[1] = disp[2] = 0.0;
  last_move_step = update->ntimestep;
  for (int k = 0; k < 3; k++) force_local[k] = force_all[k] = 0.0;

  vector_flag = 1;
  size_vector = 6;
  global_freq = 1;
  extvector = -1;
  extlist = new int[6];
  extlist[0] = extlist[1] = extlist[2] = 1;   // total force: extensive
  extlist[3] = extlist[4] = extlist[5] = 0;   // displacement: intensive
  restart_global = 1;
  restart_peratom = 1;
  dynamic_group_allow = 1;

  grow_arrays(atom->nmax);
  atom->add_callback(0);
  atom->add_callback(1);
}

FixBendRoller::~FixBendRoller()
{
  atom->delete_callback(id,0);
  atom->delete_callback(id,1);
  memory->destroy(shear);
  memory->destroy(candidates);
  delete [] E_p;
  delete [] nu_p;
  delete [] extlist;
  extlist = NULL;
  for (int k = 0; k < 3; k++) delete [] vstr[k];
}

int FixBendRoller::setmask()
{
  int mask = 0;
  mask |= POST_FORCE;
  return mask;
}

/* ----------------------------------------------------------------------
   particle elastic constants per atom type: fix property/global
   youngsModulus / poissonsRatio peratomtype if defined, else the keywords
------------------------------------------------------------------------- */

void FixBendRoller::init()
{
  char str[512];
  for (int k = 0; k < 3; k++) {
    if (!vstr[k]) continue;
    vvar[k] = input->variable->find(vstr[k]);
    if (vvar[k] < 0) {
      bpm_error_all(lmp,FLERR,"Fix bend/roller: variable '%s' of the velocity does not exist",
                    vstr[k]);
    }
    if (!input->variable->equalstyle(vvar[k])) {
      bpm_error_all(lmp,FLERR,"Fix bend/roller: variable '%s' of the velocity must be an "
                    "equal-style variable",vstr[k]);
    }
  }
  const int ntypes = atom->ntypes;
  delete [] E_p;
  delete [] nu_p;
  E_p = new double[ntypes + 1];
  nu_p = new double[ntypes + 1];
  ntypes_alloc = ntypes;

  const char *names[2] = {"youngsModulus","poissonsRatio"};
  double *dest[2] = {E_p,nu_p};
  const double kw[2] = {E_p_kw,nu_p_kw};
  const bool have_kw[2] = {E_p_kw > 0.0,nu_p_kw > -1.5};
  for (int q = 0; q < 2; q++) {
    Fix *fp = modify->find_fix_property(names[q],"property/global","peratomtype",
                                        0,0,style,false);
    if (fp) {
      // exists: it must hold one value per atom type (LIGGGHTS's own error)
      FixPropertyGlobal *fpg = static_cast<FixPropertyGlobal *>(
        modify->find_fix_property(names[q],"property/global","peratomtype",
                                  ntypes,0,style,true));
      for (int t = 1; t <= ntypes; t++) dest[q][t] = fpg->compute_vector(t - 1);
      if (have_kw[q] && comm->me == 0) {
        snprintf(str,sizeof(str),"Fix bend/roller: particle elastic constants "
                 "are taken from fix property/global %s; keyword '%s' ignored",
                 names[q],q == 0 ? "particle_youngs" : "particle_poisson");
        error->warning(FLERR,str);
      }
    } else if (have_kw[q]) {
      for (int t = 1; t <= ntypes; t++) dest[q][t] = kw[q];
    } else {
      error->all(FLERR,"Fix bend/roller: the particles' elastic constants are "
                 "unavailable: define 'fix ID all property/global youngsModulus "
                 "peratomtype ...' and 'poissonsRatio peratomtype ...', or give "
                 "'particle_youngs E particle_poisson NU'");
    }
  }
  for (int t = 1; t <= ntypes; t++) {
    if (!(E_p[t] > 0.0)) {
      bpm_error_all(lmp,FLERR,"Fix bend/roller: particle Young's modulus of "
               "atom type %d must be > 0 (got %g)",t,E_p[t]);
    }
    if (!(nu_p[t] > -1.0 && nu_p[t] < 0.5)) {
      bpm_error_all(lmp,FLERR,"Fix bend/roller: particle Poisson's ratio of "
               "atom type %d must lie in (-1, 0.5) (got %g)",t,nu_p[t]);
    }
  }
}

/* ---------------------------------------------------------------------- */

void FixBendRoller::setup(int /*vflag*/)
{
  candidates_valid = false;   // commands between runs may have moved or removed atoms
  apply(false);
}

void FixBendRoller::post_force(int /*vflag*/)
{
  apply(true);
}

/* ----------------------------------------------------------------------
   contact forces. increment = false (setup of a run): neither the roller
   nor the tangential springs advance, so run N + run M == run N+M.
------------------------------------------------------------------------- */

void FixBendRoller::update_velocity()
{
  modify->clearstep_compute();
  for (int k = 0; k < 3; k++) {
    if (!vstr[k]) continue;
    vel[k] = input->variable->compute_equal(vvar[k]);
    if (!std::isfinite(vel[k])) {
      bpm_error_all(lmp,FLERR,"Fix bend/roller: variable '%s' of the velocity is not a finite "
                    "number at step " BIGINT_FORMAT,vstr[k],update->ntimestep);
    }
  }
  modify->addstep_compute(update->ntimestep + 1);
}

void FixBendRoller::apply(bool increment)
{
  const bigint step = update->ntimestep;
  const double dt = update->dt;
  // the roller moves from step n-1 to n with the velocity of step n
  if (vel_varying) update_velocity();
  if (increment && step > last_move_step)
    for (int k = 0; k < 3; k++) disp[k] += vel[k]*dt*(double)(step - last_move_step);
  last_move_step = step;
  const bool do_inc = increment && step > last_increment_step;
  if (increment) last_increment_step = step;

  const double p0 = c0[0] + disp[perp[0]];
  const double p1 = c0[1] + disp[perp[1]];
  BPM::RollerContactLaw law;
  law.roller_radius = radius;
  law.E_r = E_r; law.nu_r = nu_r;
  law.mu = mu; law.beta = beta;

  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  double **omega = atom->omega;
  double **torque = atom->torque;
  double *rad = atom->radius;
  double *rmass = atom->rmass;
  double *mass = atom->mass;
  int *type = atom->type;
  int *mask = atom->mask;
  const int nlocal = atom->nlocal;

  for (int k = 0; k < 3; k++) force_local[k] = 0.0;
  force_flag = 0;
  const bool periodic = domain->xperiodic || domain->yperiodic || domain->zperiodic;

  // one atom: its contact with the roller, or its spring cleared when out of reach
  auto contact = [&](int i) {
    if (!(mask[i] & groupbit)) return;
    double d[3] = {0.0,0.0,0.0};
    d[perp[0]] = x[i][perp[0]] - p0;
    d[perp[1]] = x[i][perp[1]] - p1;
    if (periodic) domain->minimum_image(d);
    d[axis] = 0.0;
    // most atoms are far from the roller: reject them by the squared
    // distance, and clear a tangential spring only where one is left
    const double dist2 = d[0]*d[0] + d[1]*d[1] + d[2]*d[2];
    const double reach = rad[i] + radius;
    if (dist2 >= reach*reach) {
      double *s = shear[i];
      if (s[0] != 0.0 || s[1] != 0.0 || s[2] != 0.0) s[0] = s[1] = s[2] = 0.0;
      return;
    }
    const double dist = sqrt(dist2);
    if (dist <= 1.0e-12*radius)
      bpm_error_one(lmp,FLERR,"Fix bend/roller: center of atom %d lies on the "
                    "roller axis (step " BIGINT_FORMAT ")",atom->tag[i],step);
    const int t = type[i];
    const double vrel[3] = {v[i][0] - vel[0],v[i][1] - vel[1],v[i][2] - vel[2]};
    const BPM::RollerContactResult c =
      BPM::roller_contact(law,d,rad[i],E_p[t],nu_p[t],rmass ? rmass[i] : mass[t],vrel,
                          omega ? omega[i] : NULL,dt,do_inc,shear[i]);
    if (!c.touching) return;
    for (int k = 0; k < 3; k++) {
      f[i][k] += c.F[k];
      force_local[k] -= c.F[k];
    }
    if (mu > 0.0) for (int k = 0; k < 3; k++) torque[i][k] += c.T[k];
  };

  if (!candidates_usable()) {
    candidates_valid = false;
    for (int i = 0; i < nlocal; i++) contact(i);
    return;
  }
  // listed again at reneighboring (atom indices may change there) and once
  // the roller has moved skin/4 since the list was made
  if (!candidates_valid || neighbor->ncalls != candidates_ncalls || nlocal != candidates_nlocal) {
    build_candidates(p0,p1);
  } else {
    const double q0 = p0 - candidates_p[0], q1 = p1 - candidates_p[1];
    const double quarter_skin = 0.25*neighbor->skin;
    if (q0*q0 + q1*q1 >= quarter_skin*quarter_skin) build_candidates(p0,p1);
  }
  for (int n = 0; n < ncandidates; n++) contact(candidates[n]);
}

/* ----------------------------------------------------------------------
   the candidate list is exact (a superset of the touching atoms) only where
   reneighboring bounds every atom's displacement from its position at the
   last build by skin/2: a distance check of every atom at every step, without
   delay, lists built more than once, in a box without periodic images
------------------------------------------------------------------------- */

bool FixBendRoller::candidates_usable() const
{
  return !(domain->xperiodic || domain->yperiodic || domain->zperiodic) &&
         neighbor->dist_check && neighbor->every == 1 && neighbor->delay == 0 &&
         !neighbor->build_once && !neighbor->includegroup && neighbor->skin > 0.0;
}

// atoms within R + r + 1.5 skin of the axis, the others with their springs
// cleared, as a scan of all atoms would. Margin: an atom is within skin/2 of
// its position at the last build, now and until the next one, so it moves
// less than skin from where it was listed (listed between two builds); the
// roller moves less than skin/4: skin + skin/4 < 1.5 skin.
void FixBendRoller::build_candidates(double p0, double p1)
{
  double **x = atom->x;
  double *rad = atom->radius;
  int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  const double margin = 1.5*neighbor->skin;
  if (nlocal > maxcandidates) {
    maxcandidates = atom->nmax;
    memory->destroy(candidates);
    memory->create(candidates,maxcandidates,"bend/roller:candidates");
  }
  ncandidates = 0;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double d0 = x[i][perp[0]] - p0, d1 = x[i][perp[1]] - p1;
    const double reach = rad[i] + radius + margin;
    if (d0*d0 + d1*d1 < reach*reach) candidates[ncandidates++] = i;
    else {
      double *s = shear[i];
      s[0] = s[1] = s[2] = 0.0;
    }
  }
  candidates_valid = true;
  candidates_ncalls = neighbor->ncalls;
  candidates_nlocal = nlocal;
  candidates_p[0] = p0;
  candidates_p[1] = p1;
}

/* ----------------------------------------------------------------------
   [0-2] force of the particles on the roller, [3-5] roller displacement
------------------------------------------------------------------------- */

double FixBendRoller::compute_vector(int n)
{
  if (n >= 3) return disp[n - 3];
  if (force_flag == 0) {
    MPI_Allreduce(force_local,force_all,3,MPI_DOUBLE,MPI_SUM,world);
    force_flag = 1;
  }
  return force_all[n];
}

/* ----------------------------------------------------------------------
   per-atom tangential spring: grows, copies, migrates and restarts
------------------------------------------------------------------------- */

void FixBendRoller::grow_arrays(int nmax_new)
{
  memory->grow(shear,nmax_new,3,"bend/roller:shear");
  for (int i = nmax; i < nmax_new; i++) shear[i][0] = shear[i][1] = shear[i][2] = 0.0;
  if (nmax_new > nmax) nmax = nmax_new;
}

void FixBendRoller::copy_arrays(int i, int j, int /*delflag*/)
{
  for (int k = 0; k < 3; k++) shear[j][k] = shear[i][k];
}

void FixBendRoller::set_arrays(int i)
{
  shear[i][0] = shear[i][1] = shear[i][2] = 0.0;
}

int FixBendRoller::pack_exchange(int i, double *buf)
{
  for (int k = 0; k < 3; k++) buf[k] = shear[i][k];
  return 3;
}

int FixBendRoller::unpack_exchange(int nlocal, double *buf)
{
  for (int k = 0; k < 3; k++) shear[nlocal][k] = buf[k];
  return 3;
}

int FixBendRoller::pack_restart(int i, double *buf)
{
  buf[0] = 4;          // LAMMPS convention: first value = size of this block
  for (int k = 0; k < 3; k++) buf[k + 1] = shear[i][k];
  return 4;
}

void FixBendRoller::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int i = 0; i < nth; i++) m += static_cast<int>(extra[nlocal][m]);
  m++;
  for (int k = 0; k < 3; k++) shear[nlocal][k] = extra[nlocal][m + k];
}

int FixBendRoller::size_restart(int /*i*/)
{
  return 4;
}

int FixBendRoller::maxsize_restart()
{
  return 4;
}

/* ----------------------------------------------------------------------
   global state: roller displacement and the steps it and the tangential
   springs correspond to
------------------------------------------------------------------------- */

void FixBendRoller::write_restart(FILE *fp)
{
  if (comm->me != 0) return;
  double list[RESTART_GLOBAL_SIZE] = {
    disp[0],disp[1],disp[2],static_cast<double>(last_move_step),
    static_cast<double>(last_increment_step),static_cast<double>(axis)};
  int size = RESTART_GLOBAL_SIZE*sizeof(double);
  fwrite(&size,sizeof(int),1,fp);
  fwrite(list,sizeof(double),RESTART_GLOBAL_SIZE,fp);
}

void FixBendRoller::restart(char *buf)
{
  double *list = (double *) buf;
  for (int k = 0; k < 3; k++) disp[k] = list[k];
  last_move_step = static_cast<bigint>(list[3]);
  last_increment_step = static_cast<bigint>(list[4]);
  if (static_cast<int>(list[5]) != axis && comm->me == 0)
    error->warning(FLERR,"Fix bend/roller: the restart file's roller had "
                   "another axis; its displacement is kept");
}

double FixBendRoller::memory_usage()
{
  return static_cast<double>(nmax)*3*sizeof(double) + static_cast<double>(maxcandidates)*sizeof(int);
}
