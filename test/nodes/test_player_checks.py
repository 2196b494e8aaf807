"""The player checks its input: types (schema, hash, decodable bytes, valid installed names), truncated
and damaged files, malformed metadata, paths outside the bag, acknowledgements, exit codes."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from residual_estimator_ros.nodes.common import NodeStartError, data_qos
from residual_estimator_ros.record import BagWriter, full_msg_definition, type_hash

from helpers import msgs
from helpers.killed import kill_writer_mid_recording
from helpers.topics import AVERAGES, PRESSURE   # root names: what a bag recorded in / holds
from helpers.rosutil import wait_for

pytestmark = pytest.mark.ros


def good_bag(path, n=10, **kw):
    w = BagWriter(path, **kw)
    w.add_topic(PRESSURE, msgs.PRESSURE_T)
    w.add_topic(AVERAGES, msgs.AVERAGES_T)
    t = 1_000_000_000
    for c in range(n):
        w.write(PRESSURE, msgs.pressure_cdr(c, 1), t, t)
        w.write(AVERAGES, msgs.averages_cdr(c), t + 1000, t + 1000)
        t += 10_000_000
    w.close()
    return path


def raw_bag(path: Path, type_name: str, schema_text: str, hash_: str, payloads: list[bytes]):
    """A bag with one /rgf/averages channel whose type, schema, hash and bytes we choose."""
    from mcap.writer import CompressionType, Writer

    path.mkdir()
    with open(path / f"{path.name}_0.mcap", "wb") as fh:
        w = Writer(fh, compression=CompressionType.NONE)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(type_name, "ros2msg", schema_text.encode())
        cid = w.register_channel(AVERAGES, "cdr", sid, {"topic_type_hash": hash_, "offered_qos_profiles": ""})
        for i, p in enumerate(payloads):
            w.add_message(cid, 1_000 + i, p, 1_000 + i, i)
        w.finish()
    return path


def player(ctx, bag, **params):
    from residual_estimator_ros.nodes.player_node import PlayerNode

    return PlayerNode(context=ctx, params={"bag": str(bag), "wait_for_subscribers": 0, "rate": 0.0,
                                           "ack_timeout_s": 5.0, **params})


def start_error(ctx, bag, **params) -> str:
    with pytest.raises(NodeStartError) as ei:
        p = player(ctx, bag, **params)
        p.close()
        p.destroy_node()
    msg = str(ei.value)
    assert "\n" not in msg and "Traceback" not in msg
    return msg


def test_type_checks(ros_context, tmp_path):
    av = [msgs.averages_cdr(c) for c in range(3)]
    other_schema = full_msg_definition(msgs.PRESSURE_T)
    e = start_error(ros_context, raw_bag(tmp_path / "schema", msgs.AVERAGES_T, other_schema, "", av))
    assert f"topic {AVERAGES} (type {msgs.AVERAGES_T})" in e and "other fields" in e
    e = start_error(ros_context, raw_bag(tmp_path / "hash", msgs.AVERAGES_T, full_msg_definition(msgs.AVERAGES_T),
                                         "RIHS01_" + "0" * 64, av))
    assert AVERAGES in e and "type hash" in e
    garbage = [b"\x00\x01\x00\x00" + os.urandom(40) + b"\xff" * 8 for _ in range(3)]
    e = start_error(ros_context, raw_bag(tmp_path / "garbage", msgs.AVERAGES_T,
                                         full_msg_definition(msgs.AVERAGES_T), type_hash(msgs.AVERAGES_T), garbage))
    assert AVERAGES in e and "does not decode" in e
    sys.modules.pop("this", None)
    e = start_error(ros_context, raw_bag(tmp_path / "this", "this/msg/X", "int32 x", "", av))
    assert "this/msg/X" in e and "this" not in sys.modules
    # a comment-only difference and the pkg/Type spelling are the same definition
    text = "# a comment\n" + full_msg_definition(msgs.AVERAGES_T).replace("MSG: std_msgs/Header",
                                                                            "MSG: std_msgs/msg/Header")
    p = player(ros_context, raw_bag(tmp_path / "same", msgs.AVERAGES_T, text, type_hash(msgs.AVERAGES_T), av))
    p.close()
    p.destroy_node()


def test_malformed_inputs_one_line_errors(ros_context, tmp_path):
    bag = good_bag(tmp_path / "meta")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [: : {\n")
    assert "malformed YAML" in start_error(ros_context, bag)
    for bad, why in (("../../../../etc/hostname", "outside the bag"), ("/etc/passwd", "absolute")):
        (bag / "metadata.yaml").write_text(
            f"rosbag2_bagfile_information:\n  relative_file_paths: ['{bad}']\n")
        assert why in start_error(ros_context, bag)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  files: 3\n")
    assert "must be a list" in start_error(ros_context, bag)
    (tmp_path / "nobag").mkdir()
    assert "no .mcap files" in start_error(ros_context, tmp_path / "nobag")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x07" * 300)
    e = start_error(ros_context, tmp_path / "junk")
    assert "no readable messages" in e and "junk_0.mcap" in e


def _play_all(ctx, p, expected_min=0):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages

    sink = Node("rgf_sink", context=ctx)
    got = []
    sink.create_subscription(CycleAverages, AVERAGES, lambda m: got.append(m.cycle), data_qos(1000))
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(sink)
    ex.add_node(p)
    try:
        wait_for(p.done.is_set, lambda: ex.spin_once(timeout_sec=0.05), timeout_s=60, what="playback")
        wait_for(lambda: len(got) >= expected_min, lambda: ex.spin_once(timeout_sec=0.05), what="delivery")
    finally:
        p.close()
        ex.shutdown()
        p.destroy_node()
        sink.destroy_node()
    return got


def test_truncated_bag_plays_what_is_intact_and_warns(ros_context, tmp_path):
    bag = tmp_path / "killed"
    assert kill_writer_mid_recording(bag) == 60
    p = player(ros_context, bag, wait_for_subscribers=1)
    assert p.counts == {PRESSURE: 30, AVERAGES: 30} and len(p.reader.damaged) == 1
    got = _play_all(ros_context, p, 30)
    assert got == list(range(30))
    assert p.published == 60 and p.exit_code() == 3 and "damaged/truncated" in p.state


def test_corrupted_chunk_plays_the_intact_ones(ros_context, tmp_path):
    bag = good_bag(tmp_path / "corrupt", n=40, chunk_bytes=30_000)
    f = bag / "corrupt_0.mcap"
    data = bytearray(f.read_bytes())
    i = data.rfind(b"ch1")            # inside a late chunk: a pressure message's sensor id
    data[i - 200:i] = b"\xee" * 200
    f.write_bytes(bytes(data))
    p = player(ros_context, bag, wait_for_subscribers=1, topics=[AVERAGES])
    assert len(p.reader.damaged) == 1 and "CRC" in next(iter(p.reader.damaged.values())).upper()
    n = p.counts[AVERAGES]
    assert 0 < n < 40
    got = _play_all(ros_context, p, n)
    assert got == list(range(n)) and p.exit_code() == 3


def test_good_bag_exit_0_after_acknowledgement(ros_context, tmp_path):
    p = player(ros_context, good_bag(tmp_path / "g", n=200), wait_for_subscribers=1, topics=[AVERAGES])
    got = _play_all(ros_context, p, 200)
    assert got == list(range(200)) and p.not_acked == [] and p.exit_code() == 0 and p.state == "done"


def test_standalone_player_one_line_error_and_loopback_default(tmp_path):
    bag = good_bag(tmp_path / "m")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [: : {\n")
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    exe = shutil.which("rgf_player", path=str(Path(sys.executable).parent)) or "rgf_player"
    r = subprocess.run([exe, "-p", f"bag:={bag}"], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 1
    assert "Traceback" not in r.stderr and "malformed YAML" in r.stderr
    assert "DDS discovery range LOCALHOST (default" in r.stderr
    assert f"ROS domain id {os.environ['ROS_DOMAIN_ID']}" in r.stderr
