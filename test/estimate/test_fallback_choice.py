"""Which fallback set-up is taken when the configured one fails (EstimatorConfig.fallback_choice),
and the pre-IVC pressure mismatch every estimate reports.

The choice is tested with the fits replaced by prepared results (which set-up converges, and how
far its simulated intake stroke is from the measured trace); the mismatch itself against the
core simulation used as its own truth, where the fitted intake stroke must be the measured one."""

from __future__ import annotations

import math
import types

import pytest

from residual_estimator_ros.estimate.estimator import Estimate, EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.options import FallbackChoice

from helpers.truthgen import make_window

# set-up (resid_mode, bc_max_area_scale) -> (RGF, pre-IVC mismatch Pa); None = does not converge
_FITS = {("bc", 3.0): None, ("bc", 30.0): (0.094, 10.0e3), ("c", 3.0): None, ("a", 3.0): (0.083, -0.3e3)}


def _fake_fit(self, window, warm, model):
    """A prepared fit per set-up instead of the solve (no simulation)."""
    key = (str(self.config.resid_mode), self.config.bc_max_area_scale)
    res = _FITS[key]
    if res == "suspect":      # converged, then refused by a plausibility check
        return Estimate.failed(f"suspect: gain check ({key[0]}, area {key[1]:g})", 0, 0, 0, "cylinder-pressure",
                               simulations=10, suspect=True), None
    if res is None:
        return Estimate.failed(f"not converged ({key[0]}, area {key[1]:g})", 0, 0, 0, "cylinder-pressure",
                               simulations=10), None
    e = Estimate(0, 0, 0, "cylinder-pressure", rgf=res[0], converged=True, status="ok", simulations=20,
                 pre_ivc_pressure_mismatch_pa=res[1])
    e.solver_state = types.SimpleNamespace(overrides=None)
    return e, None


@pytest.fixture
def window(engine, sim):
    return make_window(engine, sim, "eivc6")[0]


@pytest.fixture
def fake_fits(monkeypatch):
    monkeypatch.setattr(ResidualEstimator, "_fit_once", _fake_fit)


def test_first_converging_fallback_is_taken_with_first(engine, window, fake_fits):
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False, fallback_choice="first")).estimate(window)
    assert est.converged and est.rgf == pytest.approx(0.094)
    assert "[fallback {'bc_max_area_scale': 30.0} after: not converged (bc, area 3)]" in est.status
    assert est.solver_state.overrides == {"bc_max_area_scale": 30.0}
    assert est.simulations == 10 + 20          # the configured set-up and the first fallback


def test_pre_ivc_choice_takes_the_fallback_closest_to_the_measured_intake_stroke(engine, window, fake_fits):
    cfg = EstimatorConfig(compute_sigma=False)
    assert cfg.fallback_choice == FallbackChoice.PRE_IVC_PRESSURE     # the default
    est = ResidualEstimator(engine, cfg).estimate(window)
    assert est.converged and est.rgf == pytest.approx(0.083)
    assert ("chosen by the pre-IVC pressure (-0.3 kPa; tried, kPa: bc_max_area_scale=30 +10.0, resid_mode=c n.c., "
            "resid_mode=a -0.3)") in est.status
    assert est.solver_state.overrides == {"resid_mode": "a"}
    assert est.simulations == 10 + 20 + 10 + 20   # every fallback fitted


def test_pre_ivc_choice_reports_the_configured_failure_when_no_fallback_converges(engine, window, monkeypatch,
                                                                                  fake_fits):
    monkeypatch.setitem(_FITS, ("bc", 30.0), None)
    monkeypatch.setitem(_FITS, ("a", 3.0), None)
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False, fallback_choice="pre-ivc-pressure")
                            ).estimate(window)
    assert not est.converged and math.isnan(est.rgf)
    assert est.status == "not converged (bc, area 3)"


@pytest.mark.parametrize("choice", ["first", "pre-ivc-pressure"])
def test_a_suspect_configured_fit_gets_the_fallbacks(engine, window, monkeypatch, fake_fits, choice):
    """A fit refused by a plausibility check may sit in a wrong basin of its set-up: a fallback
    that converges and passes every check is taken, and the status says what it replaced."""
    monkeypatch.setitem(_FITS, ("bc", 3.0), "suspect")
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False, fallback_choice=choice)).estimate(window)
    assert est.converged and not est.suspect
    assert "after: suspect: gain check (bc, area 3)]" in est.status


def test_suspect_everywhere_is_reported_suspect(engine, window, monkeypatch, fake_fits):
    """Data that fail the checks in every set-up: the configured set-up's suspect estimate, NaN."""
    for key in _FITS:
        monkeypatch.setitem(_FITS, key, "suspect")
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False)).estimate(window)
    assert est.suspect and not est.converged and math.isnan(est.rgf)
    assert est.status == "suspect: gain check (bc, area 3)"


@pytest.mark.parametrize("bad", [(-10.0, -30.0), (-10.0, 5.0), (0.0, 0.0)])
def test_pre_ivc_window_must_lie_before_ivc(bad):
    with pytest.raises(ValueError, match="pre_ivc_window_deg"):
        EstimatorConfig(pre_ivc_window_deg=bad)


def test_unknown_fallback_choice_is_refused():
    with pytest.raises(ValueError, match="fallback_choice must be one of"):
        EstimatorConfig(fallback_choice="best")


def test_pre_ivc_mismatch_vanishes_against_the_core_as_its_own_truth(engine, window):
    """The truth trace is the core's own at a known intake pressure: the fit that recovers the
    residual also reproduces the intake stroke (the mismatch is the pressure target's order)."""
    est = ResidualEstimator(engine, EstimatorConfig(compute_sigma=False, fallbacks=())).estimate(window)
    assert est.converged, est.status
    assert abs(est.pre_ivc_pressure_mismatch_pa) < 300.0


def test_cost_record_adds_time_simulations_and_cycles():
    from residual_estimator_ros.estimate.estimator import _Cost

    a = Estimate(0, 0, 0, "cylinder-pressure", simulations=10, sim_cycles=40, elapsed_s=1.5)
    b = Estimate(0, 0, 0, "cylinder-pressure", simulations=3, sim_cycles=7, elapsed_s=0.25)
    total = _Cost() + _Cost.of(a) + _Cost.of(b)
    assert total == _Cost(1.75, 13, 47)
    total.record_on(b)
    assert (b.elapsed_s, b.simulations, b.sim_cycles) == (1.75, 13, 47)
