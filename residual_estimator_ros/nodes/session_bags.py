"""Recorded sessions -> records: the ResidualEstimate and CycleAverages of rosbag2 bags.

ROS glue for ``rgf rtmodel fit --from-bags``: the bag is read with ``replay.BagReader``
(complete files through their summary, a killed writer's file up to its last complete
chunk), CDR is decoded by rclpy's serializer and the messages are converted to the pure
records (``convert.from_msg``) that ``rtmodel/sessions.py`` works on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..replay.bag_reader import BagReader, bag_custom_data
from .common import AVERAGES, ESTIMATE, qualify
from .convert import from_msg


def read_session(bag: str | Path) -> tuple[list[Any], list[Any]]:
    """(estimates, averages) records of one bag, in recording order (its topics in the namespace
    it was recorded in: /rgf/* for a bag of the root namespace, /cell7/rgf/* for one of /cell7)."""
    from rclpy.serialization import deserialize_message
    from residual_estimator_msgs.msg import CycleAverages, ResidualEstimate

    from .recorder_node import NAMESPACE_KEY

    ns = bag_custom_data(bag).get(NAMESPACE_KEY, "/")
    estimate = qualify(ESTIMATE, ns)
    cls = {estimate: ResidualEstimate, qualify(AVERAGES, ns): CycleAverages}
    reader = BagReader(bag)
    have = set(reader.topics())
    missing = [t for t in cls if t not in have]
    if missing:
        raise ValueError(f"bag {bag} has no {', '.join(missing)} topic (recorded topics: {sorted(have)})")
    est, avs = [], []
    for m in reader.messages(cls):
        rec = from_msg(deserialize_message(m.data, cls[m.topic]))
        (est if m.topic == estimate else avs).append(rec)
    return est, avs
