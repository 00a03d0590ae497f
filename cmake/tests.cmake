# One gtest executable per area so that building one area's tests does not compile the others.
find_package(GTest REQUIRED)

# Where tests find ../shared/data (absent on a fresh clone: tests that need it skip and say so).
get_filename_component(MLG_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" ABSOLUTE)

# gtest's main() plus a record of the skipped cases (test/unit/gtest_main.cpp), shared by every executable.
add_library(mlg_gtest_main STATIC test/unit/gtest_main.cpp)
target_link_libraries(mlg_gtest_main PUBLIC GTest::gtest)
# Where each executable's skip report goes (one file per test, rewritten by every run).
set(MLG_GTEST_SKIP_DIR ${CMAKE_BINARY_DIR}/gtest_skips)
file(MAKE_DIRECTORY ${MLG_GTEST_SKIP_DIR})

# Each executable gives two ctest entries: NAME runs every case and passes or fails on gtest's exit code alone
# (a skipped case never turns a failure into a skip), and NAME_skips, run after it, lists the cases that
# skipped and why, and is itself reported as skipped when there are any (ctest's summary then names it under
# "did not run"); scripts/run_tests.sh ends with the same list.
function(mlg_test name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_compile_options(${name} PRIVATE ${MLG_WARNINGS})
  target_compile_definitions(${name} PRIVATE
    MLG_SHARED_DIR="${MLG_SHARED_DIR}" MLG_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    MLG_BINARY_DIR="${CMAKE_BINARY_DIR}")
  target_link_libraries(${name} PRIVATE ${A_LIBS} mlg_gtest_main)
  target_precompile_headers(${name} PRIVATE <torch/torch.h>)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set(report ${MLG_GTEST_SKIP_DIR}/${name}.txt)
  add_test(NAME ${name} COMMAND ${name} --gtest_color=no)
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2;MLG_GTEST_SKIP_REPORT=${report}")
  add_test(NAME ${name}_skips COMMAND ${CMAKE_COMMAND} -DTEST=${name} -DREPORT=${report}
           -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/report_gtest_skips.cmake)
  set_tests_properties(${name}_skips PROPERTIES DEPENDS ${name} SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endfunction()

file(GLOB WEIGHTS_TESTS CONFIGURE_DEPENDS test/unit/weights/*.cpp)
if(WEIGHTS_TESTS)
  mlg_test(test_weights SOURCES ${WEIGHTS_TESTS} LIBS mlg_stereo_weights)
endif()
file(GLOB NETWORK_TESTS CONFIGURE_DEPENDS test/unit/network/*.cpp)
if(NETWORK_TESTS)
  mlg_test(test_network SOURCES ${NETWORK_TESTS} LIBS mlg_stereo_network mlg_stereo_training)
endif()
file(GLOB EVALUATION_TESTS CONFIGURE_DEPENDS test/unit/evaluation/*.cpp)
if(EVALUATION_TESTS)
  mlg_test(test_evaluation SOURCES ${EVALUATION_TESTS} LIBS mlg_stereo_evaluation)
endif()
file(GLOB TRAINING_TESTS CONFIGURE_DEPENDS test/unit/training/*.cpp)
if(TRAINING_TESTS)
  # libtorch only, like the generator and metrics it tests: runs on a GPU machine without OpenCV.
  mlg_test(test_training SOURCES ${TRAINING_TESTS} LIBS mlg_stereo_training)
endif()
if(OpenCV_FOUND)
  file(GLOB CORE_TESTS CONFIGURE_DEPENDS test/unit/core/*.cpp)
  if(CORE_TESTS)
    mlg_test(test_core SOURCES ${CORE_TESTS} LIBS mlg_stereo_data mlg_stereo_core mlg_stereo_training)
    # The layers: the library the nodelet links holds no training code (the data loaders live in
    # mlg_stereo_data, above it).
    add_test(NAME core_library_holds_no_training_code COMMAND bash -c
      "ar t '$<TARGET_FILE:mlg_stereo_core>' | grep -E '(dataset_samples|texture_bank|trainer|scene_generator)' && exit 1 || exit 0")
  endif()
endif()
file(GLOB CLI_TESTS CONFIGURE_DEPENDS test/unit/cli/*.cpp)
if(NOT OpenCV_FOUND)
  list(FILTER CLI_TESTS EXCLUDE REGEX ".*/test_(infer|stream|train_refinement)_cli\\.cpp$")  # these read images
endif()
if(CLI_TESTS)
  mlg_test(test_cli SOURCES ${CLI_TESTS} LIBS ${MLG_CLI_LIB})
  add_dependencies(test_cli mlg_stereo_cli)
  target_compile_definitions(test_cli PRIVATE MLG_CLI_PATH="$<TARGET_FILE:mlg_stereo_cli>")
endif()

# The command line and its tests as a libtorch-only machine builds them (no OpenCV, no ROS: the
# `#ifndef MLG_STEREO_HAVE_OPENCV` branches), from this build's libtorch-only libraries, which compile the same
# in both configurations: the test command checks that configuration without a second build tree
# (scripts/run_tests.sh --libtorch-only-tree builds the real one, as scripts/gpu_check.sh does).
if(OpenCV_FOUND AND CLI_TESTS)
  mlg_cli(mlg_stereo_cli_libtorch_only SOURCES ${CLI_LIBTORCH_ONLY_SOURCES} LIBS mlg_stereo_training)
  set_target_properties(mlg_stereo_cli_libtorch_only PROPERTIES OUTPUT_NAME mlg_stereo_libtorch_only
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set(LIBTORCH_ONLY_CLI_TESTS ${CLI_TESTS})
  list(FILTER LIBTORCH_ONLY_CLI_TESTS EXCLUDE REGEX ".*/test_(infer|stream|train_refinement)_cli\\.cpp$")
  mlg_test(test_cli_libtorch_only SOURCES ${LIBTORCH_ONLY_CLI_TESTS} LIBS mlg_stereo_training)
  add_dependencies(test_cli_libtorch_only mlg_stereo_cli_libtorch_only)
  target_compile_definitions(test_cli_libtorch_only PRIVATE
    MLG_CLI_PATH="$<TARGET_FILE:mlg_stereo_cli_libtorch_only>")
  # It must not need OpenCV or ROS at run time either (a GPU machine has neither).
  add_test(NAME libtorch_only_cli_links_torch_only
    COMMAND bash -c "readelf -d \"$1\" | grep -q NEEDED && ! readelf -d \"$1\" | grep -E 'NEEDED.*(opencv|roscpp)'"
            _ $<TARGET_FILE:mlg_stereo_cli_libtorch_only>)
endif()

# The GPU check script's CPU path (tiny configuration, small sizes, this build), so that it cannot rot
# between the times a GPU machine runs it in full. It passes on the script's exit status and a fresh table
# (no PASS_REGULAR_EXPRESSION: with one, ctest ignores the exit status).
add_test(NAME gpu_check_cpu
  COMMAND bash -c "rm -f \"$3/gpu_check.md\" && bash \"$1\" --device cpu --quick --skip-build --build \"$2\" --out \"$3\" && test -s \"$3/gpu_check.md\""
          _ ${CMAKE_CURRENT_SOURCE_DIR}/scripts/gpu_check.sh ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/gpu_check_cpu)

# One version: package.xml's (CMakeLists.txt reads it) equals CHANGELOG.md's newest heading and this build's.
add_test(NAME version_matches_changelog
  COMMAND ${CMAKE_COMMAND} -DPACKAGE_XML=${CMAKE_CURRENT_SOURCE_DIR}/package.xml
          -DCHANGELOG=${CMAKE_CURRENT_SOURCE_DIR}/CHANGELOG.md -DPROJECT_VERSION=${PROJECT_VERSION}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_version.cmake)
# ... and that check fails when they differ (a made-up CHANGELOG whose newest heading is another version).
file(WRITE ${CMAKE_BINARY_DIR}/version_check/CHANGELOG.md "# Changelog\n\n## 0.0.1 (unreleased)\n\n## ${PROJECT_VERSION}\n")
add_test(NAME version_check_detects_a_mismatch
  COMMAND bash -c "out=$(\"$1\" -DPACKAGE_XML=\"$2\" -DCHANGELOG=\"$3\" -P \"$4\" 2>&1); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && echo $out | grep -q 'newest heading of .* is .## 0.0.1'"
          _ ${CMAKE_COMMAND} ${CMAKE_CURRENT_SOURCE_DIR}/package.xml ${CMAKE_BINARY_DIR}/version_check/CHANGELOG.md
          ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_version.cmake)

# scripts/check_debian.sh takes the Debian mirror from the host's apt sources (made-up ones here).
add_test(NAME check_debian_mirror COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test/scripts/check_debian_mirror_test.sh)

# demo_launch's accuracy check (test/ros/depth_accuracy.py) on stand-in backend outputs built from Aloe's ground
# truth: the ground truth passes, a constant or shifted disparity fails. Python and numpy only, no ROS; it
# needs opencv-doc's aloeGT.png (and python3-opencv to read it: exit status 77, a skip, without).
set(MLG_ALOE_GT /usr/share/doc/opencv-doc/examples/data/aloeGT.png)
if(EXISTS ${MLG_ALOE_GT})
  get_filename_component(MLG_ALOE_DATA ${MLG_ALOE_GT} DIRECTORY)
  add_test(NAME demo_accuracy_check
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test/ros/depth_accuracy_test.py ${MLG_ALOE_DATA})
  set_tests_properties(demo_accuracy_check PROPERTIES SKIP_RETURN_CODE 77)
else()
  message(STATUS "test demo_accuracy_check skipped: ${MLG_ALOE_GT} is absent (apt-get install opencv-doc)")
endif()
