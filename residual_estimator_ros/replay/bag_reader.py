"""Reader for rosbag2-format MCAP bags (ours or any rosbag2 MCAP), tolerant of truncated files.

A complete file is read through its summary (indexed, in log-time order). A
file without a summary (its writer was killed) is read record by record from
the start until the first incomplete record; everything in complete chunks is
returned. A bag directory lists its files in ``metadata.yaml`` (or, missing
that, every ``*.mcap`` in split order); every listed path must stay inside the
bag directory. A malformed ``metadata.yaml`` or file raises :class:`BagError`
(one line, no traceback needed); a chunk that fails its CRC or cannot be
decoded ends the reading of its file there, with the reason in ``damaged``.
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

from ..record.names import UnsafeNameError, path_inside


class BagError(ValueError):
    """Not a readable bag: missing, malformed metadata.yaml, a path outside the bag, not MCAP."""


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
    schema_encoding: str = ""      # of the bag's schema record ("ros2msg")
    schema_text: str = ""          # the bag's schema text (root type and its dependencies)


def bag_files(path: str | os.PathLike) -> list[Path]:
    """The .mcap files of a bag directory (in split order), or [path] for a single file."""
    p = Path(path)
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise FileNotFoundError(f"no bag at {p}")
    meta = p / "metadata.yaml"
    if meta.is_file():
        files = [f for f in _listed_files(p, meta) if f.is_file()]
        if files:
            return files
    def idx(f: Path) -> tuple[int, str]:
        m = re.search(r"_(\d+)\.mcap$", f.name)
        return (int(m.group(1)) if m else 0, f.name)
    files = sorted(p.glob("*.mcap"), key=idx)
    if not files:
        raise FileNotFoundError(f"no .mcap files in {p}")
    return files


def _bagfile_information(meta: Path) -> dict | None:
    """metadata.yaml's rosbag2_bagfile_information mapping (None when it has none)."""
    try:
        data = yaml.safe_load(meta.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BagError(f"{meta}: malformed YAML ({first})") from None
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    return info if isinstance(info, dict) else None


def bag_custom_data(path: str | os.PathLike) -> dict[str, str]:
    """The ``custom_data`` map of a bag directory's metadata.yaml ({} for a bare .mcap file or
    a bag without it)."""
    meta = Path(path) / "metadata.yaml"
    if not meta.is_file():
        return {}
    info = _bagfile_information(meta)
    custom = info.get("custom_data") if isinstance(info, dict) else None
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def _listed_files(bag: Path, meta: Path) -> list[Path]:
    """Files metadata.yaml lists, each checked to resolve inside the bag directory."""
    info = _bagfile_information(meta)
    if not isinstance(info, dict):
        raise BagError(f"{meta}: no 'rosbag2_bagfile_information' mapping")
    rel = info.get("relative_file_paths")
    if not rel:
        entries = info.get("files") or []
        if not isinstance(entries, list) or not all(isinstance(f, dict) for f in entries):
            raise BagError(f"{meta}: 'files' must be a list of mappings")
        rel = [f.get("path") for f in entries]
    if not isinstance(rel, list):
        raise BagError(f"{meta}: 'relative_file_paths' must be a list")
    try:
        return [path_inside(bag, r, "metadata.yaml file path") for r in rel]
    except UnsafeNameError as exc:
        raise BagError(f"{meta}: {exc}") from None


def _has_summary(path: Path) -> bool:
    """True when the file ends with the MCAP footer+magic (i.e. was finished)."""
    magic = b"\x89MCAP0\r\n"
    size = path.stat().st_size
    if size < 2 * len(magic) + 29:
        return False
    with open(path, "rb") as fh:
        fh.seek(-len(magic), os.SEEK_END)
        return fh.read() == magic


def _stream_records(path: Path, damaged: dict[Path, str] | None = None) -> Iterator[object]:
    """Records of a possibly truncated file; stops at the first incomplete or CRC-invalid record
    (the reason goes into ``damaged[path]``)."""
    with open(path, "rb") as fh:
        reader = StreamReader(fh, skip_magic=False, validate_crcs=True)
        it = reader.records
        while True:
            try:
                rec = next(it)
            except StopIteration:
                return
            except Exception as exc:  # truncated record / chunk: the writer died here
                if damaged is not None:
                    damaged[path] = _reason(exc)
                return
            yield rec


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}"[:200] if text else type(exc).__name__


def _qos(ch: Channel) -> list[dict]:
    text = ch.metadata.get("offered_qos_profiles", "")
    try:
        q = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return q if isinstance(q, list) else []


def _text(sch: Schema | None) -> str:
    if sch is None:
        return ""
    try:
        return bytes(sch.data).decode()
    except UnicodeDecodeError:
        return "\ufffd"  # not text: never equal to an installed definition


class BagReader:
    """Iterate the messages of a bag directory or single .mcap file."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.files = bag_files(self.path)
        self.truncated_files: list[Path] = [f for f in self.files if not _has_summary(f)]
        self.damaged: dict[Path, str] = {}   # file -> why reading stopped before its end
        self._topics: dict[str, TopicInfo] | None = None

    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> TopicInfo, with message counts (one pass over the bag)."""
        if self._topics is None:
            topics: dict[str, TopicInfo] = {}
            for f in self.files:
                for kind, ch, sch, _msg in self._records(f, None):
                    if ch.topic not in topics:
                        topics[ch.topic] = TopicInfo(ch.topic, sch.name if sch else "", _qos(ch),
                                                     ch.metadata.get("topic_type_hash", ""),
                                                     schema_encoding=sch.encoding if sch else "",
                                                     schema_text=_text(sch))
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
                try:
                    reader = make_reader(fh, validate_crcs=True)
                    summary = reader.get_summary()
                except Exception as exc:  # a footer but a broken summary: read it as a stream
                    self.damaged.setdefault(f, f"summary unreadable ({_reason(exc)})")
                    summary = None
                if summary is not None:
                    for ch in summary.channels.values():
                        yield "channel", ch, summary.schemas.get(ch.schema_id), None
                    it = reader.iter_messages(topics=list(wanted) if wanted else None, log_time_order=True)
                    while True:
                        try:
                            sch, ch, msg = next(it)
                        except StopIteration:
                            return
                        except Exception as exc:  # corrupt chunk: play what is intact, say where it ended
                            self.damaged[f] = _reason(exc)
                            return
                        yield "message", ch, sch, msg
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        for rec in _stream_records(f, self.damaged):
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
