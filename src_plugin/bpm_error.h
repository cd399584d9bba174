/* ----------------------------------------------------------------------
   liggghts-bpm: error on one rank that is never lost.
   Stock Error::one prints to the (buffered) screen and calls MPI_Abort
   without flushing, so the message vanishes when stdout is a pipe or file.
   This writes it to stderr and the log file, flushed, then aborts.
------------------------------------------------------------------------- */

#ifndef LMP_BPM_ERROR_H
#define LMP_BPM_ERROR_H

#include "lammps.h"
#include "mpi.h"
#include <cstdio>

namespace LAMMPS_NS {

inline void bpm_error_one(LAMMPS *lmp, const char *file, int line, const char *msg)
{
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
