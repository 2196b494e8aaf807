"""Replay: timing (rate, loops, topic filters) and reading a bag written by another tool."""

import pytest

from residual_estimator_ros.record import full_msg_definition
from residual_estimator_ros.replay import BagReader, ReplayConfig, schedule

from helpers import msgs
from helpers.msgs import write_bag

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:mcap_ros2.*")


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
    # the player's type check accepts the independent writer's schema text as the same definition
    from residual_estimator_ros.replay.checks import check_topics
    assert r.topics()["/rgf/averages"].schema_text and check_topics(r.topics()) == []
