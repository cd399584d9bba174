#!/usr/bin/env bash
# Main job: set up, then run the tension-bar example with 2 MPI ranks and
# print its summary (modulus vs closed form, peak load vs bond strength).
# `tools/bpm tension` writes the lattice bar, runs
# examples/tension_bar/in.tension_bar under mpirun (progress and ETA on
# stderr) and analyses it; `tools/bpm tension --help` for its options.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
bash "$ROOT/tools/setup.sh"
OUT="${1:-$ROOT/out/tension_bar}"
NP="${NP:-2}"
"$ROOT/tools/bpm" tension --out "$OUT" --np "$NP" --json "$OUT/result.json"
