/* ----------------------------------------------------------------------
   liggghts-bpm: fix restart/forces

   Makes a run continued from a restart file step exactly as the run that
   wrote it. Velocity Verlet starts each step with the forces of the last
   one, v(n+1/2) = v(n) + dt/2 f(n)/m; a restarted run recomputes f(n) in
   its set-up from the full-step velocities, while the run that went on
   had used the half-step ones in every velocity-dependent force (bond,
   roller and viscous damping). This fix stores each atom's force and
   torque in the restart file and, at the set-up of the first run after
   read_restart, puts them back after every other force is computed.
   Define it after the fixes that add forces (its set-up must run last).
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(restart/forces,FixRestartForces)

#else

#ifndef LMP_FIX_RESTART_FORCES_H
#define LMP_FIX_RESTART_FORCES_H

#include "fix.h"

namespace LAMMPS_NS {

class FixRestartForces : public Fix {
 public:
  FixRestartForces(class LAMMPS *, int, char **);
  ~FixRestartForces();
  int setmask();
  void init();
  void setup(int);

  void grow_arrays(int);
  void copy_arrays(int, int, int);
  int pack_exchange(int, double *);
  int unpack_exchange(int, double *);
  int pack_restart(int, double *);
  void unpack_restart(int, int);
  int size_restart(int);
  int maxsize_restart();
  double memory_usage();

 private:
  double **saved;     // per atom: f[3], torque[3] read from the restart file
  int *has_saved;     // per atom: 1 if saved holds the restart file's values
  int nmax;
  bool pending;       // a restart file's forces wait for the next set-up
  int nvalues;        // 6 with torque, 3 without
};

}

#endif
#endif
