"""rosbag2-format MCAP bag writer for raw CDR bytes (no re-encoding), crash-tolerant and split.

Layout (as rosbag2_storage_mcap, Jazzy, metadata version 9)::

    <bag>/metadata.yaml        rosbag2_bagfile_information (version 9, storage mcap)
    <bag>/<bag>_0.mcap         header profile 'ros2'
    <bag>/<bag>_1.mcap         next split, ...

In every file: one ``ros2msg`` schema per type (full text with dependencies),
one ``cdr`` channel per topic with ``offered_qos_profiles`` and
``topic_type_hash`` metadata, messages with log_time = receive time and
publish_time = source time (ns), a ``rosbag2`` metadata record
(``serialized_metadata``), and the summary with Statistics at close.

Crash tolerance: messages are buffered in one open chunk which is written and
flushed to the OS when it reaches ``chunk_bytes`` or is ``chunk_interval_s``
old (call :meth:`tick` from a timer so an idle bag also flushes). A writer
killed with SIGKILL therefore loses at most the open chunk; the file lacks only
its summary, which MCAP readers can do without (see replay.bag_reader).
``metadata.yaml`` is rewritten at every split, so even a killed bag lists its
files.

Splitting: a new file is started when the current one reaches
``max_file_bytes`` or spans ``max_file_duration_s`` of log time (0 = never).
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

from .msgdef import complete_qos, full_msg_definition, type_hash as installed_type_hash

LIBRARY = "residual_estimator_ros record (mcap-python)"


@dataclass
class _Topic:
    name: str
    type_name: str
    qos: list[dict]
    hash: str
    count: int = 0          # whole bag
    seq: int = 0


@dataclass
class _File:
    path: str
    t0: int | None = None
    t1: int | None = None
    count: int = 0
    channel_ids: dict[str, int] = field(default_factory=dict)


@dataclass
class WriterStats:
    """Running totals (for /diagnostics)."""

    messages: int = 0
    bytes_payload: int = 0     # CDR bytes handed to write()
    chunks_flushed: int = 0
    files: int = 0


class BagWriter:
    """Write raw CDR messages of registered topics to a rosbag2 MCAP bag directory."""

    def __init__(self, bag_dir: str | os.PathLike, *, chunk_bytes: int = 256 * 1024,
                 chunk_interval_s: float = 0.5, max_file_bytes: int = 0, max_file_duration_s: float = 0.0,
                 zstd: bool = False, ros_distro: str = "jazzy", custom_data: dict[str, str] | None = None):
        self.dir = Path(bag_dir)
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}  # metadata.yaml custom_data
        self.dir.mkdir(parents=True, exist_ok=False)
        self.name = self.dir.name
        self.chunk_bytes = int(chunk_bytes)
        self.chunk_interval_s = float(chunk_interval_s)
        self.max_file_bytes = int(max_file_bytes)
        self.max_file_ns = int(max_file_duration_s * 1e9)
        self._compression = CompressionType.ZSTD if zstd else CompressionType.NONE
        self._distro = ros_distro
        self._topics: dict[str, _Topic] = {}
        self._files: list[_File] = []
        self._lock = threading.Lock()
        self._fh = None
        self._w: Writer | None = None
        self._schemas: dict[str, int] = {}
        self._pending = 0
        self._last_flush = time.monotonic()
        self.stats = WriterStats()
        self.closed = False
        self._open_file()
        self._write_yaml()

    # -- public --------------------------------------------------------------------------
    @property
    def files(self) -> list[Path]:
        return [self.dir / f.path for f in self._files]

    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def topic_counts(self) -> dict[str, int]:
        return {n: t.count for n, t in self._topics.items()}

    def add_topic(self, topic: str, type_name: str, offered_qos: list[dict] | None = None,
                  type_hash: str | None = None) -> None:
        """Register a topic (before its first message). type_name is 'pkg/msg/Type'."""
        with self._lock:
            if topic in self._topics:
                return
            h = type_hash if type_hash else installed_type_hash(type_name)
            self._topics[topic] = _Topic(topic, type_name, [complete_qos(q) for q in offered_qos or []], h)
            self._register(self._topics[topic])

    def write(self, topic: str, cdr: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one message's CDR bytes (with the 4-byte encapsulation header)."""
        with self._lock:
            if self.closed:
                raise RuntimeError(f"bag {self.dir} is closed")
            t = self._topics[topic]
            f = self._files[-1]
            if self._should_split(f, log_time_ns):
                self._split()
                f = self._files[-1]
            self._w.add_message(channel_id=f.channel_ids[topic], log_time=int(log_time_ns), data=cdr,
                                publish_time=int(publish_time_ns if publish_time_ns is not None else log_time_ns),
                                sequence=t.seq)
            t.seq += 1
            t.count += 1
            f.count += 1
            f.t0 = log_time_ns if f.t0 is None else min(f.t0, log_time_ns)
            f.t1 = log_time_ns if f.t1 is None else max(f.t1, log_time_ns)
            self.stats.messages += 1
            self.stats.bytes_payload += len(cdr)
            self._pending += len(cdr)
            if self._pending >= self.chunk_bytes:
                self._flush()

    def tick(self) -> None:
        """Flush the open chunk if it is older than chunk_interval_s (call from a timer)."""
        with self._lock:
            if not self.closed and self._pending and time.monotonic() - self._last_flush >= self.chunk_interval_s:
                self._flush()

    def close(self) -> None:
        """Finish the current file (summary, statistics, metadata record) and write metadata.yaml."""
        with self._lock:
            if self.closed:
                return
            self._finish_file()
            self._write_yaml()
            self.closed = True

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals -----------------------------------------------------------------------
    def _open_file(self) -> None:
        f = _File(f"{self.name}_{len(self._files)}.mcap")
        self._files.append(f)
        self._fh = open(self.dir / f.path, "wb")
        # The writer's own chunking is disabled (huge size): chunks are closed by _flush.
        self._w = Writer(self._fh, chunk_size=1 << 40, compression=self._compression)
        self._w.start(profile="ros2", library=LIBRARY)
        self._schemas = {}
        for t in self._topics.values():
            self._register(t)
        self._w.flush()
        self.stats.files += 1

    def _register(self, t: _Topic) -> None:
        if t.type_name not in self._schemas:
            self._schemas[t.type_name] = self._w.register_schema(
                name=t.type_name, encoding="ros2msg", data=full_msg_definition(t.type_name).encode())
        qos_yaml = yaml.safe_dump(t.qos, sort_keys=False).strip() if t.qos else ""
        self._files[-1].channel_ids[t.name] = self._w.register_channel(
            topic=t.name, message_encoding="cdr", schema_id=self._schemas[t.type_name],
            metadata={"offered_qos_profiles": qos_yaml, "topic_type_hash": t.hash})

    def _should_split(self, f: _File, log_time_ns: int) -> bool:
        if f.count == 0:
            return False
        if self.max_file_bytes and self._fh.tell() + self._pending >= self.max_file_bytes:
            return True
        return bool(self.max_file_ns and f.t0 is not None and log_time_ns - f.t0 >= self.max_file_ns)

    def _flush(self) -> None:
        self._w.flush()  # closes the chunk, writes it and flushes the Python buffer to the OS
        self._pending = 0
        self._last_flush = time.monotonic()
        self.stats.chunks_flushed += 1

    def _split(self) -> None:
        self._finish_file()
        self._open_file()
        self._write_yaml()

    def _finish_file(self) -> None:
        self._w.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self._metadata(), sort_keys=False)})
        self._w.finish()
        self._fh.close()
        self._pending = 0

    def _metadata(self) -> dict:
        starts = [f.t0 for f in self._files if f.t0 is not None]
        ends = [f.t1 for f in self._files if f.t1 is not None]
        start = min(starts) if starts else 0
        dur = (max(ends) - start) if ends else 0
        total = sum(f.count for f in self._files)
        return {
            "version": 9, "storage_identifier": "mcap",
            "duration": {"nanoseconds": int(dur)}, "starting_time": {"nanoseconds_since_epoch": int(start)},
            "message_count": int(total),
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type_name, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos, "type_description_hash": t.hash},
                 "message_count": int(t.count)} for t in self._topics.values()],
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [f.path for f in self._files],
            "files": [{"path": f.path,
                       "starting_time": {"nanoseconds_since_epoch": int(f.t0 or 0)},
                       "duration": {"nanoseconds": int((f.t1 - f.t0) if f.count else 0)},
                       "message_count": int(f.count)} for f in self._files],
            "custom_data": dict(self.custom_data), "ros_distro": self._distro,
        }

    def _write_yaml(self) -> None:
        tmp = self.dir / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": self._metadata()}, sort_keys=False))
        os.replace(tmp, self.dir / "metadata.yaml")
