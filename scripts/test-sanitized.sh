#!/usr/bin/env bash
# Runs the whole test suite a second time under AddressSanitizer (with LeakSanitizer) and
# UndefinedBehaviorSanitizer, in its own tree build-sanitize/. Any sanitizer report aborts
# the test that triggered it, so the script fails. Extra arguments go to ctest.
#
# Environment: SPHCUT_JOBS (parallel build jobs, default: nproc).
# See docs/reliability.md ("Sanitizers").
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

# The same packages as the Release build; setup.sh installs only what is missing and, when
# build/ is already up to date (as in CI after scripts/test.sh), returns in seconds.
./scripts/setup.sh

jobs="${SPHCUT_JOBS:-$(nproc)}"
# RelWithDebInfo at -O1 -g: readable stacks at about half the cost of -O0. NDEBUG is left
# out on purpose, so that assert() and Eigen's bounds checks run as well.
# The Python module is off: an ASan-instrumented extension cannot be loaded by a plain
# python3 (the ASan runtime must come first, LD_PRELOAD), and the Release run of
# scripts/test.sh runs its tests. What it calls is the library the suite tests here.
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DSPHCUT_SANITIZE=ON \
  -DSPHCUT_WARNINGS_AS_ERRORS=ON -DSPHCUT_BUILD_TESTS=ON -DSPHCUT_BUILD_BENCHMARKS=OFF \
  -DSPHCUT_BUILD_PYTHON=OFF
cmake --build build-sanitize -j"${jobs}"

# Stop at the first report of either sanitizer (abort, so ctest counts it as a failure);
# leaks are checked at exit. Programs the tests start (the CLI) inherit these settings.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

# The install test (label "install") is left out: it installs this instrumented libsphcut.a
# and links a consumer built without -fsanitize against it, which cannot link (undefined
# __asan_*/__ubsan_* symbols). The Release run of scripts/test.sh covers it.
#
# So are the three slowest tests, which the Release run covers as well. Under the
# instrumentation they took 213, 247 and 144 s on an idle 2-core machine (6 min of wall time
# at -j2, next slowest test 131 s) and 491, 460 and 298 s while another build shared it,
# close to the 600 s test timeout, so they would make CI slow and flaky. They run code the
# faster tests run too:
# - VtkOutput.WritesHundredThousandParticlesQuickly: a speed test of the VTK writer (its
#   5 s bound means nothing here); nearly all its time is building a 110 592-particle
#   model. The other VtkOutput tests check the writer under the sanitizers;
# - UniaxialStretch.VariationalOperatorGivesAxialAndLateralStrain and
#   WaveSpeed.VariationalOperatorAtSixCellPulse: long validation runs
#   against elasticity theory. What they run (the variational operator, its boundary
#   rules, the time step) stays under the sanitizers through the VariationalOperator.*,
#   Cantilever.*, ShippedScenes/* and the other UniaxialStretch and WaveSpeed tests.
# - Cantilever.CorotationalLargeDeflectionMatchesTheElastica: the nonlinear model's large-
#   deflection run against the elastica (34 s in Release, its own static Newton solve at 8
#   particles across). The nonlinear force path stays here through Nonlinear/*, Force/*,
#   FreedPiece.*, SmallStrainLimit.* and the other Cantilever tests.
# - Multigrid.IterationsAreIndependentOfTheRefinement: solves at 8^3, 16^3, 24^3 (20 s in
#   Release at load 4); the other Multigrid tests keep the V-cycle under the sanitizers.
# SPHCUT_SANITIZE_ALL=1 runs them too (about 6 more minutes on an idle machine).
slow='^(Multigrid\.IterationsAreIndependentOfTheRefinement|Cantilever\.CorotationalLargeDeflectionMatchesTheElastica|VtkOutput\.WritesHundredThousandParticlesQuickly|UniaxialStretch\.VariationalOperatorGivesAxialAndLateralStrain|WaveSpeed\.VariationalOperatorAtSixCellPulse)$'
exclude=()
[[ "${SPHCUT_SANITIZE_ALL:-0}" == 1 ]] || exclude=(-E "${slow}")
# The viewer's tests (label "gl") run here too, under Xvfb, except the two that drive the
# window with xdotool (label "interactive"): their input is timed against a viewer drawing tens
# of frames per second, and sanitized it draws one every few seconds, so the clicks and keys
# fall between frames. What they exercise (view's frame loop, its replay recording, the
# blade's contact) runs here through Viewer.PlaysAReplayToItsEnd..., Viewer.ItsRecording...
# and the ViewerSession tests. See tests/viewer/CMakeLists.txt for the one GL test that runs
# without LeakSanitizer (Mesa's driver unloaded at eglTerminate) and why.
exec ctest --test-dir build-sanitize --output-on-failure -j2 -LE 'install|interactive' "${exclude[@]}" "$@"
