"""The on-line estimator against the core simulation used as a truth generator.

The truth runs use an exhaust-pipe HT multiplier and a piezo offset the
estimator must find, and a MAP that is off (initial guess only)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator

from helpers.truthgen import OFFSET_PA, make_window


@pytest.fixture(scope="module")
def windows(engine, sim):
    return {k: make_window(engine, sim, k) for k in ("eivc6", "decp19", "nvo24")}


@pytest.mark.parametrize("point", ["eivc6", "decp19", "nvo24"])
def test_converges_and_recovers_truth(engine, windows, point):
    w, truth = windows[point]
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False)).estimate(w)
    assert est.converged, est.status
    assert est.status.startswith("ok")
    assert abs(est.rgf - truth.rgf) < 0.003
    # auto-pegging recovers the unknown offset
    assert est.pegging_offset_pa == pytest.approx(OFFSET_PA, abs=300.0)
    # weakly determined: the TC reading moves ~1 K per 0.1 of multiplier
    assert est.exhaust_ht_multiplier == pytest.approx(1.6, rel=0.15)
    assert abs(est.airflow_mismatch) <= 5e-3
    assert est.trapped_air_kg + est.trapped_fuel_kg + est.trapped_residual_kg > 0


@pytest.mark.parametrize("mode", ["a", "c"])
def test_other_modes_on_eivc(engine, windows, mode):
    w, truth = windows["eivc6"]
    est = ResidualEstimator(engine, EstimatorConfig(resid_mode=mode, compute_sigma=False)).estimate(w)
    assert est.converged, est.status
    assert abs(est.rgf - truth.rgf) < 0.005


def test_known_pegging_and_warm_start(engine, windows):
    w, truth = windows["eivc6"]
    e = ResidualEstimator(engine, EstimatorConfig(pegging="known", known_offset_pa=OFFSET_PA,
                                                  compute_sigma=False))
    cold = e.estimate(w)
    assert cold.converged and abs(cold.rgf - truth.rgf) < 0.003
    w2 = dataclasses.replace(w, airflow_cyl_kg_s=w.airflow_cyl_kg_s * 1.002, t_exh_tc_k=w.t_exh_tc_k + 1.0)
    warm = e.estimate(w2, warm=cold)
    assert warm.converged
    assert warm.simulations < cold.simulations
    assert abs(warm.rgf - cold.rgf) < 0.01


def test_inconsistent_window_is_reported_failed(engine, windows):
    w, _ = windows["eivc6"]
    e = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False, max_iter=12))
    bad = e.estimate(dataclasses.replace(w, airflow_cyl_kg_s=w.airflow_cyl_kg_s * 4.0))
    assert not bad.converged and math.isnan(bad.rgf) and bad.status != "ok"
    nan = e.estimate(dataclasses.replace(w, pressure_pa=np.where(np.arange(w.pressure_pa.size) == 7, np.nan,
                                                                  w.pressure_pa)))
    assert not nan.converged and "invalid input" in nan.status
    slip = e.estimate(dataclasses.replace(w, map_pa=0.9))   # bar given instead of Pa
    assert not slip.converged and ("map_pa" in slip.status or "range" in slip.status)


def test_uncertainty_shrinks_with_input_uncertainty(engine, windows):
    from residual_estimator_ros.estimate.uncertainty import default_sigmas

    w, _ = windows["eivc6"]
    sig = default_sigmas()
    full = ResidualEstimator(engine, EstimatorConfig(sigmas=sig)).estimate(w)
    assert full.converged and 0.0 < full.rgf_sigma < 0.05
    # the published 1-sigma is the inputs' part and the structural part in quadrature
    ms = full.rgf_sigma_contributions["model_structure"]
    # the engine file's own structural 1-sigma (structural_uncertainty.rgf_sigma) when stated
    assert ms == engine.model_structure_sigma_rgf > 0.0
    assert full.rgf_sigma == pytest.approx(math.hypot(full.rgf_sigma_inputs, ms), rel=1e-12)
    inputs = [v for k, v in full.rgf_sigma_contributions.items() if k != "model_structure"]
    assert full.rgf_sigma_inputs == pytest.approx(math.sqrt(sum(v * v for v in inputs)), rel=1e-12)
    half = ResidualEstimator(engine, EstimatorConfig(sigmas={k: v / 2 for k, v in sig.items()})).estimate(w)
    assert half.rgf_sigma_inputs < 0.75 * full.rgf_sigma_inputs
    assert half.rgf_sigma == pytest.approx(math.hypot(half.rgf_sigma_inputs, ms), rel=1e-12)
    # the linearised airflow sensitivity agrees with a full re-solve
    e = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False))
    nominal = e.estimate(w)
    plus = e.estimate(dataclasses.replace(w, airflow_cyl_kg_s=w.airflow_cyl_kg_s * 1.01), warm=nominal)
    lin = full.rgf_sigma_contributions["airflow"]
    assert abs(plus.rgf - nominal.rgf) == pytest.approx(lin, rel=0.3, abs=5e-4)


def test_port_pressure_method(engine, sim):
    from helpers.truthgen import make_port_window

    w, truth = make_port_window(engine, sim, "eivc6")
    est = ResidualEstimator(engine, EstimatorConfig(method="port-pressure", compute_sigma=False)).estimate(w)
    assert est.converged, est.status
    assert abs(est.rgf - truth.rgf) < 0.003
    assert abs(est.airflow_mismatch) <= 5e-3
    # the same window without its port-pressure traces: the port-pressure method refuses it with the reason
    no_port = dataclasses.replace(w, p_int_port_pa=None, p_exh_port_pa=None)
    bad = ResidualEstimator(engine, EstimatorConfig(method="port-pressure", compute_sigma=False)).estimate(no_port)
    assert not bad.converged and "port pressure" in bad.status


def test_egr_burned_gas_fraction(engine, sim):
    w, truth = make_window(engine, sim, "eivc6", egr=0.10)
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False)).estimate(w)
    assert est.converged, est.status
    assert abs(est.rgf - truth.rgf) < 0.003
    bgf_true = truth.m_burned_ivc_kg / truth.m_trap_kg     # all burned gas at IVC
    assert est.burned_gas_fraction == pytest.approx(bgf_true, abs=0.003)
    assert est.burned_gas_fraction > est.rgf + 0.07
    assert est.rgf_no_fuel > est.rgf


@pytest.mark.parametrize("method", ["bdc_map", "exhaust_window"])
def test_classic_pegging_methods(engine, windows, method):
    from residual_estimator_ros.estimate import pegging as peg

    w, truth = windows["eivc6"]
    est = ResidualEstimator(engine, EstimatorConfig(pegging=method, compute_sigma=False)).estimate(w)
    assert est.converged, est.status
    th, p = w.theta_deg(), w.mean_trace()
    expected = (peg.peg_offset_bdc_map(th, p, w.map_pa) if method == "bdc_map"
                else peg.peg_offset_exhaust_window(th, p, w.pexh_pa))
    assert est.pegging_offset_pa == pytest.approx(expected)
    # a classic peg is off by kPa here (MAP is 2.5 kPa off, the exhaust stroke is not at P_exh):
    # the RGF follows the pegging error, unlike auto-pegging
    auto = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False)).estimate(w)
    assert abs(auto.rgf - truth.rgf) <= abs(est.rgf - truth.rgf) + 1e-3


def test_rgf_burned_species_definition(engine):
    """The published rgf is the burned-species RGF (CO2 sampling's and the test cell's), and lies
    below the not-fresh RGF by the carried-over unburned mixture (combustion efficiency < 1).
    Without blowby (it takes mostly unburned charge out before the exhaust, a second term)."""
    from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim

    engine = dataclasses.replace(engine, blowby_fraction=0.0)
    w, truth = make_window(engine, SingleCylinderSim(engine, step_deg=0.5), "eivc6")
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False)).estimate(w)
    assert est.converged, est.status
    rgf_b_true = (truth.m_burned_ivc_kg - truth.m_egr_kg) / truth.m_trap_kg
    assert est.rgf == pytest.approx(rgf_b_true, abs=0.003)
    assert est.rgf_burned == est.rgf           # the older field carries the same value
    eta = engine.combustion_efficiency
    assert eta < 1.0
    # residual mass times the unburned share of the exhaust gas, to first order
    assert est.rgf_not_fresh - est.rgf == pytest.approx((1.0 - eta) * est.rgf_not_fresh, rel=0.3)


@pytest.mark.parametrize("bounds", [(2.2, 5.0), (0.3, 1.15)])
def test_ht_multiplier_held_at_either_bound(engine, sim, bounds):
    """Truth made with multiplier 1.6: a range that excludes it holds the multiplier at the near
    bound (lower or upper) and reports the thermocouple miss with the sign of that bound."""
    w, truth = make_window(engine, sim, "eivc6")
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False, fallbacks=(), ht_exh_mult_bounds=bounds,
                                                    t_exh_unmatched_max_k=50.0)).estimate(w)
    assert est.converged, est.status
    near = bounds[0] if bounds[0] > 1.6 else bounds[1]
    assert est.exhaust_ht_multiplier == pytest.approx(near, rel=1e-6)
    assert "held at its bound" in est.status
    # more pipe heat transfer than the truth's: the simulated thermocouple reads cold, and hot with less
    assert (est.exhaust_temperature_mismatch_k < 0) == (near > 1.6)


def test_large_linearised_sensitivity_is_re_solved(engine, windows, monkeypatch):
    """A 1-sigma contribution above sigma_verify_rgf is re-computed by warm re-solves at +/- its
    1-sigma. Where the fit is well conditioned both ways agree; a linearised value made 50 times
    too large (as the implicit-function derivative can be near a poorly conditioned fit) is
    replaced by the re-solved one, and the status says so."""
    w, _ = windows["eivc6"]
    sig = {"airflow": 0.01, "t_exh": 20.0, "compression_ratio": 0.1}
    lin = ResidualEstimator(engine, EstimatorConfig(sigmas=sig, sigma_verify_rgf=math.inf)).estimate(w)
    allv = ResidualEstimator(engine, EstimatorConfig(sigmas=sig, sigma_verify_rgf=0.0)).estimate(w)
    assert lin.converged and allv.converged and "re-solved" not in lin.status
    assert "re-solved" in allv.status and allv.rgf == lin.rgf
    for k in sig:
        assert allv.rgf_sigma_contributions[k] == pytest.approx(lin.rgf_sigma_contributions[k], rel=0.3, abs=5e-4), k

    real = ResidualEstimator._sensitivities

    def inflated(self, *a, **kw):
        s = real(self, *a, **kw)
        s["airflow"] *= 50.0
        return s

    monkeypatch.setattr(ResidualEstimator, "_sensitivities", inflated)
    fixed = ResidualEstimator(engine, EstimatorConfig(sigmas=sig)).estimate(w)
    assert fixed.converged and "re-solved" in fixed.status and "airflow" in fixed.status
    assert fixed.rgf_sigma_contributions["airflow"] == pytest.approx(lin.rgf_sigma_contributions["airflow"],
                                                                     rel=0.3, abs=5e-4)
    assert fixed.simulations > lin.simulations     # the re-solves are counted


@pytest.mark.parametrize("exc", [ZeroDivisionError("division by zero"), FloatingPointError("diverged")])
def test_failed_perturbed_simulation_leaves_the_estimate_with_a_reason(engine, windows, monkeypatch, exc):
    """A perturbed simulation of the 1-sigma can fail where the nominal converged (a division by
    zero in the cycle kernel was seen at a diesel point with input errors): the estimate is kept,
    its 1-sigma is NaN, and the status says why; nothing raises."""
    w, _ = windows["eivc6"]

    def failing(self, *a, **kw):
        raise exc

    monkeypatch.setattr(ResidualEstimator, "_sensitivities", failing)
    e = ResidualEstimator(engine, EstimatorConfig()).estimate(w)
    assert e.converged and 0.0 < e.rgf < 1.0
    assert math.isnan(e.rgf_sigma) and f"uncertainty not available: {type(exc).__name__}" in e.status
