#!/usr/bin/env bash
# Test command: set up, then the kernel unit tests (GoogleTest via ctest) and
# the LIGGGHTS deck tests (pytest, Debian's python3).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
bash "$ROOT/tools/setup.sh"
cd "$ROOT"
ctest --test-dir build --output-on-failure
/usr/bin/python3 -m pytest -v -p no:cacheprovider --durations=20 tests "$@"
