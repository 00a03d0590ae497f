# ROS 1 layer, part 1 (before the core targets): find catkin, generate the dynamic reconfigure header and
# declare the catkin package. Included with include(), so plain set() reaches the top-level scope.
# Without catkin the rest of the project still builds; MLG_WITH_ROS stays OFF.
find_package(catkin QUIET)
if(NOT catkin_FOUND)
  message(STATUS "catkin not found: building without the ROS nodelet")
  set(MLG_WITH_ROS OFF)
  return()
endif()

set(MLG_ROS_COMPONENTS
  roscpp nodelet pluginlib image_transport message_filters cv_bridge sensor_msgs stereo_msgs std_msgs
  dynamic_reconfigure diagnostic_updater)
find_package(catkin REQUIRED COMPONENTS ${MLG_ROS_COMPONENTS})

# Must precede catkin_package(); writes devel/include/mlg_stereo/StereoDepthConfig.h and the Python module.
generate_dynamic_reconfigure_options(cfg/StereoDepth.cfg)

catkin_package(
  LIBRARIES mlg_stereo_nodelet
  CATKIN_DEPENDS ${MLG_ROS_COMPONENTS})

set(MLG_WITH_ROS ON)
