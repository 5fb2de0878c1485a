<?xml version="1.0"?>
<package format="3">
  <name>avrd_bringup</name>
  <version>0.1.0</version>
  <description>Entry point: scenarios, the lockstep runner (single or multi process), the MCAP recorder, benchmarks.</description>
  <maintainer email="avrd@example.com">AVRD engineers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>avrd_common</exec_depend>
  <exec_depend>avrd_sim</exec_depend>
  <exec_depend>avrd_vision</exec_depend>
  <exec_depend>avrd_estimation</exec_depend>
  <exec_depend>avrd_guidance</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>avrd_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
