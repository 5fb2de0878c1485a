<?xml version="1.0"?>
<package format="3">
  <name>avrd_estimation</name>
  <version>0.1.0</version>
  <description>The position filter and the target-attitude filter (two Kalman filters) and their nodes.</description>
  <maintainer email="avrd@example.com">AVRD engineers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>avrd_common</exec_depend>
  <exec_depend>avrd_sim</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>avrd_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
