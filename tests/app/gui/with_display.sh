#!/usr/bin/env bash
# Runs a command with a display: the one there is (DISPLAY set), or a private Xvfb at 1280x800x24
# (Mesa llvmpipe). Parallel test processes each get their own server; a server number another
# process took at the same moment is retried with the next one.
set -u
if [ -n "${DISPLAY:-}" ]; then exec "$@"; fi
if ! command -v xvfb-run >/dev/null; then
  echo "with_display.sh: no DISPLAY and no xvfb-run (install xvfb and xauth)" >&2
  exit 127
fi
base=$(( 200 + ($$ % 300) ))
for attempt in 0 1 2 3 4 5 6 7; do
  n=$(( base + attempt * 7 ))
  [ -e "/tmp/.X${n}-lock" ] && continue
  err=$(mktemp)
  xvfb-run -n "$n" -s "-screen 0 1280x800x24 -nolisten tcp" "$@" 2>"$err"
  rc=$?
  if grep -q "Xvfb failed to start\|Server is already active" "$err"; then rm -f "$err"; continue; fi
  cat "$err" >&2; rm -f "$err"
  exit $rc
done
echo "with_display.sh: could not start Xvfb" >&2
exit 127
