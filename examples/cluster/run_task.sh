#!/bin/bash
# One task of the study array (examples/cluster/README.md): task index ->
# (composition, seed) -> one MPI run of the paper deck examples/paper/in.sample_<c>
# (generation, bonding, four-point bending in one LIGGGHTS run), then its
# analysis (tools/bpm analyse). Called by study.sbatch; runs anywhere:
#
#   SLURM_ARRAY_TASK_ID=4 BPM_MPIRUN="mpirun -np 2" BPM_SCALE=0.35 bash examples/cluster/run_task.sh
#
# Task i of N = ${#samples} x BPM_SEEDS: composition samples[i / BPM_SEEDS],
# seed i % BPM_SEEDS + 1 (task 0 = 62 % seed 1, 1 = 62 % seed 2, ...).
# Environment (all optional):
#   BPM_ROOT     repository root (default: SLURM_SUBMIT_DIR, else two levels above this file)
#   BPM_EXE      LIGGGHTS executable (default: BPM_ROOT/build/liggghts-bpm; the
#                source-tree build's lmp_* works the same way)
#   BPM_MPIRUN   MPI launcher (default: srun, which takes the task's allocation)
#   BPM_OUT      results folder (default: BPM_ROOT/out/cluster); the run goes to
#                BPM_OUT/sample_<c>/seed<k>/
#   BPM_SAMPLES  compositions (default: "62 64 65.5 67 69", the decks in examples/paper/)
#   BPM_SEEDS    seeds per composition (default 3)
#   BPM_SCALE    beam scale (default 1: the Table 1 beam, ~16 k particles)
#   BPM_TRAVEL   roller travel as a fraction of the span (default 0.025: past failure,
#                which comes near 2 % of the span)
#   BPM_VARS     further deck variables, e.g. "-var cutbend 8e-5 -var pairstyle gran"
#   BPM_PYTHON   Python with numpy, scipy, matplotlib (default: python3)
#   BPM_CHECKPOINT  loading steps between restart files (default 100000: ~2 min of a
#                full-scale beam on 16 ranks, ~4 min on 8; 0: none). A task that finds
#                a complete checkpoint in its folder (requeued after preemption or a
#                wall-time limit: sbatch --requeue, or submitted again) continues
#                from it (tools/bpm bend --resume) instead of starting over.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=${BPM_ROOT:-${SLURM_SUBMIT_DIR:-$here/../..}}
root=$(cd "$root" && pwd)
[[ -f $root/examples/paper/in.paper ]] || { echo "run_task.sh: $root is not the liggghts-bpm repository root (set BPM_ROOT)" >&2; exit 2; }
exe=${BPM_EXE:-$root/build/liggghts-bpm}
[[ -x $exe ]] || { echo "run_task.sh: no LIGGGHTS executable $exe (build it, or set BPM_EXE)" >&2; exit 2; }
read -r -a samples <<< "${BPM_SAMPLES:-62 64 65.5 67 69}"
nseeds=${BPM_SEEDS:-3}
scale=${BPM_SCALE:-1}
travel=${BPM_TRAVEL:-0.025}
out=${BPM_OUT:-$root/out/cluster}
python=${BPM_PYTHON:-python3}
every=${BPM_CHECKPOINT:-100000}
read -r -a mpirun <<< "${BPM_MPIRUN:-srun}"
read -r -a extra <<< "${BPM_VARS:-}"

task=${SLURM_ARRAY_TASK_ID:?run_task.sh: set SLURM_ARRAY_TASK_ID (0 .. compositions x seeds - 1)}
ntasks=$(( ${#samples[@]} * nseeds ))
if (( task < 0 || task >= ntasks )); then
    echo "run_task.sh: task $task outside 0..$((ntasks - 1)) (${#samples[@]} compositions x $nseeds seeds)" >&2
    exit 2
fi
sample=${samples[task / nseeds]}
seed=$(( task % nseeds + 1 ))
deck=$root/examples/paper/in.sample_$sample
[[ -f $deck ]] || { echo "run_task.sh: no deck $deck" >&2; exit 2; }

# Insertion seeds of in.generate_beam (primes > 10000): seed 1 = the deck's own
# defaults, seed k = the next primes after default + (k - 1) x 1000003.
next_prime() {
    local n=$1
    while [[ $(factor "$n" | wc -w) -ne 2 ]]; do n=$((n + 1)); done
    echo "$n"
}
seedvars=()
names=(seedA seed1 seed2 seed3 seed4)
defaults=(49979687 67867967 86028121 104395301 122949823)   # in.generate_beam
if (( seed > 1 )); then
    for i in "${!names[@]}"; do
        seedvars+=(-var "${names[i]}" "$(next_prime $(( defaults[i] + (seed - 1) * 1000003 )))")
    done
fi

dir=$out/sample_$sample/seed$seed
mkdir -p "$dir"
# roller travel: BPM_TRAVEL x the support span (3.6 mm x scale, in.paper)
deflection=$(awk -v t="$travel" -v s="$scale" 'BEGIN { printf "%.6e", t * 3.6e-3 * s }')
echo "run_task.sh: task $task -> sample $sample, seed $seed, scale $scale, travel $deflection m, in $dir"
echo "run_task.sh: ${mpirun[*]} $exe -in $deck ${seedvars[*]+${seedvars[*]}} ${extra[*]+${extra[*]}}"
cd "$dir"
if [[ -f run.json ]] && compgen -G "checkpoint.*" > /dev/null \
   && "$python" "$root/tools/bpm" bend --resume "$dir" --mpirun "${mpirun[*]}" --executable "$exe" --quiet; then
    echo "run_task.sh: task $task continued from its checkpoint (${SLURM_RESTART_COUNT:-0} requeues)"
else
    # a fresh start: no checkpoint yet, or none complete (then the continuation above said why)
    rm -f checkpoint.* curve.resume.* log.resume.*
    "${mpirun[@]}" "$exe" -in "$deck" -log none -echo none \
        -var root "$root" -var dir "$dir" -var scale "$scale" -var deflection "$deflection" \
        -var checkpoint "$every" ${seedvars[@]+"${seedvars[@]}"} ${extra[@]+"${extra[@]}"}
    rm -f checkpoint.*
fi
"$python" "$root/tools/bpm" analyse "$dir" --json "$dir/analyse.json" \
    || echo "run_task.sh: WARNING: the analysis of $dir failed (the run itself finished; tools/bpm collect lists it)" >&2
echo "run_task.sh: task $task ended at $(date +%s.%N)"
