# ROS 1 layer, part 2 (after the core targets): the nodelet library, the standalone node, the demo
# publisher, install rules and the rostests. The ROS code never includes torch headers; it reaches the
# matchers only through StereoMatcher (mlg_stereo_core).
# src/ros holds the nodelet library; src/nodes the executables, one file each (as stereo_image_proc).
file(GLOB MLG_ROS_SOURCES CONFIGURE_DEPENDS src/ros/*.cpp)

add_library(mlg_stereo_nodelet SHARED ${MLG_ROS_SOURCES})
target_include_directories(mlg_stereo_nodelet PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_INCLUDE_DESTINATION})
target_include_directories(mlg_stereo_nodelet SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
target_compile_options(mlg_stereo_nodelet PRIVATE ${MLG_WARNINGS})
target_link_libraries(mlg_stereo_nodelet PUBLIC mlg_stereo_core ${catkin_LIBRARIES})
# The generated StereoDepthConfig.h must exist before the nodelet compiles.
add_dependencies(mlg_stereo_nodelet ${PROJECT_NAME}_gencfg ${catkin_EXPORTED_TARGETS})
set_target_properties(mlg_stereo_nodelet PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_LIB_DESTINATION})

function(mlg_ros_executable name source)
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE ${MLG_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARGN})
  # rosrun and roslaunch look for executables in the package's libexec folder.
  set_target_properties(${name} PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  install(TARGETS ${name} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endfunction()

mlg_ros_executable(stereo_depth_node src/nodes/stereo_depth_main.cpp mlg_stereo_nodelet)
# The demo publisher needs only ROS and OpenCV (it reads two images and publishes them).
mlg_ros_executable(stereo_pair_publisher src/nodes/stereo_pair_publisher.cpp ${catkin_LIBRARIES} ${OpenCV_LIBS})
# Stores one published frame as files (the end of the demo); the message conversions live in the nodelet library.
mlg_ros_executable(depth_snapshot src/nodes/depth_snapshot.cpp mlg_stereo_nodelet)
target_include_directories(stereo_pair_publisher SYSTEM PRIVATE ${catkin_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})

install(TARGETS mlg_stereo_nodelet LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
# No headers are installed: the ROS headers need the core's, and the product is the nodelet, not a C++ API.
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # ROS-free helpers of the ROS layer (validation, conversion, worker, settings) without a master.
  catkin_add_gtest(test_ros_units test/ros/ros_units_test.cpp)
  if(TARGET test_ros_units)
    target_compile_options(test_ros_units PRIVATE ${MLG_WARNINGS})
    # Debian's catkin links gtest without its main().
    find_package(GTest REQUIRED)
    target_link_libraries(test_ros_units mlg_stereo_nodelet GTest::gtest_main)
    target_compile_definitions(test_ros_units PRIVATE MLG_STEREO_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endif()
  # Node-level tests: python test nodes against the nodelet (sgbm, tiny images) under rostest.
  set(MLG_ROSTEST_DEPS mlg_stereo_nodelet stereo_depth_node stereo_pair_publisher depth_snapshot)
  foreach(t synthetic_geometry bad_input lazy_reconfigure mlg_plumbing mlg_geometry startup_failure bag_replay)
    add_rostest(test/ros/${t}.test DEPENDENCIES ${MLG_ROSTEST_DEPS})
  endforeach()
  # A consumer nobody here wrote: Debian's depth_image_proc nodelets (libdepth-image-proc-dev has their
  # plugin description) on our depth.
  if(EXISTS /usr/share/depth_image_proc/nodelet_plugins.xml)
    add_rostest(test/ros/depth_image_proc_consumer.test DEPENDENCIES ${MLG_ROSTEST_DEPS})
  else()
    message(STATUS "rostest depth_image_proc_consumer skipped: apt-get install libdepth-image-proc-dev")
  endif()
  # The installed tree, moved away from the build: command line and node run on the installed model.
  add_test(NAME install_tree COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test/install/check_install.sh ${CMAKE_BINARY_DIR})
  # demo.launch on the real Aloe pair that opencv-doc ships (scripts/install_deps.sh installs it).
  set(MLG_ALOE_LEFT /usr/share/doc/opencv-doc/examples/data/aloeL.jpg)
  if(EXISTS ${MLG_ALOE_LEFT})
    add_rostest(test/ros/demo_launch.test DEPENDENCIES ${MLG_ROSTEST_DEPS})
  else()
    message(STATUS "rostest demo_launch skipped: ${MLG_ALOE_LEFT} is absent (apt-get install opencv-doc)")
  endif()
endif()
