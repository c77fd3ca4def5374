<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bspline_pnp</name>
  <version>0.1.0</version>
  <description>
    Smooth, fast pick-and-place trajectories for Delta and SCARA robots: quintic B-spline
    profiles along two axes of a local frame (Li, Huang and Chetwynd 2018), with the cycle
    time set by the robot's limits, streamed as trajectory_msgs/JointTrajectory.
  </description>
  <maintainer email="maintainers@bspline-pnp.invalid">bspline_pnp maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- rosbags (bag writing and reading) has no rosdep key: pip install rosbags==0.11.9;
       mcap (reading a bag cut short, from its records) likewise: pip install mcap==1.6.0 -->

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- without rosdep keys, from pip (pins in requirements.txt): ruckig and toppra (the
       peers of `bspline-pnp` benchmarks, bspline_pnp.tools.peers) and mcap-ros2-support
       (with mcap, an independent bag reader of the tests) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
