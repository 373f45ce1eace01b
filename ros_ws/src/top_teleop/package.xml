<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>top_teleop</name>
  <version>0.1.0</version>
  <description>Teleoperation: human pose sources (file, UDP JSON, keyboard), retargeting to the G1 upper body, live MotionFrame publishing.</description>
  <maintainer email="maintainers@top-robotics.dev">TOP maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>top_msgs</exec_depend>
  <exec_depend>top_core</exec_depend>
  <exec_depend>top_ros</exec_depend>
  <exec_depend>top_motion</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
