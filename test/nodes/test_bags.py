"""The shipped bags (bags/): read by two independent readers, and replayed through the graph.

The replay plays each session's recorded /rgf/pressure and /rgf/averages through
window + estimator (same parameters as the recording session) and compares the
published estimates with those recorded in the bag: the same windows, the same
converged/failed outcome, and RGF within 0.005 (0.5 % RGF). With the estimator
of the recording the differences come only from warm starts (about 1e-4);
the margin lets the estimator evolve a little before the bags must be recorded
again (config/nodes/session_*.yaml, see bags/README.md).
"""

import math
from pathlib import Path

import pytest
import yaml

from residual_estimator_ros.nodes.common import load_params
from residual_estimator_ros.paths import config_dir, repo_root

from helpers.topics import AVERAGES, ESTIMATE, PRESSURE, WINDOW
from helpers.rosutil import Collector, wait_for

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:mcap_ros2.*")
BAGS = {"case8_steady": "session_case8.yaml", "intake_sweep": "session_intake_sweep.yaml"}
RGF_TOL = 0.005


def bag_dir(name: str) -> Path:
    p = repo_root() / "bags" / name
    assert (p / "metadata.yaml").is_file(), f"shipped bag {p} missing"
    return p


def session_params(name: str, node: str) -> dict:
    from residual_estimator_ros.nodes.launch import read_launch

    _, files = read_launch(config_dir() / "nodes" / BAGS[name])
    return load_params(node, files)


@pytest.mark.parametrize("name", list(BAGS))
def test_bag_size_and_two_readers(name):
    bag = bag_dir(name)
    files = list(bag.glob("*.mcap"))
    assert files and sum(f.stat().st_size for f in files) < 5e6
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    meta = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    ncyl = int(session_params(name, "rgf_window").get("ingest.n_cylinders", 6))

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    rb: dict[str, list] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as ar:
        for c in ar.connections:
            assert ar.typestore.hash_rihs01(c.msgtype) == c.digest
        for c, _, raw in ar.messages():
            rb.setdefault(c.topic, []).append(ar.deserialize(raw, c.msgtype))
    from mcap_ros2.reader import read_ros2_messages
    mr: dict[str, list] = {}
    for f in sorted(files):
        for m in read_ros2_messages(str(f)):
            mr.setdefault(m.channel.topic, []).append(m.ros_msg)
    for topic, n in meta.items():
        assert len(rb.get(topic, [])) == n == len(mr.get(topic, [])), topic

    # values: both readers agree, and the session has the structure the test cell publishes
    cycles = [a.cycle for a in rb[AVERAGES]]
    assert cycles == list(range(cycles[0], cycles[0] + len(cycles)))
    assert [a.intake_manifold_pressure_pa for a in rb[AVERAGES]] == [a.intake_manifold_pressure_pa
                                                                     for a in mr[AVERAGES]]
    assert len(rb[PRESSURE]) == ncyl * len(cycles)
    for x, y in zip(rb[PRESSURE], mr[PRESSURE]):
        assert (x.cycle, x.cylinder) == (y.cycle, y.cylinder) and len(x.pressure_pa) == 1440
        assert x.pressure_pa[700] == y.pressure_pa[700] and math.isfinite(x.pressure_pa[700])
    assert sorted({p.cylinder for p in rb[PRESSURE]}) == list(range(1, ncyl + 1))
    est = rb.get(ESTIMATE, [])
    assert est, "the session recorded no estimates"
    for e in est:
        if e.converged:
            assert 0.0 < e.rgf < 1.0 and e.rgf_sigma > 0 and e.status.startswith("ok")
        else:
            assert math.isnan(e.rgf) and e.status
    if name == "intake_sweep":
        rejected = [w for w in rb[WINDOW] if not w.ok]
        assert rejected and all("intake cam phase moved" in w.status for w in rejected)
        phases = sorted({round(a.intake_cam_phase_deg) for a in rb[AVERAGES]})
        assert len(phases) == 3


@pytest.mark.ros
@pytest.mark.parametrize("name", list(BAGS))
def test_replay_reproduces_recorded_estimates(name, ros_context):
    from mcap_ros2.reader import read_ros2_messages
    from residual_estimator_msgs.msg import ResidualEstimate

    from residual_estimator_ros.nodes.graph import Graph

    bag = bag_dir(name)
    # decoded with the schema stored in the bag: messages gain fields over time (appended),
    # and a bag recorded before keeps its own definition
    recorded = {(m.ros_msg.first_cycle, m.ros_msg.cylinder): m.ros_msg
                for f in sorted(bag.glob("*.mcap")) for m in read_ros2_messages(str(f), topics=[ESTIMATE])}
    params = {
        "rgf_window": session_params(name, "rgf_window"),
        "rgf_estimator": {**session_params(name, "rgf_estimator"), "worker": "thread", "skip_when_busy": False},
        "rgf_player": {"bag": str(bag), "rate": 0.0, "topics": [PRESSURE, AVERAGES], "wait_for_subscribers": 1},
    }
    g = Graph(ros_context, ["window", "estimator", "player"], params)
    from rclpy.node import Node
    sink = Node("sink", context=ros_context)
    got = Collector(sink, ResidualEstimate, ESTIMATE)
    ex = g._executor()
    ex.add_node(sink)
    try:
        wait_for(lambda: len(got.msgs) >= len(recorded), lambda: ex.spin_once(timeout_sec=0.05), timeout_s=240,
                 what=f"{len(recorded)} estimates")
        wait_for(g.idle, lambda: ex.spin_once(timeout_sec=0.05), what="estimator idle")
    finally:
        ex.remove_node(sink)
        g.close()
        sink.destroy_node()
    replayed = {(m.first_cycle, m.cylinder): m for m in got.msgs}
    assert set(recorded) <= set(replayed)
    n_conv = 0
    for k, r in recorded.items():
        p = replayed[k]
        assert p.converged == r.converged, (k, p.status, r.status)
        if r.converged:
            n_conv += 1
            assert abs(p.rgf - r.rgf) <= RGF_TOL, (k, p.rgf, r.rgf)
        else:
            assert math.isnan(p.rgf) and p.status
    # the sweep's 42 and 32 deg windows converge on the present test cell; at case 8's own
    # phasing (52 deg) it does not (see bags/README.md): failures must replay as failures
    assert n_conv > 0 or name == "case8_steady"
