<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_payload_bringup</name>
  <version>0.2.0</version>
  <description>Bringing the uav-payload suite up: launch file, project launcher, recorder node and demo</description>
  <maintainer email="maintainers@uav-payload.org">uav-payload maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uav_payload_core</exec_depend>
  <exec_depend>uav_payload_ros</exec_depend>
  <exec_depend>uav_payload_sim</exec_depend>
  <exec_depend>uav_payload_estimation</exec_depend>
  <exec_depend>uav_payload_control</exec_depend>
  <exec_depend>uav_payload_analysis</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <!-- the recorder imports the message package of every recorded topic (contract.RECORDED_TOPICS) -->
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
