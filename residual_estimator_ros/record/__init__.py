"""rosbag2-format MCAP writer for raw CDR bytes (crash-tolerant chunks, file splits), reindexer,
name checks. No rclpy."""

from .bag_writer import BagWriteError, BagWriter, WriterStats
from .msgdef import full_msg_definition, qos_to_v9, type_hash
from .names import UnsafeNameError, check_type_name, is_importable_type, path_inside, validate_output_name

__all__ = ["BagWriteError", "BagWriter", "WriterStats", "full_msg_definition", "qos_to_v9", "type_hash",
           "UnsafeNameError", "check_type_name", "is_importable_type", "path_inside", "validate_output_name"]
