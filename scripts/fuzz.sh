#!/usr/bin/env bash
# Bounded fuzzing: builds the libFuzzer targets of fuzz/ with clang++-14 (ASan + UBSan) in
# build-fuzz/ and runs each one for SECONDS (default 60) on a temporary copy of its seed
# corpus, so the corpus in the repository stays as it is. Exits non-zero if any target
# finds a crash, a leak, a timeout or an out-of-memory input; the input is copied to
# fuzz/crashes/NAME/ with instructions for turning it into a regression test.
#
# Usage: scripts/fuzz.sh [SECONDS]
# Environment: SPHCUT_JOBS (parallel build jobs, default: nproc),
#              SPHCUT_FUZZ_TIMEOUT (seconds one input may take, default 10).
# See docs/reliability.md ("Fuzzing").
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

seconds="${1:-60}"
if ! [[ "${seconds}" =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: scripts/fuzz.sh [SECONDS]   (seconds per target, a positive integer; default 60)" >&2
  exit 2
fi
timeout="${SPHCUT_FUZZ_TIMEOUT:-10}"

# The library's own packages (setup.sh installs only what is missing; fast when done).
./scripts/setup.sh

# libFuzzer and the sanitizer runtimes come with clang-14 and libclang-rt-14-dev; Clang's
# -fopenmp needs LLVM's OpenMP runtime (libomp-14-dev), which g++ builds do not use.
packages=(clang-14 libclang-rt-14-dev libomp-14-dev)
is_installed() {
  dpkg -s "$1" 2>/dev/null | grep -q '^Status: install ok installed$'
}
missing=()
for p in "${packages[@]}"; do
  is_installed "$p" || missing+=("$p")
done
if ((${#missing[@]} > 0)); then
  echo "fuzz: installing missing packages: ${missing[*]}"
  sudo=()
  if [[ $(id -u) -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1; then
      sudo=(sudo)
    else
      echo "fuzz: not root and sudo is not available; as root run:" >&2
      echo "  apt-get update && apt-get install -y --no-install-recommends ${missing[*]}" >&2
      exit 1
    fi
  fi
  install_missing() {
    "${sudo[@]}" apt-get update &&
      "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y --no-install-recommends "${missing[@]}"
  }
  install_missing || {
    echo "fuzz: installing failed; retrying once in 5 s" >&2
    sleep 5
    install_missing
  }
fi

jobs="${SPHCUT_JOBS:-$(nproc)}"
# -O1 -g without NDEBUG: readable stacks, and assert() and Eigen's bounds checks stay on.
cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DSPHCUT_FUZZ=ON -DSPHCUT_WARNINGS_AS_ERRORS=ON \
  -DSPHCUT_BUILD_TESTS=OFF -DSPHCUT_BUILD_BENCHMARKS=OFF -DSPHCUT_BUILD_PYTHON=OFF
cmake --build build-fuzz -j"${jobs}" --target sphcut_fuzzers

work="$(mktemp -d "${TMPDIR:-/tmp}/sphcut-fuzz.XXXXXX")"
trap 'rm -rf "${work}"' EXIT

export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
failed=()
while IFS='|' read -r name executable corpus dict; do
  [[ -z "${name}" || "${name}" == \#* ]] && continue
  mkdir -p "${work}/${name}/corpus" "${work}/${name}/artifacts"
  cp -R "${corpus}/." "${work}/${name}/corpus/"
  seeds=$(find "${work}/${name}/corpus" -type f | wc -l)
  args=(-max_total_time="${seconds}" -timeout="${timeout}" -rss_limit_mb=2048 -max_len=8192
    -print_final_stats=1 -artifact_prefix="${work}/${name}/artifacts/")
  [[ -n "${dict}" ]] && args+=(-dict="${dict}")
  log="${work}/${name}/fuzz.log"
  echo "fuzz: ${name}: ${seconds} s from ${seeds} seeds (${corpus#"${PWD}/"})"
  status=0
  "${executable}" "${args[@]}" "${work}/${name}/corpus" </dev/null >"${log}" 2>&1 || status=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "${log}")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "${log}")
  inputs=$(find "${work}/${name}/corpus" -type f | wc -l)
  if ((status == 0)); then
    echo "fuzz: ${name}: passed, ${runs:-?} inputs run (${rate:-?}/s), corpus ${seeds} -> ${inputs}"
    continue
  fi
  failed+=("${name}")
  echo "fuzz: ${name}: FAILED (libFuzzer exit status ${status}); the end of its log:" >&2
  tail -n 80 "${log}" >&2
  mkdir -p "fuzz/crashes/${name}"
  cp "${log}" "fuzz/crashes/${name}/fuzz.log"
  found=0
  for artifact in "${work}/${name}/artifacts"/*; do
    [[ -f "${artifact}" ]] || continue
    cp "${artifact}" "fuzz/crashes/${name}/"
    found=1
    copy="fuzz/crashes/${name}/$(basename "${artifact}")"
    cat >&2 <<MESSAGE
fuzz: ${name}: the input is saved as ${copy}
  reproduce:  ${executable#"${PWD}/"} ${copy}
  minimise:   ${executable#"${PWD}/"} -minimize_crash=1 -max_total_time=60 ${copy}
  Turn it into a regression test: move it (or its minimised form) to
  fuzz/regressions/${name}/ under a name saying what it does, fix the bug, and check that
  the replay test passes (ctest --test-dir build -R FuzzRegression). Do not leave it
  in fuzz/crashes/, which git ignores.
MESSAGE
  done
  ((found)) || echo "fuzz: ${name}: libFuzzer left no input; see fuzz/crashes/${name}/fuzz.log" >&2
done <build-fuzz/fuzz/fuzzers.txt

if ((${#failed[@]} > 0)); then
  echo "fuzz: findings in: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz: no findings"
