/* ----------------------------------------------------------------------
   liggghts-bpm plugin glue.

   Stock LIGGGHTS 3.8 picks bond styles in a compile-time chain
   (Force::new_bond) and fix/compute styles from private maps filled in the
   Modify constructor. libliggghts.so calls these through the PLT, so this
   library, loaded before libliggghts (link order of the liggghts-bpm driver,
   or LD_PRELOAD into the stock liggghts), interposes them:
     Force::new_bond      - our bond styles first, others to the original
     Modify::add_fix      - adds our fix styles to fix_map, then the original
     Modify::add_compute  - adds our compute styles to compute_map, then the original
   A load-time check and bpm_self_test() make sure the hook is really used.
------------------------------------------------------------------------- */

#include "bpm_plugin.h"
#include "bpm_styles.h"
#include "lammps.h"
#include "force.h"
#include "modify.h"
#include "error.h"
#include "bond.h"
#include "bpm_error.h"
#include <string>
#include "bpm_interpose.h"
#include <dlfcn.h>
#include <cstdio>
#include <cstdlib>
#include <cstring>

using namespace LAMMPS_NS;

#define BPM_VERSION "0.1.0"

namespace {

const char NEW_BOND_SYMBOL[] = "_ZN9LAMMPS_NS5Force8new_bondEPKcS2_Ri";
const char ADD_FIX_SYMBOL[] = "_ZN9LAMMPS_NS6Modify7add_fixEiPPcS1_";
const char ADD_COMPUTE_SYMBOL[] = "_ZN9LAMMPS_NS6Modify11add_computeEiPPcS1_";

typedef Bond *(*NewBondFn)(Force *, const char *, const char *, int &);
typedef void (*AddFixFn)(Modify *, int, char **, char *);
typedef void (*AddComputeFn)(Modify *, int, char **, char *);

template <typename T> Bond *create_bond(LAMMPS *lmp) { return new T(lmp); }
template <typename T> Fix *create_fix(LAMMPS *lmp, int narg, char **arg)
{ return new T(lmp, narg, arg); }
template <typename T> Compute *create_compute(LAMMPS *lmp, int iarg, int narg, char **arg)
{ return new T(lmp, iarg, narg, arg); }

struct BondEntry { const char *name; Bond *(*create)(LAMMPS *); };
struct FixEntry { const char *name; Fix *(*create)(LAMMPS *, int, char **); };
struct ComputeEntry { const char *name; Compute *(*create)(LAMMPS *, int, int, char **); };

#define BOND_CLASS
#define BondStyle(key,Class) { #key, &create_bond<Class> },
const BondEntry bond_styles[] = {
#include "bpm_styles.h"
};
#undef BondStyle
#undef BOND_CLASS

#define FIX_CLASS
#define FixStyle(key,Class) { #key, &create_fix<Class> },
const FixEntry fix_styles[] = {
#include "bpm_styles.h"
};
#undef FixStyle
#undef FIX_CLASS

#define COMPUTE_CLASS
#define ComputeStyle(key,Class) { #key, &create_compute<Class> },
const ComputeEntry compute_styles[] = {
#include "bpm_styles.h"
};
#undef ComputeStyle
#undef COMPUTE_CLASS

const int n_bond_styles = sizeof(bond_styles)/sizeof(bond_styles[0]);
const int n_fix_styles = sizeof(fix_styles)/sizeof(fix_styles[0]);
const int n_compute_styles = sizeof(compute_styles)/sizeof(compute_styles[0]);

int new_bond_hook_calls = 0;

// Load-time check: the global symbol lookup, which libliggghts's PLT uses,
// must resolve Force::new_bond to this library's definition.
__attribute__((constructor)) void check_interposition()
{
  if (getenv("LIGGGHTS_BPM_SKIP_LOAD_CHECK")) return;
  Dl_info self;
  if (!dladdr((void *) &check_interposition, &self)) return;
  void *handle = dlopen(self.dli_fname, RTLD_LAZY | RTLD_NOLOAD);
  void *ours = handle ? dlsym(handle, NEW_BOND_SYMBOL) : NULL;
  void *global = dlsym(RTLD_DEFAULT, NEW_BOND_SYMBOL);
  if (handle) dlclose(handle);
  if (ours && global != ours) {
    fprintf(stderr,
      "liggghts-bpm: FATAL: the plugin %s is loaded, but libliggghts will not "
      "call its Force::new_bond hook (the symbol resolves elsewhere). Load it "
      "before libliggghts: use the liggghts-bpm driver, or "
      "LD_PRELOAD=%s liggghts ...\n", self.dli_fname, self.dli_fname);
    std::_Exit(3);
  }
}

} // namespace

/* ---------------------------------------------------------------------- */

Bond *Force::new_bond(const char *style, const char *suffix, int &sflag)
{
  new_bond_hook_calls++;
  for (int k = 0; k < n_bond_styles; k++)
    if (strcmp(style, bond_styles[k].name) == 0) {
      sflag = 0;
      return bond_styles[k].create(lmp);
    }
  if (strncmp(style, "musen/", 6) == 0) {
    std::string names;
    for (int k = 0; k < n_bond_styles; k++)
      names += std::string(k ? ", " : "") + bond_styles[k].name;
    bpm_error_all(lmp, FLERR, "Invalid bond style '%s': liggghts-bpm %s provides "
                  "bond_style %s", style, BPM_VERSION, names.c_str());
  }
  static NewBondFn orig = (NewBondFn) bpm_next_definition(NEW_BOND_SYMBOL);
  return orig(this, style, suffix, sflag);
}

void Modify::add_fix(int narg, char **arg, char *suffix)
{
  for (int k = 0; k < n_fix_styles; k++)
    (*fix_map)[fix_styles[k].name] = fix_styles[k].create;
  static AddFixFn orig = (AddFixFn) bpm_next_definition(ADD_FIX_SYMBOL);
  orig(this, narg, arg, suffix);
}

void Modify::add_compute(int narg, char **arg, char *suffix)
{
  for (int k = 0; k < n_compute_styles; k++)
    (*compute_map)[compute_styles[k].name] = compute_styles[k].create;
  static AddComputeFn orig = (AddComputeFn) bpm_next_definition(ADD_COMPUTE_SYMBOL);
  orig(this, narg, arg, suffix);
}

/* ---------------------------------------------------------------------- */

void bpm_self_test(LAMMPS *lmp)
{
  // 'none' is valid for both the hook and the stock chain, so the stock one
  // cannot error out first: only the hook's call counter tells them apart
  const int before = new_bond_hook_calls;
  lmp->force->create_bond("none", NULL);
  if (new_bond_hook_calls == before)
    lmp->error->all(FLERR, "liggghts-bpm self-test failed: libliggghts did not "
                    "call the plugin's Force::new_bond hook, so bond_style "
                    "musen/elastic cannot be selected (was libliggghts linked "
                    "before the plugin, or built with -Bsymbolic?)");
}

const char *bpm_version() { return BPM_VERSION; }
