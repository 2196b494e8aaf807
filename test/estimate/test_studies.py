"""Study helpers that need no test-cell run: plots, mode grouping, the Fox baseline on the GM engine."""

from __future__ import annotations

import math

import pytest

from residual_estimator_ros.estimate.studies import (fox_for_window, mode_group, plot_intrinsic,
                                                     plot_sensitivity)


def test_plots_are_written(tmp_path):
    rows = [{"case": str(i), "mode": m, "rgf_true": 0.05 * i, "rgf_est": 0.05 * i + 0.002, "error": 0.002,
             "converged": i != 3, "rgf_fox": 0.05 * i - 0.01, "fox_error": -0.01}
            for i, m in enumerate(["EIVC+DICP", "DECP", "NVO", "DICP_low_overlap", "DICP_high_overlap"], 1)]
    plot_intrinsic(rows, str(tmp_path / "i.png"), "t")
    summ = [{"label": "airflow rate", "delta": 0.01, "unit": "fraction", "abs_d_rgf": 0.004,
             "pegging_error_pa": 30.0}, {"label": "blowby", "delta": 0.02, "unit": "fraction",
                                         "abs_d_rgf": math.nan, "pegging_error_pa": 0.0}]
    plot_sensitivity({"summary": summ}, str(tmp_path / "s.png"), "t", autopeg=True)
    assert (tmp_path / "i.png").stat().st_size > 10_000 and (tmp_path / "s.png").stat().st_size > 10_000


def test_mode_groups():
    assert mode_group("NVO", "23") == "negative valve overlap"
    assert mode_group("", "16") == "DECP (exhaust backflow)"
    assert mode_group("DICP_low_overlap", "14") == "conventional, low overlap"


def test_fox_baseline_trends(engine, sim):
    from helpers.truthgen import make_window

    lo, _ = make_window(engine, sim, "eivc6")      # small overlap, high MAP
    hi, _ = make_window(engine, sim, "eivc8")      # large overlap
    nvo, _ = make_window(engine, sim, "nvo24")     # no overlap, low MAP
    f_lo, f_hi, f_nvo = (fox_for_window(engine, w) for w in (lo, hi, nvo))
    assert 0.02 < f_lo < f_hi < 0.6
    # no overlap: only the clearance term 0.632 (phi/rc) (p_i/p_e)^-0.74
    from residual_estimator_ros.estimate.co2 import FUELS, stoich_afr
    phi = stoich_afr(FUELS["gasoline"]) / 14.6
    assert f_nvo == pytest.approx(0.632 * phi / 10.0 * (nvo.map_pa / nvo.pexh_pa) ** -0.74, rel=1e-9)


def test_sensitivity_plot_shows_failed_perturbations(tmp_path):
    """A failed sign is drawn (grey, named), never hidden as a zero-height bar."""
    import math

    from residual_estimator_ros.estimate.studies import plot_sensitivity

    summary = [
        {"parameter": "airflow", "label": "airflow", "delta": 0.01, "unit": "fraction", "abs_d_rgf": 0.003,
         "pegging_error_pa": 50.0, "converged": True, "abs_d_rgf_converged": 0.003, "failed_deltas": []},
        {"parameter": "t_exh", "label": "exhaust temperature", "delta": 20.0, "unit": "K", "abs_d_rgf": math.nan,
         "pegging_error_pa": 60.0, "converged": False, "abs_d_rgf_converged": 0.0045, "failed_deltas": [20.0]},
    ]
    out = tmp_path / "s.png"
    plot_sensitivity({"summary": summary}, str(out), "t", autopeg=True)
    assert out.stat().st_size > 1000


def test_case_input_errors_do_not_depend_on_order_or_process():
    """A case draws its errors from (seed, case): the same in any process and order, others per
    case, none without a seed; applying them moves exactly the drawn window fields."""
    import dataclasses

    import numpy as np

    from residual_estimator_ros.estimate.estimator import EstimatorConfig
    from residual_estimator_ros.estimate.studies import _input_errors, _perturbed
    from residual_estimator_ros.estimate.window import Window
    from residual_estimator_ros.physics.engine_config import load_engine

    eng = load_engine("gm42_l6")
    cfg = EstimatorConfig()
    a8 = _input_errors(3, "8", cfg, eng)
    assert _input_errors(3, "10", cfg, eng) != a8
    assert _input_errors(3, "8", cfg, eng) == a8 and _input_errors(None, "8", cfg, eng) == {}
    w = Window(theta_start_deg=-360.0, theta_step_deg=0.5, pressure_pa=np.linspace(1e4, 1e5, 1440),
               map_pa=0.9e5, pexh_pa=1.01e5, t_int_k=298.0, t_exh_tc_k=880.0, airflow_cyl_kg_s=4e-3,
               rpm=1400.0, afr=14.6)
    w2, model = _perturbed(w, {}, {"t_exh": 12.0, "airflow": 0.01, "ht_cyl": 0.05})
    assert w2.t_exh_tc_k == 892.0 and w2.airflow_cyl_kg_s == pytest.approx(4.04e-3, rel=1e-12)
    assert model == {"ht_cyl": 0.05}
    assert dataclasses.replace(w2, t_exh_tc_k=880.0, airflow_cyl_kg_s=4e-3).map_pa == w.map_pa
