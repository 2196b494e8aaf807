"""Reindex a crashed rosbag2 MCAP bag (like ``ros2 bag reindex``), and describe a bag. No rclpy.

A recorder killed with SIGKILL leaves MCAP files without summary, footer and end
magic; readers that start from the footer (mcap's ``make_reader``, rosbags'
``AnyReader``) read none of it. :func:`reindex_bag` reads every such file from
the start up to its last complete, CRC-valid record, writes a complete MCAP
(the same schemas, channels and messages, a ``rosbag2`` metadata record,
summary with statistics, chunk and message indexes, footer) next to it and
renames it over the original (so a crash during reindexing leaves the
original), then rewrites ``metadata.yaml`` from the files. The rewritten file
keeps the chunk compression of the original (zstd, lz4 or none, from its first
chunk) when the library for it is installed, else it is written uncompressed. Files that are
already complete are left as they are and only counted.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.records import Attachment, Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .bag_writer import FileMeta, TopicMeta, bag_metadata, write_metadata_yaml
from .msgdef import type_hash as installed_type_hash
from ..replay.bag_reader import BagError, bag_custom_data
from ..replay.bag_reader import _qos as offered_qos

LIBRARY = "residual_estimator_ros reindex (mcap-python)"
MAGIC = b"\x89MCAP0\r\n"


@dataclass
class FileReport:
    """What reindexing found in one file."""

    path: str                   # relative to the bag directory
    complete: bool              # had its summary and footer already
    messages: int = 0           # messages in the (rewritten) file
    stopped: str = ""           # why reading stopped before the end ("" = read to the end)
    t0: int | None = None       # first / last log time, ns
    t1: int | None = None
    counts: dict[str, int] = field(default_factory=dict)   # per topic
    compression: str = ""       # chunk compression as MCAP names it ("zstd", "lz4", "" = none)
    size_bytes: int = 0         # file size on disk, bytes


@dataclass
class _TopicAcc:
    name: str
    type_name: str
    qos: list[dict]
    hash: str
    count: int = 0


@dataclass
class BagReport:
    """Result of :func:`reindex_bag` / :func:`describe_bag`."""

    bag: str
    files: list[FileReport]
    topics: list[TopicMeta]

    @property
    def message_count(self) -> int:
        return sum(f.messages for f in self.files)

    @property
    def size_bytes(self) -> int:
        return sum(f.size_bytes for f in self.files)

    @property
    def duration_s(self) -> float:
        """Log time from the first to the last message over all files, s (0 without messages)."""
        t0 = [f.t0 for f in self.files if f.t0 is not None]
        t1 = [f.t1 for f in self.files if f.t1 is not None]
        return (max(t1) - min(t0)) * 1e-9 if t0 and t1 else 0.0

    @property
    def compression(self) -> str:
        """The files' chunk compressions, e.g. "zstd" or "none" ("zstd, none" when mixed)."""
        kinds = sorted({f.compression or "none" for f in self.files})
        return ", ".join(kinds) if kinds else "none"

    def lines(self) -> list[str]:
        """Human-readable summary like ``ros2 bag info``: totals, then one line per file and topic."""
        out = [f"bag {self.bag}: {len(self.files)} file(s), {self.message_count} messages",
               f"  size: {_size_text(self.size_bytes)}",
               f"  duration: {self.duration_s:.3f} s",
               f"  compression: {self.compression} (MCAP chunks)"]
        for f in self.files:
            state = "complete" if f.complete else "recovered"
            dur = (f.t1 - f.t0) * 1e-9 if f.t0 is not None and f.t1 is not None else 0.0
            out.append(f"  {f.path}: {state}, {f.messages} messages, {dur:.3f} s, "
                       f"{_size_text(f.size_bytes)}, {f.compression or 'none'}"
                       + (f", read stopped: {f.stopped}" if f.stopped else ""))
        for t in self.topics:
            out.append(f"  {t.name} [{t.type_name}]: {t.count}")
        return out


def _size_text(n_bytes: int) -> str:
    return f"{n_bytes} B ({n_bytes / 1e6:.2f} MB)"


class BagFormatError(ValueError):
    """The path is not a bag (no MCAP files, not MCAP at all); the message says why."""


def mcap_files(bag: str | os.PathLike) -> list[Path]:
    """The *.mcap files of a bag directory in split order (``<name>_<k>.mcap``)."""
    d = Path(bag)
    if not d.is_dir():
        raise BagFormatError(f"{d} is not a bag directory")

    def idx(f: Path) -> tuple[int, str]:
        m = re.search(r"_(\d+)\.mcap$", f.name)
        return (int(m.group(1)) if m else 0, f.name)

    files = sorted((f for f in d.glob("*.mcap") if f.is_file() and not f.is_symlink()), key=idx)
    if not files:
        raise BagFormatError(f"no .mcap files in {d}")
    return files


def has_footer(path: Path) -> bool:
    """True when the file ends with the MCAP end magic (its writer finished it)."""
    if path.stat().st_size < 2 * len(MAGIC) + 29:
        return False
    with open(path, "rb") as fh:
        fh.seek(-len(MAGIC), os.SEEK_END)
        return fh.read() == MAGIC


def _complete_file_report(path: Path, rel: str, topics: dict[str, _TopicAcc]) -> FileReport:
    from mcap.reader import make_reader

    rep = FileReport(rel, complete=True)
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or summary.statistics is None:
        raise BagFormatError(f"{path}: finished MCAP without a summary/statistics")
    st = summary.statistics
    for cid, ch in summary.channels.items():
        n = int(st.channel_message_counts.get(cid, 0))
        sch = summary.schemas.get(ch.schema_id)
        _topic(topics, ch, sch).count += n
        rep.counts[ch.topic] = rep.counts.get(ch.topic, 0) + n
    rep.messages = int(st.message_count)
    rep.compression = next((ci.compression for ci in summary.chunk_indexes), "")
    rep.size_bytes = path.stat().st_size
    if rep.messages:
        rep.t0, rep.t1 = int(st.message_start_time), int(st.message_end_time)
    return rep


def _topic(topics: dict[str, _TopicAcc], ch: Channel, sch: Schema | None) -> _TopicAcc:
    if ch.topic not in topics:
        type_name = sch.name if sch else ""
        h = ch.metadata.get("topic_type_hash", "")
        if not h and type_name:
            try:
                h = installed_type_hash(type_name)
            except ValueError:
                h = ""
        topics[ch.topic] = _TopicAcc(ch.topic, type_name, offered_qos(ch), h)
    return topics[ch.topic]


_WRITER_COMPRESSION = {"": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}


def first_chunk_compression(path: Path) -> str:
    """Compression of the first complete chunk of an MCAP file ("" = none or no chunk)."""
    with open(path, "rb") as src:
        it = StreamReader(src, emit_chunks=True).records
        try:
            for rec in it:
                if isinstance(rec, Chunk):
                    return rec.compression
        except Exception:  # truncated: no complete chunk before the cut
            return ""
    return ""


def writer_compression(name: str) -> CompressionType:
    """The mcap writer's CompressionType for an MCAP compression name, NONE when its library is missing."""
    kind = _WRITER_COMPRESSION.get(name, CompressionType.NONE)
    module = {CompressionType.ZSTD: "zstandard", CompressionType.LZ4: "lz4"}.get(kind)
    if module is not None:
        try:
            __import__(module)
        except ImportError:
            return CompressionType.NONE
    return kind


def _rewrite(path: Path, rel: str, topics: dict[str, _TopicAcc], chunk_bytes: int) -> FileReport:
    """Copy every complete record of a truncated file into a finished MCAP, then rename it over."""
    rep = FileReport(rel, complete=False)
    with open(path, "rb") as fh:
        if fh.read(len(MAGIC)) != MAGIC:
            raise BagFormatError(f"{path}: not a readable MCAP file (no MCAP magic at the start); left unchanged")
    tmp = path.with_name(path.name + ".reindex.tmp")
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    compression = writer_compression(first_chunk_compression(path))
    with open(path, "rb") as src, open(tmp, "wb") as out:
        w = Writer(out, chunk_size=chunk_bytes, compression=compression)
        w.start(profile="ros2", library=LIBRARY)
        for rec in _records_until_torn(src, rep):
            if isinstance(rec, Schema):
                if rec.id not in schema_ids:
                    schemas[rec.id] = rec
                    schema_ids[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data) if rec.id else 0
            elif isinstance(rec, Channel):
                if rec.id not in channel_ids:
                    channels[rec.id] = rec
                    channel_ids[rec.id] = w.register_channel(rec.topic, rec.message_encoding,
                                                             schema_ids.get(rec.schema_id, 0), rec.metadata)
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None:
                    continue  # a message before its channel: not readable by anyone, dropped
                w.add_message(channel_ids[rec.channel_id], rec.log_time, rec.data, rec.publish_time,
                              rec.sequence)
                _topic(topics, ch, schemas.get(ch.schema_id)).count += 1
                rep.counts[ch.topic] = rep.counts.get(ch.topic, 0) + 1
                rep.messages += 1
                rep.t0 = rec.log_time if rep.t0 is None else min(rep.t0, rec.log_time)
                rep.t1 = rec.log_time if rep.t1 is None else max(rep.t1, rec.log_time)
            elif isinstance(rec, Attachment):
                w.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
            elif isinstance(rec, Metadata) and rec.name != "rosbag2":
                w.add_metadata(rec.name, rec.metadata)
        own = [TopicMeta(t.name, t.type_name, t.qos, t.hash, rep.counts.get(t.name, 0))
               for t in topics.values() if t.name in rep.counts]
        meta = bag_metadata(own, [FileMeta(rel, rep.t0, rep.t1, rep.messages)])
        w.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(meta, sort_keys=False)})
        w.finish()
        out.flush()
        os.fsync(out.fileno())
    os.replace(tmp, path)
    rep.compression = {CompressionType.ZSTD: "zstd", CompressionType.LZ4: "lz4"}.get(compression, "")
    rep.size_bytes = path.stat().st_size
    return rep


def _scan(bag: Path, rewrite: bool, chunk_bytes: int) -> BagReport:
    topics: dict[str, _TopicAcc] = {}
    files: list[FileReport] = []
    for f in mcap_files(bag):
        rel = f.name
        try:
            if has_footer(f):
                files.append(_complete_file_report(f, rel, topics))
            elif rewrite:
                files.append(_rewrite(f, rel, topics, chunk_bytes))
            else:
                files.append(_count_truncated(f, rel, topics))
        except BagFormatError:
            raise
        except Exception as exc:  # not MCAP at all, unreadable header...
            raise BagFormatError(f"{f}: not a readable MCAP file ({type(exc).__name__}: {exc})") from exc
    tl = [TopicMeta(t.name, t.type_name, t.qos, t.hash, t.count) for t in topics.values()]
    return BagReport(str(bag), files, tl)


def _count_truncated(path: Path, rel: str, topics: dict[str, _TopicAcc]) -> FileReport:
    rep = FileReport(rel, complete=False, compression=first_chunk_compression(path),
                     size_bytes=path.stat().st_size)
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    with open(path, "rb") as src:
        for rec in _records_until_torn(src, rep):
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message) and rec.channel_id in channels:
                ch = channels[rec.channel_id]
                _topic(topics, ch, schemas.get(ch.schema_id)).count += 1
                rep.counts[ch.topic] = rep.counts.get(ch.topic, 0) + 1
                rep.messages += 1
                rep.t0 = rec.log_time if rep.t0 is None else min(rep.t0, rec.log_time)
                rep.t1 = rec.log_time if rep.t1 is None else max(rep.t1, rec.log_time)
    return rep


def _records_until_torn(src, rep: FileReport):
    """The file's records in order, stopping at the first truncated or corrupt one (where its
    writer died); the reason goes to ``rep.stopped``."""
    it = StreamReader(src, validate_crcs=True).records
    while True:
        try:
            rec = next(it)
        except StopIteration:
            return
        except Exception as exc:  # truncated or corrupt record
            rep.stopped = _why(exc)
            return
        yield rec


def _why(exc: BaseException) -> str:
    from mcap.exceptions import EndOfFile

    if isinstance(exc, EndOfFile):
        return "the file ends inside a record (its writer was killed)"
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}"[:200]


def _distro(bag: Path) -> str:
    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return str(info.get("ros_distro") or "jazzy")
    except Exception:  # missing or malformed: that is what reindexing repairs
        return "jazzy"


def _custom_data(bag: Path) -> dict[str, str]:
    """The old metadata.yaml's custom_data (e.g. rgf.namespace), kept through a reindex."""
    try:
        return bag_custom_data(bag)
    except BagError:  # malformed: nothing to keep
        return {}


def reindex_bag(bag: str | os.PathLike, chunk_bytes: int = 1 << 20) -> BagReport:
    """Make a crashed bag readable by every reader: complete its MCAP files, rewrite metadata.yaml."""
    d = Path(bag)
    rep = _scan(d, rewrite=True, chunk_bytes=chunk_bytes)
    fm = [FileMeta(f.path, f.t0, f.t1, f.messages) for f in rep.files]
    write_metadata_yaml(d, bag_metadata(rep.topics, fm, _distro(d), _custom_data(d)))
    return rep


def describe_bag(bag: str | os.PathLike) -> BagReport:
    """Files, completeness, counts and topics of a bag, without changing it."""
    return _scan(Path(bag), rewrite=False, chunk_bytes=0)
