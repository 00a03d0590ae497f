# Placeholder until the nodelet lands: ROS is found but nothing is built for it yet.
find_package(catkin QUIET)
