<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_payload_offline</name>
  <version>0.2.0</version>
  <description>Offline studies of uav-payload without middleware: the closed loop, its command, the controller comparison and the robustness campaigns on Dask</description>
  <maintainer email="maintainers@uav-payload.org">uav-payload maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uav_payload_core</exec_depend>
  <exec_depend>uav_payload_sim</exec_depend>
  <exec_depend>uav_payload_estimation</exec_depend>
  <exec_depend>uav_payload_control</exec_depend>
  <exec_depend>uav_payload_analysis</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-dask-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-optuna-pip</exec_depend>
  <!-- *-pip keys: PyPI packages (requirements.txt pins them) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
