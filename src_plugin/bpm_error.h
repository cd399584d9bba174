/* ----------------------------------------------------------------------
   liggghts-bpm: the plugin's error helpers, printf-style, formatted with
   snprintf into one bounded buffer (user strings never overrun it: an
   over-long message is cut, not written past the end).

   bpm_error_all: every rank calls it (Error::all).
   bpm_error_one: one rank; never lost. Stock Error::one prints to the
   (buffered) screen and calls MPI_Abort without flushing, so the message
   vanishes when stdout is a pipe or file. This writes it to stderr and the
   log file, flushed, then aborts; in the plugin build Error::one itself
   does that on every rank (plugin/bpm_error_paths.cpp), so it hands over.
------------------------------------------------------------------------- */

#ifndef LMP_BPM_ERROR_H
#define LMP_BPM_ERROR_H

#include "lammps.h"
#include "error.h"
#include "mpi.h"
#include <cstdarg>
#include <cstdio>

// defined by the plugin's error paths (plugin/bpm_error_paths.cpp), which make
// Error::one itself reach stderr and the log on every rank; absent in a
// LIGGGHTS source tree, where bpm_error_one does it for the plugin's errors
extern "C" int bpm_error_paths_active() __attribute__((weak));

namespace LAMMPS_NS {

static const int BPM_ERROR_LENGTH = 2048;

inline void bpm_format(char *buf, int size, const char *fmt, va_list ap)
{
  vsnprintf(buf,size,fmt,ap);
  buf[size-1] = '\0';
}

inline void bpm_error_one(LAMMPS *lmp, const char *file, int line, const char *fmt, ...)
  __attribute__((format(printf, 4, 5)));

inline void bpm_error_one(LAMMPS *lmp, const char *file, int line, const char *fmt, ...)
{
  char msg[BPM_ERROR_LENGTH];
  va_list ap;
  va_start(ap,fmt);
  bpm_format(msg,sizeof(msg),fmt,ap);
  va_end(ap);
  if (bpm_error_paths_active) {     // the plugin's Error::one reaches stderr and the log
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

inline void bpm_error_all(LAMMPS *lmp, const char *file, int line, const char *fmt, ...)
  __attribute__((format(printf, 4, 5)));

inline void bpm_error_all(LAMMPS *lmp, const char *file, int line, const char *fmt, ...)
{
  char msg[BPM_ERROR_LENGTH];
  va_list ap;
  va_start(ap,fmt);
  bpm_format(msg,sizeof(msg),fmt,ap);
  va_end(ap);
  lmp->error->all(file,line,msg);
}

// a bounded printf-style line into a std::string-like sink (reports)
inline int bpm_format_line(char *buf, int size, const char *fmt, ...)
  __attribute__((format(printf, 3, 4)));

inline int bpm_format_line(char *buf, int size, const char *fmt, ...)
{
  va_list ap;
  va_start(ap,fmt);
  const int n = vsnprintf(buf,size,fmt,ap);
  va_end(ap);
  buf[size-1] = '\0';
  return n;
}

}

#endif
