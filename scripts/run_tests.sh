#!/usr/bin/env bash
# Installs everything, builds, and runs every test with ctest: the unit tests (gtest) and, when ROS is
# installed, the ROS tests (catkin registers its gtests and rostests with ctest; rostest starts its own
# roscore). Tests that need ../shared/data skip and say so when it is absent; the last lines list every
# skipped gtest case and why (ctest shows them as the skipped entries <test>_skips, cmake/tests.cmake).
set -euo pipefail
cd "$(dirname "$0")/.."
LIBTORCH_ONLY_TREE=0
for arg in "$@"; do
  case "$arg" in
    --libtorch-only-tree) LIBTORCH_ONLY_TREE=1 ;;
    *) echo "usage: bash scripts/run_tests.sh [--libtorch-only-tree]" >&2; exit 2 ;;
  esac
done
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
# How many gtest cases skipped and why, from the reports their main() writes (test/unit/gtest_main.cpp):
# printed last, after a failure too.
skip_summary() {
  local total=0 dir file line test lines=()
  for dir in "$@"; do
    for file in "$dir"/gtest_skips/*.txt; do
      [ -f "$file" ] || continue
      test=$(basename "$file" .txt)
      while IFS= read -r line; do
        [ -n "$line" ] || continue
        lines+=("  $test: ${line%%$'\t'*}: ${line#*$'\t'}")
        total=$((total + 1))
      done <"$file"
    done
  done
  if [ "$total" = 0 ]; then
    echo "== skipped: no gtest case"
  else
    echo "== skipped: $total gtest case(s) (test: case: reason)"
    printf '%s\n' "${lines[@]}"
  fi
}
skip_dirs=(build)
rm -f build/gtest_skips/*.txt
cd build
status=0
ctest --output-on-failure || status=$?
if command -v catkin_test_results >/dev/null && [ -d test_results ]; then
  results=0
  catkin_test_results test_results || results=$?
  [ "$status" != 0 ] || status=$results
fi
cd ..
if [ "$status" != 0 ]; then skip_summary "${skip_dirs[@]}"; exit "$status"; fi
# The libtorch-only command line and its tests (what a GPU machine without ROS or OpenCV builds) are part of
# the build above (tests.cmake: test_cli_libtorch_only, libtorch_only_cli_links_torch_only). --libtorch-only-tree
# also configures that machine's whole build tree without OpenCV and runs its tests (about 19 more minutes
# on 2 cores).
if [ "$LIBTORCH_ONLY_TREE" = 1 ]; then
  cmake -S . -B build_libtorch_only -DMLG_STEREO_WITH_ROS=OFF -DCMAKE_DISABLE_FIND_PACKAGE_OpenCV=TRUE \
    -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
  cmake --build build_libtorch_only -j"$(nproc)"
  if readelf -d build_libtorch_only/bin/mlg_stereo | grep -E "NEEDED.*(opencv|roscpp)"; then
    echo "the libtorch-only mlg_stereo links OpenCV or ROS directly" >&2
    exit 1
  fi
  skip_dirs+=(build_libtorch_only)
  rm -f build_libtorch_only/gtest_skips/*.txt
  (cd build_libtorch_only && ctest --output-on-failure) || status=$?
fi
skip_summary "${skip_dirs[@]}"
exit "$status"
