<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dtwm_ros</name>
  <version>0.1.0</version>
  <description>Dexterous Tactile World Model (DTWM) for ROS 2: online video prediction of egocentric bimanual manipulation from video, glove pressure and hand skeletons.</description>
  <maintainer email="dtwm@example.org">dtwm_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages the nodes import -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>

  <!-- launch/predictor.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>

  <!-- Python libraries with a rosdep key, checked against ros/rosdistro rosdep/python.yaml
       (commit 8468e88, 2026-08-22). apt keys: -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip keys (rosdep runs pip for them): torch + torchvision (python3-pytorch-pip; the apt
       key python3-torch gives Ubuntu 24.04's torch 2.1, older than the model code needs),
       transformers, rosbags. -->
  <exec_depend>python3-pytorch-pip</exec_depend>
  <exec_depend>python3-transformers-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- No rosdep key at that commit (neither python3-NAME nor python3-NAME-pip): pip-installed
       from requirements-colcon.txt, see the README's colcon route: diffusers, peft,
       accelerate, safetensors, sentencepiece, lpips. Optional, from
       requirements-foxglove.txt: foxglove-sdk (the foxglove_bridge executable). -->

  <test_depend>python3-pytest</test_depend>
  <!-- the reference the SSIM is tested against -->
  <test_depend>python3-skimage</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
