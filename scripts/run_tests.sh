#!/usr/bin/env bash
# Installs everything, builds, and runs every test with ctest: the unit tests (gtest) and, when ROS is
# installed, the ROS tests (catkin registers its gtests and rostests with ctest; rostest starts its own
# roscore). Tests that need ../shared/data skip and say so when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh
export PATH=/usr/bin:$PATH
if [ -f build/devel/setup.bash ]; then
  # catkin's test executables are not part of `all`.
  cmake --build build --target tests -j"$(nproc)"
  # catkin's setup scripts read unset variables.
  set +u
  # shellcheck disable=SC1091
  source build/devel/setup.bash
  set -u
fi
cd build
ctest --output-on-failure
if command -v catkin_test_results >/dev/null && [ -d test_results ]; then
  catkin_test_results test_results
fi
