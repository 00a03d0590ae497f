#!/usr/bin/env bash
# Configures and builds the package (core, command line, nodelet when ROS is installed) into build/.
set -euo pipefail
cd "$(dirname "$0")/.."
# Debian's ROS tools need the system python3 first on PATH (a pyenv python3 lacks the ROS modules).
export PATH=/usr/bin:$PATH
cmake -S . -B build -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 "$@"
cmake --build build -j"$(nproc)"
