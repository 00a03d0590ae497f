#!/usr/bin/env bash
# Installs every Debian package the build, the tests and the demo need, as root or as a user with sudo;
# package.xml declares the same dependencies by their ROS names. Debian 12 (bookworm) and Debian 13 (trixie)
# name every one of them alike (checked against both releases' package indexes; scripts/check_debian13.sh
# runs this script in a trixie root), so there is no per-release list: a name that differs in a later
# release belongs in a `case "$VERSION_CODENAME"` here, the one place.
#
# MLG_STEREO_TORCH=cuda installs Debian 13's CUDA build of libtorch instead (contrib and non-free in the apt
# sources; it conflicts with libtorch-dev, and its nvidia-cudnn installer downloads cuDNN from NVIDIA):
# libtorch-cuda-dev, python3-torch-cuda and the CUDA toolkit that its CMake files look for.
set -euo pipefail
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
case "${MLG_STEREO_TORCH:-cpu}" in
  cpu) TORCH_PACKAGES="libtorch-dev python3-torch" ;;
  cuda) TORCH_PACKAGES="libtorch-cuda-dev python3-torch-cuda nvidia-cuda-toolkit" ;;
  *) echo "install_deps.sh: MLG_STEREO_TORCH='${MLG_STEREO_TORCH}': expected cpu or cuda" >&2; exit 2 ;;
esac
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends \
  build-essential cmake pkg-config git \
  $TORCH_PACKAGES libopenblas0-pthread \
  libopencv-dev libgtest-dev libgmock-dev \
  catkin libroscpp-dev libnodeletlib-dev libnodelet-dev libnodeletlib-tools libcv-bridge-dev \
  libimage-transport-dev libmessage-filters-dev libstereo-msgs-dev \
  libdynamic-reconfigure-config-init-mutex-dev libdiagnostic-updater-dev \
  ros-core python3-rostest librostest-dev python3-sensor-msgs python3-rosbag python3-dynamic-reconfigure \
  python3-numpy python3-opencv \
  rosbash python3-stereo-msgs python3-diagnostic-msgs opencv-doc libdepth-image-proc-dev >/dev/null
# libdepth-image-proc-dev: depth_image_proc's nodelets (with their plugin description), a consumer of our
# depth in the tests. rosbash: rosrun; python3-stereo-msgs, python3-diagnostic-msgs: the rostest nodes; opencv-doc: the demo's
# sample pair (aloeL.jpg/aloeR.jpg). rviz (optional, large) only for demo.launch/replay.launch rviz:=true.
