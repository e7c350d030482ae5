<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_payload_analysis</name>
  <version>0.1.0</version>
  <description>Offline analysis of uav-payload bags: metrics, paper-style figures, animation, report, comparison, CSV export</description>
  <maintainer email="maintainers@uav-payload.org">uav-payload maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uav_payload_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosbags and mcap come from PyPI (pip install rosbags mcap): no rosdep keys -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
