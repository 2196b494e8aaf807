"""Names that come from outside (parameters, bags, the live graph) checked before use. No rclpy.

- Output names (``bag_name``, file stems): one path component, no separators, no
  ``..``, not absolute, so nothing is written outside the configured directory.
- Paths listed in a bag's ``metadata.yaml`` must resolve inside the bag directory.
- Message type names drive imports (``pkg.msg``), so only a syntactically valid
  ``pkg/msg/Name`` of an installed interface package (its ``share/pkg/msg/Name.msg``
  exists) is ever imported; ``this/msg/X`` or ``os/msg/X`` never reach importlib.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from .msgdef import share_dirs

# ROS 2 package names: lower case, digits, underscores, starting with a letter;
# message names: CamelCase starting with an upper-case letter (rosidl's own rules).
_TYPE_RE = re.compile(r"^([a-z][a-z0-9_]*)/msg/([A-Z][A-Za-z0-9]*)$")
_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")
MAX_NAME_LEN = 200


class UnsafeNameError(ValueError):
    """A name or path from outside would leave its directory or drive an unsafe import."""


def validate_output_name(name: str, what: str = "name") -> str:
    """Return ``name`` if it is one safe path component, else raise UnsafeNameError with the reason."""
    if not isinstance(name, str) or not name:
        raise UnsafeNameError(f"{what} must be a non-empty string, got {name!r}")
    if os.path.isabs(name) or name.startswith("~"):
        raise UnsafeNameError(f"{what} {name!r} is an absolute path; give a plain name")
    if "/" in name or "\\" in name or (os.sep in name) or (os.altsep and os.altsep in name):
        raise UnsafeNameError(f"{what} {name!r} contains a path separator; give a plain name")
    if name in (".", "..") or ".." in name:
        raise UnsafeNameError(f"{what} {name!r} contains '..'")
    if len(name) > MAX_NAME_LEN or not _NAME_RE.match(name):
        raise UnsafeNameError(f"{what} {name!r}: only letters, digits, '_', '-', '.' (at most {MAX_NAME_LEN})")
    return name


def path_inside(base: str | os.PathLike, rel: str, what: str = "path") -> Path:
    """``base / rel`` if it resolves inside ``base`` (symlinks followed), else UnsafeNameError."""
    if not isinstance(rel, str) or not rel:
        raise UnsafeNameError(f"{what} must be a non-empty string, got {rel!r}")
    if os.path.isabs(rel):
        raise UnsafeNameError(f"{what} {rel!r} is absolute; bag files must be relative to the bag directory")
    root = Path(base).resolve()
    p = (root / rel).resolve()
    if p != root and root not in p.parents:
        raise UnsafeNameError(f"{what} {rel!r} points outside the bag directory {root}")
    return p


def check_type_name(type_name: str) -> tuple[str, str]:
    """'pkg/msg/Name' -> ('pkg', 'Name') when syntactically valid, else UnsafeNameError."""
    m = _TYPE_RE.match(type_name) if isinstance(type_name, str) else None
    if m is None:
        raise UnsafeNameError(f"not a valid ROS 2 message type name (pkg/msg/Name): {type_name!r}")
    return m.group(1), m.group(2)


def installed_msg_file(type_name: str) -> Path:
    """The installed .msg file of a valid type name; UnsafeNameError when no interface package has it."""
    pkg, name = check_type_name(type_name)
    for share in share_dirs():
        f = share / pkg / "msg" / f"{name}.msg"
        if f.is_file():
            return f
    raise UnsafeNameError(f"message type {type_name!r} is not an installed interface "
                          f"(no {pkg}/msg/{name}.msg under the ament share directories)")


def is_importable_type(type_name: str) -> bool:
    """True for a valid 'pkg/msg/Name' of an installed interface package (safe to import)."""
    try:
        installed_msg_file(type_name)
    except UnsafeNameError:
        return False
    return True
