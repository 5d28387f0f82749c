<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>biped_bringup</name>
  <version>0.1.0</version>
  <description>Bringup: walk launcher, MCAP recorder and player, analysis and figures.</description>
  <maintainer email="maintainers@biped-impedance.invalid">biped_impedance maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>biped_model</exec_depend>
  <exec_depend>biped_common</exec_depend>
  <exec_depend>biped_sim</exec_depend>
  <exec_depend>biped_gait_phase</exec_depend>
  <exec_depend>biped_impedance_controller</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- the launch file's record:=true runs `ros2 bag record -s mcap` -->
  <exec_depend>ros2bag</exec_depend>
  <!-- and robot_state_publisher:=true the URDF's TF -->
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rosbag2_storage_mcap</exec_depend>
  <!-- biped-bag-recover reads the chunks itself -->
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <!-- rosbags, mcap and mcap-ros2-support have no rosdep keys: pip install them on a ROS
       install (README, "On a ROS 2 Jazzy install"); the venv gets them from requirements.txt -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
