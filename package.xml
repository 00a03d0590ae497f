<?xml version="1.0"?>
<package format="2">
  <name>mlg_stereo</name>
  <version>0.9.0</version>
  <description>
    Learned stereo depth for ROS 1: the MLG-Stereo network (ViT-based iterative stereo matching) on libtorch,
    a ROS-free core library and command line, and a nodelet that publishes disparity, metric depth and
    point clouds.
  </description>
  <maintainer email="maintainers@mlg-stereo.org">mlg_stereo maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>image_transport</depend>
  <depend>message_filters</depend>
  <depend>cv_bridge</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <depend>stereo_msgs</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>diagnostic_updater</depend>
  <depend>diagnostic_msgs</depend>
  <!-- System libraries (rosdep keys): the core's image I/O and SGBM, the network's runtime. -->
  <depend>libopencv-dev</depend>
  <depend>libtorch-dev</depend>
  <depend>boost</depend>
  <exec_depend>libopenblas0-pthread</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>python3-numpy</test_depend>
  <test_depend>python3-opencv</test_depend>
  <test_depend>python3-torch</test_depend>
  <test_depend>libgmock-dev</test_depend>
  <test_depend>rosbag</test_depend>
  <test_depend>depth_image_proc</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
