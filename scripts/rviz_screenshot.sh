#!/usr/bin/env bash
# Screenshot of rviz showing demo.launch's output, taken headless under Xvfb (the README's picture).
# Usage: scripts/rviz_screenshot.sh OUT.png [extra roslaunch args, e.g. backend:=mlg]
# Needs: rviz xvfb x11-apps imagemagick (apt-get install), and a built package (scripts/build.sh).
set -euo pipefail
out=$(realpath -m "${1:?usage: rviz_screenshot.sh OUT.png [roslaunch args]}")
shift
cd "$(dirname "$0")/.."
export PATH=/usr/bin:$PATH
set +u
source build/devel/setup.bash
set -u
display=:${RVIZ_DISPLAY:-77}
Xvfb "$display" -screen 0 1600x1000x24 >/dev/null 2>&1 &
xvfb=$!
trap 'kill -INT $launch 2>/dev/null || true; sleep 3; kill $xvfb 2>/dev/null || true' EXIT
sleep 2
export DISPLAY=$display LIBGL_ALWAYS_SOFTWARE=1
roslaunch mlg_stereo demo.launch rviz:=true "$@" >/tmp/rviz_screenshot_launch.log 2>&1 &
launch=$!
# Model load, warm-up, the first frames and rviz's first render.
sleep "${RVIZ_WAIT:-45}"
xwd -root -silent -display "$display" | /usr/bin/convert xwd:- -crop 1400x900+0+0 +repage "$out"
echo "wrote $out (launch log: /tmp/rviz_screenshot_launch.log)"
