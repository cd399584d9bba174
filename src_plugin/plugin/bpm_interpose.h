/* ----------------------------------------------------------------------
   liggghts-bpm plugin glue: the definition that the plugin interposes.
   The plugin defines some of libliggghts's (or MPI's) functions; its own
   definition finds the original, the next one in the lookup order after
   this library, with dlsym(RTLD_NEXT).
------------------------------------------------------------------------- */

#ifndef LMP_BPM_INTERPOSE_H
#define LMP_BPM_INTERPOSE_H

#include <dlfcn.h>
#include <cstdio>
#include <cstdlib>

// the next definition of a (mangled) symbol after this library; a missing
// one is fatal: the plugin would otherwise call itself
inline void *bpm_next_definition(const char *symbol)
{
  void *p = dlsym(RTLD_NEXT, symbol);
  if (!p) {
    fprintf(stderr, "liggghts-bpm: FATAL: cannot find the original %s (%s)\n",
            symbol, dlerror());
    std::abort();
  }
  return p;
}

#endif
