/* ----------------------------------------------------------------------
   liggghts-bpm: BondBPM, the law-neutral base of the plugin's bond styles

   It owns what every bonded-particle law shares: the local bond list,
   force/torque accumulation, the history fix (fix bond/history/bpm, one
   row per bond whose width the law decides), the first use of a bond (L0),
   breakage bookkeeping, the style options (length, rotation, break,
   damping), restart and write_data of the coefficients, and what computes
   and fixes ask of a bond (its reported quantities, its diameter).

   A bond law (bond_musen_elastic.h, bond_musen_viscoelastic.h) supplies a
   BondLaw description (coefficient names and usage, the index of D_b, the
   history width and layout), checks and converts its coefficients, starts
   a history row, and runs its batched kernel through run_batches() /
   report_batches() below, templates that call the kernel once per batch of
   BPM::BATCH_SIZE bonds (no virtual call per bond).
------------------------------------------------------------------------- */

#ifndef LMP_BOND_BPM_H
#define LMP_BOND_BPM_H

#include "bond.h"
#include "bpm_bond_batch.h"
#include "fix_bond_history_bpm.h"
#include "atom.h"
#include "update.h"
#include <cstdio>
#include <cmath>

namespace LAMMPS_NS {

// a bond's quantities as computes report them (total loads of all arms)
struct BondReport {
  double stretch;       // L/L0 (1 for a bond not used yet)
  double normal_force;  // > 0 in tension
  double Ft_abs, Mn_abs, Mt_abs;  // |F_t|, |M_n| (torsion), |M_t| (bending)
  double sigma, tau;    // breakage stresses
  double energy;        // elastic energy stored in the bond
  bool broken;
};

// what a bond law declares about itself
struct BondLaw {
  const char *name;               // style name, e.g. "musen/elastic"
  int ncoeff;                     // bond_coeff values after the type
  const char *coeff_usage;        // "E_b nu_b sigma_n sigma_t D_b"
  int diameter_coeff;             // index of D_b among the coefficients
  int history_width;              // doubles per bond in fix bond/history/bpm
  int history_broken;             // column of the broken flag (column 0 is L0, > 0 once used)
  const char *history_layout;     // names of the row's columns (documentation, errors)
};

class BondBPM : public Bond {
 public:
  enum { MAXCOEFF = 16 };

  BondBPM(class LAMMPS *);
  virtual ~BondBPM();
  virtual void compute(int, int);
  virtual void settings(int, char **);
  virtual void coeff(int, char **);
  virtual void init_style();
  virtual double equilibrium_distance(int);
  virtual void write_restart(FILE *);
  virtual void read_restart(FILE *);
  virtual void write_data(FILE *);
  virtual double single(int, double, int, int, double &);
  virtual double memory_usage();

  // one local bond: owner i (local), partner j (local or ghost), slot m of i,
  // its row in the history pool
  // damp: the bond's damping coefficients once a batch computed them
  // (damp_known), kept until the list is rebuilt or the run re-initialised
  struct LocalBond { int i, j, slot, type, row, damp_known; double damp[4]; };

  // ---- what computes and fixes ask of a bond style
  virtual const BondLaw &law() const = 0;
  int local_bond_count();
  const LocalBond *local_bonds();
  // quantities of n local bonds from the history as it is (no increment)
  virtual void report_bonds(const LocalBond *bonds, int n, BondReport *out) = 0;
  // local intact and broken bonds of the list, their elastic energy
  void count_bonds(double &intact, double &broken, double &energy);
  // broken bonds already removed from the topology (all ranks)
  bigint broken_bonds_removed() const;
  // bonds removed because their partner atom no longer exists (all ranks)
  bigint lost_bonds() const;
  // bond diameter D_b of a type; set it (re-checked), copying the other
  // coefficients from type `from` when it differs
  double bond_diameter(int type) const;
  void set_bond_diameter(int type, double D, int from);
  // a bond slot got a new bond: its L0 is taken at its first use
  void reset_bond_history(int i, int m);
  // the caller changed the bond topology: rebuild the local list
  void topology_changed() { list_ncalls = -1; }
  // instantaneous Young's and shear moduli of a type (time-step check)
  virtual void type_moduli(int type, double &E, double &G) const = 0;
  // columns the base appends to the law's history row
  enum { BASE_PARTNER = 0,    // tag of the partner atom (0: row not used yet)
         BASE_CENTER0 = 1,    // centre distance at first use (rest length's source)
         BASE_COLUMNS = 2 };
  int base_column(int k) const { return law().history_width + k; }
  int row_width() const { return law().history_width + BASE_COLUMNS; }
  // write_data: broken bonds leave the topology, a warning for bonds whose
  // history a data file cannot hold (all ranks)
  void prepare_write_data();

 protected:
  // ---- what a bond law supplies
  // error->all naming the problem if the coefficients of one type are invalid
  virtual void check_coeff(const double *c) = 0;
  // the law's per-type constants from its coefficients
  virtual void set_type(int type, const double *c) = 0;
  // start a history row at bond vector d = x_i - x_j; returns L0
  virtual double init_row(double *h, const double *d, double ri, double rj, int type) = 0;
  // every bond of the list through the law's kernel
  virtual void compute_bonds(bool increment, unsigned want) = 0;

  // ---- shared by the laws
  BPM::BondOptions options;
  double (*coeffs)[MAXCOEFF];   // [ntypes+1] the bond_coeff values
  class FixBondHistoryBPM *fix_history;
  LocalBond *list;
  int nlist, maxlist;
  bigint list_ncalls, list_layout;
  bool rest_lengths_stale;      // a D_b changed since the rows' L0 were taken

  // a bond's centre distance along a periodic dimension must stay below
  // (1 - IMAGE_MARGIN) L/2: nearer to L/2 its nearest image is ambiguous
  static constexpr double IMAGE_MARGIN = 0.01;
  double image_reach(int dim) const;
  // the periodic dimensions and their reach in this force call (bond loop)
  int nreach, reach_dim[3];
  double reach_limit[3];
  void set_image_reach();
  // the error of a bond past its reach (never returns)
  __attribute__((noreturn, cold))
  void image_reach_error(const LocalBond &b, int dim, double value);

  // checks at the setup of every run (all ranks): radii, periodic images,
  // the time step, a timestep reset
  void setup_checks();
  void check_radii();
  void check_periodic_images();
  void check_time_step();
  void update_rest_lengths();
  void check_finite_loads();
  void nonfinite_bond_error(const LocalBond &b, const double *F, const double *Ti,
                            const double *Tj, double energy);

  bool list_stale() const;
  void build_local_list();
  void allocate();
  void find_or_create_history_fix();
  void init_bond(const LocalBond &, double *hist);   // L0 at first use, checked
  struct AtomArrays {
    const double *x, *v, *omega, *rmass, *radius;
    double *f, *torque;
  };
  AtomArrays atom_arrays() const;
  void accumulate(const LocalBond &b, const double *F, const double *Ti,
                  const double *Tj, double energy_bond, const double *d, const AtomArrays &at);
  bool find_bond(int i, int j, LocalBond &b);

  template <class Batch>
  void load_lane(Batch &batch, int k, const LocalBond &b, const AtomArrays &at);
  template <class Batch, class Type,
            void (*KERNEL)(Batch &, const BPM::BondOptions &, double, unsigned, bool)>
  void run_batches(const Type *types, bool increment, unsigned want);
  template <class Batch, class Type,
            void (*KERNEL)(Batch &, const BPM::BondOptions &, double, unsigned, bool),
            bool REACH>
  void run_batches_loop(const Type *types, bool increment, unsigned want);
  template <class Batch, class Type,
            void (*KERNEL)(Batch &, const BPM::BondOptions &, double, unsigned, bool),
            bool REACH>
  void flush(Batch &batch, int &nb, const int *which, bool increment, unsigned want,
             const AtomArrays &at, double *pool, int width);
  template <class Batch, class Type,
            void (*KERNEL)(Batch &, const BPM::BondOptions &, double, unsigned, bool)>
  void report_batches(const Type *types, const LocalBond *bonds, int n, BondReport *out);
};

/* ----------------------------------------------------------------------
   the batched bond loop of every law (templates: one kernel call per batch)
------------------------------------------------------------------------- */

// the atoms' arrays a bond loop reads and adds to ([nmax][3] arrays as flat
// pointers), taken once per loop: loads through this->atom inside the loop
// cannot be hoisted by the compiler past the stores into f and torque
inline BondBPM::AtomArrays BondBPM::atom_arrays() const
{
  AtomArrays a;
  a.x = atom->x[0]; a.v = atom->v[0]; a.omega = atom->omega[0];
  a.rmass = atom->rmass; a.radius = atom->radius;
  a.f = atom->f[0]; a.torque = atom->torque[0];
  return a;
}

// forces of one bond onto its atoms, energy and virial tallies
inline void BondBPM::accumulate(const LocalBond &b, const double *F, const double *Ti,
                                const double *Tj, double energy_bond, const double *d,
                                const AtomArrays &at)
{
  double *fi = at.f + 3*b.i, *fj = at.f + 3*b.j;
  double *ti = at.torque + 3*b.i, *tj = at.torque + 3*b.j;
  fi[0] += F[0]; fi[1] += F[1]; fi[2] += F[2];
  fj[0] -= F[0]; fj[1] -= F[1]; fj[2] -= F[2];
  ti[0] += Ti[0]; ti[1] += Ti[1]; ti[2] += Ti[2];
  tj[0] += Tj[0]; tj[1] += Tj[1]; tj[2] += Tj[2];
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

// bond b's kinematics, type and history into lane k
template <class Batch>
inline void BondBPM::load_lane(Batch &batch, int k, const LocalBond &b, const AtomArrays &at)
{
  const double *xi = at.x + 3*b.i, *xj = at.x + 3*b.j;
  const double *vi = at.v + 3*b.i, *vj = at.v + 3*b.j;
  const double *wi = at.omega + 3*b.i, *wj = at.omega + 3*b.j;
  for (int a = 0; a < 3; a++) {
    batch.d[a][k] = xi[a] - xj[a];
    batch.dv[a][k] = vi[a] - vj[a];
    batch.wi[a][k] = wi[a];
    batch.wj[a][k] = wj[a];
  }
  if (options.damping > 0.0) {
    batch.mi[k] = at.rmass[b.i]; batch.mj[k] = at.rmass[b.j];
    batch.c_n[k] = b.damp[0]; batch.c_t[k] = b.damp[1];
    batch.c_b[k] = b.damp[2]; batch.c_r[k] = b.damp[3];
    batch.damp_known = (k == 0 || batch.damp_known) && b.damp_known;
  }
}

template <class Batch, class Type,
          void (*KERNEL)(Batch &, const BPM::BondOptions &, double, unsigned, bool),
          bool REACH>
inline __attribute__((always_inline)) void BondBPM::flush(Batch &batch, int &nb, const int *which,
                                                          bool increment, unsigned want,
                                                          const AtomArrays &at, double *pool,
                                                          int width)
{
  if (nb == 0) return;
  batch.n = nb;
  KERNEL(batch,options,update->dt,want,increment);
  if (REACH) {          // periodic box: no bond past its reach (lanes padded by the kernel)
    int out = 0;
    for (int p = 0; p < nreach; p++) {
      const double *d = batch.d[reach_dim[p]], limit = reach_limit[p];
      for (int k = 0; k < BPM::BATCH_SIZE; k++) out |= std::fabs(d[k]) > limit;
    }
    if (out)
      for (int p = 0; p < nreach; p++)
        for (int k = 0; k < nb; k++)
          if (std::fabs(batch.d[reach_dim[p]][k]) > reach_limit[p])
            image_reach_error(list[which[k]],reach_dim[p],batch.d[reach_dim[p]][k]);
  }
  if (options.damping > 0.0 && !batch.damp_known)    // keep what the kernel computed
    for (int k = 0; k < nb; k++) {
      LocalBond &b = list[which[k]];
      b.damp[0] = batch.c_n[k]; b.damp[1] = batch.c_t[k];
      b.damp[2] = batch.c_b[k]; b.damp[3] = batch.c_r[k];
      b.damp_known = 1;
    }
  for (int k = 0; k < nb; k++) {
    const LocalBond &b = list[which[k]];
    if (increment) batch.store(k,pool + (bigint) b.row*width);
    if (batch.broke[k]) continue;
    const double F[3] = {batch.F[0][k],batch.F[1][k],batch.F[2][k]};
    const double Ti[3] = {batch.Ti[0][k],batch.Ti[1][k],batch.Ti[2][k]};
    const double Tj[3] = {batch.Tj[0][k],batch.Tj[1][k],batch.Tj[2][k]};
    const double d[3] = {batch.d[0][k],batch.d[1][k],batch.d[2][k]};
    const double e = (want & BPM::WANT_ENERGY) ? batch.energy[k] : 0.0;
    accumulate(b,F,Ti,Tj,e,d,at);
  }
  nb = 0;
}

// every live bond of the list; a bond used for the first time takes L0 and
// is evaluated without increment (in a batch of its own)
template <class Batch, class Type,
          void (*KERNEL)(Batch &, const BPM::BondOptions &, double, unsigned, bool)>
void BondBPM::run_batches(const Type *types, bool increment, unsigned want)
{
  // a box without periodic dimensions runs the loop without the reach check
  if (nreach) run_batches_loop<Batch,Type,KERNEL,true>(types,increment,want);
  else run_batches_loop<Batch,Type,KERNEL,false>(types,increment,want);
}

template <class Batch, class Type,
          void (*KERNEL)(Batch &, const BPM::BondOptions &, double, unsigned, bool),
          bool REACH>
void BondBPM::run_batches_loop(const Type *types, bool increment, unsigned want)
{
  static const int PREFETCH_AHEAD = 8;   // bonds ahead whose history rows are prefetched
  const int width = fix_history->width, broken_column = fix_history->broken_column;
  double *const pool = fix_history->row_ptr(0);
  const AtomArrays at = atom_arrays();
  const LocalBond *const bonds = list;
  const int nbonds = nlist;
  Batch batch, fresh;
  int which[BPM::BATCH_SIZE], which_fresh[BPM::BATCH_SIZE];
  int nb = 0, nf = 0;
  for (int n = 0; n < nbonds; n++) {
    const LocalBond &b = bonds[n];
    double *hist = pool + (bigint) b.row*width;
    if (n + PREFETCH_AHEAD < nbonds) {      // rows stream in order: fetch ahead
      const double *ahead = pool + (bigint) bonds[n + PREFETCH_AHEAD].row*width;
      __builtin_prefetch(ahead, 1);
      __builtin_prefetch(ahead + width - 1, 1);
    }
    if (hist[broken_column] != 0.0) continue;
    if (!(hist[0] > 0.0)) {                 // L0 not taken yet
      init_bond(b,hist);
      if (increment) {
        load_lane(fresh,nf,b,at);
        fresh.load(nf,types[b.type],at.radius[b.i],at.radius[b.j],hist);
        which_fresh[nf++] = n;
        if (nf == BPM::BATCH_SIZE)
          flush<Batch,Type,KERNEL,REACH>(fresh,nf,which_fresh,false,want,at,pool,width);
        continue;
      }
    }
    load_lane(batch,nb,b,at);
    batch.load(nb,types[b.type],at.radius[b.i],at.radius[b.j],hist);
    which[nb++] = n;
    if (nb == BPM::BATCH_SIZE)
      flush<Batch,Type,KERNEL,REACH>(batch,nb,which,increment,want,at,pool,width);
  }
  flush<Batch,Type,KERNEL,REACH>(batch,nb,which,increment,want,at,pool,width);
  flush<Batch,Type,KERNEL,REACH>(fresh,nf,which_fresh,false,want,at,pool,width);
}

// reported quantities of n bonds (computes, single()): the kernel without
// increment, history unchanged
template <class Batch, class Type,
          void (*KERNEL)(Batch &, const BPM::BondOptions &, double, unsigned, bool)>
void BondBPM::report_batches(const Type *types, const LocalBond *bonds, int n,
                             BondReport *out)
{
  const AtomArrays at = atom_arrays();
  Batch batch;
  int which[BPM::BATCH_SIZE];
  int nb = 0;
  for (int m = 0; m <= n; m++) {
    if (m < n) {
      const LocalBond &b = bonds[m];
      const double *hist = fix_history->row_ptr(b.row);
      BondReport &r = out[m];
      r.broken = fix_history->broken(hist);
      if (r.broken || !(hist[0] > 0.0)) {
        r.stretch = 1.0;
        r.normal_force = r.Ft_abs = r.Mn_abs = r.Mt_abs = 0.0;
        r.sigma = r.tau = r.energy = 0.0;
        continue;
      }
      load_lane(batch,nb,b,at);
      batch.load(nb,types[b.type],at.radius[b.i],at.radius[b.j],hist);
      which[nb++] = m;
      if (nb < BPM::BATCH_SIZE) continue;
    }
    if (nb == 0) break;
    batch.n = nb;
    KERNEL(batch,options,update->dt,BPM::WANT_ALL,false);
    for (int k = 0; k < nb; k++) {
      BondReport &r = out[which[k]];
      r.stretch = batch.stretch[k];
      r.normal_force = batch.normal_force[k];
      r.Ft_abs = batch.Ft_abs[k]; r.Mn_abs = batch.Mn_abs[k]; r.Mt_abs = batch.Mt_abs[k];
      r.sigma = batch.sigma[k]; r.tau = batch.tau[k];
      r.energy = batch.energy[k];
    }
    nb = 0;
  }
}

// the active bond style as a liggghts-bpm style (NULL if it is none), or
// an error naming the caller
BondBPM *bpm_bond_style(class LAMMPS *);
BondBPM *bpm_bond_style_or_error(class LAMMPS *, const char *who);

}

#endif
