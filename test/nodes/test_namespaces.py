"""Namespaces as rcl does them: relative topic names, `rgf launch --namespace`, params-file keys
that follow the (remapped, namespaced) node name, recorder and player in namespaces, and two
graphs in one domain without cross-talk."""

import subprocess
import sys
import time

import pytest
import yaml

from residual_estimator_ros.nodes.common import (AVERAGES, PRESSURE, REALTIME, WINDOW, load_params,
                                                 node_identity, node_key_matches, normalize_namespace,
                                                 qualify, relative_to)
from residual_estimator_ros.replay import BagReader
from residual_estimator_ros.replay.bag_reader import bag_custom_data

from helpers.msgs import make_bag


# -- names, without ROS ---------------------------------------------------------------------
def test_qualify_and_relative():
    assert qualify(PRESSURE) == "/rgf/pressure"          # the shipped bags' names in "/"
    assert qualify(PRESSURE, "/cell7") == "/cell7/rgf/pressure"
    assert qualify("/rgf/pressure", "/cell7") == "/rgf/pressure"   # absolute stays
    assert relative_to("/cell7/rgf/pressure", "/cell7") == "rgf/pressure"
    assert relative_to("/cell70/rgf/pressure", "/cell7") is None   # token boundary
    assert relative_to("/rgf/pressure", "/") == "rgf/pressure"
    assert normalize_namespace("") == "/" and normalize_namespace("cell7/") == "/cell7"
    for bad in ("/7cell", "/cell-7", "/a//b"):
        with pytest.raises(ValueError, match="invalid namespace"):
            normalize_namespace(bad)


@pytest.mark.parametrize("key, fqn, match", [
    ("rgf_rtmodel", "/rgf_rtmodel", True),
    ("rgf_rtmodel", "/cell7/rgf_rtmodel", False),      # rcl: a bare key is from the root
    ("/cell7/rgf_rtmodel", "/cell7/rgf_rtmodel", True),
    ("/cell7/rgf_rtmodel", "/cell8/rgf_rtmodel", False),
    ("/**/rgf_rtmodel", "/rgf_rtmodel", True),
    ("/**/rgf_rtmodel", "/a/b/rgf_rtmodel", True),
    ("/**", "/cell7/my_rt", True),
    ("/*/rgf_rtmodel", "/cell7/rgf_rtmodel", True),
    ("/*/rgf_rtmodel", "/a/b/rgf_rtmodel", False),      # '*' is one token
    ("/cell7/*", "/cell7/my_rt", True),
])
def test_params_key_rule(key, fqn, match):
    assert node_key_matches(key, fqn) is match


def test_node_identity_from_ros_args():
    assert node_identity("rgf_rtmodel", []) == ("rgf_rtmodel", "/")
    assert node_identity("rgf_rtmodel", ["--ros-args", "-r", "__node:=my_rt", "-r", "__ns:=/cell7"]) == \
        ("my_rt", "/cell7")
    assert node_identity("rgf_rtmodel", ["--ros-args", "--remap", "rgf_rtmodel:__ns:=/c1",
                                         "-r", "other:__node:=x"]) == ("rgf_rtmodel", "/c1")
    assert node_identity("rgf_rtmodel", ["-r", "__node:=x"]) == ("rgf_rtmodel", "/")  # not ROS args
    assert node_identity("n", ["--ros-args", "-r", "__node:=a", "-r", "__node:=b"]) == ("a", "/")  # first wins


def test_params_follow_the_remapped_name(tmp_path, capsys):
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump({
        "/**": {"ros__parameters": {"common_s": 1.0}},
        "rgf_rtmodel": {"ros__parameters": {"who": "rgf_rtmodel"}},
        "my_rt": {"ros__parameters": {"who": "my_rt", "nested": {"a": 2}}},
        "/cell7/my_rt": {"ros__parameters": {"cell": 7}},
        "/**/my_rt": {"ros__parameters": {"any_ns": True}},
    }, sort_keys=False))
    assert load_params("my_rt", [f]) == {"common_s": 1.0, "who": "my_rt", "nested.a": 2, "any_ns": True}
    assert load_params("rgf_rtmodel", [f]) == {"common_s": 1.0, "who": "rgf_rtmodel"}
    capsys.readouterr()
    got = load_params("/cell7/my_rt", [f])
    assert got == {"common_s": 1.0, "cell": 7, "any_ns": True}
    assert "block 'my_rt' is for /my_rt, not /cell7/my_rt" in capsys.readouterr().err


def test_shipped_node_files_apply_in_any_namespace():
    from residual_estimator_ros.nodes.common import node_config_file

    f = node_config_file("window")
    assert load_params("/cell7/rgf_window", [f]) == load_params("rgf_window", [f]) != {}


# -- ROS --------------------------------------------------------------------------------------
def _graph_file(tmp_path, bags: dict[str, tuple]) -> str:
    cfg = {"launch": {"nodes": ["player", "window", "rtmodel", "recorder"], "mode": "single"},
           "/**/rgf_window": {"ros__parameters": {"ingest": {"n_cylinders": 1}}}}
    for ns, (bag, out) in bags.items():
        cfg[f"{ns}/rgf_player"] = {"ros__parameters": {"bag": str(bag), "rate": 1.0, "wait_for_subscribers": 2,
                                                      "exit_when_done": True, "wait_timeout_s": 60.0}}
        cfg[f"{ns}/rgf_recorder"] = {"ros__parameters": {"output_dir": str(out), "bag_name": "rec",
                                                        "chunk_interval_s": 0.1}}
    f = tmp_path / "two_cells.yaml"
    f.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return str(f)


def _counts(bag_dir) -> dict[str, int]:
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}


@pytest.mark.ros
def test_two_graphs_one_domain_no_cross_talk(tmp_path):
    """/cell1 and /cell2 run the same graph from one launch file (fully-qualified keys pick
    each cell's bag and output): each records only its own namespace's topics, with exactly
    its own player's message counts (20 vs 30 cycles: any cross-talk would add them up)."""
    cycles = {"/cell1": 20, "/cell2": 30}
    bags = {}
    for ns, n in cycles.items():
        make_bag(tmp_path / f"src{ns[1:]}", n=n)           # recorded in "/": /rgf/pressure, ...
        bags[ns] = (tmp_path / f"src{ns[1:]}", tmp_path / f"out{ns[1:]}")
    cfg = _graph_file(tmp_path, bags)
    procs = {ns: subprocess.Popen([sys.executable, "-m", "residual_estimator_ros.cli", "launch", cfg,
                                   "--namespace", ns], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for ns in cycles}
    outs = {}
    try:
        for ns, p in procs.items():
            outs[ns], _ = p.communicate(timeout=180)       # hang guard only
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    for ns, n in cycles.items():
        assert procs[ns].returncode == 0, outs[ns]
        assert f"namespace {ns}" in outs[ns]
        rec = bags[ns][1] / "rec"
        counts = _counts(rec)
        assert all(t.startswith(ns + "/") for t in counts), counts      # nothing of the other cell
        assert counts[qualify(PRESSURE, ns)] == n and counts[qualify(AVERAGES, ns)] == n, counts
        assert counts[qualify(REALTIME, ns)] == n, counts                # one per cycle of this cell
        assert qualify(WINDOW, ns) in counts and counts[f"{ns}/diagnostics"] > 0
        assert bag_custom_data(rec)["rgf.namespace"] == ns
        assert BagReader(rec).truncated_files == []


@pytest.mark.ros
def test_player_moves_a_namespaced_bag_into_its_namespace(tmp_path):
    """A bag recorded in /cell1 (metadata: rgf.namespace /cell1) played by a player in /cell2
    arrives on /cell2/rgf/...; with bag_namespace '/cell9' (not containing them) the names stay
    as recorded, with '/' (containing everything) they all move into /cell2."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from residual_estimator_msgs.msg import CycleAverages

    from residual_estimator_ros.nodes.common import data_qos
    from residual_estimator_ros.nodes.player_node import PlayerNode
    from residual_estimator_ros.record import BagWriter

    from helpers.msgs import AVERAGES_T, averages_cdr

    src = tmp_path / "cell1_bag"
    w = BagWriter(src, custom_data={"rgf.namespace": "/cell1"})
    w.add_topic("/cell1/rgf/averages", AVERAGES_T)
    for c in range(5):
        w.write("/cell1/rgf/averages", averages_cdr(c), 1_000_000_000 + c, 1_000_000_000 + c)
    w.close()
    ctx = rclpy.Context()
    rclpy.init(args=["t", "--ros-args", "-r", "__ns:=/cell2"], context=ctx)
    try:
        for bag_ns, topic in (("", "/cell2/rgf/averages"), ("/cell9", "/cell1/rgf/averages"),
                              ("/", "/cell2/cell1/rgf/averages")):
            sink = rclpy.create_node("sink", context=ctx)
            got = []
            sink.create_subscription(CycleAverages, topic, lambda m, got=got: got.append(m.cycle), data_qos(100))
            player = PlayerNode(context=ctx, params={"bag": str(src), "rate": 0.0, "bag_namespace": bag_ns,
                                                     "wait_timeout_s": 30.0})
            assert player.names == {"/cell1/rgf/averages": topic}
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(sink)
            ex.add_node(player)
            t_end = time.monotonic() + 30.0                # hang guard
            while len(got) < 5 and time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.05)
            assert got == [0, 1, 2, 3, 4]
            player.close()
            ex.shutdown()
            player.destroy_node()
            sink.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


@pytest.mark.ros
def test_node_executable_takes_the_block_of_its_remapped_name(ros_context, tmp_path):
    """rgf_window run as /cell7/my_win (-r __node / __ns): the '/cell7/my_win' block applies, not
    'rgf_window' nor 'my_win' (the root's); seen on its diagnostics in /cell7."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    from residual_estimator_ros.nodes.common import data_qos

    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump({
        "rgf_window": {"ros__parameters": {"frame_id": "wrong_default_name"}},
        "my_win": {"ros__parameters": {"frame_id": "wrong_root_namespace"}},
        "/cell7/my_win": {"ros__parameters": {"frame_id": "cell7_my_win", "diagnostics_period_s": 0.2}},
    }))
    proc = subprocess.Popen([sys.executable, "-m", "residual_estimator_ros.nodes.window_node", "--params-file",
                             str(f), "--ros-args", "-r", "__node:=my_win", "-r", "__ns:=/cell7"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sink = __import__("rclpy").create_node("diag_sink", context=ros_context)
    got = []
    sink.create_subscription(DiagnosticArray, "/cell7/diagnostics",
                             lambda m: got.extend((s.name, s.hardware_id) for s in m.status), data_qos(10))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(sink)
    try:
        t_end = time.monotonic() + 60.0                     # hang guard
        while not got and time.monotonic() < t_end and proc.poll() is None:
            ex.spin_once(timeout_sec=0.1)
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=30)
        ex.shutdown()
        sink.destroy_node()
    assert got and got[0] == ("my_win: window", "cell7_my_win"), out


@pytest.mark.ros
def test_guard_takes_expected_node_names_in_the_guarded_nodes_namespace():
    """The rtmodel in /cell7 expects rgf_testcell on rgf/averages as /cell7/rgf_testcell; the
    same node name in /cell1 publishing on /cell7/rgf/averages is foreign (fully-qualified names);
    allowed names are relative to the guarded node's namespace unless absolute."""
    import rclpy
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages

    from residual_estimator_ros.nodes.common import data_qos
    from residual_estimator_ros.nodes.rtmodel_node import RtModelNode
    from residual_estimator_ros.nodes.stream_guard import TopicGuard

    from helpers.rosutil import tiny_rtmodel, wait_for

    ctx = rclpy.Context()
    rclpy.init(args=["t", "--ros-args", "-r", "__ns:=/cell7"], context=ctx)
    nodes = []
    try:
        rt = RtModelNode(context=ctx, params={"guard.period_s": 0.0}, model=tiny_rtmodel())
        own = Node("rgf_testcell", context=ctx)                                   # /cell7 (global __ns)
        other = Node("rgf_testcell", namespace="/cell1", context=ctx, use_global_arguments=False)
        nodes = [rt, own, other]
        assert rt.get_fully_qualified_name() == "/cell7/rgf_rtmodel"
        own.create_publisher(CycleAverages, AVERAGES, data_qos(10))
        other.create_publisher(CycleAverages, "/cell7/rgf/averages", data_qos(10))
        wait_for(lambda: len(rt.get_publishers_info_by_topic(AVERAGES)) >= 2
                 and all(i.node_name != "_NODE_NAME_UNKNOWN_" for i in rt.get_publishers_info_by_topic(AVERAGES)),
                 lambda: time.sleep(0.05), timeout_s=60.0, what="both publishers in the rtmodel's graph")
        assert rt.topic_guard.check() == {"/cell7/rgf/averages": ["/cell1/rgf_testcell"]}
        explicit = TopicGuard(rt, [], {"/cell7/rgf/averages": ["rgf_testcell", "/cell1/rgf_testcell"]}, period_s=0)
        assert explicit.check() == {}
        only_root = TopicGuard(rt, [], {"/cell7/rgf/averages": ["/rgf_testcell"]}, period_s=0)
        assert only_root.check() == {"/cell7/rgf/averages": ["/cell1/rgf_testcell", "/cell7/rgf_testcell"]}
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=ctx)
