<?xml version="1.0"?>
<package format="3">
  <name>avrd_common</name>
  <version>0.1.0</version>
  <description>Shared conventions: frames, quaternions, constants, geometry, scenario schema, stage data types.</description>
  <maintainer email="avrd@example.com">AVRD engineers</maintainer>
  <license>Apache-2.0</license>

  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
