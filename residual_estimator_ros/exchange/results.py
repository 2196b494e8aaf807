"""Results out: the per-cycle table of cycle averages, real-time RGF and estimates, as MDF4 or CSV.

One row per engine cycle (the master channel ``cycle``). An estimate belongs to a window
of cycles: its values fill every cycle of that window (``EST_FIRST_CYCLE_k`` and
``EST_LAST_CYCLE_k`` say which), NaN elsewhere; a failed window has NaN values,
``EST_CONVERGED_k`` 0 and its reason in ``EST_STATUS_k``. ``k`` is the cylinder,
0 the engine mean. Units are SI (RGF as a fraction, unit "1"), each channel with a
comment. Files are written to a temporary name in the target directory and renamed at
the end, so a failed export leaves nothing half-written.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..ingest.records import Averages
from .errors import ExchangeError


@dataclass
class RealtimeRow:
    """One RealTimeRgf message."""

    cycle: int
    rgf: float
    in_range: bool
    valid: bool


@dataclass
class EstimateRow:
    """One ResidualEstimate message (the fields the export carries)."""

    first_cycle: int
    last_cycle: int
    cylinder: int
    rgf: float
    rgf_sigma: float
    rgf_burned: float
    rgf_no_fuel: float
    temperature_ivc_k: float
    pegging_offset_pa: float
    converged: bool
    status: str


@dataclass
class OutChannel:
    """One output channel: name, unit, comment, one value per cycle (float or bytes)."""

    name: str
    unit: str
    comment: str
    values: np.ndarray


@dataclass
class ResultTable:
    cycles: np.ndarray
    channels: list[OutChannel] = field(default_factory=list)

    def channel(self, name: str) -> OutChannel:
        return next(c for c in self.channels if c.name == name)


# Averages field -> (channel name, unit, comment)
AVERAGE_CHANNELS: dict[str, tuple[str, str, str]] = {
    "engine_speed_rpm": ("SPEED", "rpm", "mean engine speed of the cycle"),
    "intake_manifold_pressure_pa": ("MAP", "Pa", "mean intake manifold absolute pressure"),
    "exhaust_manifold_pressure_pa": ("PEXH", "Pa", "mean exhaust manifold absolute pressure"),
    "intake_air_temperature_k": ("T_INT", "K", "intake air temperature"),
    "exhaust_temperature_k": ("T_EXH", "K", "exhaust thermocouple reading"),
    "air_mass_flow_kg_s": ("AIRFLOW", "kg/s", "engine fresh-air mass flow"),
    "fuel_mass_flow_kg_s": ("FUELFLOW", "kg/s", "engine fuel mass flow"),
    "egr_fraction": ("EGR", "1", "external EGR mass fraction of the intake charge"),
    "intake_cam_phase_deg": ("CAM_INT", "deg", "intake cam advance from park, crank deg"),
    "exhaust_cam_phase_deg": ("CAM_EXH", "deg", "exhaust cam retard from park, crank deg"),
    "nmep_pa": ("NMEP", "Pa", "net mean effective pressure"),
}


def _est_channels(k: int) -> list[tuple[str, str, str, str]]:
    """(EstimateRow field or derived key, channel name, unit, comment) of cylinder k's estimate."""
    who = "engine mean" if k == 0 else f"cylinder {k}"
    return [
        ("rgf", f"RGF_EST_{k}", "1",
         f"estimated residual gas fraction M_resid/M_trap at IVC, {who}; NaN unless converged"),
        ("rgf_sigma", f"RGF_EST_SIGMA_{k}", "1", f"1-sigma uncertainty of RGF_EST_{k} from the input uncertainties"),
        ("lo", f"RGF_EST_LO_{k}", "1", f"RGF_EST_{k} - RGF_EST_SIGMA_{k}"),
        ("hi", f"RGF_EST_HI_{k}", "1", f"RGF_EST_{k} + RGF_EST_SIGMA_{k}"),
        ("rgf_burned", f"RGF_BURNED_{k}", "1",
         f"burned gas at IVC less EGR / M_trap (as CO2 sampling counts it), {who}"),
        ("rgf_no_fuel", f"RGF_NO_FUEL_{k}", "1", f"RGF with M_trap = M_air + M_resid, {who}"),
        ("temperature_ivc_k", f"T_IVC_EST_{k}", "K", f"in-cylinder temperature at IVC of the fitted simulation, {who}"),
        ("pegging_offset_pa", f"PEG_OFFSET_{k}", "Pa", f"offset added to the relative pressure trace, {who}"),
        ("converged", f"EST_CONVERGED_{k}", "1", f"1 when the estimate of {who} met every target, else 0"),
        ("first_cycle", f"EST_FIRST_CYCLE_{k}", "1", f"first cycle of the window the estimate of {who} belongs to"),
        ("last_cycle", f"EST_LAST_CYCLE_{k}", "1", "last cycle of that window"),
    ]


def build_table(averages: list[Averages], realtime: list[RealtimeRow], estimates: list[EstimateRow]) -> ResultTable:
    """The per-cycle table; cycles are every cycle any input names, in order."""
    cyc = set(a.cycle for a in averages) | set(r.cycle for r in realtime)
    for e in estimates:
        cyc.update(range(e.first_cycle, e.last_cycle + 1))
    if not cyc:
        raise ValueError("nothing to export: no averages, real-time RGF or estimates")
    cycles = np.array(sorted(cyc), dtype=np.int64)
    row = {int(c): i for i, c in enumerate(cycles)}
    n = cycles.size
    t = ResultTable(cycles)
    by_av = {a.cycle: a for a in averages}
    for f, (name, unit, comment) in AVERAGE_CHANNELS.items():
        v = np.full(n, math.nan)
        for c, a in by_av.items():
            v[row[c]] = getattr(a, f)
        t.channels.append(OutChannel(name, unit, comment, v))
    rgf, inr, val = np.full(n, math.nan), np.zeros(n), np.zeros(n)
    for r in realtime:
        i = row[r.cycle]
        rgf[i], inr[i], val[i] = r.rgf, float(r.in_range), float(r.valid)
    t.channels += [OutChannel("RGF_RT", "1",
                              "real-time model RGF of the cycle (tables + regression); NaN when invalid", rgf),
                   OutChannel("RGF_RT_IN_RANGE", "1", "1 when no real-time model input was clamped", inr),
                   OutChannel("RGF_RT_VALID", "1", "1 when the real-time model inputs were valid", val)]
    for k in sorted({e.cylinder for e in estimates}):
        cols = {key: np.full(n, math.nan) for key, *_ in _est_channels(k)}
        cols["converged"][:] = 0.0
        status = np.array([b""] * n, dtype=object)
        for e in sorted((e for e in estimates if e.cylinder == k), key=lambda e: e.last_cycle):
            vals = {"rgf": e.rgf, "rgf_sigma": e.rgf_sigma, "lo": e.rgf - e.rgf_sigma, "hi": e.rgf + e.rgf_sigma,
                    "rgf_burned": e.rgf_burned, "rgf_no_fuel": e.rgf_no_fuel, "temperature_ivc_k": e.temperature_ivc_k,
                    "pegging_offset_pa": e.pegging_offset_pa, "converged": float(e.converged),
                    "first_cycle": float(e.first_cycle), "last_cycle": float(e.last_cycle)}
            for c in range(e.first_cycle, e.last_cycle + 1):
                for key, v in vals.items():
                    cols[key][row[c]] = v
                status[row[c]] = e.status.encode("utf-8", "replace")
        for key, name, unit, comment in _est_channels(k):
            t.channels.append(OutChannel(name, unit, comment, cols[key]))
        width = max(1, max(len(s) for s in status))
        t.channels.append(OutChannel(f"EST_STATUS_{k}", "", "'ok' or why the estimate failed (empty: no window)",
                                     np.array(list(status), dtype=f"S{width}")))
    return t


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")


def _commit(tmp: Path, path: Path) -> None:
    os.replace(tmp, path)


def write_mdf4(table: ResultTable, path: str | Path, comment: str = "") -> Path:
    """Write the table as one MDF4 channel group on the cycle master; temp name, renamed at the end."""
    from asammdf import MDF, Signal

    path = Path(path)
    tmp = _tmp_name(path)
    try:
        mdf = MDF(version="4.10")
        master = table.cycles.astype(np.float64)
        sigs = [Signal(samples=np.asarray(c.values), timestamps=master, name=c.name, unit=c.unit, comment=c.comment,
                       encoding="utf-8" if np.asarray(c.values).dtype.kind == "S" else None)
                for c in table.channels]
        mdf.append(sigs, comment=comment or "rgf results per engine cycle (master: cycle number)",
                   common_timebase=True)
        _name_cycle_master(mdf)
        out = Path(mdf.save(tmp, overwrite=True))
        mdf.close()
        _commit(out, path)
    except ExchangeError:
        tmp.unlink(missing_ok=True)
        raise
    except Exception as exc:
        tmp.unlink(missing_ok=True)
        raise ExchangeError(path, f"MDF4 export failed ({type(exc).__name__}: {exc}); nothing written")
    return path


def _name_cycle_master(mdf) -> None:
    """Call the group's master 'cycle', unit '1', sync type index (it counts cycles, not seconds)."""
    for g, idx in mdf.masters_db.items():
        ch = mdf.groups[g].channels[idx]
        ch.name = "cycle"
        ch.unit = "1"
        ch.comment = "engine cycle number (increments at gas-exchange TDC)"
        ch.sync_type = 4


def write_csv(table: ResultTable, path: str | Path) -> Path:
    """Write the table as CSV (header ``NAME [unit]``); temp name, renamed at the end."""
    path = Path(path)
    tmp = _tmp_name(path)
    try:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["cycle [1]"] + [f"{c.name} [{c.unit}]" for c in table.channels])
            for i, cyc in enumerate(table.cycles):
                row: list[str] = [str(int(cyc))]
                for c in table.channels:
                    v = c.values[i]
                    row.append(v.decode("utf-8", "replace") if isinstance(v, bytes) else repr(float(v)))
                w.writerow(row)
        _commit(tmp, path)
    except Exception as exc:
        tmp.unlink(missing_ok=True)
        raise ExchangeError(path, f"CSV export failed ({type(exc).__name__}: {exc}); nothing written")
    return path
