#!/bin/bash
# Queue the study (array job, study.sbatch) and its analysis (collect.sbatch),
# which starts when every array task has ended. Run from the repository root:
#
#   bash examples/cluster/submit.sh [sbatch options for the array, e.g. --ntasks=32]
#
# Environment for both jobs: BPM_SCALE, BPM_TRAVEL, BPM_SEEDS, BPM_SAMPLES, BPM_VARS,
# BPM_EXE, BPM_OUT, BPM_MODULES, BPM_PYTHON; for the analysis BPM_TARGET_E,
# BPM_TARGET_STRENGTH (Pa), BPM_EXPERIMENT (CSV), BPM_STATIC=1 (README.md).
set -euo pipefail
[[ -f examples/paper/in.paper ]] || { echo "submit.sh: run it from the repository root" >&2; exit 2; }
read -r -a samples <<< "${BPM_SAMPLES:-62 64 65.5 67 69}"
n=$(( ${#samples[@]} * ${BPM_SEEDS:-3} ))
mkdir -p "${BPM_OUT:-out/cluster}/logs" out/cluster/logs
array=$(sbatch --parsable --export=ALL --array=0-$((n - 1)) "$@" examples/cluster/study.sbatch)
array=${array%%;*}
collect=$(sbatch --parsable --export=ALL --dependency=afterany:"$array" examples/cluster/collect.sbatch)
echo "study: array job $array ($n tasks), analysis job ${collect%%;*} after it"
echo "results: ${BPM_OUT:-out/cluster}/sample_<c>/seed<k>/ and ${BPM_OUT:-out/cluster}/study/"
