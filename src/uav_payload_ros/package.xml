<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_payload_ros</name>
  <version>0.2.0</version>
  <description>ROS-side support shared by the nodes of uav-payload: node base class, message classes of the contract, message checks, diagnostics</description>
  <maintainer email="maintainers@uav-payload.org">uav-payload maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uav_payload_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- tf2_msgs: /tf where it is installed (it has no PyPI wheel); imported by name, checked at run time -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
