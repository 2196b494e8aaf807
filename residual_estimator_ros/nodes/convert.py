"""Message conversion: ``to_msg`` / ``from_msg`` for every message of the interface package.

Each message type has one field table that pairs a message field with an attribute of the
pure record it carries (``ingest/records.py``, ``window/builder.py``, ``estimate/estimator.py``,
``rtmodel/model.py``), with its unit. Both directions walk the same table, so they stay
symmetric; adding a message field is one table entry (and the record attribute it maps to).
A test walks ``get_fields_and_field_types()`` of every message and fails on a field no table
maps. A float field of a message that no table maps is published as NaN ("not measured" /
"not good"), never as the 0.0 of a fresh message.

Adding a field: add it to the .msg file and to the record (with a default that means "not
known": NaN for floats), then one line in the table below, e.g. ``f64("fit_residual_pa", "Pa")``,
``uint("sequence")``, ``text("publisher_id")`` or ``stamp_field("input_stamp", "input_stamp_ns")``
for a builtin_interfaces/Time.

The message classes and the record classes are imported lazily, on first use: a node that
only converts pressure and averages does not load the estimator (numba) to import this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

MSG_PKG = "residual_estimator_msgs"


def _same(v: Any) -> Any:
    return v


def _f64_array(v: Any) -> np.ndarray:
    return np.asarray(v, dtype=np.float64)


@dataclass(frozen=True)
class Field:
    """One message field <-> one record attribute, with the conversion each way."""

    msg: str                                   # message field name
    attr: str                                  # record attribute name
    unit: str                                  # SI unit, "1" (dimensionless), "bool" or "text"
    put: Callable[[Any], Any] = float          # record value -> message value
    get: Callable[[Any], Any] = float          # message value -> record value
    gated: bool = False                        # only when the record's gate attribute is true

    def to_msg(self, obj: Any, msg: Any, frame_id: str) -> None:
        setattr(msg, self.msg, self.put(getattr(obj, self.attr)))

    def from_msg(self, msg: Any) -> dict[str, Any]:
        return {self.attr: self.get(getattr(msg, self.msg))}

    @property
    def msg_fields(self) -> tuple[str, ...]:
        return (self.msg,)

    @property
    def attrs(self) -> tuple[str, ...]:
        return (self.attr,)


@dataclass(frozen=True)
class Group:
    """Several message fields <-> several record attributes that only convert together
    (a flattened cylinder-major trace array and its shape; a nested message)."""

    msg_fields: tuple[str, ...]
    attrs: tuple[str, ...]
    unit: str
    put: Callable[[Any, Any, str], None]       # (record, message, frame_id) -> fills the message
    get: Callable[[Any], dict[str, Any]]       # message -> {attribute: value}
    gated: bool = False

    def to_msg(self, obj: Any, msg: Any, frame_id: str) -> None:
        self.put(obj, msg, frame_id)

    def from_msg(self, msg: Any) -> dict[str, Any]:
        return self.get(msg)


def f64(name: str, unit: str, attr: str = "", gated: bool = False) -> Field:
    return Field(name, attr or name, unit, gated=gated)


def uint(name: str, attr: str = "", gated: bool = False) -> Field:
    return Field(name, attr or name, "1", put=int, get=int, gated=gated)


def flag(name: str, attr: str = "", gated: bool = False) -> Field:
    return Field(name, attr or name, "bool", put=bool, get=bool, gated=gated)


def text(name: str, attr: str = "") -> Field:
    return Field(name, attr or name, "text", put=str, get=str)


def _time_from_ns(t_ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def _ns_from_time(t) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def stamp_field(name: str, attr: str, gated: bool = False) -> Field:
    """A builtin_interfaces/Time message field <-> an integer-ns record attribute."""
    return Field(name, attr, "ns", put=_time_from_ns, get=_ns_from_time, gated=gated)


_RECORD_CLASSES: dict[str, type] = {}
_MSG_CLASSES: dict[str, type] = {}


@dataclass(frozen=True)
class Table:
    """The field table of one message type and the record class it converts to and from."""

    msg_type: str                     # "Name" of residual_estimator_msgs/msg/Name
    record: str                       # "module:Class" of the record, relative to residual_estimator_ros
    fields: tuple[Field | Group, ...]
    stamp: str = ""                   # record attribute of header.stamp: "..._ns" int ns or "..._s" float s
    frame: str = ""                   # record attribute of header.frame_id ("" = given to to_msg only)
    gate: str = ""                    # bool record attribute: gated fields convert only when it is true

    def msg_class(self):
        if self.msg_type not in _MSG_CLASSES:
            import importlib

            _MSG_CLASSES[self.msg_type] = getattr(importlib.import_module(f"{MSG_PKG}.msg"), self.msg_type)
        return _MSG_CLASSES[self.msg_type]

    def record_class(self) -> type:
        if self.record not in _RECORD_CLASSES:
            import importlib

            mod, _, name = self.record.partition(":")
            _RECORD_CLASSES[self.record] = getattr(importlib.import_module(f"residual_estimator_ros.{mod}"), name)
        return _RECORD_CLASSES[self.record]

    @property
    def record_name(self) -> str:
        return self.record.partition(":")[2]

    def mapped(self) -> set[str]:
        """Message fields this table maps (the header included when it has a stamp or frame)."""
        out = {m for f in self.fields for m in f.msg_fields}
        return out | {"header"}

    def float_attrs(self) -> list[str]:
        """Record attributes of the table's float64 scalar fields."""
        return [f.attr for f in self.fields if isinstance(f, Field) and f.put is float]


# -- the tables ----------------------------------------------------------------------------
PRESSURE = Table("CylinderPressureCycle", "ingest.records:PressureCycle", (
    uint("cycle"),
    uint("cylinder"),
    f64("engine_speed_rpm", "rev/min"),
    f64("theta_start_deg", "deg"),
    f64("theta_step_deg", "deg"),
    Field("pressure_pa", "pressure_pa", "Pa", put=_f64_array, get=_f64_array),
    flag("pegged"),
    text("sensor_id"),
), stamp="stamp_ns")

AVERAGES = Table("CycleAverages", "ingest.records:Averages", (
    uint("cycle"),
    f64("engine_speed_rpm", "rev/min"),
    f64("intake_manifold_pressure_pa", "Pa"),
    f64("exhaust_manifold_pressure_pa", "Pa"),
    f64("intake_air_temperature_k", "K"),
    f64("exhaust_temperature_k", "K"),
    f64("air_mass_flow_kg_s", "kg/s"),
    f64("fuel_mass_flow_kg_s", "kg/s"),
    f64("egr_fraction", "1"),
    f64("intake_cam_phase_deg", "deg"),
    f64("exhaust_cam_phase_deg", "deg"),
    f64("nmep_pa", "Pa"),
), stamp="stamp_ns")


def _put_traces(w: Any, m: Any, frame_id: str) -> None:
    cyls = w.cylinders
    m.cylinders = cyls
    m.samples_per_trace = int(w.pressure_pa[cyls[0]].size)
    m.pressure_pa = np.concatenate([w.pressure_pa[c] for c in cyls])
    m.pressure_cov = [float(w.pressure_cov[c]) for c in cyls]


def _get_traces(m: Any) -> dict[str, Any]:
    n = int(m.samples_per_trace)
    p = np.asarray(m.pressure_pa, dtype=np.float64)
    cyls = [int(c) for c in m.cylinders]
    if n <= 0 or p.size != n * len(cyls):
        return {"ok": False, "status": f"malformed_window: {p.size} samples for {len(cyls)} cylinders x {n}"}
    return {"pressure_pa": {c: p[i * n:(i + 1) * n] for i, c in enumerate(cyls)},
            "pressure_cov": {c: float(v) for c, v in zip(cyls, m.pressure_cov)}}


def _put_window_averages(w: Any, m: Any, frame_id: str) -> None:
    to_msg(w.averages, m.averages, frame_id=frame_id)


WINDOW = Table("CycleWindow", "window.builder:EnsembleWindow", (
    uint("first_cycle"),
    uint("last_cycle"),
    uint("n_cycles"),
    flag("ok"),
    text("status"),
    f64("engine_speed_spread_rpm", "rev/min", attr="speed_spread_rpm"),
    f64("intake_cam_phase_spread_deg", "deg", attr="intake_cam_spread_deg"),
    f64("exhaust_cam_phase_spread_deg", "deg", attr="exhaust_cam_spread_deg"),
    flag("operating_point_changed"),
    # a rejected window (ok = false) carries no traces and NaN angles
    Group(("cylinders", "samples_per_trace", "pressure_pa", "pressure_cov"), ("pressure_pa", "pressure_cov"),
          "Pa; fraction", _put_traces, _get_traces, gated=True),
    f64("theta_start_deg", "deg", gated=True),
    f64("theta_step_deg", "deg", gated=True),
    flag("pegged", gated=True),
    Group(("averages",), ("averages",), "CycleAverages", _put_window_averages,
          lambda m: {"averages": from_msg(m.averages)}, gated=True),
), gate="ok")

_METHODS = {"cylinder-pressure": 0, "port-pressure": 1}   # ResidualEstimate.METHOD_*
_METHOD_NAMES = {v: k for k, v in _METHODS.items()}

ESTIMATE = Table("ResidualEstimate", "estimate.estimator:Estimate", (
    uint("first_cycle"),
    uint("last_cycle"),
    uint("cylinder"),
    Field("method", "method", "METHOD_*", put=lambda s: _METHODS.get(s, 0), get=lambda v: _METHOD_NAMES[int(v)]),
    f64("rgf", "1"),
    f64("rgf_sigma", "1"),
    f64("rgf_no_fuel", "1"),
    f64("rgf_burned", "1"),
    f64("burned_gas_fraction", "1"),
    f64("trapped_air_kg", "kg"),
    f64("trapped_fuel_kg", "kg"),
    f64("trapped_residual_kg", "kg"),
    f64("temperature_ivc_k", "K"),
    f64("fitted_intake_pressure_pa", "Pa"),
    f64("fitted_exhaust_pressure_pa", "Pa"),
    f64("exhaust_ht_multiplier", "1"),
    f64("pegging_offset_pa", "Pa"),
    f64("polyc_measured", "1"),
    f64("polyc_simulated", "1"),
    f64("airflow_mismatch", "1"),
    f64("pressure_mismatch_pa", "Pa"),
    f64("exhaust_temperature_mismatch_k", "K"),
    uint("iterations"),
    flag("converged"),
    text("status"),
    stamp_field("input_stamp", "input_stamp_ns"),
    f64("input_age_s", "s"),
    f64("pressure_residual_rms_pa", "Pa"),
    f64("trace_residual_rms_pa", "Pa"),
    f64("polyc_expansion_measured", "1"),
    f64("polyc_expansion_simulated", "1"),
    f64("noise_rms_pa", "Pa"),
    flag("suspect"),
), stamp="stamp_s", frame="frame_id")

REALTIME = Table("RealTimeRgf", "rtmodel.model:RtResult", (
    uint("cycle"),
    f64("rgf", "1"),
    f64("engine_speed_rpm", "rev/min"),
    f64("intake_cam_phase_deg", "deg"),
    f64("exhaust_cam_phase_deg", "deg"),
    f64("intake_pressure_pa", "Pa"),
    f64("exhaust_pressure_pa", "Pa"),
    flag("in_range"),
    flag("valid"),
    text("calibration_id"),
    text("clamped_inputs"),
    f64("model_engine_speed_rpm", "rev/min"),
    f64("model_intake_cam_phase_deg", "deg"),
    f64("model_exhaust_cam_phase_deg", "deg"),
    f64("model_intake_pressure_pa", "Pa"),
    f64("model_exhaust_pressure_pa", "Pa"),
    stamp_field("input_stamp", "input_stamp_ns"),
    f64("input_to_publish_latency_s", "s"),
    text("reason"),
    text("publisher_id"),
    uint("sequence"),
), stamp="stamp_ns", frame="frame_id")

TABLES: tuple[Table, ...] = (PRESSURE, AVERAGES, WINDOW, ESTIMATE, REALTIME)
_BY_RECORD = {t.record_name: t for t in TABLES}
_BY_MSG = {t.msg_type: t for t in TABLES}


# -- conversion ----------------------------------------------------------------------------
def stamp_ns(header) -> int:
    """header.stamp as integer ns."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _fill_time(tm, t_ns: int) -> None:
    """A builtin_interfaces Time filled in place from integer ns."""
    tm.sec = int(t_ns // 1_000_000_000)
    tm.nanosec = int(t_ns % 1_000_000_000)


def set_stamp(header, t_ns: int) -> None:
    """header.stamp from integer ns."""
    _fill_time(header.stamp, t_ns)


def _record_stamp_ns(table: Table, obj: Any) -> int:
    v = getattr(obj, table.stamp)
    return int(v) if table.stamp.endswith("_ns") else int(round(float(v) * 1e9))


_UNMAPPED_FLOATS: dict[str, tuple[str, ...]] = {}


def _unmapped_floats(table: Table, msg_t) -> tuple[str, ...]:
    if table.msg_type not in _UNMAPPED_FLOATS:
        mapped = table.mapped()
        _UNMAPPED_FLOATS[table.msg_type] = tuple(
            n for n, t in msg_t.get_fields_and_field_types().items() if t == "double" and n not in mapped)
    return _UNMAPPED_FLOATS[table.msg_type]


_PLAIN, _STAMP, _OTHER = 0, 1, 2
_PLANS: dict[int, tuple[Table, tuple[tuple[int, str, str, Callable, bool, Any], ...]]] = {}


def _plan(table: Table) -> tuple[tuple[int, str, str, Callable, bool, Any], ...]:
    """The table's fields as flat tuples (kind, message field, attribute, put, gated, entry), made
    once per table object: the per-message walk then reads no dataclass attributes. A Time field
    is written in place into the message's own Time (no new Time per message)."""
    ent = _PLANS.get(id(table))
    if ent is None or ent[0] is not table:
        ent = (table, tuple(
            (_STAMP if f.put is _time_from_ns else _PLAIN, f.msg, f.attr, f.put, f.gated, f) if type(f) is Field
            else (_OTHER, "", "", _same, f.gated, f) for f in table.fields))
        _PLANS[id(table)] = ent
    return ent[1]


def to_msg(obj: Any, msg: Any = None, *, frame_id: str | None = None, stamp_ns: int | None = None):
    """Record -> message (a new one, or ``msg`` filled in place), walking the record's table.

    ``frame_id`` / ``stamp_ns`` set the header instead of the record's own attributes
    (records without them: frame_id "" and stamp 0 unless given)."""
    table = _BY_RECORD[type(obj).__name__]
    if msg is None:
        msg = table.msg_class()()
    for name in _unmapped_floats(table, type(msg)):
        setattr(msg, name, math.nan)
    frame = frame_id if frame_id is not None else (getattr(obj, table.frame) if table.frame else "")
    msg.header.frame_id = str(frame)
    t_ns = stamp_ns if stamp_ns is not None else (_record_stamp_ns(table, obj) if table.stamp else 0)
    set_stamp(msg.header, t_ns)
    gate = bool(getattr(obj, table.gate)) if table.gate else True
    for kind, name, attr, put, gated, f in _plan(table):  # runs per message on the real-time path
        if gate or not gated:
            if kind == _PLAIN:
                setattr(msg, name, put(getattr(obj, attr)))
            elif kind == _STAMP:
                _fill_time(getattr(msg, name), int(getattr(obj, attr)))
            else:
                f.to_msg(obj, msg, msg.header.frame_id)
    if not gate:
        for f in table.fields:  # a gated-off record carries no numbers
            if f.gated and isinstance(f, Field) and f.put is float:
                setattr(msg, f.msg, math.nan)
    return msg


def from_msg(msg: Any):
    """Message -> record, walking the message type's table (the inverse of ``to_msg``)."""
    table = _BY_MSG[type(msg).__name__]
    kw: dict[str, Any] = {}
    if table.stamp:
        t_ns = stamp_ns(msg.header)
        kw[table.stamp] = t_ns if table.stamp.endswith("_ns") else t_ns / 1e9
    if table.frame:
        kw[table.frame] = str(msg.header.frame_id)
    for f in table.fields:
        if type(f) is Field:
            if not f.gated:
                kw[f.attr] = f.get(getattr(msg, f.msg))
        elif not f.gated:
            kw.update(f.from_msg(msg))
    obj = table.record_class()(**kw)
    if table.gate and getattr(obj, table.gate):
        for f in table.fields:
            if f.gated:
                for k, v in f.from_msg(msg).items():
                    setattr(obj, k, v)
                if not getattr(obj, table.gate):  # malformed: stop, the record says why
                    break
    return obj


def table_for(msg_t) -> Table:
    """The table of a message class."""
    return _BY_MSG[msg_t.__name__]
