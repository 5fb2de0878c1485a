<?xml version="1.0"?>
<package format="3">
  <name>avrd_common</name>
  <version>0.1.0</version>
  <description>Shared pure conventions (no ROS): frames, quaternions, constants, geometry, rigid-body and noise models, scenario schema, stage data types and lifecycle, the wiring of the graph.</description>
  <maintainer email="avrd@example.com">AVRD engineers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
