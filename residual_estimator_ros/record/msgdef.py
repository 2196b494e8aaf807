"""ROS 2 message definitions and type hashes as rosbag2 stores them in an MCAP schema.

rosbag2_storage_mcap stores a schema as encoding ``ros2msg`` whose data is the
root ``.msg`` text followed by every dependency exactly once (depth first, in
sorted order), each as ``"\\n" + "=" * 80 + "\\nMSG: pkg/Type\\n" + text``.
The type hash (``RIHS01_...``) comes from the ``.json`` type description that
rosidl installs next to the ``.msg``.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

SEP = "=" * 80
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string", "wstring"}
# The field-type regex rosbag2 itself uses to find dependencies.
# package and message names as rosidl allows them: the names build file paths, never '..'
_PKG_RE = re.compile(r"^[a-z][a-z0-9_]*$")
_MSG_RE = re.compile(r"^[A-Z][A-Za-z0-9]*$")
_FIELD_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")


def share_dirs() -> list[Path]:
    """Where installed interface packages live: AMENT_PREFIX_PATH entries, then this prefix."""
    out = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    out.append(Path(sys.prefix) / "share")
    return out


def _msg_file(pkg: str, name: str) -> Path:
    for share in share_dirs():
        f = share / pkg / "msg" / f"{name}.msg"
        if f.is_file():
            return f
    raise FileNotFoundError(f"{pkg}/msg/{name}.msg not found under {[str(s) for s in share_dirs()]}")


def split_type(type_name: str) -> tuple[str, str]:
    """'pkg/msg/Type' (or 'pkg/Type') -> ('pkg', 'Type')."""
    parts = type_name.split("/")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != "msg") \
            or not _PKG_RE.match(parts[0]) or not _MSG_RE.match(parts[-1]):
        raise ValueError(f"not a ROS 2 message type name: {type_name!r}")
    return parts[0], parts[-1]


@lru_cache(maxsize=None)
def full_msg_definition(type_name: str) -> str:
    """The rosbag2-style concatenated ros2msg text for 'pkg/msg/Type'."""
    pkg, name = split_type(type_name)
    seen: set[str] = set()

    def rec(pkg: str, name: str) -> str:
        text = _msg_file(pkg, name).read_text()
        deps = set()
        for t in _FIELD_RE.findall(text):
            if t in _PRIMITIVES:
                continue
            deps.add(t if "/" in t else f"{pkg}/{t}")
        out = text
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                dpkg, dname = dep.split("/")[0], dep.split("/")[-1]
                out += f"\n{SEP}\nMSG: {dpkg}/{dname}\n" + rec(dpkg, dname)
        return out

    return rec(pkg, name)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """RIHS01 hash of 'pkg/msg/Type' from its installed type description ('' if not found)."""
    pkg, name = split_type(type_name)
    full = f"{pkg}/msg/{name}"
    for share in share_dirs():
        f = share / pkg / "msg" / f"{name}.json"
        if f.is_file():
            for h in json.loads(f.read_text())["type_hashes"]:
                if h["type_name"] == full:
                    return h["hash_string"]
    return ""


_INF = {"sec": 9223372036, "nsec": 854775807}


def qos_to_v9(qos) -> dict:
    """An rclpy QoSProfile as a rosbag2 metadata-version-9 ``offered_qos_profiles`` entry."""
    def dur(d):
        ns = d.nanoseconds
        return dict(_INF) if ns == 0 or ns >= 9223372036854775807 else {"sec": ns // 10**9, "nsec": ns % 10**9}

    return {
        "history": qos.history.name.lower(), "depth": int(qos.depth),
        "reliability": qos.reliability.name.lower(), "durability": qos.durability.name.lower(),
        "deadline": dur(qos.deadline), "lifespan": dur(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": dur(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


_QOS_DEFAULTS = {
    "history": "unknown", "depth": 0, "reliability": "reliable", "durability": "volatile",
    "deadline": _INF, "lifespan": _INF, "liveliness": "automatic",
    "liveliness_lease_duration": _INF, "avoid_ros_namespace_conventions": False,
}


def complete_qos(entry: dict) -> dict:
    """A v9 QoS entry with every key rosbag2 (and rosbags) expect; missing keys get defaults."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in _QOS_DEFAULTS.items()}
    out.update(entry)
    return out
