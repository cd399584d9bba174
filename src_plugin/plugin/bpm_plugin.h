/* liggghts-bpm plugin glue: style registration into a stock libliggghts */
#ifndef LIGGGHTS_BPM_PLUGIN_H
#define LIGGGHTS_BPM_PLUGIN_H

namespace LAMMPS_NS { class LAMMPS; }

// Checks, in this running LAMMPS instance, that the bond style hook is the
// one libliggghts calls: sets bond_style none through the library's own
// Force::create_bond and errors out loudly (error->all) if the hook did not
// see the call.
void bpm_self_test(LAMMPS_NS::LAMMPS *lmp);

// Version string of the plugin.
const char *bpm_version();

#endif
