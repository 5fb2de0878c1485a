<?xml version="1.0"?>
<package format="3">
  <name>avrd_ros</name>
  <version>0.1.0</version>
  <description>The ROS adapter every AVRD node shares: node base (sim time, the scenario parameter, main), QoS, message conversion.</description>
  <maintainer email="avrd@example.com">AVRD engineers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>avrd_common</exec_depend>
  <exec_depend>avrd_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
