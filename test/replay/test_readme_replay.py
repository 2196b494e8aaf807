"""The README's replay command, run exactly as written (from the checkout, loopback discovery, the
allocated domain): it plays a shipped bag's inputs and exits 0, and a subscriber here receives every
/rgf/averages message of the bag."""

import shlex
import subprocess
import threading
import time

import pytest

from residual_estimator_ros.paths import repo_root
from residual_estimator_ros.replay import BagReader

pytestmark = [pytest.mark.ros, pytest.mark.filterwarnings("ignore::DeprecationWarning:mcap_ros2.*")]

MARK = ".venv/bin/rgf_player --params-file config/nodes/player.yaml"


def readme_replay_command() -> list[str]:
    lines = [ln for ln in (repo_root() / "README.md").read_text().splitlines() if ln.startswith(MARK)]
    assert len(lines) == 1, f"README must hold exactly one line starting with {MARK!r}, found {len(lines)}"
    return shlex.split(lines[0], comments=True)


def test_readme_replay_command_plays_a_shipped_bag(ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from residual_estimator_msgs.msg import CycleAverages

    root = repo_root()
    cmd = readme_replay_command()
    if not (root / cmd[0]).is_file():
        pytest.skip(f"{cmd[0]} not in the checkout (not a `make setup` venv)")
    bag = next(a.split(":=", 1)[1] for a in cmd if a.startswith("bag:="))
    expected = sum(1 for m in BagReader(root / bag).messages() if m.topic == "/rgf/averages")
    assert expected > 0

    import rclpy
    node = rclpy.create_node("readme_replay_listener", context=ros_context)
    got: list[int] = []
    node.create_subscription(CycleAverages, "/rgf/averages", lambda m: got.append(m.cycle),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    stop = threading.Event()

    def spin_until_stopped() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    spin = threading.Thread(target=spin_until_stopped, daemon=True)
    spin.start()
    try:
        proc = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=300)  # hang guard only
        t_end = time.monotonic() + 30
        while len(got) < expected and time.monotonic() < t_end:
            time.sleep(0.05)
    finally:
        stop.set()
        spin.join(timeout=10)
        ex.shutdown()
        node.destroy_node()
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "type check failed" not in proc.stderr
    assert len(got) == expected and got == sorted(got)
