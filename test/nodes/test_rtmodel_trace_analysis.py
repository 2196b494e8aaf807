"""test/benchmarks/analyse_rtmodel_trace.py: the split of slow messages by cause, on a hand-made trace."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

TOOL = Path(__file__).resolve().parents[1] / "benchmarks" / "analyse_rtmodel_trace.py"


def _tool():
    spec = importlib.util.spec_from_file_location("analyse_rtmodel_trace", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _row(t0_ms: float, wait_ms: float, cb_ms: float, rd_before_ms: float = 0.0, rd_during_ms: float = 0.0,
         cpu_ms: float = 0.05, blocked: int = 0) -> list[int]:
    ns = lambda ms: int(round(ms * 1e6))  # noqa: E731
    recv = ns(1e6 + t0_ms)
    return [recv, recv + ns(wait_ms), recv + ns(wait_ms + cb_ms), ns(rd_before_ms), ns(rd_during_ms), 0,
            ns(cpu_ms), blocked, 0, 0, 0]


def test_slow_messages_are_split_into_wait_callback_preemption_and_gc(tmp_path):
    fields = ["recv_ns", "entry_ns", "exit_ns", "run_delay_wait_ns", "run_delay_callback_ns",
              "run_delay_other_threads_ns", "node_callback_cpu_ns", "node_callback_voluntary_switches",
              "node_callback_involuntary_switches", "node_callback_major_faults", "node_callback_minor_faults"]
    rows = [_row(40.0 * k, 0.2, 0.3) for k in range(198)]
    rows.append(_row(40.0 * 198, 6.0, 0.3, rd_before_ms=5.5))              # woken late: pre-empted before
    rows.append(_row(40.0 * 199, 0.2, 3.0, cpu_ms=0.05, blocked=1))        # blocked in the callback
    gc_start = rows[5][0] + int(0.1e6)
    trace = {"fields": fields, "rows": rows, "gc_fields": ["start_ns", "stop_ns", "generation", "collected"],
             "gc": [[gc_start, gc_start + int(0.2e6), 0, 0]]}
    path = tmp_path / "trace.json"
    path.write_text(json.dumps(trace))
    tool = _tool()
    res = tool.split(*tool.load(path), over_ms=2.0)
    assert res["messages"] == 200 and res["messages_overlapping_gc"] == 1
    over = res["over_2_ms"]
    assert over["n"] == 2 and over["with_exec_preempted_gt_0p5ms"] == 1 and over["with_node_callback_blocked"] == 1
    assert over["wait_mean"] == pytest.approx((6.0 + 0.2) / 2)
    assert over["exec_thread_runnable_before_mean"] == pytest.approx(5.5 / 2)
    assert over["callback_unaccounted_mean"] == pytest.approx(((0.3 - 0.05) + (3.0 - 0.05)) / 2)
    assert res["latency_p50_p99_max"][2] == pytest.approx(6.3)
