<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>water_sim</name>
  <version>0.1.0</version>
  <description>Water simulation for ROS 2: FFT ocean, Gerstner and height-field pools, SPH particles, floating bodies and caustics, published as ROS topics and services and shown in Rerun.</description>
  <maintainer email="water_sim@example.com">water_sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>water_sim_interfaces</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- rosdep key python3-numba resolves on Debian (and Ubuntu bionic/focal only, not noble):
       on Ubuntu 24.04 install numba with pip (requirements.txt). -->
  <exec_depend>python3-numba</exec_depend>
  <!-- pyFFTW has no rosdep key (Debian ships python3-pyfftw, rosdistro does not map it):
       it is pip-only here, see requirements.txt. -->
  <exec_depend>python3-yaml</exec_depend>
  <!-- rerun-sdk (visualisation) and pysplashsurf (the particle fluid's 3D surface) are pip-only as well:
       requirements.txt. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
