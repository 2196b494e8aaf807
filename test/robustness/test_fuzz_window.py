"""Fuzz of the window node's pipeline (ingest -> alignment -> windows) with every bad-input kind.

For each kind a good stream is broken once, then continues. Every case asserts that the
pipeline keeps running (no exception), the reason is counted, no good window contains a
cycle that carried bad input, and good windows resume within one window length of the
last bad message (counter discontinuities: the confirming cycle). Pure, no ROS: the node
is a thin wrapper around this pipeline (tests of the node itself: test/nodes/).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from residual_estimator_ros.ingest import IngestConfig
from residual_estimator_ros.window import WindowConfig, WindowPipeline

from helpers.synth import averages, pressure_cycle

NCYL = 3
N_WIN = 3


def good(c: int, rpm: float = 1400.0, **akw):
    ev = [("p", pressure_cycle(c, k, rpm=rpm)) for k in range(1, NCYL + 1)]
    return ev + [("a", averages(c, rpm=rpm, **akw))]


def with_trace(c: int, cyl: int, fn):
    """Cycle c with cylinder cyl's trace changed by fn(PressureCycle)."""
    ev = good(c)
    pc = ev[cyl - 1][1]
    fn(pc)
    return ev


def with_avg(c: int, **changes):
    ev = good(c)
    av = dataclasses.replace(ev[-1][1], **changes)
    return ev[:-1] + [("a", av)]


def _set(attr, value):
    def f(pc):
        setattr(pc, attr, value)
    return f


def _p(fn):
    def f(pc):
        pc.pressure_pa = fn(np.asarray(pc.pressure_pa, dtype=float).copy())
    return f


def _nan(p):
    p[100] = math.nan
    return p


def _inf(p):
    p[700] = math.inf
    return p


# kind -> (events for the bad part, given the cycle c where it starts; expected reason(s);
#          cycles that must never be in a good window; first cycle of the good continuation)
def kinds():
    k = {}
    # --- single-message checks (README bad-input list)
    k["nan_sample"] = (lambda c: with_trace(c, 2, _p(_nan)), {"nan_or_inf"})
    k["inf_sample"] = (lambda c: with_trace(c, 1, _p(_inf)), {"nan_or_inf"})
    k["trace_too_short"] = (lambda c: with_trace(c, 1, _p(lambda p: p[:-1])), {"wrong_length"})
    k["trace_too_long"] = (lambda c: with_trace(c, 3, _p(lambda p: np.concatenate([p, p]))), {"wrong_length"})
    k["trace_empty"] = (lambda c: with_trace(c, 3, _p(lambda p: p[:0])), {"wrong_length"})
    k["crank_step"] = (lambda c: with_trace(c, 1, _set("theta_step_deg", 1.0)), {"crank_step_mismatch"})
    k["crank_step_nan"] = (lambda c: with_trace(c, 1, _set("theta_step_deg", math.nan)), {"crank_step_mismatch"})
    k["crank_start"] = (lambda c: with_trace(c, 2, _set("theta_start_deg", -180.0)), {"crank_start_mismatch"})
    k["bar_slip"] = (lambda c: with_trace(c, 1, _p(lambda p: p / 1e5)), {"pressure_unit_slip"})
    k["kpa_slip"] = (lambda c: with_trace(c, 1, _p(lambda p: p / 1e3)), {"pressure_unit_slip"})
    k["mpa_slip"] = (lambda c: with_trace(c, 1, _p(lambda p: p / 1e6)), {"pressure_unit_slip"})
    k["flat_trace"] = (lambda c: with_trace(c, 2, _p(lambda p: np.full_like(p, 1e5))), {"pressure_unit_slip"})
    k["pressure_huge"] = (lambda c: with_trace(c, 2, _p(lambda p: p * 1e3)), {"pressure_out_of_range"})
    k["pegged_negative"] = (lambda c: with_trace(c, 1, lambda pc: (setattr(pc, "pegged", True),
                                                                    setattr(pc, "pressure_pa", pc.pressure_pa - 5e5))),
                            {"pressure_out_of_range"})
    k["sign_inverted"] = (lambda c: with_trace(c, 2, _p(lambda p: -p)), {"trace_shape_implausible"})
    k["tdc_shift_90deg"] = (lambda c: with_trace(c, 1, _p(lambda p: np.roll(p, 180))), {"trace_shape_implausible"})
    k["tdc_shift_half_cycle"] = (lambda c: with_trace(c, 3, _p(lambda p: np.roll(p, 720))),
                                 {"trace_shape_implausible"})
    k["cylinder_zero"] = (lambda c: good(c) + [("p", pressure_cycle(c, 0))], {"cylinder_out_of_range"})
    k["cylinder_high"] = (lambda c: good(c) + [("p", pressure_cycle(c, 200))], {"cylinder_out_of_range"})
    k["speed_nan"] = (lambda c: with_trace(c, 1, _set("engine_speed_rpm", math.nan)), {"speed_invalid"})
    k["speed_negative"] = (lambda c: with_trace(c, 1, _set("engine_speed_rpm", -1400.0)), {"speed_invalid"})
    k["speed_huge"] = (lambda c: with_trace(c, 1, _set("engine_speed_rpm", 1e9)), {"speed_invalid"})
    k["avg_nan_map"] = (lambda c: with_avg(c, intake_manifold_pressure_pa=math.nan), {"averages_missing"})
    k["avg_nan_airflow"] = (lambda c: with_avg(c, air_mass_flow_kg_s=math.nan), {"averages_missing"})
    k["avg_inf_texh"] = (lambda c: with_avg(c, exhaust_temperature_k=math.inf), {"averages_missing"})
    k["avg_map_bar"] = (lambda c: with_avg(c, intake_manifold_pressure_pa=0.9), {"averages_unit_slip"})
    k["avg_map_kpa"] = (lambda c: with_avg(c, intake_manifold_pressure_pa=90.0), {"averages_unit_slip"})
    k["avg_pexh_bar"] = (lambda c: with_avg(c, exhaust_manifold_pressure_pa=1.02), {"averages_unit_slip"})
    k["avg_t_celsius"] = (lambda c: with_avg(c, intake_air_temperature_k=25.0), {"averages_unit_slip"})
    k["avg_flow_g_s"] = (lambda c: with_avg(c, air_mass_flow_kg_s=30.0), {"averages_unit_slip"})
    k["avg_fuel_g_s"] = (lambda c: with_avg(c, fuel_mass_flow_kg_s=2.0), {"averages_unit_slip"})
    k["avg_flow_negative"] = (lambda c: with_avg(c, air_mass_flow_kg_s=-0.03), {"averages_out_of_range"})
    k["avg_speed_out"] = (lambda c: with_avg(c, engine_speed_rpm=50000.0), {"averages_out_of_range"})
    k["avg_map_huge"] = (lambda c: with_avg(c, intake_manifold_pressure_pa=5e7), {"averages_out_of_range"})
    k["avg_texh_huge"] = (lambda c: with_avg(c, exhaust_temperature_k=5000.0), {"averages_out_of_range"})
    k["avg_egr_one"] = (lambda c: with_avg(c, egr_fraction=1.5), {"averages_out_of_range"})
    k["avg_cam_huge"] = (lambda c: with_avg(c, intake_cam_phase_deg=500.0), {"averages_out_of_range"})
    # --- cross-checks
    k["speed_traces_vs_averages"] = (lambda c: [(t, dataclasses.replace(x, engine_speed_rpm=3000.0))
                                                if t == "p" else (t, x) for t, x in good(c)], {"speed_mismatch"})
    k["one_trace_speed_off"] = (lambda c: with_trace(c, 2, _set("engine_speed_rpm", 2500.0)), {"speed_mismatch"})
    # --- stream order
    k["duplicate_trace"] = (lambda c: good(c) + [good(c)[0]], {"duplicate"})
    k["duplicate_averages"] = (lambda c: good(c) + [good(c)[-1]], {"duplicate"})
    k["missing_trace"] = (lambda c: good(c)[1:] + good(c + 1) + good(c + 2), {"incomplete_cycle"})
    k["missing_averages"] = (lambda c: good(c)[:-1] + good(c + 1) + good(c + 2), {"averages_not_received"})
    k["gap"] = (lambda c: good(c + 5), {"gap"})
    k["gap_inside_window"] = (lambda c: good(c) + good(c + 3), {"gap", "window_broken"})
    return k


# counter discontinuities: the whole stream continues from the new numbering
COUNTER = {
    "restart_to_1": (1, {"cycle_counter_reset"}),
    "restart_back_500": (-500, {"cycle_counter_reset"}),
    "restart_back_20": (-20, {"cycle_counter_reset"}),
    "restart_to_0": (0, {"cycle_counter_reset"}),
    "jump_forward_200": (200, {"cycle_jump"}),
    "jump_forward_huge": (10 ** 12, {"cycle_jump"}),
}

WILD = {   # one message with a wild cycle number, the stream itself continues
    "wild_uint64_max": 2 ** 64 - 1,
    "wild_plus_200": 200,
    "wild_bit_flip": 1 << 33,
    "wild_zero": 0,
}


def pipeline():
    return WindowPipeline(IngestConfig(n_cylinders=NCYL), WindowConfig(n_cycles=N_WIN))


def run(events, pl):
    wins = []
    for kind, x in events:
        out = pl.add_pressure(x) if kind == "p" else pl.add_averages(x)
        wins += out.windows
    return wins


def stream(c0: int, c1: int):
    return [e for c in range(c0, c1) for e in good(c)]


@pytest.mark.parametrize("kind", sorted(kinds()))
def test_bad_message_kind(kind):
    make, reasons = kinds()[kind]
    pl = pipeline()
    wins = run(stream(1, 10), pl)                       # windows 1..3, 4..6, 7..9
    n_before = len(wins)
    bad = make(10)                                      # the bad input is in cycle 10
    # cycle 10 carries the bad message (duplicates and gaps spoil no cycle of their own)
    poisoned = set() if kind.startswith(("duplicate", "gap", "cylinder_")) else {10}
    wins += run(bad, pl)
    c_next = max(x.cycle for _t, x in bad) + 1
    wins += run(stream(c_next, c_next + 2 * N_WIN), pl)
    counted = {r for r in reasons if pl.counter.counts.get(r, 0) > 0}
    assert counted == reasons, f"{kind}: counted {dict(pl.counter.counts)}"
    assert n_before == 3 and all(w.ok for w in wins[:n_before])
    ok = [w for w in wins[n_before:] if w.ok]
    for w in ok:   # no good window holds a cycle with bad input
        assert not set(range(w.first_cycle, w.last_cycle + 1)) & poisoned, (kind, w)
    # recovered: a good window closes within one window length after the bad input's cycles
    assert ok and ok[0].last_cycle <= c_next + 2 * N_WIN - 1, (kind, [(w.first_cycle, w.ok) for w in wins])


@pytest.mark.parametrize("kind", sorted(COUNTER))
def test_counter_discontinuity(kind):
    step, reasons = COUNTER[kind]
    pl = pipeline()
    wins = run(stream(5000, 5012), pl)
    new0 = step if step in (0, 1) else 5012 + step
    wins2 = run(stream(new0, new0 + 2 * N_WIN), pl)
    assert {r for r in reasons if pl.counter.counts.get(r, 0)} == reasons, dict(pl.counter.counts)
    assert pl.counter.counts.get("out_of_order", 0) == 0     # nothing arrived out of order
    ok = [w for w in wins2 if w.ok]
    # nothing lost: the first window after the discontinuity starts at its first cycle
    assert ok and ok[0].first_cycle == new0 and ok[0].last_cycle == new0 + N_WIN - 1
    assert len(ok) == 2 and all(w.ok for w in wins)


@pytest.mark.parametrize("kind", sorted(WILD))
def test_single_wild_cycle_number(kind):
    wild = WILD[kind]
    pl = pipeline()
    wins = run(stream(5000, 5006), pl)
    w0 = with_trace(5006, 2, lambda pc: None)
    pc = dataclasses.replace(w0[1][1], cycle=wild if wild in (0, 2 ** 64 - 1) or wild > 5000 else 5006 + wild)
    ev = w0[:1] + [("p", pc)] + w0[2:]               # cycle 5006 loses cylinder 2 to the wild number
    wins += run(ev, pl)
    wins += run(stream(5007, 5016), pl)
    assert pl.counter.counts["cycle_outlier"] == 1, dict(pl.counter.counts)
    assert "cycle_counter_reset" not in pl.counter.counts and "cycle_jump" not in pl.counter.counts
    ok = [(w.first_cycle, w.last_cycle) for w in wins if w.ok]
    # the reference stayed: windows continue; 5006 is incomplete (its trace had the wild number)
    assert (5000, 5002) in ok and (5003, 5005) in ok and all(not (a <= 5006 <= b) for a, b in ok)
    assert any(a >= 5007 for a, _ in ok)


def test_sign_inverted_window_of_relative_traces():
    """Every trace of a window sign-inverted (a wrongly wired charge amplifier): no window."""
    pl = pipeline()
    ev = [(t, dataclasses.replace(x, pressure_pa=-x.pressure_pa) if t == "p" else x) for t, x in stream(1, 7)]
    assert [w for w in run(ev, pl) if w.ok] == []
    assert pl.counter.counts["trace_shape_implausible"] == 6 * NCYL


def test_counted_kinds():
    """The figure reported for this suite: how many kinds it exercises."""
    n = len(kinds()) + len(COUNTER) + len(WILD) + 1
    assert n >= 55
