<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>top_bringup</name>
  <version>0.1.0</version>
  <description>Graph launcher, graph configs, and the `top` command line of the TOP stack.</description>
  <maintainer email="maintainers@top-robotics.dev">TOP maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>top_msgs</exec_depend>
  <exec_depend>top_core</exec_depend>
  <exec_depend>top_ros</exec_depend>
  <exec_depend>top_motion</exec_depend>
  <exec_depend>top_policies</exec_depend>
  <exec_depend>top_sim_bridge</exec_depend>
  <exec_depend>top_teleop</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <!-- pip-only in this workspace (requirements/): foxglove-sdk (the viz node's Foxglove server) -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
