/* ----------------------------------------------------------------------
   liggghts-bpm: the list of the plugin's style headers. Included once
   normally (class definitions) and once with BOND_CLASS / FIX_CLASS /
   COMPUTE_CLASS defined (style tables), the way LIGGGHTS's style_*.h work.
------------------------------------------------------------------------- */

#include "bond_musen_elastic.h"
#include "bond_musen_viscoelastic.h"
#include "bond_musen_kelvin.h"
#include "fix_bond_history_bpm.h"
#include "compute_bond_musen.h"
#include "compute_bond_musen_local.h"
#include "fix_bend_roller.h"
#include "fix_bond_create_musen.h"
#include "fix_restart_forces.h"
