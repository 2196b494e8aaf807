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
``metadata.yaml`` is rewritten (atomic rename) at every chunk and every split,
so a killed bag lists its files and the counts of every flushed chunk;
``record.reindex`` then rewrites the killed file as a complete MCAP.

Disk faults: any ``OSError`` (ENOSPC, EIO, the directory removed...) while
writing, flushing or closing marks the writer failed: it closes what it can
(the file handle, a last metadata.yaml if the disk takes it), counts the
messages of the open chunk as lost and raises :class:`BagWriteError`; later
writes raise it again at once (the caller counts them as lost).

Splitting: a new file is started when the current one reaches
``max_file_bytes`` or spans ``max_file_duration_s`` of log time (0 = never).
"""

from __future__ import annotations

import errno
import json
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
    flushed: int = 0        # of count, on disk


@dataclass
class _File:
    path: str
    t0: int | None = None
    t1: int | None = None
    count: int = 0
    channel_ids: dict[str, int] = field(default_factory=dict)
    flushed: int = 0        # of count, on disk
    t1_flushed: int | None = None


@dataclass
class WriterStats:
    """Running totals (for /diagnostics)."""

    messages: int = 0
    bytes_payload: int = 0     # CDR bytes handed to write()
    chunks_flushed: int = 0
    files: int = 0
    messages_lost: int = 0     # never on disk: the open chunk at a disk fault, and every write() after it


class BagWriteError(OSError):
    """The bag could not be written (disk full, I/O error, directory gone); ``reason`` says which."""

    def __init__(self, reason: str, errno_: int | None = None):
        super().__init__(errno_, reason)
        self.reason = reason


def describe_os_error(exc: OSError) -> str:
    """'ENOSPC: No space left on device (path)' - the errno name first, for diagnostics."""
    name = errno.errorcode.get(exc.errno or 0, "OSError")
    where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
    return f"{name}: {exc.strerror or exc}{where}"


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
        self.failed: str | None = None   # reason of the disk fault that stopped the writer
        self._pending_msgs = 0
        self._guard(self._open_file)
        self._guard(self._write_yaml)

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
            if self.failed:
                self.stats.messages_lost += 1
                raise BagWriteError(self.failed)
            if self.closed:
                raise RuntimeError(f"bag {self.dir} is closed")
            n0 = self.stats.messages
            try:
                self._guard(self._write_locked, topic, cdr, log_time_ns, publish_time_ns)
            except BagWriteError:
                if self.stats.messages == n0:   # failed before this message was taken (a split)
                    self.stats.messages_lost += 1
                raise

    def _write_locked(self, topic: str, cdr: bytes, log_time_ns: int, publish_time_ns: int | None) -> None:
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
        self._pending_msgs += 1
        if self._pending >= self.chunk_bytes:
            self._flush()

    def tick(self) -> None:
        """Flush the open chunk if it is older than chunk_interval_s (call from a timer).

        Also notices a bag directory that vanished while idle. Raises BagWriteError on a disk fault."""
        with self._lock:
            if self.closed or self.failed:
                return
            if not self.dir.is_dir():
                self._guard(self._raise_vanished)
            if self._pending and time.monotonic() - self._last_flush >= self.chunk_interval_s:
                self._guard(self._flush)

    def close(self) -> None:
        """Finish the current file (summary, statistics, metadata record) and write metadata.yaml.

        After a disk fault only releases the file handle (the bag stays as the fault left it)."""
        with self._lock:
            if self.closed:
                return
            if self.failed:
                self.closed = True
                return
            try:
                self._guard(self._finish_file)
                self._guard(self._write_yaml)
            finally:
                self.closed = True

    # -- disk faults -----------------------------------------------------------------------
    def _raise_vanished(self) -> None:
        raise FileNotFoundError(errno.ENOENT, "bag directory vanished", str(self.dir))

    def _guard(self, fn, *args):
        """Run fn; on OSError close what can be closed, count the open chunk lost, raise BagWriteError."""
        try:
            return fn(*args)
        except OSError as exc:
            self.failed = describe_os_error(exc)
            self.stats.messages_lost += self._pending_msgs
            self._pending_msgs = 0
            self._pending = 0
            self._abort()
            raise BagWriteError(self.failed, exc.errno) from exc

    def _abort(self) -> None:
        fh, self._fh = self._fh, None
        if fh is not None:
            try:
                fh.close()      # may try to write the buffer again and fail again: fine
            except OSError:
                pass
        try:
            self._write_yaml(fast=True)  # the counts of what did reach the disk, if the disk takes it
        except OSError:
            pass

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
        self._pending_msgs = 0
        self._last_flush = time.monotonic()
        self.stats.chunks_flushed += 1
        self._flushed_counts()
        self._write_yaml(fast=True)  # a kill now leaves correct counts of every flushed message

    def _flushed_counts(self) -> None:
        """Remember the counts of what is on disk (metadata.yaml must not list the open chunk)."""
        for t in self._topics.values():
            t.flushed = t.count
        for f in self._files:
            f.flushed, f.t1_flushed = f.count, f.t1

    def _split(self) -> None:
        self._finish_file()
        self._open_file()
        self._write_yaml()

    def _finish_file(self) -> None:
        self._flushed_counts()  # finish() writes the open chunk too: the metadata record counts it
        self._w.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self._metadata(), sort_keys=False)})
        self._w.finish()
        self._fh.close()
        self._fh = None
        self._pending = 0
        self._pending_msgs = 0

    def _metadata(self) -> dict:
        """rosbag2 metadata of what has been flushed to disk (not the open chunk)."""
        return bag_metadata(
            [TopicMeta(t.name, t.type_name, t.qos, t.hash, t.flushed) for t in self._topics.values()],
            [FileMeta(f.path, f.t0 if f.flushed else None, f.t1_flushed, f.flushed) for f in self._files],
            self._distro, self.custom_data)

    def _write_yaml(self, fast: bool = False) -> None:
        write_metadata_yaml(self.dir, self._metadata(), fast)


@dataclass
class TopicMeta:
    """One topic as metadata.yaml lists it."""

    name: str
    type_name: str
    qos: list[dict]
    hash: str
    count: int


@dataclass
class FileMeta:
    """One bag file as metadata.yaml lists it (times in ns, None when it holds no message)."""

    path: str
    t0: int | None
    t1: int | None
    count: int


def bag_metadata(topics: list[TopicMeta], files: list[FileMeta], distro: str = "jazzy",
                 custom_data: dict[str, str] | None = None) -> dict:
    """The rosbag2_bagfile_information (version 9, storage mcap) for these topics and files
    (``custom_data``: rosbag2's free-form string map, e.g. the recorder's namespace)."""
    starts = [f.t0 for f in files if f.t0 is not None]
    ends = [f.t1 for f in files if f.t1 is not None]
    start = min(starts) if starts else 0
    dur = (max(ends) - start) if ends else 0
    total = sum(f.count for f in files)
    return {
        "version": 9, "storage_identifier": "mcap",
        "duration": {"nanoseconds": int(dur)}, "starting_time": {"nanoseconds_since_epoch": int(start)},
        "message_count": int(total),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type_name, "serialization_format": "cdr",
                                "offered_qos_profiles": t.qos, "type_description_hash": t.hash},
             "message_count": int(t.count)} for t in topics],
        "compression_format": "", "compression_mode": "",  # MCAP compresses inside its chunks
        "relative_file_paths": [f.path for f in files],
        "files": [{"path": f.path,
                   "starting_time": {"nanoseconds_since_epoch": int(f.t0 or 0)},
                   "duration": {"nanoseconds": int((f.t1 - f.t0) if f.count and f.t0 is not None else 0)},
                   "message_count": int(f.count)} for f in files],
        "custom_data": dict(custom_data or {}), "ros_distro": distro,
    }


def write_metadata_yaml(bag_dir: str | os.PathLike, info: dict, fast: bool = False) -> None:
    """Write <bag>/metadata.yaml atomically (temporary file, then rename).

    ``fast`` (at every chunk while recording) writes the same content as JSON, which is valid
    YAML (flow style) and some hundred times cheaper to produce than PyYAML's block style;
    closed bags get block-style YAML."""
    d = Path(bag_dir)
    tmp = d / "metadata.yaml.tmp"
    doc = {"rosbag2_bagfile_information": info}
    tmp.write_text(json.dumps(doc, indent=1) + "\n" if fast else yaml.safe_dump(doc, sort_keys=False))
    os.replace(tmp, d / "metadata.yaml")
