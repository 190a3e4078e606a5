<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ride7dof_ros</name>
  <version>0.1.0</version>
  <description>
    Real-time 7-DOF full-vehicle ride simulator (heave, roll, pitch and four wheels) after
    Abu Bakar, Mohd Samin and Abd Aziz (2014), publishing IMU-like sensor messages and recording
    rosbag2/MCAP, with an offline sim-to-real gap diagnosis.
  </description>
  <maintainer email="ride7dof@example.com">ride7dof_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- rosdep keys as checked in docs/packaging.md. The core, for the node and the offline
       tools; rosbags and mcap have no rosdep key and come from pip (requirements.txt). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <!-- The tests, and the optional extras they exercise (setup.py extras_require: plots ->
       matplotlib, mdf -> h5py; asammdf, mujoco, pytest-xdist, mcap-ros2-support and
       import-linter have no rosdep key and come from pip: requirements-test.txt). -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-sympy</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>python3-colcon-common-extensions</test_depend>
  <test_depend>python3-flake8</test_depend>
  <test_depend>python3-flake8-quotes</test_depend>
  <test_depend>python3-flake8-docstrings</test_depend>
  <test_depend>pydocstyle</test_depend>
  <test_depend>python3-matplotlib</test_depend>
  <test_depend>python3-h5py</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
