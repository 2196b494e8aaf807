"""Test-wide set-up: keep DDS on loopback and give every process its own domain."""

import os
import sys
from pathlib import Path

import pytest

# test helpers are imported one way everywhere: ``from helpers.<module> import ...`` (test/helpers/)
sys.path.insert(0, str(Path(__file__).resolve().parent))

# rcl reads both at rclpy.init(); set them before any test imports rclpy.
# Each pytest process (and xdist worker) gets a domain id of its own so parallel
# runs never cross-talk; DDS discovery never leaves the loopback interface.
# The base id comes from the Makefile (TEST_DOMAIN_ID); worker k of pytest-xdist uses base + k.
_worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").lstrip("gw") or "0")
_base = int(os.environ.get("ROS_DOMAIN_ID", str(10 + os.getpid() % 80)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str((_base + _worker) % 101)


@pytest.fixture
def ros_context():
    """A fresh rclpy context, shut down after the test."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


@pytest.fixture(scope="session")
def engine():
    """The GM 4.2 L6 engine file (config/engines/gm42_l6.yaml); read-only, shared by every test."""
    from residual_estimator_ros.physics.engine_config import load_engine

    return load_engine("gm42_l6")


@pytest.fixture(scope="session")
def sim(engine):
    """The core single-cylinder simulation of ``engine`` at 0.5 deg (stateless between runs)."""
    from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim

    return SingleCylinderSim(engine, step_deg=0.5)
