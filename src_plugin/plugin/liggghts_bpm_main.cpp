/* ----------------------------------------------------------------------
   liggghts-bpm driver: the stock LIGGGHTS main() (same command line:
   -in, -var, -log, -echo, -screen, ...) with the plugin's styles registered
   and its hook self-tested before the input is read.
------------------------------------------------------------------------- */

#include "mpi.h"
#include "lammps.h"
#include "input.h"
#include "bpm_plugin.h"
#include <csignal>

using namespace LAMMPS_NS;

int main(int argc, char **argv)
{
  MPI_Init(&argc, &argv);
  LAMMPS *lammps = new LAMMPS(argc, argv, MPI_COMM_WORLD);
  bpm_self_test(lammps);
  lammps->input->file();
  delete lammps;
  MPI_Finalize();
  return 0;
}
