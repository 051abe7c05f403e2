#!/usr/bin/env bash
# Drives `sphcut view` as a user would, with xdotool under the X server of DISPLAY: a right
# drag moves the blade up through the body, a left drag orbits, Esc quits. Used by
# Viewer.MouseDragsTheBladeThroughTheBody (viewer_test.cpp).
# Usage: drag_blade.sh SPHCUT SCENE OUT_DIR
set -euo pipefail
cli="$1" scene="$2" out="$3"
"${cli}" view "${scene}" --width 800 --height 600 --record "${out}/drag.replay.json" \
  --screenshot "${out}/drag.png" >"${out}/view.log" 2>&1 &
pid=$!
window=""
for _ in $(seq 100); do  # up to 10 s for the window to appear
  window=$(xdotool search --name '^sphcut$' 2>/dev/null | head -1 || true)
  [[ -n "${window}" ]] && break
  sleep 0.1
done
if [[ -z "${window}" ]]; then
  kill "${pid}" 2>/dev/null || true
  echo "drag_blade: no viewer window" >&2
  cat "${out}/view.log" >&2
  exit 1
fi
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
# Esc goes to the focused window (XTEST); should it not arrive, SIGTERM, on which the viewer
# closes as on Esc (writing its replay and screenshot).
for _ in $(seq 30); do
  kill -0 "${pid}" 2>/dev/null || break
  sleep 0.1
done
if kill -0 "${pid}" 2>/dev/null; then
  echo "drag_blade: Esc did not close the viewer; SIGTERM"
  kill -TERM "${pid}" 2>/dev/null || true
else
  echo "drag_blade: Esc closed the viewer"
fi
wait "${pid}"
cat "${out}/view.log"
