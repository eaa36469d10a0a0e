<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_selforg</name>
  <version>0.1.0</version>
  <description>
    Self-organized task switching of a simulated 2-joint planar arm (Koglin, Sandor, Gros):
    moving targets, the arm dynamics with its adaptive dissipation (ED, TP, AT), following-phase
    metrics, MCAP recording and replay, and the paper's experiments.
  </description>
  <maintainer email="arm-selforg@example.org">arm_selforg developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every key here resolves with rosdep on Jazzy and Kilted (scripts/check_rosdep.py).
       What rosdep has no key for (mcap, zstandard, lz4, imageio-ffmpeg, dask) is in
       requirements-python.txt; test/test_dependencies.py keeps both lists and the imports
       of the package in step. -->

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- launch/ros2_control.launch.py -->
  <exec_depend>controller_manager</exec_depend>
  <exec_depend>hardware_interface</exec_depend>
  <exec_depend>joint_state_broadcaster</exec_depend>
  <exec_depend>forward_command_controller</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-imageio</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>python3-flake8</test_depend>
  <test_depend>python3-psutil</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
