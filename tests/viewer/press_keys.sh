#!/usr/bin/env bash
# Drives `sphcut view` from the keyboard with xdotool under the X server of DISPLAY: N
# steps (paused), W held and tapped moves the blade in depth, P takes a screenshot, M starts and stops
# a movie, F2 saves the replay, space runs, Esc quits. Used by
# Viewer.KeysStepScreenshotRecordAndQuit (viewer_test.cpp).
# Usage: press_keys.sh SPHCUT SCENE OUT_DIR
set -euo pipefail
# shellcheck source=viewer_window.sh
source "$(dirname "$0")/viewer_window.sh"
cli="$1" scene="$2" out="$3"
cd "${out}"  # P writes screenshot_NNN.png into the working directory
"${cli}" view "${scene}" --paused --width 640 --height 480 --record "${out}/keys.replay.json" \
  --movie-dir "${out}/movie" >"${out}/view.log" 2>&1 &
pid=$!
window=$(wait_for_window press_keys "${pid}" "${out}/view.log")
sleep 1
# The pointer over the scene, away from the panel (which would take the keys).
xdotool mousemove --window "${window}" 500 400
xdotool windowfocus --sync "${window}" 2>/dev/null || true
sleep 1  # the first frames (a key before them is lost)
for _ in 1 2 3; do xdotool key n; sleep 0.3; done
xdotool keydown w; sleep 0.4; xdotool keyup w
for _ in 1 2 3; do xdotool key w; sleep 0.1; done
sleep 0.2
xdotool key p; sleep 0.5
xdotool key m; sleep 0.5; xdotool key m
sleep 0.2
xdotool key F2; sleep 0.5
cp "${out}/keys.replay.json" "${out}/f2.replay.json" 2>/dev/null || true  # exit rewrites it
xdotool key space; sleep 1
xdotool key Escape
wait_for_exit press_keys "${pid}" "${out}/view.log" 50
