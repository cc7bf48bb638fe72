<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sihd_ros</name>
  <version>0.1.0</version>
  <description>
    Angular velocity and acceleration of the CRAFT cable robot winches from their
    encoder angles: a cascade of two SIHD-2 differentiators (semi-implicit
    homogeneous Euler differentiator with two projectors), a live rclpy node, a
    bag-replay tool with the Diop et al. and backward-difference references, and a
    CRAFT recording simulator with ground truth.
  </description>
  <maintainer email="sihd-ros@users.noreply.example">sihd_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>python3-setuptools</buildtool_depend>

  <!-- ROS packages: keys of jazzy/distribution.yaml (imported by the node, player, launch). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <!-- Python libraries: keys of rosdep/python.yaml (install_requires of setup.py). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- The mcap library has no key of its own; mcap-ros2-support (pip) installs it as its
       dependency. Optuna (sihd_tune only) has no key either and is not declared: sihd_tune
       says what to pip install when it is missing ('optuna>=5,<6', as setup.py; Ubuntu's
       python3-optuna 3.5 is older). -->
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-catkin-pkg-modules</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
