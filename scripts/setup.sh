#!/usr/bin/env bash
# Installs the Debian 12 packages sphcut needs (only the missing ones), then configures
# and builds the Release tree in build/. Safe to run any number of times: on a machine
# that has everything it installs nothing and only brings the build up to date.
#
# Environment: SPHCUT_JOBS (parallel build jobs, default: nproc).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

# OpenMP comes with g++ (libgomp), so libomp-dev (LLVM's runtime) is not needed. The Python
# module (python/, docs/python.md) needs python3-dev and pybind11-dev; its tests need
# python3-numpy and python3-pytest, its example python3-matplotlib.
packages=(
  build-essential
  cmake
  libeigen3-dev
  nlohmann-json3-dev
  libcli11-dev
  libtinyobjloader-dev
  libgtest-dev
  libgmock-dev
  libbenchmark-dev
  python3-vtk9
  clang-format
  python3-dev
  pybind11-dev
  python3-numpy
  python3-pytest
  python3-matplotlib
  # The viewer (sphcut view, sphcut render; docs/viewer.md): GLFW, the libepoxy GL loader,
  # EGL, Dear ImGui (with its GLFW and OpenGL 3 backend sources), stb_image_write; Mesa's
  # software OpenGL (llvmpipe) for GLX and EGL, Xvfb and xdotool for the viewer's tests.
  libglfw3-dev
  libepoxy-dev
  libegl-dev
  libimgui-dev
  libstb-dev
  libgl1-mesa-dri
  libglx-mesa0
  libegl-mesa0
  xvfb
  xauth
  xdotool
  # `sphcut render --mp4` and its test (Render.Mp4WritesTheFramesAsAMovie, ffprobe included).
  ffmpeg
)

is_installed() {
  dpkg -s "$1" 2>/dev/null | grep -q '^Status: install ok installed$'
}

missing=()
if command -v dpkg >/dev/null 2>&1; then
  for p in "${packages[@]}"; do
    is_installed "$p" || missing+=("$p")
  done
else
  echo "setup: dpkg not found; this script supports Debian 12 only." >&2
  echo "setup: install the equivalents of: ${packages[*]}" >&2
  exit 1
fi

retry_once() {
  "$@" || {
    echo "setup: '$*' failed; retrying once in 5 s" >&2
    sleep 5
    "$@"
  }
}

if ((${#missing[@]} > 0)); then
  echo "setup: installing missing packages: ${missing[*]}"
  sudo=()
  if [[ $(id -u) -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1; then
      sudo=(sudo)
    else
      echo "setup: not root and sudo is not available; as root run:" >&2
      echo "  apt-get update && apt-get install -y --no-install-recommends ${missing[*]}" >&2
      exit 1
    fi
  fi
  install_missing() {
    "${sudo[@]}" apt-get update &&
      "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y --no-install-recommends "${missing[@]}"
  }
  retry_once install_missing
else
  echo "setup: all required Debian packages are installed"
fi

jobs="${SPHCUT_JOBS:-$(nproc)}"
# Tests, benchmarks and the Python module are named explicitly so that a stale cache cannot
# switch them off.
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSPHCUT_WARNINGS_AS_ERRORS=ON \
  -DSPHCUT_BUILD_TESTS=ON -DSPHCUT_BUILD_BENCHMARKS=ON -DSPHCUT_BUILD_PYTHON=ON
cmake --build build -j"${jobs}"
