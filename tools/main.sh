#!/usr/bin/env bash
# Main job: set up, then the seed paper's job at a reduced scale: a Table 4
# beam (65.5 vol% Cu, flat faces) generated and bonded, bent to failure by
# DEM on NP MPI ranks (default 1: on this 968-particle beam one rank beat two
# on the shared 2-core VM, 2 min 39 s against 4.5-8 min; NP=2 to use both)
# with the quasi-static acceleration
# (density scaling, loading speed: doc/fourpoint.md), with the static path
# (Hertz supports) beside it; prints E (eq. 6, moment zone), the flexural
# strength and the quasi-static report, writes the load-deflection plot and
# the Fig. 3-like bond-force side view. `tools/bpm fourpoint --help` for
# its options. The former main job, the lattice bar in tension, is
# `tools/bpm tension` (examples/tension_bar/).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
bash "$ROOT/tools/setup.sh"
OUT="${1:-$ROOT/out/fourpoint}"
NP="${NP:-1}"
"$ROOT/tools/bpm" fourpoint --out "$OUT" --np "$NP"        # writes $OUT/result.json too
