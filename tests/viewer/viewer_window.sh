# Sourced by drag_blade.sh and press_keys.sh: waiting for the viewer's window and for it to
# close. Both take the tool's name (for messages), the viewer's pid and its log file.

# Prints the viewer's X window id once it appears (up to 10 s); else kills the viewer,
# shows its log and exits 1.
wait_for_window() {
  local tool="$1" pid="$2" log="$3" window=""
  for _ in $(seq 100); do
    window=$(xdotool search --name '^sphcut$' 2>/dev/null | head -1 || true)
    [[ -n "${window}" ]] && break
    sleep 0.1
  done
  if [[ -z "${window}" ]]; then
    kill "${pid}" 2>/dev/null || true
    echo "${tool}: no viewer window" >&2
    cat "${log}" >&2
    exit 1
  fi
  echo "${window}"
}

# After Esc: waits up to TENTHS tenths of a second for the viewer to exit; should Esc not
# have arrived, SIGTERM, on which the viewer closes as on Esc (writing its replay and
# screenshot). Says which, waits for the viewer and shows its log.
wait_for_exit() {
  local tool="$1" pid="$2" log="$3" tenths="$4"
  for _ in $(seq "${tenths}"); do
    kill -0 "${pid}" 2>/dev/null || break
    sleep 0.1
  done
  if kill -0 "${pid}" 2>/dev/null; then
    echo "${tool}: Esc did not close the viewer; SIGTERM"
    kill -TERM "${pid}" 2>/dev/null || true
  else
    echo "${tool}: Esc closed the viewer"
  fi
  wait "${pid}"
  cat "${log}"
}
