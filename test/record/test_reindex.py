"""Killed bags readable by everyone: metadata.yaml current at every chunk, `rgf bag reindex`, then
mcap's default reader and rosbags' AnyReader read every recovered message."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from residual_estimator_ros.record.reindex import BagFormatError, describe_bag, reindex_bag
from residual_estimator_ros.replay import BagReader

from helpers import child_env
from helpers.killed import kill_writer_mid_recording
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:mcap_ros2.*")


def read_mcap_default(f: Path) -> list:
    from mcap.reader import make_reader
    with open(f, "rb") as fh:
        return list(make_reader(fh).iter_messages())


def read_anyreader(target: Path) -> list:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([target], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as ar:
        return [(c.topic, ar.deserialize(raw, c.msgtype)) for c, _, raw in ar.messages()]


@pytest.mark.parametrize("compression", ["", "zstd"])
def test_kill9_then_reindex_every_reader_reads_everything(tmp_path, compression):
    bag = tmp_path / "killed"
    flushed = kill_writer_mid_recording(bag, zstd=compression == "zstd")
    assert flushed == 60
    f = bag / "killed_0.mcap"
    # before: the recorder kept metadata.yaml current at every chunk (counts of the flushed ones)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 60
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]} == \
        {"/rgf/pressure": 30, "/rgf/averages": 30}
    # ... but the file has no footer: mcap's default reader reads nothing
    with pytest.raises(Exception):  # noqa: B017 - mcap's error type for a missing footer varies by version
        read_mcap_default(f)
    assert describe_bag(bag).files[0].complete is False
    assert describe_bag(bag).files[0].compression == compression

    rep = reindex_bag(bag)
    assert rep.message_count == 60 and rep.files[0].stopped  # stopped at the open (lost) chunk
    assert rep.files[0].compression == compression            # reindexing keeps the compression
    assert not f.with_name(f.name + ".reindex.tmp").exists()

    got = read_mcap_default(f)
    assert len(got) == 60
    from mcap.reader import make_reader
    with open(f, "rb") as fh:
        summ = make_reader(fh).get_summary()
    assert summ.statistics.message_count == 60
    assert {ci.compression for ci in summ.chunk_indexes} == {compression}
    assert all(ch.metadata["topic_type_hash"].startswith("RIHS01_") for ch in summ.channels.values())

    for target in (bag, f):
        vals = read_anyreader(target)
        assert len(vals) == 60
        assert [v.cycle for t, v in vals if t == "/rgf/averages"] == list(range(30))
        assert max(v.cycle for t, v in vals if t == "/rgf/pressure") == 29

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 60 and info["relative_file_paths"] == ["killed_0.mcap"]
    assert info["files"][0]["message_count"] == 60 and info["duration"]["nanoseconds"] > 0
    # idempotent: a second run finds a complete file and changes nothing
    again = reindex_bag(bag)
    assert again.files[0].complete and again.message_count == 60
    assert len(list(BagReader(bag).messages())) == 60


def test_reindex_cli_and_errors(tmp_path, capsys):
    from residual_estimator_ros.cli import main

    bag = tmp_path / "k"
    kill_writer_mid_recording(bag, zstd=True)
    size = (bag / "k_0.mcap").stat().st_size
    assert main(["bag", "info", str(bag)]) == 0
    out = capsys.readouterr().out   # like ros2 bag info: size, duration, compression, files, topics
    assert f"size: {size} B" in out and "compression: zstd" in out and "duration: 2.465 s" in out
    assert "k_0.mcap: recovered, 60 messages" in out
    assert "/rgf/averages [residual_estimator_msgs/msg/CycleAverages]: 30" in out
    assert main(["bag", "reindex", str(bag)]) == 0
    assert len(read_mcap_default(bag / "k_0.mcap")) == 60
    (tmp_path / "empty").mkdir()
    assert main(["bag", "reindex", str(tmp_path / "empty")]) == 1
    with pytest.raises(BagFormatError, match="no .mcap"):
        reindex_bag(tmp_path / "empty")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk_0.mcap").write_bytes(b"not an mcap file at all" * 10)
    with pytest.raises(BagFormatError, match="not a readable MCAP"):
        reindex_bag(tmp_path / "junk")


@pytest.mark.ros
def test_kill9_of_the_recorder_node_then_reindex(tmp_path):
    """The real rgf_recorder, killed with SIGKILL while a feeder publishes; after reindex both readers
    read every message that reached the disk, and that is all but at most the open chunk."""
    feeder = subprocess.Popen([sys.executable, "-m", "helpers.feed_child", "400"], stdout=subprocess.PIPE, text=True,
                              env=child_env())
    rec = subprocess.Popen([sys.executable, "-m", "residual_estimator_ros.nodes.recorder_node",
                            "-p", f"output_dir:={tmp_path}", "-p", "bag_name:=live", "-p", "chunk_interval_s:=0.2",
                            "-p", "topics:=[/rgf/averages]"], stderr=subprocess.PIPE, text=True)
    bag = tmp_path / "live"
    try:
        import time
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:  # wait until a few chunks are on disk
            m = bag / "metadata.yaml"
            if m.is_file():
                info = yaml.safe_load(m.read_text()) or {}
                if info.get("rosbag2_bagfile_information", {}).get("message_count", 0) >= 50:
                    break
            time.sleep(0.1)
        else:
            pytest.fail("recorder wrote nothing")
        os.kill(rec.pid, signal.SIGKILL)
        rec.wait(timeout=30)
    finally:
        feeder.kill()
        feeder.wait(timeout=30)
        if rec.poll() is None:
            rec.kill()
    before = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["message_count"]
    with pytest.raises(Exception):  # noqa: B017 - mcap's error type for a missing footer varies by version
        read_mcap_default(bag / "live_0.mcap")   # killed: no footer
    assert describe_bag(bag).compression == "zstd"   # the recorder's default
    rep = reindex_bag(bag)
    assert rep.message_count >= before >= 50
    assert rep.files[0].compression == "zstd" and describe_bag(bag).compression == "zstd"  # kept
    got = read_mcap_default(bag / "live_0.mcap")
    vals = read_anyreader(bag)
    assert len(got) == len(vals) == rep.message_count
    print(f"killed recorder: metadata.yaml listed {before}, after reindex mcap reads {len(got)}, "
          f"rosbags {len(vals)}")
    cycles = [v.cycle for _, v in vals]
    assert cycles == list(range(cycles[0], cycles[0] + len(cycles)))  # nothing lost in between
