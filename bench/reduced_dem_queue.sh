#!/bin/bash
# The size-effect comparison of the paper's study at full scale: the same five Table 4 samples and seeds 1-3 as
# bench/fullscale_dem_queue.sh, bent to failure by the same `tools/bpm fourpoint` at 0.35 x 0.5 x 0.5 of the
# Table 1 beam (about 1,400 particles, under a minute a run on one rank):
#   bash bench/reduced_dem_queue.sh [OUT]          (default OUT: out/reduced_dem)
# then `PYTHONPATH=tools /usr/bin/python3 bench/fullscale_dem.py --reduced --archive OUT` archives and tabulates
# (bench/reduced_dem/). Runs at nice 19 in an autogroup of nice 19, like the full-scale queue.
cd "$(dirname "$0")/.."
out=${1:-out/reduced_dem}
mkdir -p "$out"
echo 19 > /proc/self/autogroup 2>/dev/null || true
for cu in 62 64 65.5 67 69; do
  for seed in 1 2 3; do
    name=${cu}_s${seed}
    [ -f bench/reduced_dem/$name/result.json ] && continue
    [ -f "$out/$name/result.json" ] && continue
    echo "$(date -u +%FT%TZ) start $name"
    nice -n 19 /usr/bin/python3 tools/bpm fourpoint --scale 0.35 0.5 0.5 --np 1 --travel-factor 1.3 --dumps 3 \
        --params inputs/sample_${cu}.json --seed "$seed" --out "$out/$name" > "$out/$name.log" 2>&1
    echo "$(date -u +%FT%TZ) end $name rc $?"
  done
done
