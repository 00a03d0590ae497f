cmake_minimum_required(VERSION 3.16)
# The version is package.xml's (one place; the test version_matches_changelog compares CHANGELOG.md with it).
include(cmake/package_version.cmake)
mlg_package_version(${CMAKE_CURRENT_SOURCE_DIR}/package.xml MLG_PACKAGE_VERSION)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS package.xml)
project(mlg_stereo VERSION ${MLG_PACKAGE_VERSION} LANGUAGES CXX)

# The core (network, weights, training) needs libtorch only; image I/O, SGBM, geometry and the `infer`
# command need OpenCV; the nodelet needs catkin. Each layer is built when its dependencies are found, so a
# GPU machine with only libtorch still builds the network, its tools and their tests.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(MLG_STEREO_WITH_ROS "Build the ROS 1 nodelet when catkin is found" ON)
option(MLG_STEREO_BUILD_TESTS "Build the unit tests" ON)
option(MLG_STEREO_OPENMP "Compile with OpenMP where libtorch's ATen uses it (our kernels' at::parallel_for)" ON)

find_package(Torch REQUIRED)
find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs calib3d)
find_package(Threads REQUIRED)
# at::parallel_for is a header template: without _OPENMP in our own translation units it runs the whole range
# on the calling thread, so every kernel of ours (attention, volumes, norms, refinement) used one core of two.
set(MLG_OPENMP_LIBS "")
if(MLG_STEREO_OPENMP)
  set(MLG_ATEN_OPENMP "")
  foreach(dir ${TORCH_INCLUDE_DIRS})
    if(NOT MLG_ATEN_OPENMP AND EXISTS "${dir}/ATen/Config.h")
      file(STRINGS "${dir}/ATen/Config.h" MLG_ATEN_OPENMP REGEX "define AT_PARALLEL_OPENMP 1")
    endif()
  endforeach()
  if(MLG_ATEN_OPENMP)
    find_package(OpenMP COMPONENTS CXX)
    if(OpenMP_CXX_FOUND)
      set(MLG_OPENMP_LIBS OpenMP::OpenMP_CXX)
    else()
      message(WARNING "libtorch uses OpenMP but no OpenMP was found: our kernels will run on one thread")
    endif()
  endif()
endif()

set(MLG_WITH_ROS OFF)
if(MLG_STEREO_WITH_ROS)
  include(cmake/ros_prelude.cmake)   # find_package(catkin ...), dynamic reconfigure, catkin_package()
endif()

set(MLG_WARNINGS -Wall -Wextra -Wpedantic -Wno-unused-parameter)
# config/ and models/ are found beside the running binary (common/share_paths); the source tree only serves
# binaries that lie inside this build folder.
set_source_files_properties(src/common/share_paths.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON COMPILE_DEFINITIONS
  "MLG_SOURCE_DIR_FOR_DATA=\"${CMAKE_CURRENT_SOURCE_DIR}\";MLG_BUILD_DIR_FOR_DATA=\"${CMAKE_BINARY_DIR}\"")

# One static library per source folder (or pair of folders), named after what it holds.
function(mlg_library name)
  cmake_parse_arguments(A "" "PCH_FROM" "SOURCES;LIBS" ${ARGN})
  add_library(${name} STATIC ${A_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_compile_options(${name} PRIVATE ${MLG_WARNINGS})
  target_link_libraries(${name} PUBLIC ${A_LIBS})
  # Parsing torch/torch.h costs ~15 s per translation unit; a precompiled header makes that once, and the
  # libtorch-only libraries (same flags) share mlg_stereo_common's.
  if(A_PCH_FROM)
    target_precompile_headers(${name} REUSE_FROM ${A_PCH_FROM})
  else()
    target_precompile_headers(${name} PRIVATE <torch/torch.h>)
  endif()
endfunction()

file(GLOB_RECURSE COMMON_SOURCES CONFIGURE_DEPENDS src/common/*.cpp)
file(GLOB_RECURSE WEIGHTS_SOURCES CONFIGURE_DEPENDS src/weights/*.cpp)
file(GLOB_RECURSE NETWORK_SOURCES CONFIGURE_DEPENDS src/network/*.cpp src/model/*.cpp)
file(GLOB_RECURSE TRAINING_SOURCES CONFIGURE_DEPENDS src/training/*.cpp)
file(GLOB_RECURSE EVALUATION_SOURCES CONFIGURE_DEPENDS src/evaluation/*.cpp)

# libtorch only, each on the one before: JSON, share paths, device/precision/threads, setting ranges;
mlg_library(mlg_stereo_common SOURCES ${COMMON_SOURCES} LIBS ${TORCH_LIBRARIES} ${MLG_OPENMP_LIBS} Threads::Threads
  ${CMAKE_DL_LIBS})
# safetensors, torch.save reader, DINOv2 import, strict state-dict loading;
mlg_library(mlg_stereo_weights SOURCES ${WEIGHTS_SOURCES} LIBS mlg_stereo_common PCH_FROM mlg_stereo_common)
# the MLG-Stereo network modules, the model and its file format;
mlg_library(mlg_stereo_network SOURCES ${NETWORK_SOURCES} LIBS mlg_stereo_weights PCH_FROM mlg_stereo_common)
# disparity metrics, the measures without ground truth and the dense baselines' hole filling;
mlg_library(mlg_stereo_evaluation SOURCES ${EVALUATION_SOURCES} LIBS mlg_stereo_common PCH_FROM mlg_stereo_common)
# generated scenes, augmentation, losses, optimiser and the trainer.
mlg_library(mlg_stereo_training SOURCES ${TRAINING_SOURCES} LIBS mlg_stereo_network mlg_stereo_evaluation
  PCH_FROM mlg_stereo_common)

if(OpenCV_FOUND)
  file(GLOB_RECURSE CORE_SOURCES CONFIGURE_DEPENDS src/io/*.cpp src/geometry/*.cpp src/matchers/*.cpp)
  # Everything a user of the library needs: images in, disparity/depth/points out, all backends.
  mlg_library(mlg_stereo_core SOURCES ${CORE_SOURCES} LIBS mlg_stereo_network ${OpenCV_LIBS})
  target_include_directories(mlg_stereo_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
  # Training data read from disk (datasets as sample sources, photo texture folders): OpenCV and the
  # trainer's types, so above both; the command line links it, the nodelet does not.
  file(GLOB_RECURSE DATA_SOURCES CONFIGURE_DEPENDS src/data/*.cpp)
  mlg_library(mlg_stereo_data SOURCES ${DATA_SOURCES} LIBS mlg_stereo_core mlg_stereo_training
    PCH_FROM mlg_stereo_core)
  set(MLG_CLI_LIB mlg_stereo_data mlg_stereo_core mlg_stereo_training)
  target_compile_definitions(mlg_stereo_core PUBLIC MLG_STEREO_HAVE_OPENCV=1)
else()
  message(STATUS "OpenCV not found: building the network and its tools without image I/O, SGBM and infer")
  set(MLG_CLI_LIB mlg_stereo_training)
endif()

file(GLOB_RECURSE CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
# What a libtorch-only build (a GPU machine without OpenCV) compiles of it: no infer, eval, scenes, stream.
set(CLI_LIBTORCH_ONLY_SOURCES ${CLI_SOURCES})
list(FILTER CLI_LIBTORCH_ONLY_SOURCES EXCLUDE REGEX ".*/(infer|eval|scenes|stream|train_refinement)_command\\.cpp$")

# The `mlg_stereo` command line from SOURCES on LIBS (tests.cmake also builds the libtorch-only variant).
function(mlg_cli target)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${target} ${A_SOURCES})
  target_compile_options(${target} PRIVATE ${MLG_WARNINGS})
  target_link_libraries(${target} PRIVATE ${A_LIBS})
  target_precompile_headers(${target} PRIVATE <torch/torch.h>)
  # A CUDA build of libtorch: the benchmark reads the caching allocator's peak statistics.
  if(TORCH_CUDA_LIBRARIES)
    target_compile_definitions(${target} PRIVATE MLG_STEREO_HAVE_CUDA=1)
  endif()
endfunction()

if(OpenCV_FOUND)
  mlg_cli(mlg_stereo_cli SOURCES ${CLI_SOURCES} LIBS ${MLG_CLI_LIB})
else()
  mlg_cli(mlg_stereo_cli SOURCES ${CLI_LIBTORCH_ONLY_SOURCES} LIBS ${MLG_CLI_LIB})
endif()
set_target_properties(mlg_stereo_cli PROPERTIES OUTPUT_NAME mlg_stereo)
if(MLG_WITH_ROS)
  # rosrun finds executables in the package's libexec folder.
  set_target_properties(mlg_stereo_cli PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
else()
  set_target_properties(mlg_stereo_cli PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()

if(MLG_WITH_ROS)
  include(cmake/ros_targets.cmake)
endif()

if(MLG_STEREO_BUILD_TESTS)
  enable_testing()
  include(cmake/tests.cmake)
endif()

# rosrun finds the command line in catkin's package folder; without ROS it goes to bin/.
if(MLG_WITH_ROS)
  install(TARGETS mlg_stereo_cli RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
else()
  install(TARGETS mlg_stereo_cli RUNTIME DESTINATION bin)
endif()
# The shipped models and configurations (training runs live elsewhere and are not installed), the .cfg.
install(DIRECTORY config models DESTINATION share/mlg_stereo)
install(FILES cfg/StereoDepth.cfg DESTINATION share/mlg_stereo/cfg)
