"""Retention of bags in an output directory (record/retention.py): oldest complete bags go first, never
the bag being written, never anything that is not one of our bags, never anything outside the directory."""

import os
from pathlib import Path

import pytest

from residual_estimator_ros.record.retention import RetentionPolicy, apply_retention, list_bags


def make_bag(root: Path, name: str, size_bytes: int, age_s: float) -> Path:
    """A bag directory (metadata.yaml + one .mcap of size_bytes) whose files are age_s old."""
    d = root / name
    d.mkdir()
    (d / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (d / f"{name}_0.mcap").write_bytes(b"\0" * size_bytes)
    t = 1_700_000_000 - age_s
    for f in d.iterdir():
        os.utime(f, (t, t))
    return d


def names(root: Path) -> set[str]:
    return {p.name for p in root.iterdir()}


def test_max_bags_deletes_oldest_first_and_never_the_current(tmp_path):
    for i, age in enumerate((50, 40, 30, 20)):
        make_bag(tmp_path, f"b{i}", 100, age)
    current = make_bag(tmp_path, "current", 100, 1000)   # oldest mtime, but it is the one being written
    res = apply_retention(tmp_path, RetentionPolicy(max_bags=3), keep=current)
    assert [b.path.name for b in res.removed] == ["b0", "b1"]
    assert names(tmp_path) == {"b2", "b3", "current"}
    assert res.removed_bytes == 2 * (100 + len("rosbag2_bagfile_information: {}\n"))


def test_max_bytes_counts_all_files_of_a_bag(tmp_path):
    meta = len("rosbag2_bagfile_information: {}\n")
    for i, age in enumerate((30, 20, 10)):
        make_bag(tmp_path, f"b{i}", 1000, age)
    res = apply_retention(tmp_path, RetentionPolicy(max_bytes=2 * (1000 + meta)))
    assert [b.path.name for b in res.removed] == ["b0"]
    assert sum(b.size_bytes for b in list_bags(tmp_path)) == 2 * (1000 + meta)
    # exactly at the limit: nothing more goes
    assert apply_retention(tmp_path, RetentionPolicy(max_bytes=2 * (1000 + meta))).removed == []


def test_only_our_bags_are_touched(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    target = make_bag(outside, "precious", 10, 999)
    root = tmp_path / "tmp"
    root.mkdir()
    (root / "link").symlink_to(target, target_is_directory=True)   # a symlinked bag: not ours to delete
    (root / "notes").mkdir()                                         # no metadata.yaml, no .mcap
    (root / "notes" / "a.txt").write_text("x")
    (root / "meta_only").mkdir()
    (root / "meta_only" / "metadata.yaml").write_text("{}")
    (root / "file.mcap").write_bytes(b"\0" * 10)                    # a file, not a bag directory
    make_bag(root, "old", 10, 100)
    make_bag(root, "new", 10, 1)
    res = apply_retention(root, RetentionPolicy(max_bags=1))
    assert [b.path.name for b in res.removed] == ["old"]
    assert names(root) == {"link", "notes", "meta_only", "file.mcap", "new"}
    assert target.is_dir() and (target / "precious_0.mcap").is_file()


def test_current_bag_alone_over_the_limit_stays(tmp_path):
    current = make_bag(tmp_path, "current", 5000, 1)
    make_bag(tmp_path, "older", 10, 50)
    res = apply_retention(tmp_path, RetentionPolicy(max_bytes=100), keep=current)
    assert [b.path.name for b in res.removed] == ["older"]
    assert names(tmp_path) == {"current"}


def test_unlimited_and_missing_directory_delete_nothing(tmp_path):
    for i in range(3):
        make_bag(tmp_path, f"b{i}", 10, i)
    assert apply_retention(tmp_path, RetentionPolicy()).removed == []
    assert len(names(tmp_path)) == 3
    assert apply_retention(tmp_path / "absent", RetentionPolicy(max_bags=1)).removed == []


def test_negative_limits_are_refused():
    with pytest.raises(ValueError, match="0 = unlimited"):
        RetentionPolicy(max_bags=-1)
    with pytest.raises(ValueError, match="0 = unlimited"):
        RetentionPolicy(max_bytes=-5)
