"""Who may publish what: stream identity and sequence checks, expected publishers per topic. No rclpy."""

from .publishers import PublisherRef, foreign_publishers
from .stream import StreamGuard, Verdict, make_publisher_id, parse_publisher_id

__all__ = ["PublisherRef", "foreign_publishers", "StreamGuard", "Verdict", "make_publisher_id",
           "parse_publisher_id"]
