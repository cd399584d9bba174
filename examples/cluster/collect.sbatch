#!/bin/bash
# The study's analysis, after every array task has ended (submit.sh queues it
# with --dependency=afterany:<array job>): every run analysed (tools/bpm
# analyse), E and strength as mean +- standard deviation per composition,
# calibration at 65.5 vol% when targets are given, the Fig. 4-like plot
# (tools/bpm collect). A task that failed shows up as INCOMPLETE in the table.
#SBATCH --job-name=bpm-collect
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=out/cluster/logs/%x_%j.out

set -euo pipefail
if command -v module > /dev/null 2>&1; then
    module load ${BPM_MODULES:-gcc openmpi python} || true
fi
root=${BPM_ROOT:-$SLURM_SUBMIT_DIR}
out=${BPM_OUT:-$root/out/cluster}
python=${BPM_PYTHON:-python3}
args=()
[[ -n ${BPM_TARGET_E:-} ]] && args+=(--target-E "$BPM_TARGET_E")
[[ -n ${BPM_TARGET_STRENGTH:-} ]] && args+=(--target-strength "$BPM_TARGET_STRENGTH")
[[ -n ${BPM_EXPERIMENT:-} ]] && args+=(--experiment "$BPM_EXPERIMENT")
[[ -n ${BPM_STATIC:-} ]] && args+=(--static)
[[ -n ${BPM_QUASI_STATIC_ONLY:-} ]] && args+=(--quasi-static-only)
echo "collect.sbatch: started at $(date +%s.%N)"
"$python" "$root/tools/bpm" collect "$out" --out "$out/study" --json "$out/study/summary.json" ${args[@]+"${args[@]}"}
