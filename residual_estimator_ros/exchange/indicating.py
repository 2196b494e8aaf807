"""Indicating data in: an MDF4 or CSV file -> the project's PressureCycle and Averages records.

The file's crank-angle-resolved cylinder pressure (angle domain, one cumulative crank
angle per sample) and cycle-averaged channels (cycle domain, one row per cycle) are
found through a channel map, converted to SI at the edge and to the project's crank
convention: degrees after the cylinder's firing TDC, each cycle running from
gas-exchange TDC (-360) to the next (+360) at the map's step. Every step refuses what
it cannot confirm, with an ExchangeError naming the file and the channel: a missing
channel, a unit other than the map's, a master that is not crank angle, a step or
cycle start other than the map's, a trace whose pressure peak is not near firing TDC
(a basis slip), values that fail the ingest checks (unit slips the file did not state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..ingest.checks import IngestConfig, check_averages, check_pressure
from ..ingest.records import Averages, PressureCycle
from .channel_map import AngleZero, ChannelMap, ChannelSpec
from .errors import ExchangeError
from .tables import Column, Sync, Table, find_any, open_table
from .units import Kind, lookup, same_unit

CYCLE_DEG = 720.0
# Where the pressure peak of a fired or motored cycle may sit, deg after firing TDC; a
# basis slip of 360 deg (gas-exchange vs firing TDC) or a wrong cylinder offset moves it out.
PEAK_WINDOW_DEG = (-40.0, 60.0)


@dataclass
class IndicatingRecord:
    """What a file held, in the project's units and crank convention."""

    source: str
    n_cylinders: int
    theta_start_deg: float
    theta_step_deg: float
    pegged: bool
    pressure: list[PressureCycle]       # sorted by (cycle, cylinder), complete cycles only
    averages: list[Averages]            # one per cycle, same cycles
    dropped: list[str] = field(default_factory=list)   # partial cycles at the ends, with the reason

    @property
    def cycles(self) -> list[int]:
        return [a.cycle for a in self.averages]


def _convert(col: Column, spec: ChannelSpec) -> np.ndarray:
    """Samples in SI; refuses a unit other than the map's (when the file states one)."""
    if col.unit and not same_unit(col.unit, spec.unit):
        raise ExchangeError(col.path, f"unit slip: the file says {col.unit!r}, the channel map says "
                                      f"{spec.unit!r}", col.name)
    u = lookup(spec.unit, spec.kind)
    assert u is not None  # checked when the map was parsed
    return col.values * u.scale + u.offset


def _angle_master(table: Table, col: Column, cmap: ChannelMap) -> np.ndarray:
    """The cumulative crank angle of each pressure sample, deg, after checking it is one."""
    if cmap.angle_master:
        m = table.find_in_group(cmap.angle_master, col.group)
        values, unit, sync, name = m.values, m.unit, Sync.ANGLE, m.name
    else:
        if col.master_values is None or not col.master_name:
            raise ExchangeError(col.path, "no master channel: set angle_domain.master in the channel map",
                                col.name)
        values, unit, sync, name = col.master_values, col.master_unit, col.master_sync, col.master_name
    if sync not in (Sync.ANGLE, Sync.NONE):
        raise ExchangeError(col.path, f"crank basis not confirmed: its master {name!r} is a {sync.name.lower()} "
                                      f"master, not crank angle", col.name)
    if unit and not same_unit(unit, cmap.angle_master_unit):
        raise ExchangeError(col.path, f"crank basis slip: master {name!r} is in {unit!r}, the channel map "
                                      f"says {cmap.angle_master_unit!r}", col.name)
    if values.size != col.values.size:
        raise ExchangeError(col.path, f"master {name!r} has {values.size} samples, the channel "
                                      f"{col.values.size}", col.name)
    u = lookup(cmap.angle_master_unit, Kind.ANGLE)
    return values * u.scale


def _cut_cycles(path: str, name: str, theta_file: np.ndarray, p_pa: np.ndarray, cmap: ChannelMap,
                cyl: int) -> dict[int, np.ndarray]:
    """File cycle index j -> one project cycle (-360..360 deg after firing TDC) of this cylinder.

    Project cycle k is numbered by the file cycle that contains its firing TDC."""
    step = cmap.step_deg
    n = int(round(CYCLE_DEG / step))
    if theta_file.size < 2:
        raise ExchangeError(path, "fewer than two samples", name)
    d = np.diff(theta_file)
    if np.any(~np.isfinite(d)) or np.max(np.abs(d - step)) > 1e-6 * max(step, 1.0) + 1e-9:
        bad = float(np.median(d)) if np.all(np.isfinite(d)) else math.nan
        raise ExchangeError(path, f"crank basis slip: samples are {bad:g} deg apart (median), the channel map "
                                  f"says step_deg {step:g}; or the angle is not cumulative", name)
    shift = (360.0 if cmap.zero is AngleZero.GAS_EXCHANGE_TDC else 0.0) + cmap.tdc_offset_deg.get(cyl, 0.0)
    theta = theta_file - shift                        # deg after this cylinder's firing TDC
    s = (theta + 360.0) / step
    g = np.round(s).astype(np.int64)
    if np.max(np.abs(s - g)) > 1e-4:
        raise ExchangeError(path, f"crank basis slip: the angle grid (first sample {theta_file[0]:g} deg) is not "
                                  f"on the {step:g} deg grid of the stated basis", name)
    # the file's own cycle boundaries must be where the map says
    js = (theta_file[0] - cmap.cycle_start_deg) / step
    if abs(js - round(js)) > 1e-4:
        raise ExchangeError(path, f"crank basis slip: first sample at {theta_file[0]:g} deg is not on the grid "
                                  f"of cycles starting at {cmap.cycle_start_deg:g} deg", name)
    k = g // n
    pos = g % n
    out: dict[int, np.ndarray] = {}
    for kk in np.unique(k):
        sel = k == kk
        if sel.sum() != n:
            continue  # partial cycle at an end
        tr = np.empty(n)
        tr[pos[sel]] = p_pa[sel]
        theta_f = CYCLE_DEG * float(kk) + shift      # file angle of this cycle's firing TDC
        j = int(math.floor((theta_f - cmap.cycle_start_deg) / CYCLE_DEG + 1e-9))
        out[j] = tr
    return out


def _check_peaks(path: str, name: str, traces: list[np.ndarray], step: float) -> None:
    """Median pressure-peak angle must be near firing TDC, else the crank basis is wrong."""
    theta = -360.0 + step * np.arange(traces[0].size)
    peaks = [float(theta[int(np.argmax(t))]) for t in traces]
    med = float(np.median(peaks))
    lo, hi = PEAK_WINDOW_DEG
    if not (lo <= med <= hi):
        raise ExchangeError(path, f"crank basis not confirmed: the pressure peak sits at {med:+.1f} deg after "
                                  f"firing TDC (median over {len(peaks)} cycles; expected {lo:g}..{hi:g}): "
                                  f"check angle_domain.zero / cycle_start_deg / tdc_offset_deg", name)


def _cycle_numbers(tables: list[Table], cmap: ChannelMap, first: Column) -> np.ndarray:
    if cmap.cycle_channel:
        t, c = find_any(tables, cmap.cycle_channel)
        vals = c.values
        where = c
    else:
        if first.master_values is None or not first.master_name:
            raise ExchangeError(first.path, "no master channel for the cycle number: set cycle_domain.cycle",
                                first.name)
        if first.master_sync not in (Sync.INDEX, Sync.NONE):
            raise ExchangeError(first.path, f"its master {first.master_name!r} is a {first.master_sync.name.lower()} "
                                            f"master, not the cycle number: set cycle_domain.cycle", first.name)
        vals, where = first.master_values, first
    if not np.all(np.isfinite(vals)) or np.any(np.abs(vals - np.round(vals)) > 1e-9) or np.any(np.diff(vals) <= 0):
        raise ExchangeError(where.path, "cycle numbers must be increasing integers", cmap.cycle_channel or
                            where.master_name)
    return np.round(vals).astype(np.int64)


def _averages(tables: list[Table], cmap: ChannelMap) -> tuple[np.ndarray, dict[str, np.ndarray], str]:
    """Cycle numbers and the SI values of every mapped Averages field."""
    cols = {f: find_any(tables, s.name)[1] for f, s in cmap.averages.items()}
    first = cols[next(iter(cols))]
    cycles = _cycle_numbers(tables, cmap, first)
    vals: dict[str, np.ndarray] = {}
    for f, col in cols.items():
        if col.values.size != cycles.size:
            raise ExchangeError(col.path, f"{col.values.size} values, but {cycles.size} cycles", col.name)
        vals[f] = _convert(col, cmap.averages[f])
    return cycles, vals, first.path


def _raise_check(path: str, what: str, reason: str, detail: str, cmap: ChannelMap, channel: str = "") -> None:
    if not channel:
        hits = [s.name for f, s in cmap.averages.items() if f in detail]
        channel = hits[0] if hits else ""
    raise ExchangeError(path, f"{what}: {reason}: {detail}", channel)


def read_indicating(paths: list[str | Path], cmap: ChannelMap) -> IndicatingRecord:
    """Read one MDF4 file (both domains) or CSV files (angle and cycle domain) through a channel map."""
    if not paths:
        raise ExchangeError("<no file>", "no input file given")
    tables: list[Table] = []
    try:
        for p in paths:
            tables.append(open_table(p))
        return _read_tables(tables, paths, cmap)
    finally:
        for t in tables:
            t.close()


def _read_tables(tables: list[Table], paths: list[str | Path], cmap: ChannelMap) -> IndicatingRecord:
    """read_indicating on open tables (it closes them)."""
    cycles, av_si, av_path = _averages(tables, cmap)
    traces: dict[int, dict[int, np.ndarray]] = {}
    dropped: list[str] = []
    sensor: dict[int, str] = {}
    for cyl, spec in sorted(cmap.pressure.items()):
        table, col = find_any(tables, spec.name)
        theta = _angle_master(table, col, cmap)
        p = _convert(col, spec)
        cut = _cut_cycles(col.path, col.name, theta, p, cmap, cyl)
        if not cut:
            raise ExchangeError(col.path, "holds no complete cycle", col.name)
        j0 = int(math.floor((theta[0] - cmap.cycle_start_deg) / CYCLE_DEG + 1e-9))
        j1 = int(math.floor((theta[-1] - cmap.cycle_start_deg) / CYCLE_DEG + 1e-9))
        if j1 - j0 + 1 != cycles.size:
            raise ExchangeError(col.path, f"the angle domain spans {j1 - j0 + 1} cycles of the stated basis "
                                          f"(cycles from {cmap.cycle_start_deg:g} deg, first sample at "
                                          f"{theta[0]:g} deg), the cycle domain ({av_path}) {cycles.size}: check "
                                          f"angle_domain.cycle_start_deg", col.name)
        _check_peaks(col.path, col.name, list(cut.values()), cmap.step_deg)
        traces[cyl] = {int(cycles[j - j0]): tr for j, tr in cut.items() if 0 <= j - j0 < cycles.size}
        sensor[cyl] = spec.name
    common = sorted(set.intersection(*(set(t) for t in traces.values())))
    for c in sorted(set(cycles.tolist()) - set(common)):
        dropped.append(f"cycle {c}: incomplete crank-angle trace at an end of the file")
    cfg = IngestConfig(n_cylinders=cmap.n_cylinders, theta_step_deg=cmap.step_deg, theta_start_deg=-360.0)
    row = {int(c): i for i, c in enumerate(cycles)}
    t_ns = 0
    pressure: list[PressureCycle] = []
    averages: list[Averages] = []
    for c in common:
        i = row[c]
        vals = {f: float(av_si[f][i]) if f in av_si else math.nan for f in Averages.value_fields()}
        if "egr_fraction" not in av_si:
            vals["egr_fraction"] = 0.0  # not mapped: no external EGR
        rpm = vals["engine_speed_rpm"]
        dt_ns = int(round(120.0 / rpm * 1e9)) if math.isfinite(rpm) and rpm > 0 else 0
        a = Averages(cycle=c, stamp_ns=t_ns + dt_ns, **vals)
        res = check_averages(a, cfg)
        if not res.ok:
            _raise_check(av_path, f"cycle {c}", res.reason, res.detail, cmap)
        averages.append(a)
        for cyl in sorted(traces):
            pc = PressureCycle(cycle=c, cylinder=cyl, engine_speed_rpm=rpm, theta_start_deg=-360.0,
                               theta_step_deg=cmap.step_deg, pressure_pa=traces[cyl][c], pegged=cmap.absolute,
                               sensor_id=sensor[cyl], stamp_ns=t_ns)
            res = check_pressure(pc, cfg)
            if not res.ok:
                _raise_check(str(paths[0]), f"cycle {c}", res.reason, res.detail, cmap, sensor[cyl])
            pressure.append(pc)
        t_ns += dt_ns
    if not averages:
        raise ExchangeError(", ".join(str(p) for p in paths), "no cycle is complete in every cylinder")
    return IndicatingRecord(source=", ".join(str(Path(p)) for p in paths), n_cylinders=cmap.n_cylinders,
                            theta_start_deg=-360.0, theta_step_deg=cmap.step_deg, pegged=cmap.absolute,
                            pressure=pressure, averages=averages, dropped=dropped)
