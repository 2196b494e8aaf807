"""Test-wide set-up: keep DDS on loopback and give every test process a ROS domain of its own.

rcl reads ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE at rclpy.init(), so both are set
here, before any test imports rclpy. DDS discovery never leaves the loopback interface.

Domain ids are *allocated*, not derived: every pytest process (the xdist controller and each
worker) takes the first free id of the range ``[ROS_DOMAIN_ID, ROS_DOMAIN_ID + RGF_TEST_DOMAIN_SPAN)``
(the Makefile passes TEST_DOMAIN_ID as ROS_DOMAIN_ID; span 20 by default) by holding an
exclusive ``flock`` on ``<tmp>/rgf_ros_domains/<id>.lock`` for its lifetime. The kernel
releases the lock when the process ends, also on SIGKILL, so a crashed run never leaks an
id. Two ``make test`` runs on one machine with the same base therefore never share a
domain; when every id of the range is taken the run stops with a clear error instead of
silently sharing one.
"""

import fcntl
import os
import sys
import tempfile
from pathlib import Path

import pytest

# test helpers are imported one way everywhere: ``from helpers.<module> import ...`` (test/helpers/)
sys.path.insert(0, str(Path(__file__).resolve().parent))

_LOCK_DIR = os.path.join(tempfile.gettempdir(), "rgf_ros_domains")
_MAX_DOMAIN_ID = 232      # largest id the DDS port mapping allows


def _allocate_domain(base: int, span: int):
    os.makedirs(_LOCK_DIR, exist_ok=True)
    for dom in range(base, min(base + span, _MAX_DOMAIN_ID + 1)):
        fd = os.open(os.path.join(_LOCK_DIR, f"{dom}.lock"), os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        return dom, fd   # fd stays open (and locked) until this process exits
    raise RuntimeError(f"no free ROS domain id in {base}..{base + span - 1} (locks in {_LOCK_DIR}); "
                       f"set TEST_DOMAIN_ID / RGF_TEST_DOMAIN_SPAN to a free range")


_base = int(os.environ.get("ROS_DOMAIN_ID", "61"))
_span = int(os.environ.get("RGF_TEST_DOMAIN_SPAN", "20"))
DOMAIN_ID, _LOCK_FD = _allocate_domain(_base, _span)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(DOMAIN_ID)


def pytest_report_header(config):
    return f"ROS domain id {DOMAIN_ID} (allocated from {_base}..{_base + _span - 1}), discovery LOCALHOST"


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
