"""Column access to MDF4 and CSV files, one interface for both (pure; asammdf imported lazily).

An MDF4 channel comes with its group's master channel (name, unit, sync type: time,
angle, index). A CSV file is one table: a header row of ``NAME [unit]`` cells (the unit
part optional), then numbers; its master is whatever column the channel map names.
"""

from __future__ import annotations

import csv
import gc
import math
import re
import shutil
import tempfile
import weakref
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np

from .errors import ExchangeError


class Sync(Enum):
    """MDF4 sync type of a master channel (what its values count)."""

    NONE = 0
    TIME = 1
    ANGLE = 2
    DISTANCE = 3
    INDEX = 4


@dataclass
class Column:
    """One channel's samples (float64), its unit as the file states it, and its master."""

    name: str
    unit: str
    values: np.ndarray
    path: str
    master_name: str = ""
    master_unit: str = ""
    master_values: np.ndarray | None = None
    master_sync: Sync = Sync.NONE
    group: object = None       # channels of one group (same master) share this key


class Table:
    """Interface: find(name) -> Column; names() -> every channel name."""

    path: str

    def find(self, name: str) -> Column:  # pragma: no cover - interface
        raise NotImplementedError

    def has(self, name: str) -> bool:  # pragma: no cover - interface
        raise NotImplementedError

    def names(self) -> list[str]:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:
        """Release the file (a CSV table holds nothing open)."""

    def find_in_group(self, name: str, group: object) -> Column:
        """A channel of the same group as another (CSV: the one table)."""
        return self.find(name)

    def missing(self, name: str) -> ExchangeError:
        have = self.names()
        hint = ", ".join(have[:8]) + (" ..." if len(have) > 8 else "")
        return ExchangeError(self.path, f"channel not in the file (it has {len(have)}: {hint})", name)


def _numeric(path: str, name: str, values) -> np.ndarray:
    try:
        arr = np.array(values, dtype=np.float64)  # a copy: asammdf may hand out views of its file's memory map
    except (TypeError, ValueError):
        raise ExchangeError(path, "samples are not numbers", name)
    if arr.ndim != 1:
        raise ExchangeError(path, f"samples are not one value per record (shape {arr.shape})", name)
    return arr


def _close_mdf(mdf, tmp_dir: str) -> None:
    """Close an asammdf file (it deletes its temporary files), then remove its temporary folder."""
    try:
        mdf.close()
    except Exception:  # a close that fails must not hide the data already read
        pass
    shutil.rmtree(tmp_dir, ignore_errors=True)


class MdfTable(Table):
    """An MDF (3 or 4) file read with asammdf."""

    def __init__(self, path: str | Path):
        self.path = str(path)
        try:
            from asammdf import MDF
        except ImportError as exc:  # pragma: no cover - pinned in requirements/python.txt
            raise ExchangeError(self.path, f"asammdf is not installed ({exc})")
        if not Path(path).is_file():
            raise ExchangeError(self.path, "file not found")
        # asammdf copies an unfinalised MDF4 (a recording that was cut off) whole into its temporary
        # folder to finalise it, and leaves the copy behind when the file then fails to read: a
        # folder of our own, removed by close() (and on failure), keeps that off /tmp
        self._tmp_dir = tempfile.mkdtemp(prefix="rgf_mdf_")
        failed = ""
        try:
            self.mdf = MDF(str(path), temporary_folder=self._tmp_dir)
        except Exception as exc:  # asammdf raises many kinds for a broken file
            failed = f"not a readable MDF file ({type(exc).__name__}: {exc})"
        if failed:
            gc.collect()  # the half-read file (held by the traceback until here) closes its temporary files
            shutil.rmtree(self._tmp_dir, ignore_errors=True)
            raise ExchangeError(self.path, failed)
        # a table nobody closed: its file and folder go with it
        self._finalizer = weakref.finalize(self, _close_mdf, self.mdf, self._tmp_dir)

    def close(self) -> None:
        """Close the file and remove the temporary folder (the columns read stay valid)."""
        self._finalizer()

    def names(self) -> list[str]:
        return sorted(n for n in self.mdf.channels_db)

    def has(self, name: str) -> bool:
        return name in self.mdf.channels_db

    def _locate(self, name: str, group: object = None) -> tuple[int, int]:
        if name not in self.mdf.channels_db:
            raise self.missing(name)
        places = list(self.mdf.channels_db[name])
        if group is not None:
            places = [gi for gi in places if gi[0] == group] or places
        return places[0]

    def find(self, name: str) -> Column:
        return self.find_in_group(name, None)

    def find_in_group(self, name: str, group: object) -> Column:
        g, i = self._locate(name, group)
        try:
            sig = self.mdf.get(name, group=g, index=i)
        except Exception as exc:
            raise ExchangeError(self.path, f"cannot read ({type(exc).__name__}: {exc})", name)
        col = Column(name=name, unit=str(sig.unit or ""), values=_numeric(self.path, name, sig.samples),
                     path=self.path, master_values=np.array(sig.timestamps, dtype=np.float64), group=g)
        m_idx = self.mdf.masters_db.get(g)
        if m_idx is not None:
            ch = self.mdf.groups[g].channels[m_idx]
            col.master_name = str(ch.name)
            col.master_unit = str(getattr(ch, "unit", "") or "")
            col.master_sync = Sync(int(getattr(ch, "sync_type", 0) or 0))
        return col


_HEADER = re.compile(r"^\s*(?P<name>.*?)\s*(\[(?P<unit>[^\]]*)\])?\s*$")


class CsvTable(Table):
    """A CSV file: header ``NAME [unit]`` cells, then one row per record, numbers only."""

    def __init__(self, path: str | Path):
        self.path = str(path)
        p = Path(path)
        if not p.is_file():
            raise ExchangeError(self.path, "file not found")
        try:
            with open(p, newline="") as fh:
                rows = list(csv.reader(fh))
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise ExchangeError(self.path, f"not a readable CSV file ({type(exc).__name__}: {exc})")
        if len(rows) < 2:
            raise ExchangeError(self.path, "CSV needs a header row and at least one data row")
        self.cols: dict[str, tuple[str, int]] = {}
        for j, cell in enumerate(rows[0]):
            m = _HEADER.match(cell)
            name = m.group("name") if m else cell
            if name in self.cols:
                raise ExchangeError(self.path, "column appears twice in the header", name)
            self.cols[name] = ((m.group("unit") or "") if m else "", j)
        width = len(rows[0])
        data = np.full((len(rows) - 1, width), math.nan)
        for r, row in enumerate(rows[1:], start=2):
            if len(row) != width:
                raise ExchangeError(self.path, f"line {r} has {len(row)} cells, the header {width}")
            for j, cell in enumerate(row):
                try:
                    data[r - 2, j] = float(cell) if cell.strip() else math.nan
                except ValueError:
                    name = rows[0][j]
                    raise ExchangeError(self.path, f"line {r}: {cell!r} is not a number", name)
        self.data = data

    def names(self) -> list[str]:
        return list(self.cols)

    def has(self, name: str) -> bool:
        return name in self.cols

    def find(self, name: str) -> Column:
        if name not in self.cols:
            raise self.missing(name)
        unit, j = self.cols[name]
        return Column(name=name, unit=unit, values=self.data[:, j].copy(), path=self.path, group=self.path)


def open_table(path: str | Path) -> Table:
    """MdfTable for .mf4/.mdf/.dat, CsvTable for .csv (by suffix)."""
    suffix = Path(path).suffix.lower()
    if suffix in (".mf4", ".mdf", ".dat", ".mf3"):
        return MdfTable(path)
    if suffix == ".csv":
        return CsvTable(path)
    raise ExchangeError(path, f"unknown file type {suffix!r} (use .mf4 / .mdf or .csv)")


def find_any(tables: list[Table], name: str) -> tuple[Table, Column]:
    """The first table that has the channel, and the channel; error naming every file otherwise."""
    for t in tables:
        if t.has(name):
            return t, t.find(name)
    if len(tables) == 1:
        raise tables[0].missing(name)
    raise ExchangeError(", ".join(t.path for t in tables), "channel in none of the files", name)
