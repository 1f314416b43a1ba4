"""The predictor's Fast DDS profile by default (``dtwm_ros.dds_profile``), and the start-up
warning when the user opted out of it."""

from __future__ import annotations

import os
import subprocess
import sys
from types import SimpleNamespace
from xml.etree import ElementTree

from rclpy.qos import ReliabilityPolicy

from dtwm_ros import dds_profile as D
from dtwm_ros import wiring as W


def test_the_package_profile_is_found_and_is_the_launch_files():
    path = D.package_profile()
    assert path is not None and path.name == "fastdds_camera.xml"
    ElementTree.parse(path)  # well-formed
    assert "<useBuiltinTransports>false</useBuiltinTransports>" in path.read_text()


NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def _default_profile(kind: str):
    """The package profile's default ``data_writer`` or ``data_reader`` element."""
    root = ElementTree.parse(D.package_profile()).getroot()
    return root.find(f"f:{kind}[@is_default_profile='true']", NS)


def test_the_profile_s_writers_repair_within_50_ms_and_fast_dds_reads_it_without_error():
    period = _default_profile("data_writer").find("f:times/f:heartbeatPeriod", NS)
    seconds = int(period.find("f:sec", NS).text) + int(period.find("f:nanosec", NS).text) / 1e9
    assert seconds == 0.05  # the stock 3 s left a stock subscriber's lost fragments that long
    # Fast DDS logs a misspelt tag as an XMLPARSER error and drops the whole profile
    code = ("import rclpy; from std_msgs.msg import String; rclpy.init(); "
            "n = rclpy.create_node('profile_probe'); n.create_publisher(String, 'probe', 1); "
            "n.destroy_node(); rclpy.shutdown()")
    env = {**os.environ, D.FASTDDS_ENV: str(D.package_profile()), D.XML_QOS_ENV: "1"}  # worker's domain
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and "XMLPARSER" not in out.stdout + out.stderr, out.stderr


def test_unset_it_points_fast_dds_at_the_package_profile_and_its_memory_policy():
    env: dict[str, str] = {}
    assert D.apply_default(env) == str(D.package_profile())
    assert env == {D.FASTDDS_ENV: str(D.package_profile()), D.XML_QOS_ENV: "1"}
    launch = {D.FASTDDS_ENV: str(D.package_profile())}  # the launch file's default dds_profile
    assert D.apply_default(launch) == str(D.package_profile()) and launch[D.XML_QOS_ENV] == "1"
    mine = {D.XML_QOS_ENV: "0"}  # the user's own choice wins
    D.apply_default(mine)
    assert mine[D.XML_QOS_ENV] == "0"


def test_the_profile_frees_history_payloads_and_keeps_synchronous_publishing():
    writer, reader = _default_profile("data_writer"), _default_profile("data_reader")
    assert writer.find("f:historyMemoryPolicy", NS).text == "DYNAMIC"
    assert reader.find("f:historyMemoryPolicy", NS).text == "DYNAMIC"
    assert writer.find("f:qos/f:publishMode/f:kind", NS).text == "SYNCHRONOUS"  # rmw's Jazzy default


def test_a_choice_already_made_is_kept():
    launch = {D.FASTDDS_ENV: "/opt/site/profile.xml"}  # the launch file's dds_profile:=
    assert D.apply_default(launch) == "/opt/site/profile.xml"
    assert launch == {D.FASTDDS_ENV: "/opt/site/profile.xml"}  # not ours: its own memory policy
    stock = {D.CHOICE_ENV: ""}  # Fast DDS's own defaults
    assert D.apply_default(stock) is None and D.FASTDDS_ENV not in stock
    own = {D.CHOICE_ENV: "/home/me/dds.xml"}
    assert D.apply_default(own) == "/home/me/dds.xml" and own[D.FASTDDS_ENV] == "/home/me/dds.xml"
    cyclone = {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}  # not Fast DDS: nothing to do
    assert D.apply_default(cyclone) is None and D.FASTDDS_ENV not in cyclone


def test_a_camera_without_a_profile_is_warned_about_at_start_up(monkeypatch):
    logged: list[str] = []
    node = SimpleNamespace(get_logger=lambda: SimpleNamespace(warning=logged.append))
    reliable = SimpleNamespace(reliability=ReliabilityPolicy.RELIABLE)
    best_effort = SimpleNamespace(reliability=ReliabilityPolicy.BEST_EFFORT)
    monkeypatch.setenv(D.FASTDDS_ENV, str(D.package_profile()))
    W.warn_without_profile(node, reliable)
    assert logged == []
    monkeypatch.delenv(D.FASTDDS_ENV)
    W.warn_without_profile(node, reliable)
    W.warn_without_profile(node, best_effort)
    assert len(logged) == 2 and all("without a Fast DDS profile" in line for line in logged)
    assert "40 %" in logged[0] and "lose fragments" in logged[1]
    assert "DTWM_DDS_PROFILE" in logged[0]
