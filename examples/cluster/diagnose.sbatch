#!/bin/bash
# The gap diagnosis at the specimen's size on a SLURM cluster (doc/gap_diagnosis.md): a Dask scheduler
# on the batch host, one single-threaded `dask worker` per SLURM task (srun), every simulation of the
# diagnosis a Dask task (tools/bpm gap diagnose --scheduler), one cache folder on the shared file system
# (entries written atomically: several diagnoses may share it). Submit from the repository root:
#
#   BPM_EXPERIMENT=exp/EXP.csv sbatch examples/cluster/diagnose.sbatch
#   BPM_EXPERIMENT=exp/EXP.csv sbatch --ntasks=256 examples/cluster/diagnose.sbatch
#   BPM_EXPERIMENT=exp/EXP.csv sbatch examples/cluster/diagnose.sbatch --effects bridges,pores
#
# Arguments after the script go to `tools/bpm gap diagnose` (e.g. --effects, --std-floor).
# Environment (all optional but BPM_EXPERIMENT):
#   BPM_EXPERIMENT  the measured table (EXP.csv, doc/gap_diagnosis.md "Inputs")
#   BPM_CAMPAIGN    CAMPAIGN.json (default examples/cluster/CAMPAIGN_fullscale.json: the Table 1 beam,
#                   "scale": [1, 1, 1])
#   BPM_GAP_OUT     output folder (default out/cluster/diagnosis): diagnosis.json, report.md, figures,
#                   dask/ (scheduler file and logs)
#   BPM_GAP_CACHE   simulation cache (default BPM_GAP_OUT/cache); keep it to rerun or resume: a diagnosis
#                   killed at any point and submitted again reuses every finished simulation
#   BPM_ROOT, BPM_PYTHON, BPM_DASK (the `dask` command), BPM_MODULES as in study.sbatch
#SBATCH --job-name=bpm-diagnose
#SBATCH --ntasks=64              # Dask workers (bench/results_gap.md: the projection to 64 and 256)
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=3G         # a full-scale static strength peaks at 2.3 GB (67_s1, 220 breaks; modulus 1.4 GB)
#SBATCH --time=08:00:00
#SBATCH --output=out/cluster/logs/%x_%j.out
##SBATCH --partition=compute
##SBATCH --account=PROJECT

set -euo pipefail
if command -v module > /dev/null 2>&1; then
    module load ${BPM_MODULES:-python} || true
fi
root=${BPM_ROOT:-$SLURM_SUBMIT_DIR}
python=${BPM_PYTHON:-python3}
dask=${BPM_DASK:-dask}
experiment=${BPM_EXPERIMENT:?diagnose.sbatch: set BPM_EXPERIMENT to the measured EXP.csv}
campaign=${BPM_CAMPAIGN:-$root/examples/cluster/CAMPAIGN_fullscale.json}
out=${BPM_GAP_OUT:-$root/out/cluster/diagnosis}
cache=${BPM_GAP_CACHE:-$out/cache}
work=$out/dask
mkdir -p "$work" "$cache"
export PYTHONPATH=$root/tools${PYTHONPATH:+:$PYTHONPATH}    # the workers import liggghts_bpm
export OMP_NUM_THREADS=1
nworkers=${SLURM_NTASKS:-1}

rm -f "$work/scheduler.json"
"$dask" scheduler --scheduler-file "$work/scheduler.json" --no-dashboard > "$work/scheduler.log" 2>&1 &
scheduler=$!
srun --ntasks="$nworkers" "$dask" worker --scheduler-file "$work/scheduler.json" --nworkers 1 --nthreads 1 \
    --no-dashboard --local-directory "$work/worker-space" > "$work/workers.log" 2>&1 &
workers=$!
trap 'kill $workers $scheduler 2> /dev/null || true' EXIT
for _ in $(seq 300); do [[ -f $work/scheduler.json ]] && break; sleep 1; done
"$python" -c "
from distributed import Client
c = Client(scheduler_file='$work/scheduler.json', timeout=60)
c.wait_for_workers($nworkers, timeout=600)
print('diagnose.sbatch: %d Dask workers' % len(c.scheduler_info()['workers']))
c.close()"
echo "diagnose.sbatch: $(date -u +%FT%TZ) diagnosing $experiment with $campaign on $nworkers workers"
"$python" "$root/tools/bpm" gap diagnose --experiment "$experiment" --campaign "$campaign" --out "$out" \
    --scheduler "$work/scheduler.json" --cache-dir "$cache" "$@"
echo "diagnose.sbatch: $(date -u +%FT%TZ) done: $out/diagnosis.json, $out/report.md"
