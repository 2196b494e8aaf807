"""The recorder's retention parameters: at start it deletes the oldest of our bags in output_dir beyond
retention_max_bags, keeps the bag it writes and everything that is not one of our bags; bad limits
refuse the start; the default bag is zstd-compressed and every reader decodes it."""

import os

import pytest

from residual_estimator_ros.replay import BagReader

from helpers import msgs

pytestmark = [pytest.mark.ros, pytest.mark.filterwarnings("ignore::DeprecationWarning:mcap_ros2.*")]


def read_mcap_ros2(f):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(f, "rb") as fh:
        return [m for _, _, _, m in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]


def old_bag(root, name, age_s):
    d = root / name
    d.mkdir(parents=True)
    (d / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (d / f"{name}_0.mcap").write_bytes(b"\0" * 100)
    t = 1_700_000_000 - age_s
    for f in d.iterdir():
        os.utime(f, (t, t))


def test_recorder_applies_retention_at_start(ros_context, tmp_path):
    from residual_estimator_ros.nodes.recorder_node import RecorderNode
    from residual_estimator_ros.record.reindex import describe_bag

    for i, age in enumerate((30, 20, 10)):
        old_bag(tmp_path, f"old{i}", age)
    (tmp_path / "notes").mkdir()
    node = RecorderNode(context=ros_context, params={"output_dir": str(tmp_path), "bag_name": "now",
                                                      "retention_max_bags": 2, "topics": ["/rgf/averages"]})
    try:
        assert sorted(p.name for p in tmp_path.iterdir()) == ["notes", "now", "old2"]
        node.writer.add_topic("/rgf/averages", msgs.AVERAGES_T)   # the node's own writer, default settings
        for c in range(5):
            node.writer.write("/rgf/averages", msgs.averages_cdr(c), 1_000 + c, 1_000 + c)
    finally:
        node.close()
        node.destroy_node()
    assert describe_bag(tmp_path / "now").compression == "zstd"
    assert [m.cycle for m in read_mcap_ros2(tmp_path / "now" / "now_0.mcap")] == list(range(5))
    assert len(list(BagReader(tmp_path / "now").messages())) == 5


def test_recorder_refuses_negative_retention(ros_context, tmp_path):
    from residual_estimator_ros.nodes.common import NodeStartError
    from residual_estimator_ros.nodes.recorder_node import RecorderNode

    with pytest.raises(NodeStartError, match="0 = unlimited"):
        RecorderNode(context=ros_context, params={"output_dir": str(tmp_path), "retention_max_bytes": -1})
    assert list(tmp_path.iterdir()) == []
