#!/usr/bin/env bash
# liggghts-bpm set-up on Debian bookworm: installs what is missing (Debian
# packages only, --no-install-recommends) and builds the plugin and driver.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(liggghts libliggghts-dev libopenmpi-dev openmpi-bin cmake g++ make
          libgtest-dev python3-numpy python3-scipy python3-pytest python3-matplotlib
          python3-statsmodels python3-distributed slurm-wlm munge
          python3-setuptools python3-venv python3-pip
          ccache xz-utils dpkg-dev)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "liggghts-bpm setup: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.cmake.log 2>&1 || { cat build.cmake.log; exit 1; }
cmake --build build -j"$(nproc)" > build.make.log 2>&1 || { tail -50 build.make.log; exit 1; }
rm -f build.cmake.log build.make.log
echo "liggghts-bpm setup: built build/liggghts-bpm, build/libliggghts_bpm.so and build/libbpm_static.so"
