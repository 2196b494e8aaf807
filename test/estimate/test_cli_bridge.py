"""rgf estimate on a test-cell record file, and the record -> window bridge.

The record is synthesised from the core simulation (all six cylinders equal)
in the test cell's own file format, so no multi-cylinder run is needed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from helpers.truthgen import OFFSET_PA, make_window


@pytest.fixture(scope="module")
def record_file(engine, sim, tmp_path_factory):
    from residual_estimator_ros.testcell.sensors import RECORD_ARRAYS, TestCellRecord

    w, res = make_window(engine, sim, "eivc6")
    nc, ncyl, ns = 3, 6, w.pressure_pa.size
    arrays = {k: np.zeros({"c": (nc,), "cn": (nc, ncyl), "cns": (nc, ncyl, ns), "n": (ncyl,)}[d])
              for k, d in RECORD_ARRAYS.items()}
    arrays["cycle"] = np.arange(10, 10 + nc, dtype=np.int64)
    arrays["pressure_pa"][:] = w.pressure_pa
    arrays["pressure_offset_pa"][:] = OFFSET_PA
    for k, v in (("map_pa", w.map_pa), ("pexh_pa", w.pexh_pa), ("t_int_k", w.t_int_k),
                 ("t_exh_tc_k", w.t_exh_tc_k), ("airflow_kg_s", 6 * w.airflow_cyl_kg_s),
                 ("fuel_flow_kg_s", 6 * w.airflow_cyl_kg_s / 14.6), ("rpm", w.rpm),
                 ("intake_phase_deg", w.intake_phase_deg), ("exhaust_phase_deg", w.exhaust_phase_deg),
                 ("rgf_true", res.rgf)):
        arrays[k][:] = v
    arrays["rgf_true_per_cyl"][:] = res.rgf
    rec = TestCellRecord(engine="gm42_l6", case="synthetic", n_cylinders=6, theta_start_deg=-360.0,
                         theta_step_deg=0.5, fuel="gasoline", afr=14.6, arrays=arrays,
                         meta={"op": {"intake_cam": "eivc", "exhaust_cam": "standard", "mode": "EIVC+DICP"}})
    path = rec.save(tmp_path_factory.mktemp("rec") / "synthetic.npz")
    return path, res.rgf, w.airflow_cyl_kg_s


def test_window_from_record(record_file):
    from residual_estimator_ros.estimate.testcell_bridge import load_record, window_from_record

    path, rgf, airflow_cyl_kg_s = record_file
    w, truth = window_from_record(load_record(str(path)), cylinder=3, first=1, last=2)
    assert w.cylinder == 3 and (w.first_cycle, w.last_cycle) == (11, 12)
    # The record holds the engine's airflow (6 cylinders); the window holds one cylinder's.
    assert w.airflow_cyl_kg_s == pytest.approx(airflow_cyl_kg_s, rel=1e-12)
    assert truth.rgf == pytest.approx(rgf) and truth.pegging_offset_pa == pytest.approx(OFFSET_PA)
    assert w.afr_value() == pytest.approx(14.6)
    with pytest.raises(ValueError):
        window_from_record(load_record(str(path)), cylinder=9)


def test_rgf_estimate_cli(record_file, capsys):
    from residual_estimator_ros.cli import main

    path, rgf, _airflow = record_file
    rc = main(["estimate", "--record", str(path), "--no-sigma", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["converged"]
    assert abs(out["rgf"] - rgf) < 0.003 and out["rgf_true"] == pytest.approx(rgf)
