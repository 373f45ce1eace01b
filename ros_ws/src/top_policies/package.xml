<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>top_policies</name>
  <version>0.1.0</version>
  <description>Learned components of TOP: beta-VAE motion prior, lower-body balance policy, time optimization policy; training, ONNX export, and their nodes.</description>
  <maintainer email="maintainers@top-robotics.dev">TOP maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>top_msgs</exec_depend>
  <exec_depend>top_core</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>top_ros</exec_depend>
  <exec_depend>top_motion</exec_depend>
  <exec_depend>top_sim_bridge</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
