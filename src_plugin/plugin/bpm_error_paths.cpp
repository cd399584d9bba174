/* ----------------------------------------------------------------------
   liggghts-bpm plugin glue: no error is lost.

   Stock LIGGGHTS writes Error::one messages to the screen only and calls
   MPI_Abort, which kills the process with its stdio buffers unwritten: when
   stdout is a file or a pipe the message and the whole (block-buffered) log
   are lost, and a message from a rank other than 0 never reaches the log.
   libliggghts.so calls these through the PLT, so this library interposes:
     MPI_Abort      - flushes every open stream, then PMPI_Abort
     Error::one     - also writes the message to the log (rank 0: its open
                      log; other ranks: appended to the log file by name)
                      and, on a rank without a screen, to stderr
     Input::file    - makes this rank's screen and log line-buffered, so what
                      was written before an abort on another rank is on disk
     Input::log     - the same for a log opened by the 'log' command, and
                      remembers its name for the other ranks
   The log file's name on ranks > 0 comes from -log/-l on the command line
   (default log.liggghts) and from later 'log' commands.
------------------------------------------------------------------------- */

#include "mpi.h"
#include "lammps.h"
#include "error.h"
#include "input.h"
#include "universe.h"
#include "bpm_interpose.h"
#include <dlfcn.h>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

using namespace LAMMPS_NS;

namespace {

const char ERROR_ONE_SYMBOL[] = "_ZN9LAMMPS_NS5Error3oneEPKciS2_";
const char INPUT_FILE_SYMBOL[] = "_ZN9LAMMPS_NS5Input4fileEv";
const char INPUT_LOG_SYMBOL[] = "_ZN9LAMMPS_NS5Input3logEv";

typedef void (*ErrorOneFn)(Error *, const char *, int, const char *);
typedef void (*InputFileFn)(Input *);
typedef void (*InputLogFn)(Input *);

// the log file's name as every rank knows it: -log/-l NAME, else the stock default
std::string log_name_from_command_line()
{
  std::string name = "log.liggghts";
  FILE *f = fopen("/proc/self/cmdline", "rb");
  if (!f) return name;
  std::string all;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), f)) > 0) all.append(buf, n);
  fclose(f);
  std::string prev;
  for (size_t start = 0; start < all.size();) {
    size_t end = all.find('\0', start);
    if (end == std::string::npos) end = all.size();
    std::string word = all.substr(start, end - start);
    if (prev == "-log" || prev == "-l") name = word;
    prev = word;
    start = end + 1;
  }
  return name;
}

std::string &log_name()
{
  static std::string name = log_name_from_command_line();
  return name;
}

void line_buffered(FILE *f)
{
  if (f && f != stderr) {
    fflush(f);
    setvbuf(f, NULL, _IOLBF, BUFSIZ);
  }
}

} // namespace

/* ---------------------------------------------------------------------- */

extern "C" int bpm_error_paths_active() { return 1; }

extern "C" int MPI_Abort(MPI_Comm comm, int errorcode)
{
  fflush(NULL);
  return PMPI_Abort(comm, errorcode);
}

void Error::one(const char *file, int line, const char *str)
{
  int me;
  MPI_Comm_rank(world, &me);
  char msg[4096];
  snprintf(msg, sizeof(msg), "ERROR on proc %d: %s (%s:%d)\n", me, str, file, line);
  if (!screen || (screen != stdout && screen != stderr)) {
    fputs(msg, stderr);
    fflush(stderr);
  }
  if (logfile) {
    fputs(msg, logfile);
    fflush(logfile);
  } else if (me != 0 && log_name() != "none") {
    FILE *f = fopen(log_name().c_str(), "a");
    if (f) {
      fputs(msg, f);
      fclose(f);
    }
  }
  // the stock routine prints to the screen and aborts (through MPI_Abort above)
  static ErrorOneFn orig = (ErrorOneFn) bpm_next_definition(ERROR_ONE_SYMBOL);
  orig(this, file, line, str);
}

void Input::file()
{
  line_buffered(screen);
  line_buffered(logfile);
  static InputFileFn orig = (InputFileFn) bpm_next_definition(INPUT_FILE_SYMBOL);
  orig(this);
}

void Input::log()
{
  static InputLogFn orig = (InputLogFn) bpm_next_definition(INPUT_LOG_SYMBOL);
  orig(this);
  if (narg >= 1) log_name() = arg[0];
  line_buffered(logfile);
}
