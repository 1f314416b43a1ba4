"""``ros2 launch dtwm_ros predictor.launch.py``: the predictor as a managed node, and optionally
the replay of a bag (with /clock; the nodes then use sim time), the planner_listener and the
Foxglove bridge.

Examples::

    ros2 launch dtwm_ros predictor.launch.py
    ros2 launch dtwm_ros predictor.launch.py bag:=/data/episode_bag foxglove:=true
    ros2 launch dtwm_ros predictor.launch.py camera_qos:=sensor_data camera_transport:=compressed

The predictor starts with ``config/predictor.yaml`` from the package share (``params_file``),
its own ``autostart`` configuring and activating it (``autostart:=false``: drive it with
``ros2 lifecycle set``). Its Fast DDS participant uses ``config/fastdds_camera.xml``
(``dds_profile``; empty for Fast DDS's defaults): best-effort 640x480 cameras lose most frames
without it (README, "Cameras").
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import LifecycleNode, Node

from launch import LaunchDescription

PACKAGE = "dtwm_ros"

# name -> (default, description); a default None is filled in from the package share
ARGUMENTS = {
    "namespace": ("", "namespace of every node started here"),
    "params_file": (None, "predictor parameter YAML (default: share/dtwm_ros/config/predictor.yaml)"),
    "dds_profile": (None, "Fast DDS XML profile of the predictor (default: "
                          "share/dtwm_ros/config/fastdds_camera.xml; empty: none)"),
    "autostart": ("true", "the predictor configures and activates itself"),
    "camera_qos": ("parameters", "parameters or sensor_data (best effort, keep last 5)"),
    "camera_transport": ("raw", "raw (camera/image_raw) or compressed (.../compressed)"),
    "bag": ("", "a rosbag2 folder to replay with --clock (empty: no replay)"),
    "rate": ("1.0", "replay rate"),
    "use_sim_time": (None, "true when a bag is replayed, else false"),
    "planner_listener": ("false", "start the planner_listener example"),
    "foxglove": ("false", "start the Foxglove bridge (needs requirements-foxglove.txt)"),
    "foxglove_port": ("8765", "the Foxglove bridge's WebSocket port (127.0.0.1)"),
}


def _defaults() -> dict[str, str]:
    share = get_package_share_directory(PACKAGE)
    return {"params_file": os.path.join(share, "config", "predictor.yaml"),
            "dds_profile": os.path.join(share, "config", "fastdds_camera.xml")}


def generate_launch_description() -> LaunchDescription:
    filled = _defaults()
    cfg = {name: LaunchConfiguration(name) for name in ARGUMENTS}
    declared = []
    for name, (default, description) in ARGUMENTS.items():
        if name == "use_sim_time":
            default = PythonExpression(["'true' if '", cfg["bag"], "' else 'false'"])
        elif default is None:
            default = filled[name]
        declared.append(DeclareLaunchArgument(name, default_value=default,
                                              description=description))
    sim_time = {"use_sim_time": cfg["use_sim_time"]}
    profile = {"FASTRTPS_DEFAULT_PROFILES_FILE": cfg["dds_profile"]}
    predictor = LifecycleNode(
        package=PACKAGE, executable="predictor", name="dtwm_predictor",
        namespace=cfg["namespace"], output="screen", additional_env=profile,
        parameters=[cfg["params_file"], sim_time,
                    {"autostart": cfg["autostart"], "camera_qos": cfg["camera_qos"],
                     "camera_transport": cfg["camera_transport"]}])
    replay = Node(
        package=PACKAGE, executable="replay", name="dtwm_replay", namespace=cfg["namespace"],
        output="screen", arguments=[cfg["bag"], "--clock", "--rate", cfg["rate"]],
        condition=IfCondition(PythonExpression(["'", cfg["bag"], "' != ''"])))
    listener = Node(
        package=PACKAGE, executable="planner_listener", name="dtwm_planner_listener",
        namespace=cfg["namespace"], output="screen", parameters=[sim_time],
        condition=IfCondition(cfg["planner_listener"]))
    bridge = Node(
        package=PACKAGE, executable="foxglove_bridge", name="dtwm_foxglove_bridge",
        namespace=cfg["namespace"], output="screen",
        parameters=[sim_time, {"port": cfg["foxglove_port"]}],
        condition=IfCondition(cfg["foxglove"]))
    return LaunchDescription([*declared, predictor, replay, listener, bridge])
