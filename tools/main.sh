#!/usr/bin/env bash
# Main job: set up, then run the tension-bar example with 2 MPI ranks and
# print its summary (modulus vs closed form, peak load vs bond strength).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
bash "$ROOT/tools/setup.sh"
OUT="${1:-$ROOT/out/tension_bar}"
mkdir -p "$OUT"
cd "$OUT"
PY=/usr/bin/python3
$PY "$ROOT/tools/make_lattice_bar.py" --out bar.data --summary bar.json
NP="${NP:-2}"
echo "running examples/tension_bar/in.tension_bar on $NP MPI ranks in $OUT (progress: thermo 'CPULeft' column)"
mpirun --allow-run-as-root --oversubscribe -np "$NP" "$ROOT/build/liggghts-bpm" \
  -in "$ROOT/examples/tension_bar/in.tension_bar" -var data bar.data -log log.liggghts \
  | grep -E "^ +[0-9]+ +[0-9.e+-]+ " || true
$PY "$ROOT/tools/analyse_tension_bar.py" --curve curve.txt --summary bar.json --plot tension_bar.png
