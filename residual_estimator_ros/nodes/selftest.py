"""`rgf info`: versions, DDS settings and an install self-test (in-process pub/sub of every message)."""

from __future__ import annotations

import argparse
import importlib.metadata as md
import os
import platform
import sys
import time


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--selftest", action="store_true",
                        help="also publish and receive every project message in-process")


def _version(dist: str) -> str:
    try:
        return md.version(dist)
    except md.PackageNotFoundError:
        return "MISSING"


def selftest(timeout_s: float = 10.0) -> list[str]:
    """Publish each project message on a private topic and receive it; returns the failures."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from residual_estimator_msgs.msg import CycleAverages, CylinderPressureCycle, RealTimeRgf, ResidualEstimate

    types = [CylinderPressureCycle, CycleAverages, ResidualEstimate, RealTimeRgf]
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    failures: list[str] = []
    try:
        node = rclpy.create_node(f"rgf_selftest_{os.getpid()}", context=ctx)
        got: set[str] = set()
        pubs = []
        for t in types:
            topic = f"/rgf_selftest/{t.__name__}"
            node.create_subscription(t, topic, lambda _m, n=t.__name__: got.add(n), 10)
            pubs.append((node.create_publisher(t, topic, 10), t))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + timeout_s
        while len(got) < len(types) and time.monotonic() < deadline:
            for pub, t in pubs:
                pub.publish(t())
            ex.spin_once(timeout_sec=0.05)
        failures = [t.__name__ for t in types if t.__name__ not in got]
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    return failures


def run(args: argparse.Namespace) -> int:
    print(f"python      {platform.python_version()} ({sys.prefix})")
    for dist in ["ros-rclpy", "ros-rmw-fastrtps-cpp", "residual-estimator-msgs", "residual-estimator-ros", "numpy",
                 "scipy", "numba", "mcap", "asammdf", "foxglove-sdk"]:
        print(f"{dist:<24}{_version(dist)}")
    from ..paths import config_dir, in_checkout

    where = "RGF_CONFIG_DIR" if os.environ.get("RGF_CONFIG_DIR") else ("checkout" if in_checkout() else "installed")
    print(f"config      {config_dir()} ({where})")
    print(f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '(unset: SUBNET)')}")
    print(f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '(unset: 0)')}")
    if args.selftest:
        if not (config_dir() / "engines").is_dir():
            print(f"selftest FAILED: no engines/ in the config directory {config_dir()}", file=sys.stderr)
            return 1
        failures = selftest()
        if failures:
            print(f"selftest FAILED: not received: {', '.join(failures)}", file=sys.stderr)
            return 1
        print("selftest ok: every message type published and received")
    return 0
