"""Recorded sessions -> records: the ResidualEstimate and CycleAverages of rosbag2 bags.

ROS glue for ``rgf rtmodel fit --from-bags``: the bag is read with ``replay.BagReader``
(complete files through their summary, a killed writer's file up to its last complete
chunk), CDR is decoded by rclpy's serializer and the messages are converted to the pure
records (``convert.from_msg``) that ``rtmodel/sessions.py`` works on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..replay.bag_reader import BagReader
from .common import AVERAGES, ESTIMATE
from .convert import from_msg


def read_session(bag: str | Path) -> tuple[list[Any], list[Any]]:
    """(estimates, averages) records of one bag, in recording order."""
    from rclpy.serialization import deserialize_message
    from residual_estimator_msgs.msg import CycleAverages, ResidualEstimate

    cls = {ESTIMATE: ResidualEstimate, AVERAGES: CycleAverages}
    reader = BagReader(bag)
    have = set(reader.topics())
    missing = [t for t in cls if t not in have]
    if missing:
        raise ValueError(f"bag {bag} has no {', '.join(missing)} topic (recorded topics: {sorted(have)})")
    est, avs = [], []
    for m in reader.messages(cls):
        rec = from_msg(deserialize_message(m.data, cls[m.topic]))
        (est if m.topic == ESTIMATE else avs).append(rec)
    return est, avs
