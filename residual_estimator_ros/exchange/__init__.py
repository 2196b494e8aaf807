"""Exchange with test-cell tools: indicating data in (ASAM MDF4 / CSV), results out (MDF4 / CSV).

Pure layer (no rclpy): ``channel_map`` (the YAML that names the file's channels, units,
crank-angle basis and cylinder numbering), ``units`` (conversion to SI at the edge),
``indicating`` (read a file into plain records of ``ingest.records``), ``results``
(per-cycle result table and its MDF4/CSV writer). The ROS glue that turns records into
messages and bags is ``nodes/exchange_cli.py`` (``rgf import`` / ``rgf export``).
"""

from .errors import ExchangeError

__all__ = ["ExchangeError"]
