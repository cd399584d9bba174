/* ----------------------------------------------------------------------
   liggghts-bpm: write_data of bonded-particle systems

   Stock WriteData::type_arrays writes the per-type Masses section even when
   the atoms carry per-atom masses (atom_style hybrid sphere molecular):
   'Masses 1 0', which read_data refuses ('Invalid mass value'). And a data
   file holds no bond history. The plugin interposes (libliggghts calls both
   through the PLT; the original is found with dlsym(RTLD_NEXT)):
     WriteData::type_arrays - no Masses section when atom->rmass_flag is set
     WriteData::write       - on all ranks, before the file is written, a
                              liggghts-bpm bond style removes broken bonds
                              from the topology and warns about bonds that
                              carry load (they restart stress-free when read)
------------------------------------------------------------------------- */

#include "mpi.h"
#include "lammps.h"
#include "atom.h"
#include "write_data.h"
#include "bond_bpm.h"
#include "bpm_interpose.h"
#include <dlfcn.h>
#include <cstdio>
#include <cstdlib>

using namespace LAMMPS_NS;

namespace {

const char TYPE_ARRAYS_SYMBOL[] = "_ZN9LAMMPS_NS9WriteData11type_arraysEv";
const char WRITE_SYMBOL[] = "_ZN9LAMMPS_NS9WriteData5writeEPc";

typedef void (*TypeArraysFn)(WriteData *);
typedef void (*WriteFn)(WriteData *, char *);

}

void WriteData::type_arrays()
{
  if (atom->rmass_flag) return;      // per-atom masses: the Atoms section has them
  static TypeArraysFn orig = (TypeArraysFn) bpm_next_definition(TYPE_ARRAYS_SYMBOL);
  orig(this);
}

void WriteData::write(char *file)
{
  BondBPM *bond = bpm_bond_style(lmp);
  if (bond) bond->prepare_write_data();
  static WriteFn orig = (WriteFn) bpm_next_definition(WRITE_SYMBOL);
  orig(this, file);
}
