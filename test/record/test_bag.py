"""rosbag2 MCAP writer: format details, two independent readers, splits, SIGKILL tolerance."""


import pytest
import yaml

from residual_estimator_ros.record import full_msg_definition, type_hash
from residual_estimator_ros.replay import BagReader

from helpers import msgs
from helpers.killed import kill_writer_mid_recording
from helpers.msgs import write_bag

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:mcap_ros2.*")


def test_schema_text_and_hash():
    text = full_msg_definition(msgs.PRESSURE_T)
    assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in text
    assert "MSG: builtin_interfaces/Time" in text and text.count("MSG: ") == 2
    assert type_hash(msgs.PRESSURE_T).startswith("RIHS01_")


def test_format_and_two_independent_readers(tmp_path):
    bag = tmp_path / "session"
    write_bag(bag)
    f = bag / "session_0.mcap"
    from mcap.reader import make_reader
    with open(f, "rb") as fh:
        r = make_reader(fh)
        assert r.get_header().profile == "ros2"
        s = r.get_summary()
        assert s.statistics.message_count == 60
        assert {x.encoding for x in s.schemas.values()} == {"ros2msg"}
        for ch in s.channels.values():
            assert ch.message_encoding == "cdr"
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
            assert "offered_qos_profiles" in ch.metadata
        meta = {m.name: m.metadata for m in r.iter_metadata()}
        inner = yaml.safe_load(meta["rosbag2"]["serialized_metadata"])
        assert inner["version"] == 9 and inner["message_count"] == 60
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap" and info["relative_file_paths"] == ["session_0.mcap"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == {"/rgf/pressure": 40, "/rgf/averages": 20}

    from mcap_ros2.reader import read_ros2_messages
    got = [(m.channel.topic, m.ros_msg) for m in read_ros2_messages(str(f))]
    press = [m for t, m in got if t == "/rgf/pressure"]
    assert len(press) == 40 and press[-1].cycle == 19 and press[-1].pressure_pa[-1] == pytest.approx(1e6 + 19)

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    for target in (bag, f):
        with AnyReader([target], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as ar:
            for c in ar.connections:  # rosbags takes the digest from metadata.yaml (dir form only)
                assert ar.typestore.hash_rihs01(c.msgtype) == (c.digest or type_hash(c.msgtype))
                assert c.digest or target == f
            vals = [ar.deserialize(raw, c.msgtype) for c, _, raw in ar.messages()
                    if c.topic == "/rgf/averages"]
        assert [v.cycle for v in vals] == list(range(20))
        assert vals[3].intake_manifold_pressure_pa == pytest.approx(0.9e5 + 3)

    ours = list(BagReader(bag).messages())
    assert len(ours) == 60 and ours[0].type_name == msgs.PRESSURE_T
    from rclpy.serialization import deserialize_message
    from residual_estimator_msgs.msg import CycleAverages
    av = [deserialize_message(m.data, CycleAverages) for m in ours if m.topic == "/rgf/averages"]
    assert av[7].cycle == 7


def test_split_by_size_and_time(tmp_path):
    w = write_bag(tmp_path / "bysize", n=30, chunk_bytes=20_000, max_file_bytes=60_000)
    assert len(w.files) > 3
    r = BagReader(tmp_path / "bysize")
    assert len(r.files) == len(w.files) and r.truncated_files == []
    assert sum(1 for _ in r.messages()) == 90
    assert r.topics()["/rgf/pressure"].message_count == 60
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([tmp_path / "bysize"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as ar:
        assert sum(1 for _ in ar.messages()) == 90
    w = write_bag(tmp_path / "bytime", n=30, max_file_duration_s=1.0)
    # 30 cycles at 85.7 ms = 2.5 s of log time -> 3 files
    assert len(w.files) == 3
    assert sum(1 for _ in BagReader(tmp_path / "bytime").messages()) == 90


def test_sigkill_loses_at_most_the_open_chunk(tmp_path):
    bag = tmp_path / "killed"
    flushed = kill_writer_mid_recording(bag)
    assert flushed == 60
    r = BagReader(bag)
    assert r.truncated_files == [bag / "killed_0.mcap"]
    got = list(r.messages())
    # exactly the flushed chunks survive; the open chunk (7 messages) is lost
    assert len(got) == flushed
    assert sum(1 for m in got if m.topic == "/rgf/averages") == 30
    from mcap_ros2.decoder import DecoderFactory
    from mcap.records import Schema
    # decode with mcap-ros2-support's own CDR decoder
    dec = DecoderFactory().decoder_for("cdr", Schema(id=1, name=msgs.PRESSURE_T, encoding="ros2msg",
                                                     data=full_msg_definition(msgs.PRESSURE_T).encode()))
    last = dec(next(m for m in reversed(got) if m.topic == "/rgf/pressure").data)
    assert last.cycle == 29
