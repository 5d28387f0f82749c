<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>biped_bag</name>
  <version>0.1.0</version>
  <description>Bags: MCAP recorder and player (rosbag2 layout), bag I/O, recovery of killed recordings.</description>
  <maintainer email="maintainers@biped-impedance.invalid">biped_impedance maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>biped_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <!-- rosbags, mcap and mcap-ros2-support have no rosdep keys: pip install them on a ROS
       install (README); the venv gets them from requirements.txt -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
