<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_payload_estimation</name>
  <version>0.2.0</version>
  <description>H-infinity Kalman filter of a planar UAV with a suspended payload: the filter, its sequencing and the estimator node</description>
  <maintainer email="maintainers@uav-payload.org">uav-payload maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uav_payload_core</exec_depend>
  <exec_depend>uav_payload_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
