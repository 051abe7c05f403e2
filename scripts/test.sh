#!/usr/bin/env bash
# Quick start 2: installs what is missing, builds Release, and runs the whole test suite.
# Exits with ctest's status. Extra arguments go to ctest (e.g. -R install).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
./scripts/setup.sh
exec ctest --test-dir build --output-on-failure -j2 "$@"
