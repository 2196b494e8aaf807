"""nodes/convert.py: every message field is mapped, and to_msg / from_msg are inverses."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from residual_estimator_ros.nodes import convert
from residual_estimator_ros.nodes.convert import TABLES, from_msg, to_msg

pytestmark = pytest.mark.ros

MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"


def _same(a, b) -> bool:
    """Field-wise equality of records or messages; NaN equals NaN, arrays compared by value."""
    if dataclasses.is_dataclass(a):
        if type(a) is not type(b):
            return False
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if hasattr(a, "get_fields_and_field_types"):
        return all(_same(getattr(a, n), getattr(b, n)) for n in a.get_fields_and_field_types())
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    if isinstance(a, (np.ndarray, list, tuple)) or type(a).__name__ == "array":
        return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    return a == b


def _averages(cycle: int = 1234):
    from residual_estimator_ros.ingest.records import Averages

    vals = {n: 1.0 + 0.5 * i for i, n in enumerate(Averages.value_fields())}
    vals["egr_fraction"] = math.nan  # not measured: NaN survives
    return Averages(cycle=cycle, stamp_ns=12_000_000_345, **vals)


def _pressure():
    from residual_estimator_ros.ingest.records import PressureCycle

    return PressureCycle(cycle=1234, cylinder=5, engine_speed_rpm=1400.0, theta_start_deg=-360.0,
                         theta_step_deg=0.5, pressure_pa=np.linspace(1.0e5, 3.0e6, 1440), pegged=True,
                         sensor_id="kistler-6125C-0042", stamp_ns=12_000_000_345)


def _window(ok: bool = True):
    from residual_estimator_ros.window.builder import EnsembleWindow

    w = EnsembleWindow(first_cycle=100, last_cycle=109, n_cycles=10, ok=ok, status="ok" if ok else "unsteady: x",
                       speed_spread_rpm=3.0, intake_cam_spread_deg=0.25, exhaust_cam_spread_deg=0.5,
                       operating_point_changed=True)
    if ok:
        w.theta_start_deg, w.theta_step_deg, w.pegged = -360.0, 0.5, True
        w.pressure_pa = {1: np.linspace(1e5, 2e6, 1440), 3: np.linspace(2e5, 3e6, 1440)}
        w.pressure_cov = {1: 0.02, 3: 0.03}
        w.averages = dataclasses.replace(_averages(109), stamp_ns=0)  # the window stamp is the message's
    return w


def _estimate():
    from residual_estimator_ros.estimate.estimator import Estimate

    floats = {a: 0.1 + i for i, a in enumerate(convert.ESTIMATE.float_attrs())}
    return Estimate(first_cycle=100, last_cycle=109, cylinder=2, method="port-pressure", iterations=7,
                    converged=True, status="ok", stamp_s=12.5, frame_id="cell1", **floats)


def _realtime():
    from residual_estimator_ros.rtmodel.model import RtResult

    return RtResult(cycle=1234, rgf=0.187, engine_speed_rpm=1400.0, intake_cam_phase_deg=30.0,
                    exhaust_cam_phase_deg=12.5, intake_pressure_pa=9.0e4, exhaust_pressure_pa=math.nan,
                    in_range=True, valid=True, calibration_id="gm42_l6_demo", stamp_ns=12_000_000_345,
                    frame_id="cell1")


SAMPLES = {"CylinderPressureCycle": _pressure, "CycleAverages": _averages, "CycleWindow": _window,
           "ResidualEstimate": _estimate, "RealTimeRgf": _realtime}


def test_a_table_for_every_message_file():
    assert {t.msg_type for t in TABLES} == {p.stem for p in MSG_DIR.glob("*.msg")}
    assert set(SAMPLES) == {t.msg_type for t in TABLES}


@pytest.mark.parametrize("table", TABLES, ids=lambda t: t.msg_type)
def test_every_message_field_is_mapped(table):
    """Fails on a message field no table entry maps: a new field needs its table line."""
    msg_fields = set(table.msg_class().get_fields_and_field_types())
    unmapped = msg_fields - table.mapped()
    assert not unmapped, f"{table.msg_type}: fields not in convert.{table.msg_type} table: {sorted(unmapped)}"
    assert table.mapped() <= msg_fields, "table names a field the message does not have"


@pytest.mark.parametrize("table", TABLES, ids=lambda t: t.msg_type)
def test_every_table_attribute_is_a_record_field(table):
    names = {f.name for f in dataclasses.fields(table.record_class())}
    attrs = {a for f in table.fields for a in f.attrs} | {a for a in (table.stamp, table.frame, table.gate) if a}
    assert attrs <= names, f"{table.record}: no attribute(s) {sorted(attrs - names)}"


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_record_round_trip(name):
    rec = SAMPLES[name]()
    back = from_msg(to_msg(rec))
    assert _same(rec, back)
    assert back is not rec


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_message_round_trip(name):
    msg = to_msg(SAMPLES[name](), frame_id="cell7")
    again = to_msg(from_msg(msg), frame_id="cell7")
    assert _same(msg, again)
    assert msg.header.frame_id == "cell7"


def test_every_field_reaches_the_message():
    """Each float attribute of a record lands in its own message field (no two share one)."""
    for name, make in SAMPLES.items():
        table = next(t for t in TABLES if t.msg_type == name)
        rec = make()
        msg = to_msg(rec)
        for f in table.fields:
            if isinstance(f, convert.Field) and f.put is float:
                assert _same(getattr(msg, f.msg), float(getattr(rec, f.attr))), (name, f.msg)


def test_header_stamp_from_record_or_argument():
    m = to_msg(_pressure())
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (12, 345)
    m = to_msg(_pressure(), frame_id="c", stamp_ns=7_000_000_001)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (7, 1, "c")
    assert to_msg(_estimate()).header.stamp.sec == 12 and to_msg(_estimate()).header.stamp.nanosec == 500_000_000


def test_rejected_window_carries_no_numbers():
    m = to_msg(_window(ok=False), frame_id="cell")
    assert not m.ok and m.status == "unsteady: x"
    assert len(m.pressure_pa) == 0 and len(m.cylinders) == 0 and m.samples_per_trace == 0
    assert math.isnan(m.theta_start_deg) and math.isnan(m.theta_step_deg)
    w = from_msg(m)
    assert not w.ok and w.pressure_pa == {} and w.averages is None


def test_malformed_window_is_rejected_with_the_reason():
    m = to_msg(_window(), frame_id="cell")
    m.samples_per_trace = 1000  # 2 x 1440 samples do not split into traces of 1000
    w = from_msg(m)
    assert not w.ok and w.status.startswith("malformed_window: 2880 samples for 2 cylinders x 1000")
    assert w.pressure_pa == {} and w.averages is None


def test_method_constants():
    from residual_estimator_msgs.msg import ResidualEstimate

    e = _estimate()
    assert to_msg(e).method == ResidualEstimate.METHOD_PORT_PRESSURE
    e.method = "cylinder-pressure"
    assert to_msg(e).method == ResidualEstimate.METHOD_CYLINDER_PRESSURE


def test_unmapped_float_field_is_nan_not_zero(monkeypatch):
    """A float message field missing from the table is published as NaN, never as 0.0."""
    short = dataclasses.replace(convert.ESTIMATE,
                                fields=tuple(f for f in convert.ESTIMATE.fields if f.msg_fields != ("rgf_burned",)))
    monkeypatch.setitem(convert._BY_RECORD, "Estimate", short)
    monkeypatch.setattr(convert, "_UNMAPPED_FLOATS", {})
    m = to_msg(_estimate())
    assert math.isnan(m.rgf_burned)
    assert m.rgf == pytest.approx(0.1)


def test_stamp_field_round_trip():
    """The helper for builtin_interfaces/Time fields (input stamps) is its own inverse."""
    f = convert.stamp_field("input_stamp", "input_stamp_ns")
    t = f.put(12_000_000_345)
    assert (t.sec, t.nanosec) == (12, 345) and f.get(t) == 12_000_000_345


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_message_filled_in_place_equals_a_new_one(name):
    """A message reused per cycle (the real-time node's) and filled from another record first
    ends equal to a new message: every field, the header and the input stamp (a Time written in
    place) are overwritten, nothing of the earlier record is left."""
    rec = SAMPLES[name]()
    table = next(t for t in TABLES if t.msg_type == name)
    other = dataclasses.replace(rec, **{a: 7.5 for a in table.float_attrs()})
    if name == "RealTimeRgf":
        other = dataclasses.replace(other, input_stamp_ns=99_000_000_001, sequence=9, reason="stale",
                                    clamped_inputs="rgf")
        rec = dataclasses.replace(rec, input_stamp_ns=12_000_000_777, sequence=3)
    reused = to_msg(other, frame_id="old")
    stamp_obj = reused.input_stamp if name == "RealTimeRgf" else None
    out = to_msg(rec, reused, frame_id="cell7")
    assert out is reused
    assert _same(out, to_msg(rec, frame_id="cell7"))
    if stamp_obj is not None:
        assert out.input_stamp is stamp_obj and (out.input_stamp.sec, out.input_stamp.nanosec) == (12, 777)
