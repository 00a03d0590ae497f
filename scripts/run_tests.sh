#!/usr/bin/env bash
# Installs everything, builds, and runs every test: unit tests through ctest, then the ROS tests (rostest
# starts its own roscore). Tests that need ../shared/data skip and say so when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh
export PATH=/usr/bin:$PATH
status=0
(cd build && ctest --output-on-failure) || status=1
if [ -f build/devel/setup.bash ] && grep -q '^run_tests:' build/Makefile 2>/dev/null; then
  # shellcheck disable=SC1091
  source build/devel/setup.bash
  cmake --build build --target run_tests -j1 || status=1
  catkin_test_results build/test_results || status=1
fi
exit $status
