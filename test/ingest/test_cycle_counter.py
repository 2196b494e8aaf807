"""Cycle-counter tracker (ingest/cycle_counter.py): every kind of discontinuity, pure."""

from __future__ import annotations

import pytest

from residual_estimator_ros.ingest.cycle_counter import (JUMP, OUTLIER, RESET, CycleCounterConfig,
                                                         CycleCounterTracker, CycleVerdict)

IN, Q, AD = CycleVerdict.IN_SEQUENCE, CycleVerdict.QUARANTINED, CycleVerdict.ADOPTED


def feed(tr: CycleCounterTracker, cycles):
    return [tr.observe(c, c) for c in cycles]


def test_steady_stream_and_small_gap():
    tr = CycleCounterTracker()
    res = feed(tr, [10, 11, 12, 15])
    assert [r.verdict for r in res] == [IN] * 4
    assert res[-1].gap_cycles == 2 and tr.reference == 15


def test_late_message_within_tolerance_is_in_sequence():
    tr = CycleCounterTracker(CycleCounterConfig(max_back_cycles=3))
    feed(tr, [10, 11, 12])
    assert tr.observe(10).verdict is IN and tr.reference == 12


@pytest.mark.parametrize("wild", [2 ** 64 - 1, 212, 12 ^ (1 << 40), 0, 1])
def test_single_wild_message_is_quarantined_then_discarded(wild):
    tr = CycleCounterTracker(CycleCounterConfig(discard_after=2))
    feed(tr, range(1000, 1010))
    r = tr.observe(wild, "wild")
    assert r.verdict is Q and tr.reference == 1009
    r1 = tr.observe(1010, 1010)
    r2 = tr.observe(1011, 1011)
    assert r1.verdict is IN and r2.verdict is IN
    assert r2.discarded == ["wild"] and tr.outliers == 1 and tr.reference == 1011
    assert r2.discarded_reason == (OUTLIER if wild > 1011 or wild < 1009 - 128 else "out_of_order")


@pytest.mark.parametrize("new_start, reason", [(1, RESET), (4501, RESET), (0, RESET), (5301, JUMP),
                                               (2 ** 63, JUMP)])
def test_confirmed_discontinuity_is_adopted_without_loss(new_start, reason):
    tr = CycleCounterTracker()
    feed(tr, range(4990, 5002))
    r0 = tr.observe(new_start, new_start)
    assert r0.verdict is Q
    r1 = tr.observe(new_start + 1, new_start + 1)
    assert r1.verdict is AD and r1.reason == reason
    assert r1.released == [new_start, new_start + 1]          # nothing lost: replay in order
    assert tr.reference == new_start + 1
    assert tr.observe(new_start + 2).verdict is IN


def test_wrap_of_the_counter():
    tr = CycleCounterTracker()
    top = 2 ** 64 - 3
    feed(tr, [top, top + 1, top + 2])
    assert tr.observe(0).verdict is Q
    r = tr.observe(1)
    assert r.verdict is AD and r.reason == RESET


def test_several_messages_per_cycle_confirm_only_on_a_later_cycle():
    # six traces of one cycle after a restart do not confirm it; the next cycle does
    tr = CycleCounterTracker(CycleCounterConfig(discard_after=7))
    feed(tr, [5000] * 6 + [5001] * 6)
    res = feed(tr, [1] * 6)
    assert all(r.verdict is Q for r in res)
    r = tr.observe(2)
    assert r.verdict is AD and len(r.released) == 7


def test_second_wild_message_replaces_the_first():
    tr = CycleCounterTracker()
    feed(tr, [10, 11])
    tr.observe(900, "a")
    r = tr.observe(90000, "b")
    assert r.verdict is Q and r.discarded == ["a"]
    assert tr.observe(90001).verdict is AD


def test_quarantine_is_bounded():
    tr = CycleCounterTracker(CycleCounterConfig(max_quarantined=3, discard_after=99))
    feed(tr, [10])
    for _ in range(5):
        tr.observe(500, "x")
    r = tr.observe(501, "y")
    assert r.verdict is AD and len(r.released) == 3 and "dropped" in r.detail


def test_flush_counts_held_messages():
    tr = CycleCounterTracker()
    feed(tr, [10, 11])
    tr.observe(10 ** 9, "w")
    assert tr.flush() == (["w"], OUTLIER) and tr.outliers == 1 and tr.quarantined == 0


def test_discarded_old_message_is_late_not_outlier():
    tr = CycleCounterTracker(CycleCounterConfig(discard_after=2))
    feed(tr, range(100, 120))
    tr.observe(102, "late")
    tr.observe(120)
    r = tr.observe(121)
    assert r.discarded == ["late"] and r.discarded_reason == "out_of_order"


def test_bad_config():
    with pytest.raises(ValueError):
        CycleCounterConfig(confirm_cycles=0)


def test_names_are_stable():
    assert (RESET, JUMP, OUTLIER) == ("cycle_counter_reset", "cycle_jump", "cycle_outlier")
