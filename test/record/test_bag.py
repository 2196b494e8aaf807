"""rosbag2 MCAP writer: format details, two independent readers, splits, SIGKILL tolerance, replay timing."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from residual_estimator_ros.record import BagWriter, full_msg_definition, type_hash
from residual_estimator_ros.replay import BagReader, ReplayConfig, schedule

from . import msgs

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:mcap_ros2.*")


def write_bag(bag, n=20, **kw):
    w = BagWriter(bag, **kw)
    w.add_topic("/rgf/pressure", msgs.PRESSURE_T, [{"history": "keep_last", "depth": 10}])
    w.add_topic("/rgf/averages", msgs.AVERAGES_T)
    t = 1_700_000_000_000_000_000
    for c in range(n):
        for cyl in (1, 2):
            w.write("/rgf/pressure", msgs.pressure_cdr(c, cyl), t + cyl, t)
        w.write("/rgf/averages", msgs.averages_cdr(c), t + 5, t + 5)
        t += 85_714_286  # one cycle at 1400 rpm
    w.close()
    return w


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
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, str(HERE / "kill_child.py"), str(bag)], stdout=subprocess.PIPE,
                            text=True, env=env)
    flushed = 0
    try:
        for line in proc.stdout:
            if line.startswith("flushed"):
                flushed = int(line.split()[1])
            if line.startswith("ready"):
                break
        else:
            pytest.fail(f"child ended early, rc={proc.wait()}")
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL and flushed == 60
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


def test_replay_timing_rate_loop_filters(tmp_path):
    bag = tmp_path / "t"
    write_bag(bag, n=5)
    r = BagReader(bag)
    s = list(schedule(r, ReplayConfig(rate=1.0), start_s=100.0))
    assert len(s) == 15 and s[0].due_s == pytest.approx(100.0)
    assert s[-1].due_s == pytest.approx(100.0 + 4 * 0.085714286 + 4e-9, abs=1e-6)
    s2 = list(schedule(r, ReplayConfig(rate=2.0), start_s=0.0))
    assert s2[-1].due_s == pytest.approx((s[-1].due_s - 100.0) / 2)
    fast = list(schedule(r, ReplayConfig(rate=0.0)))
    assert all(x.due_s is None for x in fast)
    only = list(schedule(r, ReplayConfig(topics=["/rgf/avera*"], loop=True, max_loops=3), start_s=0.0))
    assert len(only) == 15 and {x.msg.topic for x in only} == {"/rgf/averages"}
    assert [x.loop_index for x in only[::5]] == [0, 1, 2]
    dues = [x.due_s for x in only]
    assert all(b > a for a, b in zip(dues, dues[1:]))  # loop seams keep time moving forward
    ex = list(schedule(r, ReplayConfig(exclude_topics=["/rgf/pressure"]), start_s=0.0))
    assert len(ex) == 5
    with pytest.raises(ValueError):
        ReplayConfig(rate=-1)


def test_reads_a_bag_written_by_rosbags(tmp_path):
    """'any rosbag2 MCAP with our types': a bag from the independent rosbags writer."""
    from rclpy.serialization import deserialize_message
    from residual_estimator_msgs.msg import CycleAverages
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    text = full_msg_definition(msgs.AVERAGES_T).split("\n" + "=" * 80)[0]
    ts.register(get_types_from_msg(text, msgs.AVERAGES_T))
    Avg = ts.types[msgs.AVERAGES_T]
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    bag = tmp_path / "foreign"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/rgf/averages", msgs.AVERAGES_T, typestore=ts)
        for c in range(5):
            m = Avg(header=Header(stamp=Time(sec=1, nanosec=c), frame_id="x"), cycle=c, engine_speed_rpm=1400.0,
                    intake_manifold_pressure_pa=9e4 + c, exhaust_manifold_pressure_pa=1e5,
                    intake_air_temperature_k=298.0, exhaust_temperature_k=900.0, air_mass_flow_kg_s=0.03,
                    fuel_mass_flow_kg_s=0.002, egr_fraction=0.0, intake_cam_phase_deg=1.0,
                    exhaust_cam_phase_deg=2.0, nmep_pa=3e5)
            w.write(conn, 1_000_000_000 + c * 1000, ts.serialize_cdr(m, msgs.AVERAGES_T))
    r = BagReader(bag)
    got = [deserialize_message(m.data, CycleAverages) for m in r.messages()]
    assert [g.cycle for g in got] == list(range(5)) and got[3].intake_manifold_pressure_pa == 9e4 + 3
    assert r.topics()["/rgf/averages"].type_name == msgs.AVERAGES_T
