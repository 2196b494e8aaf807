"""Regression of the tables: exact recovery, smoothing of thin data, input checks."""

import numpy as np
import pytest

from residual_estimator_ros.rtmodel.fit import FitData, fit_model, compare_forms, best_form
from residual_estimator_ros.rtmodel.grid import MapGrid
from residual_estimator_ros.rtmodel.sources import SyntheticSource
from residual_estimator_ros.rtmodel.sweep import evaluate_point
from helpers.rt_helpers import random_model


def data_from_model(m, p_int, p_exh=(1.0e5, 1.08e5), drop=()):
    """Noise-free data of model m at its nodes and the given pressures; drop: (k, i, j) nodes left out."""
    rows = []
    for k, r in enumerate(m.rpm):
        for i, a in enumerate(m.intake_phase_deg):
            for j, b in enumerate(m.exhaust_phase_deg):
                if (k, i, j) in drop:
                    continue
                for pi in p_int:
                    for pe in p_exh:
                        rows.append((r, a, b, pi, pe, m.evaluate(r, a, b, pi, pe)[0]))
    return FitData(*map(np.array, zip(*rows)))


@pytest.mark.parametrize("form", ["fox", "fox_ratio", "flow_ratio", "flow", "flow_log"])
def test_exact_data_recover_the_tables(form):
    m = random_model(form, seed=11)
    d = data_from_model(m, [3.5e4, 5e4, 6.5e4, 8e4, 9.5e4])
    fit = fit_model(d, m.rpm, m.intake_phase_deg, m.exhaust_phase_deg, form=form, lam=1e-12)
    assert np.max(np.abs(fit.coef - m.coef)) < 1e-7
    assert fit.provenance["fit"]["stats_in_sample"]["max_abs"] < 1e-9


def test_off_node_data_fit_the_interpolated_model():
    m = random_model("flow_ratio", seed=12)
    rng = np.random.default_rng(0)
    n = 400
    k = rng.integers(0, m.rpm.size, n)
    X = (m.rpm[k], rng.uniform(0, 40, n), rng.uniform(0, 40, n), rng.uniform(3.5e4, 9.5e4, n),
         rng.uniform(1e5, 1.1e5, n))
    d = FitData(*X, m.evaluate_many(*X)[0])
    fit = fit_model(d, m.rpm, m.intake_phase_deg, m.exhaust_phase_deg, form="flow_ratio", lam=1e-12)
    assert np.max(np.abs(fit.coef - m.coef)) < 1e-6


def test_empty_and_thin_nodes_are_filled_from_neighbours():
    # A smooth underlying source; remove all data at two nodes and leave a third with one pressure.
    src = SyntheticSource()
    g = MapGrid(rpm=[1500, 2500], intake_phase_deg=[0, 10, 20, 30], exhaust_phase_deg=[0, 10, 20, 30],
                p_int_pa=[3e4, 5e4, 7e4, 9e4], p_exh_pa=[1e5])
    recs = [evaluate_point(src, p) for p in g.points()
            if (p.intake_phase_deg, p.exhaust_phase_deg) not in {(10, 10), (20, 20)}
            and not (p.intake_phase_deg == 10 and p.exhaust_phase_deg == 20 and p.p_int_pa != 5e4)]
    d = FitData.from_records(recs)
    full = FitData.from_records([evaluate_point(src, p) for p in g.points()])
    m = fit_model(d, g.rpm, g.intake_phase_deg, g.exhaust_phase_deg, form="fox", lam=1e-4)
    per = m.provenance["fit"]["per_speed"][0]
    assert per["empty_nodes"] == 2 and per["thin_nodes"] == 3
    pred, ok = m.evaluate_many(full.rpm, full.intake_phase_deg, full.exhaust_phase_deg, full.p_int_pa,
                               full.p_exh_pa)
    err = pred - full.rgf
    empty = np.isin(full.intake_phase_deg, [10, 20]) & (full.intake_phase_deg == full.exhaust_phase_deg)
    thin = (full.intake_phase_deg == 10) & (full.exhaust_phase_deg == 20)
    # Nodes without data are outside the mapped domain below the top pressure: flagged, not silently guessed.
    assert not ok[empty & (full.p_int_pa < 9e4)].any()
    assert ok[empty & (full.p_int_pa == 9e4)].all()
    # The single point at the thin node sets its lower limit: 5e4 in range, 3e4 flagged.
    assert ok[thin & (full.p_int_pa == 5e4)].all() and not ok[thin & (full.p_int_pa == 3e4)].any()
    # Filled nodes are predicted within 1.5 % RGF from their neighbours (smooth source), the rest closely.
    assert np.max(np.abs(err[ok])) < 0.015
    assert np.max(np.abs(err[ok & ~empty & ~thin])) < 0.005


def test_smoothing_does_not_bias_well_determined_nodes():
    m = random_model("fox_ratio", seed=13)
    d = data_from_model(m, [3.5e4, 5e4, 6.5e4, 8e4, 9.5e4])
    fit = fit_model(d, m.rpm, m.intake_phase_deg, m.exhaust_phase_deg, form="fox_ratio", lam=1e-4)
    assert fit.provenance["fit"]["stats_in_sample"]["max_abs"] < 2e-3


def test_max_rgf_filter_and_domain_lower_limit():
    src = SyntheticSource(base_overlap_deg=30.0)
    g = MapGrid(rpm=[1000, 2000], intake_phase_deg=[0, 20, 40], exhaust_phase_deg=[0, 20, 40],
                p_int_pa=[3e4, 4.5e4, 6e4, 7.5e4, 9e4], p_exh_pa=[1e5])
    d = FitData.from_records([evaluate_point(src, p) for p in g.points()])
    assert d.rgf.max() > 0.4
    m = fit_model(d, g.rpm, g.intake_phase_deg, g.exhaust_phase_deg, form="flow", max_rgf=0.4)
    fitp = m.provenance["fit"]
    assert fitp["n_points_used"] == int(np.sum(d.rgf <= 0.4)) < fitp["n_points_offered"] == len(d)
    # At the node with the most overlap the lowest usable MAP is above the grid minimum ...
    assert m.p_int_min_pa[0, 2, 2] > 3e4 and m.p_int_min_pa[0, 0, 0] == pytest.approx(3e4)
    # ... and an input below it is raised to it and flagged.
    r_lo, ok_lo = m.evaluate(1000, 40, 40, 3e4, 1e5)
    r_at, ok_at = m.evaluate(1000, 40, 40, m.p_int_min_pa[0, 2, 2], 1e5)
    assert not ok_lo and ok_at and r_lo == r_at


def test_bad_data_are_rejected_with_reasons():
    m = random_model("fox", seed=1)
    d = data_from_model(m, [4e4, 6e4, 8e4])
    with pytest.raises(ValueError, match="speeds not in the calibration"):
        fit_model(d, [1000.0, 2500.0, 3000.0], m.intake_phase_deg, m.exhaust_phase_deg)
    with pytest.raises(ValueError, match="no mapping data at 1500"):
        fit_model(d, [1000.0, 1500.0, 2000.0, 3000.0], m.intake_phase_deg, m.exhaust_phase_deg)
    with pytest.raises(ValueError, match="outside the phase grid"):
        fit_model(d, m.rpm, [0.0, 20.0], m.exhaust_phase_deg)
    d.rgf[0] = 1.2
    with pytest.raises(ValueError, match=r"outside \[0, 1\)"):
        fit_model(d, m.rpm, m.intake_phase_deg, m.exhaust_phase_deg)


def test_one_pressure_per_node_is_undetermined():
    m = random_model("fox", seed=1)
    d = data_from_model(m, [6e4], p_exh=(1e5,))
    with pytest.raises(ValueError, match="undetermined"):
        fit_model(d, m.rpm, m.intake_phase_deg, m.exhaust_phase_deg, form="fox")


def test_compare_forms_picks_the_form_that_generated_the_data():
    m = random_model("flow_ratio", seed=21)
    train = data_from_model(m, [3e4, 5e4, 7e4, 9e4])
    rng = np.random.default_rng(3)
    n = 200
    k = rng.integers(0, m.rpm.size, n)
    X = (m.rpm[k], rng.uniform(0, 40, n), rng.uniform(0, 40, n), rng.uniform(3e4, 9e4, n), np.full(n, 1.04e5))
    test = FitData(*X, m.evaluate_many(*X)[0])
    c = compare_forms(train, test, m.rpm, m.intake_phase_deg, m.exhaust_phase_deg, ["fox", "flow_ratio"])
    assert best_form(c) == "flow_ratio"
    assert c["flow_ratio"]["heldout"]["rms"] < 1e-4 < c["fox"]["heldout"]["rms"]
