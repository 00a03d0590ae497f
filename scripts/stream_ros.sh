#!/usr/bin/env bash
# The live-camera check through ROS: starts stereo_depth.launch (its defaults, or the arguments given) in its
# own roscore, plays a folder of frames at RATE Hz with scripts/stream_ros.py and prints the output rate,
# latency and bad-2 it measured on <camera>/disparity, then the node's per-stage latencies from its diagnostics.
# usage: bash scripts/stream_ros.sh ROOT [RATE] [-- launch arguments, e.g. backend:=sgbm]
# ROOT: e.g. `mlg_stereo scenes --out /tmp/seq --size 640x480 --max-disp 128 --frames 100` then /tmp/seq/scene_000.
# Needs a build (scripts/build.sh) and python3-opencv.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$1; shift
RATE=10
if [ $# -gt 0 ] && [ "$1" != "--" ]; then RATE=$1; shift; fi
[ "${1:-}" = "--" ] && shift
export PATH=/usr/bin:$PATH ROSCONSOLE_STDOUT_LINE_BUFFERED=1
# shellcheck disable=SC1091
set +u; source build/devel/setup.bash; set -u
export ROS_MASTER_URI=http://localhost:${MLG_ROS_PORT:-11399}
roslaunch -p "${MLG_ROS_PORT:-11399}" mlg_stereo stereo_depth.launch "$@" > /tmp/mlg_stream_ros_launch.log 2>&1 &
LAUNCH=$!
trap 'kill $LAUNCH 2>/dev/null || true; wait $LAUNCH 2>/dev/null || true' EXIT
for _ in $(seq 60); do grep -q "ready:" /tmp/mlg_stream_ros_launch.log && break; sleep 1; done
grep -q "ready:" /tmp/mlg_stream_ros_launch.log || { echo "stream_ros.sh: the node did not start, see /tmp/mlg_stream_ros_launch.log" >&2; exit 1; }
/usr/bin/python3 scripts/stream_ros.py "$ROOT" --rate "$RATE"
