"""Retention of recorded bags in one output directory (e.g. bags/tmp). No rclpy.

:func:`apply_retention` keeps at most ``max_bags`` bags and at most ``max_bytes``
bytes of bags in a directory by deleting the oldest first. Only direct
subdirectories that look like our bags (a ``metadata.yaml`` and at least one
``.mcap`` file, no symlinks) are counted or deleted; the bag being written
(``keep``) is never deleted, nor anything outside the directory. Age is the
newest modification time of a bag's files, so a bag appended to lately is young.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class RetentionPolicy:
    """Limits for one bag directory; 0 = unlimited."""

    max_bags: int = 0           # complete bags kept, including the one being written
    max_bytes: int = 0          # total size of the bags kept, bytes

    def __post_init__(self) -> None:
        if self.max_bags < 0 or self.max_bytes < 0:
            raise ValueError(f"retention limits must be >= 0 (0 = unlimited), got max_bags={self.max_bags}, "
                             f"max_bytes={self.max_bytes}")

    @property
    def unlimited(self) -> bool:
        return self.max_bags == 0 and self.max_bytes == 0


@dataclass(frozen=True)
class BagDir:
    """A bag directory found in the output directory."""

    path: Path
    size_bytes: int
    mtime_ns: int               # newest modification time of its files, ns


@dataclass
class RetentionResult:
    """What :func:`apply_retention` found and deleted."""

    removed: list[BagDir] = field(default_factory=list)
    kept: list[BagDir] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)    # bags that could not be deleted, with the reason

    @property
    def removed_bytes(self) -> int:
        return sum(b.size_bytes for b in self.removed)


def looks_like_bag(d: Path) -> bool:
    """A real directory (no symlink) holding metadata.yaml and at least one regular .mcap file."""
    if d.is_symlink() or not d.is_dir():
        return False
    meta = d / "metadata.yaml"
    if meta.is_symlink() or not meta.is_file():
        return False
    return any(f.is_file() and not f.is_symlink() for f in d.glob("*.mcap"))


def _bag_dir(d: Path) -> BagDir:
    files = [f for f in d.iterdir() if f.is_file() and not f.is_symlink()]
    st = [f.stat() for f in files]
    return BagDir(d, sum(s.st_size for s in st), max((s.st_mtime_ns for s in st), default=0))


def list_bags(out_dir: str | os.PathLike) -> list[BagDir]:
    """The bags directly in out_dir, oldest first."""
    root = Path(out_dir)
    if not root.is_dir():
        return []
    bags = [_bag_dir(d) for d in root.iterdir() if looks_like_bag(d)]
    return sorted(bags, key=lambda b: (b.mtime_ns, b.path.name))


def _over(policy: RetentionPolicy, bags: list[BagDir]) -> bool:
    if policy.max_bags and len(bags) > policy.max_bags:
        return True
    return bool(policy.max_bytes) and sum(b.size_bytes for b in bags) > policy.max_bytes


def apply_retention(out_dir: str | os.PathLike, policy: RetentionPolicy,
                    keep: str | os.PathLike | None = None) -> RetentionResult:
    """Delete the oldest bags of out_dir until the policy holds (never ``keep``, the bag being written).

    The bag being written counts towards both limits but is never removed, so
    the limits may stay exceeded when it alone is over them.
    """
    res = RetentionResult()
    bags = list_bags(out_dir)
    if policy.unlimited:
        res.kept = bags
        return res
    keep_path = Path(keep).resolve() if keep is not None else None
    root = Path(out_dir).resolve()
    remaining = list(bags)
    for bag in bags:
        if not _over(policy, remaining):
            break
        target = bag.path.resolve()
        if target == keep_path or target.parent != root:
            continue
        try:
            shutil.rmtree(target)
        except OSError as exc:
            res.errors.append(f"{bag.path}: {exc}")
            continue
        res.removed.append(bag)
        remaining.remove(bag)
    res.kept = remaining
    return res
