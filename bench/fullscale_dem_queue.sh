#!/bin/bash
# The full-scale DEM study (the paper's study at full scale), one run after another (11-15 min each on 2 ranks of the
# 2-core VM), skipping every run that failed (a finished test) in bench/fullscale_dem/ or under OUT:
#   bash bench/fullscale_dem_queue.sh [OUT]          (default OUT: out/fullscale_dem)
# then `PYTHONPATH=tools /usr/bin/python3 bench/fullscale_dem.py --archive OUT` archives and tabulates.
# Runs at nice 19 in an autogroup of nice 19 (Linux groups a session's processes: plain nice does not yield to
# other sessions), so foreground work keeps the machine. Needs the build (bash tools/setup.sh).
cd "$(dirname "$0")/.."
out=${1:-out/fullscale_dem}
mkdir -p "$out"
echo 19 > /proc/self/autogroup 2>/dev/null || true
for run in 65.5:3 62:1 69:1 62:2 69:2 62:3 64:1 67:1 64:2 67:2 69:3 67:3 64:3 65.5:1 65.5:2; do
  cu=${run%%:*}; seed=${run##*:}; name=${cu}_s${seed}
  # done: a run that failed (one whose load did not drop within its travel is run again)
  grep -qs '"failed": true' bench/fullscale_dem/$name/result.json && continue
  grep -qs '"failed": true' "$out/$name/result.json" && continue
  echo "$(date -u +%FT%TZ) start $name"
  nice -n 19 /usr/bin/python3 tools/bpm fourpoint --scale 1 --np 2 --travel-factor 1.15 --dumps 12 \
      --params inputs/sample_${cu}.json --seed "$seed" --out "$out/$name" > "$out/$name.log" 2>&1
  echo "$(date -u +%FT%TZ) end $name rc $?"
done
