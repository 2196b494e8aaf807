"""Reader for rosbag2-format MCAP bags (ours or any rosbag2 MCAP), tolerant of truncated files.

A complete file is read through its summary (indexed, in log-time order). A
file without a summary (its writer was killed) is read record by record from
the start until the first incomplete record; everything in complete chunks is
returned. A bag directory lists its files in ``metadata.yaml`` (or, missing
that, every ``*.mcap`` in split order).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import yaml
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader


@dataclass
class BagMessage:
    """One stored message: raw CDR bytes as recorded."""

    topic: str
    type_name: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int


@dataclass
class TopicInfo:
    """What a bag says about one topic."""

    name: str
    type_name: str
    offered_qos: list[dict]
    type_hash: str
    message_count: int = 0


def bag_files(path: str | os.PathLike) -> list[Path]:
    """The .mcap files of a bag directory (in split order), or [path] for a single file."""
    p = Path(path)
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise FileNotFoundError(f"no bag at {p}")
    meta = p / "metadata.yaml"
    if meta.is_file():
        info = yaml.safe_load(meta.read_text()).get("rosbag2_bagfile_information", {})
        rel = info.get("relative_file_paths") or [f["path"] for f in info.get("files", [])]
        files = [p / r for r in rel if (p / r).is_file()]
        if files:
            return files
    def idx(f: Path) -> tuple[int, str]:
        m = re.search(r"_(\d+)\.mcap$", f.name)
        return (int(m.group(1)) if m else 0, f.name)
    files = sorted(p.glob("*.mcap"), key=idx)
    if not files:
        raise FileNotFoundError(f"no .mcap files in {p}")
    return files


def bag_custom_data(path: str | os.PathLike) -> dict[str, str]:
    """The ``custom_data`` map of a bag directory's metadata.yaml ({} for a bare .mcap file or
    a bag without it)."""
    meta = Path(path) / "metadata.yaml"
    if not meta.is_file():
        return {}
    info = (yaml.safe_load(meta.read_text()) or {}).get("rosbag2_bagfile_information", {})
    data = info.get("custom_data") or {}
    return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else {}


def _has_summary(path: Path) -> bool:
    """True when the file ends with the MCAP footer+magic (i.e. was finished)."""
    magic = b"\x89MCAP0\r\n"
    size = path.stat().st_size
    if size < 2 * len(magic) + 29:
        return False
    with open(path, "rb") as fh:
        fh.seek(-len(magic), os.SEEK_END)
        return fh.read() == magic


def _stream_records(path: Path) -> Iterator[object]:
    """Records of a possibly truncated file; stops quietly at the first incomplete record."""
    with open(path, "rb") as fh:
        reader = StreamReader(fh, skip_magic=False)
        it = reader.records
        while True:
            try:
                rec = next(it)
            except StopIteration:
                return
            except Exception:  # truncated record / chunk: the writer died here
                return
            yield rec


class BagReader:
    """Iterate the messages of a bag directory or single .mcap file."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.files = bag_files(self.path)
        self.truncated_files: list[Path] = [f for f in self.files if not _has_summary(f)]
        self._topics: dict[str, TopicInfo] | None = None

    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> TopicInfo, with message counts (one pass over the bag)."""
        if self._topics is None:
            topics: dict[str, TopicInfo] = {}
            for f in self.files:
                for kind, ch, sch, _msg in self._records(f, None):
                    if ch.topic not in topics:
                        qos = ch.metadata.get("offered_qos_profiles", "")
                        topics[ch.topic] = TopicInfo(ch.topic, sch.name if sch else "",
                                                     (yaml.safe_load(qos) or []) if qos else [],
                                                     ch.metadata.get("topic_type_hash", ""))
                    if kind == "message":
                        topics[ch.topic].message_count += 1
            self._topics = topics
        return self._topics

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order within each file (files in split order)."""
        wanted = set(topics) if topics is not None else None
        for f in self.files:
            for kind, ch, sch, msg in self._records(f, wanted):
                if kind == "message":
                    yield BagMessage(ch.topic, sch.name if sch else "", bytes(msg.data), msg.log_time,
                                     msg.publish_time, msg.sequence)

    def _records(self, f: Path, wanted: set[str] | None):
        """(kind, channel, schema, message) for channels ('channel') and messages ('message')."""
        if f not in self.truncated_files:
            from mcap.reader import make_reader
            with open(f, "rb") as fh:
                reader = make_reader(fh)
                summary = reader.get_summary()
                if summary is not None:
                    for ch in summary.channels.values():
                        yield "channel", ch, summary.schemas.get(ch.schema_id), None
                    for sch, ch, msg in reader.iter_messages(topics=list(wanted) if wanted else None,
                                                             log_time_order=True):
                        yield "message", ch, sch, msg
                    return
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        for rec in _stream_records(f):
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
                yield "channel", rec, schemas.get(rec.schema_id), None
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None or (wanted is not None and ch.topic not in wanted):
                    continue
                yield "message", ch, schemas.get(ch.schema_id), rec
