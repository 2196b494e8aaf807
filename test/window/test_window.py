"""Alignment, duplicates/out-of-order/gaps, windows of N cycles, steady-state detection, ensemble mean."""

import math

import numpy as np

from residual_estimator_ros.ingest import IngestConfig
from residual_estimator_ros.window import WindowConfig, WindowPipeline

from helpers.synth import averages, pressure_cycle

NCYL = 3


def make(n_cycles=2, **kw):
    return WindowPipeline(IngestConfig(n_cylinders=NCYL), WindowConfig(n_cycles=n_cycles, **kw))


def feed_cycle(pl, cycle, skip_cyl=None, skip_avg=False, av=None, order=None, **pkw):
    wins = []
    cyls = order or list(range(1, NCYL + 1))
    for cyl in cyls:
        if cyl != skip_cyl:
            wins += pl.add_pressure(pressure_cycle(cycle, cyl, **pkw)).windows
    if not skip_avg:
        wins += pl.add_averages(av or averages(cycle)).windows
    return wins


def test_windows_of_n_and_ensemble_mean():
    pl = make(n_cycles=2)
    w = []
    for c in range(1, 5):
        # alternate p_ivc so the ensemble mean is distinguishable from either cycle
        w += feed_cycle(pl, c, p_ivc_pa=0.8e5 if c % 2 else 1.0e5)
    assert [(x.first_cycle, x.last_cycle, x.ok) for x in w] == [(1, 2, True), (3, 4, True)]
    from helpers.synth import trace
    expected = 0.5 * (trace(p_ivc_pa=0.8e5) + trace(p_ivc_pa=1.0e5))
    np.testing.assert_allclose(w[0].pressure_pa[2], expected, rtol=1e-12)
    assert w[0].cylinders == [1, 2, 3] and w[0].pressure_cov[1] > 0
    assert pl.counter.total() == 0


def test_n_equals_one_is_cycle_resolved():
    pl = make(n_cycles=1)
    w = []
    for c in range(10, 13):
        w += feed_cycle(pl, c)
    assert [x.first_cycle for x in w] == [10, 11, 12] and all(x.ok for x in w)
    assert all(x.pressure_cov[1] == 0.0 for x in w)


def test_overlapping_windows_with_hop():
    pl = make(n_cycles=3, hop_cycles=1)
    w = []
    for c in range(1, 6):
        w += feed_cycle(pl, c)
    assert [(x.first_cycle, x.last_cycle) for x in w] == [(1, 3), (2, 4), (3, 5)]


def test_interleaved_and_reordered_messages_align():
    pl = make(n_cycles=1)
    w = []
    # cycle 2's messages arrive before cycle 1 is complete; cylinders shuffled
    w += pl.add_pressure(pressure_cycle(1, 3)).windows
    w += pl.add_pressure(pressure_cycle(2, 1)).windows
    w += pl.add_averages(averages(2)).windows
    w += pl.add_pressure(pressure_cycle(1, 1)).windows
    w += pl.add_pressure(pressure_cycle(2, 3)).windows
    w += pl.add_averages(averages(1)).windows
    w += pl.add_pressure(pressure_cycle(2, 2)).windows
    assert w == []  # cycle 1 still lacks cylinder 2
    w += pl.add_pressure(pressure_cycle(1, 2)).windows
    assert [x.first_cycle for x in w] == [1, 2]
    assert pl.counter.total() == 0


def test_duplicate_trace_and_averages_counted():
    pl = make(n_cycles=1)
    pl.add_pressure(pressure_cycle(1, 1))
    pl.add_pressure(pressure_cycle(1, 1))
    pl.add_averages(averages(1))
    pl.add_averages(averages(1))
    assert pl.counter.counts["duplicate"] == 2
    feed_cycle(pl, 1, order=[2, 3], skip_avg=True)
    # a duplicate of an already released cycle
    feed_cycle(pl, 1, order=[2], skip_avg=True)
    assert pl.counter.counts["duplicate"] == 3


def test_out_of_order_beyond_horizon():
    pl = make(n_cycles=1, max_pending_cycles=2)
    feed_cycle(pl, 1, skip_cyl=2)
    feed_cycle(pl, 2)
    feed_cycle(pl, 3)  # cycle 1 given up now (2 newer cycles seen)
    assert pl.counter.counts["incomplete_cycle"] == 1
    out = pl.add_pressure(pressure_cycle(1, 2))
    assert out.windows == [] and pl.counter.counts["out_of_order"] == 1


def test_gap_counted_and_window_broken():
    pl = make(n_cycles=2)
    w = feed_cycle(pl, 1) + feed_cycle(pl, 2) + feed_cycle(pl, 3)
    w += feed_cycle(pl, 7) + feed_cycle(pl, 8)
    assert pl.counter.counts["gap"] == 1 and "4..6" in pl.counter.last_detail["gap"]
    assert pl.counter.counts["window_broken"] == 1
    assert [(x.first_cycle, x.last_cycle) for x in w] == [(1, 2), (7, 8)]


def test_averages_not_received_and_stale():
    pl = make(n_cycles=1, max_pending_cycles=2)
    w = feed_cycle(pl, 1, skip_avg=True) + feed_cycle(pl, 2) + feed_cycle(pl, 3)
    assert pl.counter.counts["averages_not_received"] == 1
    assert [x.first_cycle for x in w] == [2, 3]
    pl.add_averages(averages(1))  # arrives after its cycle was given up
    assert pl.counter.counts["averages_stale"] == 1


def test_rejected_input_poisons_its_cycle_only():
    pl = make(n_cycles=1)
    w = feed_cycle(pl, 1)
    bad = pressure_cycle(2, 2)
    bad.pressure_pa[5] = math.nan
    out = pl.add_pressure(bad)
    assert not out.check.ok and out.check.reason == "nan_or_inf"
    w += feed_cycle(pl, 2, skip_cyl=2) + feed_cycle(pl, 3)
    assert [x.first_cycle for x in w] == [1, 3]  # no window from cycle 2
    assert pl.counter.counts["nan_or_inf"] == 1 and pl.counter.counts["cycle_has_rejected_input"] == 1
    av = averages(4)
    av.air_mass_flow_kg_s = math.nan
    w2 = feed_cycle(pl, 4, av=av) + feed_cycle(pl, 5)
    assert [x.first_cycle for x in w2] == [5] and pl.counter.counts["averages_missing"] == 1


def test_cylinder_out_of_range_does_not_block():
    pl = make(n_cycles=1)
    pl.add_pressure(pressure_cycle(1, 9))
    w = feed_cycle(pl, 1)
    assert len(w) == 1 and w[0].ok and pl.counter.counts["cylinder_out_of_range"] == 1


def test_speed_or_cam_change_inside_window_rejected():
    pl = make(n_cycles=3, cam_tol_deg=1.0, speed_tol_rpm=30.0)
    w = []
    for c, ip in zip(range(1, 4), (10.0, 12.0, 14.0)):
        w += feed_cycle(pl, c, av=averages(c, intake_phase=ip))
    assert len(w) == 1 and not w[0].ok and "intake cam phase moved 4.00 deg" in w[0].status
    assert w[0].status.startswith("operating_point_change") and w[0].pressure_pa == {}
    for c, rpm in zip(range(4, 7), (1400.0, 1450.0, 1500.0)):
        w += feed_cycle(pl, c, av=averages(c, rpm=rpm), rpm=rpm)
    assert not w[1].ok and "speed moved 100.0 rpm" in w[1].status
    for c in range(7, 10):
        w += feed_cycle(pl, c, av=averages(c, exhaust_phase=5.0 + 0.5 * (c == 8)))
    assert w[2].ok  # 0.5 deg is inside the 1 deg tolerance
    assert pl.counter.counts["operating_point_change"] == 2


def test_operating_point_changed_flag_between_windows():
    pl = make(n_cycles=2)
    w = feed_cycle(pl, 1) + feed_cycle(pl, 2)
    w += feed_cycle(pl, 3, av=averages(3, intake_phase=20.0)) + feed_cycle(pl, 4, av=averages(4, intake_phase=20.0))
    w += feed_cycle(pl, 5, av=averages(5, intake_phase=20.0)) + feed_cycle(pl, 6, av=averages(6, intake_phase=20.0))
    assert [x.operating_point_changed for x in w] == [False, True, False]


def test_cycle_counter_reset():
    # the restart is adopted once the next cycle confirms it; its first cycle is not lost
    pl = make(n_cycles=1)
    feed_cycle(pl, 5000)
    w = feed_cycle(pl, 1)
    assert w == []
    w += feed_cycle(pl, 2)
    assert pl.counter.counts["cycle_counter_reset"] == 2          # once per stream
    assert [x.first_cycle for x in w] == [1, 2]


def test_burst_on_one_topic_does_not_drop_cycles():
    # the small averages overtake the large traces by more than max_pending cycles
    pl = make(n_cycles=1, max_pending_cycles=3)
    w = []
    for c in range(1, 11):
        w += pl.add_averages(averages(c)).windows
    for c in range(1, 11):
        w += feed_cycle(pl, c, skip_avg=True)
    assert [x.first_cycle for x in w] == list(range(1, 11)) and pl.counter.total() == 0


def test_dead_stream_does_not_stall():
    pl = make(n_cycles=1, max_pending_cycles=2, max_lead_cycles=8)
    w = []
    for c in range(1, 12):  # averages only: the trace stream is dead
        w += pl.add_averages(averages(c)).windows
    assert w == [] and pl.counter.counts["incomplete_cycle"] >= 2
