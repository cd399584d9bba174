#!/bin/bash
# The paper's study on a cluster: one array task per composition x seed, each an
# MPI run of examples/paper/in.sample_<c> (examples/cluster/README.md).
# Submit from the repository root with submit.sh (which also queues the analysis),
# or alone:  sbatch examples/cluster/study.sbatch
#
# 5 compositions (62 64 65.5 67 69 vol% Cu) x 3 seeds = 15 tasks, 0..14; change
# --array together with BPM_SAMPLES / BPM_SEEDS (run_task.sh).
#SBATCH --job-name=bpm-study
#SBATCH --array=0-14
#SBATCH --ntasks=16              # MPI ranks per run (bench/results_scaling.md: efficiency 0.34-0.84 at 16)
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=1G         # a full-scale run needs ~30 MB per rank
#SBATCH --time=48:00:00          # to failure at full scale: see README.md "Cost"
#SBATCH --output=out/cluster/logs/%x_%A_%a.out
#SBATCH --open-mode=append       # a requeued task's output goes on in the same file
#SBATCH --requeue                # preempted or failed node: run again, from the task's last checkpoint
# Site-specific lines (uncomment and adapt):
##SBATCH --partition=compute
##SBATCH --account=PROJECT

set -euo pipefail
# Modules: the compiler and MPI the source-tree LIGGGHTS was built with, and a
# Python with numpy, scipy and matplotlib (names differ between sites).
if command -v module > /dev/null 2>&1; then
    module load ${BPM_MODULES:-gcc openmpi python} || true
fi
export OMP_NUM_THREADS=1
root=${BPM_ROOT:-$SLURM_SUBMIT_DIR}
export BPM_ROOT=$root
export BPM_MPIRUN=${BPM_MPIRUN:-srun}
bash "$root/examples/cluster/run_task.sh"
