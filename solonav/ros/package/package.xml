<?xml version="1.0"?>
<package format="2">
  <name>solonav</name>
  <version>0.1.0</version>
  <description>SoLo T-DIRL socially-aware local planner, crowd simulator, Voronoi global planner and map server
    (solonav's ROS 1 nodes; launched through `solonav ros launch`, which puts this folder on ROS_PACKAGE_PATH).</description>
  <maintainer email="maintainers@users.noreply.example">solonav maintainers</maintainer>
  <license>MIT</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
</package>
