#!/usr/bin/env bash
# Main job: set up, then the seed paper's job at a reduced scale: a Table 4
# beam (65.5 vol% Cu, flat faces) generated and bonded, bent to failure by
# DEM on NP MPI ranks (default 2: 1 min 32 s on the quiet 2-core VM, 2 min 7 s
# on one rank, the same figures; on a machine busy with other jobs NP=1 can be
# faster)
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
NP="${NP:-2}"
"$ROOT/tools/bpm" fourpoint --out "$OUT" --np "$NP"        # writes $OUT/result.json too
