#!/usr/bin/env bash
# Installs every Debian package the build, the tests and the demo need (Debian 12 bookworm, as root).
set -euo pipefail
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
  build-essential cmake pkg-config git \
  libtorch-dev libopenblas0-pthread python3-torch \
  libopencv-dev libeigen3-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev \
  catkin libroscpp-dev libnodeletlib-dev libnodelet-dev libnodeletlib-tools libcv-bridge-dev \
  libimage-transport-dev libmessage-filters-dev libimage-geometry-dev libstereo-msgs-dev \
  libdynamic-reconfigure-config-init-mutex-dev libdiagnostic-updater-dev librosbag-dev \
  ros-core python3-rostest librostest-dev python3-sensor-msgs python3-rosbag python3-dynamic-reconfigure \
  ros-stereo-image-proc python3-numpy python3-opencv \
  rosbash python3-stereo-msgs python3-diagnostic-msgs opencv-doc >/dev/null
# rosbash: rosrun; python3-stereo-msgs, python3-diagnostic-msgs: the rostest nodes; opencv-doc: the demo's
# sample pair (aloeL.jpg/aloeR.jpg). rviz (optional, large) only for demo.launch/replay.launch rviz:=true.
