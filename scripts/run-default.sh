#!/usr/bin/env bash
# Quick start 1: installs what is missing, builds Release, and runs the embedded default
# scene (the thesis cube of ch. 5), writing VTK, probes and a summary to out/default/.
# Extra arguments go to `sphcut run` (e.g. --steps 100 --threads 2).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
./scripts/setup.sh
exec build/sphcut run --out out/default "$@"
