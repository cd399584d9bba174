/* ----------------------------------------------------------------------
   liggghts-bpm: fix bend/roller

   A rigid, infinitely long cylinder (roller) along x, y or z that pushes the
   particles of the group by Hertzian sphere-cylinder contact, optionally
   with viscous normal damping and Coulomb friction (incremental Mindlin
   tangential spring, per-atom history that migrates and restarts with the
   atom). The roller may move with a constant velocity; its displacement
   since the fix was defined is part of the fix's global restart state.

   Global vector (6): [1-3] total force of the particles on the roller,
   [4-6] roller displacement since the fix was defined.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(bend/roller,FixBendRoller)

#else

#ifndef LMP_FIX_BEND_ROLLER_H
#define LMP_FIX_BEND_ROLLER_H

#include "fix.h"

namespace LAMMPS_NS {

class FixBendRoller : public Fix {
 public:
  FixBendRoller(class LAMMPS *, int, char **);
  ~FixBendRoller();
  int setmask();
  void init();
  void setup(int);
  void post_force(int);
  double compute_vector(int);

  void grow_arrays(int);
  void copy_arrays(int, int, int);
  void set_arrays(int);
  int pack_exchange(int, double *);
  int unpack_exchange(int, double *);
  int pack_restart(int, double *);
  void unpack_restart(int, int);
  int size_restart(int);
  int maxsize_restart();
  void write_restart(FILE *);
  void restart(char *);
  double memory_usage();

 private:
  void apply(bool increment);
  bool candidates_usable() const;
  void build_candidates(double p0, double p1);
  void update_velocity();
  double read_value(int narg, char **arg, int iarg, const char *keyword, int k, int need);

  int axis;                  // 0, 1, 2 = x, y, z
  int perp[2];               // the two other dimensions, ascending
  double c0[2];              // axis position in those dimensions at definition
  double radius;             // R
  double vel[3];             // roller velocity (this step's where given by variables)
  char *vstr[3];             // name of the equal-style variable of a velocity component, else NULL
  int vvar[3];               // its index (init())
  bool vel_varying;          // some component is a variable
  double E_r, nu_r;          // roller elastic constants
  double E_p_kw, nu_p_kw;    // particle constants from keywords (< 0: unset)
  double mu;                 // Coulomb friction coefficient
  double beta;               // normal damping, fraction of critical

  double *E_p, *nu_p;        // per atom type [1..ntypes], set in init()
  int ntypes_alloc;

  double disp[3];            // roller displacement since definition
  bigint last_move_step;     // step the displacement corresponds to
  bigint last_increment_step;// step whose friction increments are applied

  double force_local[3];     // force of the particles on the roller, this rank
  double force_all[3];       // the same summed over the ranks
  int force_flag;

  double **shear;            // per-atom tangential spring displacement [3]
  int nmax;

  // the atoms that can touch the roller until they are listed again: those
  // within R + r + 1.5 skin of the axis when listed (ascending index, so the
  // roller's force is summed in the order of a scan of all atoms)
  int *candidates;
  int ncandidates, maxcandidates;
  bool candidates_valid;
  bigint candidates_ncalls;  // neighbor->ncalls when listed
  int candidates_nlocal;
  double candidates_p[2];    // the axis position when listed
};

}

#endif
#endif
