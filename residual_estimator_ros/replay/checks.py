"""Checks of a bag's topic types against the installed message definitions. No rclpy.

A bag may carry a type name we have installed but another definition (an older
message version, another package of the same name) or plain garbage. Before
anything is published, every topic is checked:

1. the type name is a valid ``pkg/msg/Name`` of an installed interface package
   (only then is it ever imported);
2. the bag's type hash (channel ``topic_type_hash`` or metadata.yaml
   ``type_description_hash``), when it has one, equals the installed RIHS01 hash;
3. the bag's ``ros2msg`` schema, when it has one, declares the same fields as the
   installed definition (compared after dropping comments, blank lines and
   formatting, and with ``pkg/msg/Type`` = ``pkg/Type`` = ``Type``, since writers
   differ in those).

The decode check of the message bytes themselves needs the generated classes
and is done by the player (``nodes/player_node.py``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..record.msgdef import SEP, full_msg_definition, type_hash
from ..record.names import UnsafeNameError, installed_msg_file
from .bag_reader import TopicInfo

_SECTION_RE = re.compile(r"^MSG:\s*(\S+)\s*$")


@dataclass(frozen=True)
class TypeProblem:
    """Why a topic of a bag cannot be played with the installed types."""

    topic: str
    type_name: str
    reason: str

    def __str__(self) -> str:
        return f"topic {self.topic} (type {self.type_name or '?'}): {self.reason}"


def _short(t: str) -> str:
    """'pkg/msg/Type' / 'pkg/Type' / 'Type' -> 'Type' (array suffixes kept)."""
    return t.split("/")[-1]


def _field_line(line: str) -> str | None:
    line = line.split("#", 1)[0].strip() if not re.match(r"^\s*string\S*\s+\w+\s*=", line) else line.strip()
    if not line:
        return None
    parts = line.split(None, 1)
    parts[0] = re.sub(r"^[A-Za-z0-9_/]+", lambda m: _short(m.group(0)), parts[0])
    return " ".join([parts[0]] + (parts[1].split() if len(parts) > 1 else []))


def normalized_definition(text: str) -> dict[str, tuple[str, ...]]:
    """ros2msg text -> {section type (short name, '' = root): field lines without comments/format}."""
    out: dict[str, list[str]] = {"": []}
    key = ""
    for raw in text.replace("\r\n", "\n").split("\n"):
        if raw.strip() == SEP:
            key = None
            continue
        if key is None:
            m = _SECTION_RE.match(raw.strip())
            key = _short(m.group(1)) if m else ""
            out.setdefault(key, [])
            if m:
                continue
        f = _field_line(raw)
        if f is not None:
            out[key].append(f)
    return {k: tuple(v) for k, v in out.items()}


def check_topic(info: TopicInfo) -> TypeProblem | None:
    """The first problem of one topic against the installed types, or None when it matches."""
    t = info.type_name
    try:
        installed_msg_file(t)
    except UnsafeNameError as exc:
        return TypeProblem(info.name, t, str(exc))
    want_hash = type_hash(t)
    if info.type_hash and want_hash and info.type_hash != want_hash:
        return TypeProblem(info.name, t, f"type hash {info.type_hash} in the bag, installed {want_hash} "
                                          f"(another version of the message)")
    if info.schema_text and info.schema_encoding in ("ros2msg", ""):
        got = normalized_definition(info.schema_text)
        want = normalized_definition(full_msg_definition(t))
        if got.get("") != want.get(""):
            return TypeProblem(info.name, t, "the bag's schema declares other fields than the installed "
                                              "definition")
        for k, v in got.items():
            if k in want and want[k] != v:
                return TypeProblem(info.name, t, f"the bag's schema of the nested type {k} differs from the "
                                                  f"installed one")
    elif info.schema_encoding and info.schema_encoding != "ros2msg":
        return TypeProblem(info.name, t, f"schema encoding {info.schema_encoding!r} (expected ros2msg)")
    return None


def check_topics(topics: dict[str, TopicInfo]) -> list[TypeProblem]:
    """Problems of every topic (empty: all can be played)."""
    return [p for p in (check_topic(i) for i in topics.values()) if p is not None]
