#!/usr/bin/env bash
# Drives `sphcut view` as a user would, with xdotool under the X server of DISPLAY: a right
# drag moves the blade up through the body, a left drag orbits, Esc quits. Used by
# Viewer.MouseDragsTheBladeThroughTheBody (viewer_test.cpp).
# Usage: drag_blade.sh SPHCUT SCENE OUT_DIR
set -euo pipefail
# shellcheck source=viewer_window.sh
source "$(dirname "$0")/viewer_window.sh"
cli="$1" scene="$2" out="$3"
"${cli}" view "${scene}" --width 800 --height 600 --record "${out}/drag.replay.json" \
  --screenshot "${out}/drag.png" >"${out}/view.log" 2>&1 &
pid=$!
window=$(wait_for_window drag_blade "${pid}" "${out}/view.log")
sleep 1
# The blade waits below the body's front; drag it right, then up through the body.
xdotool mousemove --window "${window}" 380 520 mousedown 3
for x in $(seq 380 8 480); do xdotool mousemove --window "${window}" "${x}" 500; sleep 0.03; done
for y in $(seq 500 -8 150); do xdotool mousemove --window "${window}" 480 "${y}"; sleep 0.03; done
xdotool mouseup 3
sleep 0.5
xdotool mousemove --window "${window}" 600 300 mousedown 1 mousemove --window "${window}" 650 320 \
  mouseup 1
sleep 0.5
xdotool windowfocus --sync "${window}" 2>/dev/null || true
xdotool key Escape
wait_for_exit drag_blade "${pid}" "${out}/view.log" 30
