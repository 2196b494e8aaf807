"""Round trip: a test-cell record written as MDF4 by asammdf -> rgf import -> the estimator graph
-> rgf export -> read back with asammdf: the same numbers as published on the graph.

Also the bag that `rgf import` writes (the same messages a test cell would publish) and the
export's bad-input and nothing-half-written cases."""

from __future__ import annotations


import numpy as np
import pytest

from residual_estimator_ros.cli import main as rgf
from residual_estimator_ros.nodes.common import TOPIC_TYPES, relative_to

from helpers.topics import AVERAGES, ESTIMATE, PRESSURE, REALTIME
from helpers.mdfcell import map_for, physics_record, synthetic_record, write_kibox_mdf4

pytestmark = pytest.mark.ros
NCYL = 2


def bag_messages(bag, topic):
    from rclpy.serialization import deserialize_message

    from residual_estimator_ros.nodes.common import msg_class
    from residual_estimator_ros.replay import BagReader

    cls = msg_class(TOPIC_TYPES[relative_to(topic, "/")])
    return [deserialize_message(m.data, cls) for m in BagReader(bag).messages([topic])]


def test_rgf_import_writes_the_test_cell_messages(tmp_path, capsys):
    rec = synthetic_record(n_cycles=3, ncyl=NCYL)
    f = write_kibox_mdf4(rec, tmp_path / "cell.mf4")
    cmap = map_for("kibox_like", NCYL, tmp_path)
    assert rgf(["import", str(f), "--map", str(cmap), "--bag", str(tmp_path / "bag")]) == 0
    ps = bag_messages(tmp_path / "bag", PRESSURE)
    av = bag_messages(tmp_path / "bag", AVERAGES)
    assert [(m.cycle, m.cylinder) for m in ps] == [(c, k) for c in (1, 2, 3) for k in (1, 2)]
    for m in ps:
        np.testing.assert_allclose(m.pressure_pa, rec.pressure_pa[m.cycle - 1, m.cylinder - 1], rtol=1e-12)
        assert m.sensor_id == f"AD/PCYL_{m.cylinder}" and m.theta_start_deg == -360.0 and not m.pegged
    assert [m.intake_manifold_pressure_pa for m in av] == pytest.approx(list(rec.map_pa), rel=1e-12)
    assert [m.exhaust_temperature_k for m in av] == pytest.approx(list(rec.t_exh_tc_k), rel=1e-12)
    # bad input: nothing written, the channel named, exit code 2
    bad = write_kibox_mdf4(rec, tmp_path / "bad.mf4", drop=("CD/AIRFLOW",))
    assert rgf(["import", str(bad), "--map", str(cmap), "--bag", str(tmp_path / "bag2")]) == 2
    assert "'CD/AIRFLOW': channel not in the file" in capsys.readouterr().err
    assert not (tmp_path / "bag2").exists() and not list(tmp_path.glob(".bag2*"))


@pytest.mark.slow
def test_mdf4_import_estimate_export_round_trip(ros_context, tmp_path):
    from asammdf import MDF
    from rclpy.node import Node
    from residual_estimator_msgs.msg import RealTimeRgf, ResidualEstimate

    from residual_estimator_ros.nodes.graph import Graph

    from helpers.rosutil import Collector, wait_for

    rec = physics_record(n_cycles=20, ncyl=NCYL)
    f = write_kibox_mdf4(rec, tmp_path / "cell.mf4")
    cmap = map_for("kibox_like", NCYL, tmp_path)
    params = {
        # import mode of the player: the MDF4 file through the channel map
        "rgf_player": {"bag": str(f), "channel_map": str(cmap), "rate": 0.0, "wait_for_subscribers": 2},
        "rgf_window": {"ingest.n_cylinders": NCYL, "window.n_cycles": 10},
        "rgf_estimator": {"engine": "gm42_l6", "n_cylinders": NCYL, "cylinders": [1], "skip_when_busy": False},
        "rgf_recorder": {"output_dir": str(tmp_path), "bag_name": "session", "chunk_interval_s": 0.1},
    }
    g = Graph(ros_context, ["player", "window", "estimator", "rtmodel", "recorder"], params)
    watch = Node("watch", context=ros_context)
    est = Collector(watch, ResidualEstimate, ESTIMATE)
    rts = Collector(watch, RealTimeRgf, REALTIME)
    ex = g._executor()
    ex.add_node(watch)
    try:
        wait_for(lambda: len([m for m in est.msgs if m.cylinder == 0]) >= 2 and len(rts.msgs) >= 20,
                 lambda: ex.spin_once(timeout_sec=0.05), timeout_s=600.0, what="two windows estimated")
    finally:
        ex.remove_node(watch)
        g.close()
    bag = tmp_path / "session"
    out_mf4, out_csv = tmp_path / "results.mf4", tmp_path / "results.csv"
    assert rgf(["export", str(bag), "--mdf4", str(out_mf4), "--csv", str(out_csv)]) == 0

    mdf = MDF(str(out_mf4))
    cyc = mdf.get("RGF_RT").timestamps
    assert list(cyc) == list(range(1, 21))
    g0 = mdf.groups[0].channels[mdf.masters_db[0]]
    assert g0.name == "cycle" and g0.sync_type == 4
    # cycle averages: the record's numbers, through bar/kPa/degC/kg/h and back
    np.testing.assert_allclose(mdf.get("MAP").samples, rec.map_pa, rtol=1e-12)
    np.testing.assert_allclose(mdf.get("T_EXH").samples, rec.t_exh_tc_k, rtol=1e-12)
    np.testing.assert_allclose(mdf.get("AIRFLOW").samples, rec.airflow_kg_s, rtol=1e-12)
    assert mdf.get("MAP").unit == "Pa" and "intake manifold" in mdf.get("MAP").comment
    # real-time RGF: exactly what the rtmodel node published
    rt = {int(m.cycle): m.rgf for m in rts.msgs}
    np.testing.assert_array_equal(mdf.get("RGF_RT").samples, [rt[c] for c in range(1, 21)])
    # estimates: exactly what the estimator published, on every cycle of its window
    e0 = {int(m.first_cycle): m for m in est.msgs if m.cylinder == 0}
    assert set(e0) == {1, 11}
    for first, m in e0.items():
        assert m.converged, m.status
        assert abs(m.rgf_burned - rec.rgf_true[0]) < 0.02 or abs(m.rgf - rec.rgf_true[0]) < 0.02
        sel = slice(first - 1, first + 9)
        np.testing.assert_array_equal(mdf.get("RGF_EST_0").samples[sel], m.rgf)
        np.testing.assert_array_equal(mdf.get("RGF_EST_SIGMA_0").samples[sel], m.rgf_sigma)
        np.testing.assert_array_equal(mdf.get("RGF_EST_LO_0").samples[sel], m.rgf - m.rgf_sigma)
        np.testing.assert_array_equal(mdf.get("EST_CONVERGED_0").samples[sel], 1.0)
        assert mdf.get("EST_STATUS_0").samples[first - 1] == m.status.encode()
    mdf.close()
    # the CSV holds the same numbers (repr of float64 round-trips exactly)
    import csv

    rows = list(csv.reader(out_csv.open()))
    head = rows[0]
    col = {h.split(" [")[0]: j for j, h in enumerate(head)}
    assert head[col["RGF_EST_0"]] == "RGF_EST_0 [1]"
    for r in rows[1:]:
        c = int(r[0])
        assert float(r[col["RGF_RT"]]) == rt[c]
        m = e0[1 if c <= 10 else 11]
        assert float(r[col["RGF_EST_0"]]) == m.rgf and r[col["EST_STATUS_0"]] == m.status


def test_export_bad_input_and_nothing_half_written(tmp_path, capsys, monkeypatch):
    assert rgf(["export", str(tmp_path / "nope"), "--mdf4", str(tmp_path / "o.mf4")]) == 2
    assert "bag not found" in capsys.readouterr().err
    # a bag with nothing to export (pressure only)
    rec = synthetic_record(n_cycles=2, ncyl=NCYL)
    f = write_kibox_mdf4(rec, tmp_path / "cell.mf4")
    assert rgf(["import", str(f), "--map", str(map_for("kibox_like", NCYL, tmp_path)), "--bag",
                str(tmp_path / "bag")]) == 0
    out = tmp_path / "o.mf4"
    assert rgf(["export", str(tmp_path / "bag"), "--mdf4", str(out), "--csv", str(tmp_path / "o.csv")]) == 0
    # a writer failing half-way leaves neither the target nor its temporary file
    import asammdf

    def broken_save(self, dst, *a, **k):
        open(dst, "wb").write(b"half")
        raise OSError("disk full")

    monkeypatch.setattr(asammdf.MDF, "save", broken_save)
    out2 = tmp_path / "o2.mf4"
    assert rgf(["export", str(tmp_path / "bag"), "--mdf4", str(out2)]) == 2
    err = capsys.readouterr().err
    assert "MDF4 export failed (OSError: disk full); nothing written" in err and str(out2) in err
    assert not out2.exists() and sorted(p.name for p in tmp_path.glob("*o2*")) == []
