"""Shared fixtures. Tests mirror the source tree (tests/data, tests/model, ...)."""

from __future__ import annotations

import os

import pytest

# One DDS domain per test process, so parallel CI jobs and a developer's own ROS graph never
# see each other's topics. Set before anything imports rclpy.
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 200))
os.environ.setdefault("OMP_NUM_THREADS", "2")


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return int(os.environ["ROS_DOMAIN_ID"])
