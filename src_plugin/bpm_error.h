/* ----------------------------------------------------------------------
   liggghts-bpm: error on one rank that is never lost.
   Stock Error::one prints to the (buffered) screen and calls MPI_Abort
   without flushing, so the message vanishes when stdout is a pipe or file.
   This writes it to stderr and the log file, flushed, then aborts. In the
   plugin build Error::one itself does that (plugin/bpm_error_paths.cpp),
   on every rank, so this hands over to it.
------------------------------------------------------------------------- */

#ifndef LMP_BPM_ERROR_H
#define LMP_BPM_ERROR_H

#include "lammps.h"
#include "mpi.h"
#include "error.h"
#include <cstdio>

// defined by the plugin's error paths (plugin/bpm_error_paths.cpp), which make
// Error::one itself reach stderr and the log; absent in a LIGGGHTS source tree
extern "C" int bpm_error_paths_active() __attribute__((weak));

namespace LAMMPS_NS {

inline void bpm_error_one(LAMMPS *lmp, const char *file, int line, const char *msg)
{
  if (bpm_error_paths_active) {
    lmp->error->one(file,line,msg);
    return;
  }
  int me;
  MPI_Comm_rank(lmp->world,&me);
  if (lmp->screen) fflush(lmp->screen);
  fprintf(stderr,"ERROR on proc %d: %s (%s:%d)\n",me,msg,file,line);
  fflush(stderr);
  if (lmp->logfile) {
    fprintf(lmp->logfile,"ERROR on proc %d: %s (%s:%d)\n",me,msg,file,line);
    fflush(lmp->logfile);
  }
  MPI_Abort(lmp->world,1);
}

}

#endif
