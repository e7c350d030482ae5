<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_payload_bringup</name>
  <version>0.1.0</version>
  <description>Launch file, recorder, project launcher and demo of the uav-payload suite</description>
  <maintainer email="maintainers@uav-payload.org">uav-payload maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uav_payload_sim</exec_depend>
  <exec_depend>uav_payload_control</exec_depend>
  <exec_depend>uav_payload_estimation</exec_depend>
  <exec_depend>uav_payload_analysis</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- rosbags and mcap come from PyPI (pip install rosbags mcap): no rosdep keys -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
