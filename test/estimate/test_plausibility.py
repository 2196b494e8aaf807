"""Plausibility checks of converged estimates (estimate/plausibility.py and its hook).

The three wrong-but-converged cases of issue 15 (a 10 deg TDC phasing error, a pressure
gain of 1.3, heavy Gaussian noise) must be refused (converged = false, suspect, the check
named in the status); the same window without the error must still converge. The pure
checks are tested first on a polytropic trace with a known answer.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from residual_estimator_ros.estimate import plausibility as pl


# ------------------------------------------------------------------ pure checks
def _polytropic(n_c=1.32, n_e=1.28, step=0.5, cr=10.0):
    """A closed-cycle trace with exponents n_c / n_e, a pressure jump at TDC (no burn model)."""
    th = np.arange(-360.0, 360.0, step)
    r = np.radians(th)
    v = 1.0 + 0.5 * (cr - 1.0) * (1.0 - np.cos(r))          # V / V_c, slider-crank-free (exact enough)
    p = np.where(th <= 0.0, 1.0e5 * (cr / v) ** n_c, 3.0e5 * (cr / v) ** n_e)
    p = np.where(np.abs(th) > 180.0, 1.0e5, p)
    return th, p, v * 5e-5


def _assess(pm, ps, th, v, **cfg):
    return pl.assess(th, pm, v, th, ps, v, (-150.0, -60.0), -90.0, 30.0, pl.PlausibilityConfig(**cfg))


def test_identical_traces_are_plausible():
    th, p, v = _polytropic()
    r = _assess(p, p, th, v)
    assert r.ok, r.failed
    assert r.pressure_residual_rms_pa == pytest.approx(0.0, abs=1e-6) and r.imep_ratio == pytest.approx(1.0)
    assert r.polyc_expansion_measured == pytest.approx(1.28, abs=2e-3)   # exact polytrope, exact exponent


def test_gain_error_is_caught_by_the_work():
    th, p, v = _polytropic()
    r = _assess(1.3 * p, p, th, v)
    assert not r.ok and r.imep_ratio == pytest.approx(1.3, rel=1e-9)
    assert any(f.startswith("gain") for f in r.failed)


def test_phasing_error_is_caught_by_the_expansion_exponent():
    th, p, v = _polytropic()
    r = _assess(np.roll(p, 20), p, th, v)          # trace 10 deg late
    assert any(f.startswith("phasing") for f in r.failed), r.failed


def _with_blowdown(th, p, evo_deg, tau_deg=15.0):
    """The trace after EVO relaxing towards 1 bar (an exhaust blowdown), time constant tau_deg."""
    out = p.copy()
    m = (th > evo_deg) & (th <= 180.0)
    out[m] = 1.0e5 + (p[m] - 1.0e5) * np.exp(-(th[m] - evo_deg) / tau_deg)
    return out


def test_expansion_window_ends_before_the_exhaust_valve_opens():
    cfg = pl.PlausibilityConfig()
    assert pl.expansion_window(cfg) == (70.0, 40.0)
    assert pl.expansion_window(cfg, evo_deg=151.0) == (70.0, 40.0)          # late EVO: window unchanged
    assert pl.expansion_window(cfg, evo_deg=100.0) == (70.0, 25.0)          # cut 5 deg before EVO
    th, p, v = _polytropic()
    # blowdown from EVO at 100 deg, faster in the measured trace than in the model (whose exhaust
    # pressure differs): over the full 70-110 deg window it would read as a phasing error
    pm, ps = _with_blowdown(th, p, 100.0, 10.0), _with_blowdown(th, p, 100.0, 30.0)
    assert any(f.startswith("phasing") for f in _assess(pm, ps, th, v).failed)
    r = pl.assess(th, pm, v, th, ps, v, (-150.0, -60.0), -90.0, 30.0, cfg, evo_deg=100.0)
    assert r.ok, r.failed
    assert r.polyc_expansion_measured == pytest.approx(1.28, abs=2e-3)


def test_early_exhaust_opening_skips_the_phasing_check_with_a_note():
    th, p, v = _polytropic()
    # EVO at 71 deg after TDC (the diesel's exhaust cam advanced 64 deg, case D8)
    pm, ps = _with_blowdown(th, p, 71.0, 10.0), _with_blowdown(th, p, 71.0, 30.0)
    cfg = pl.PlausibilityConfig(imep_mismatch_max=0.5)    # the blowdowns differ in work too
    r = pl.assess(th, pm, v, th, ps, v, (-150.0, -60.0), -90.0, 30.0, cfg, evo_deg=71.0)
    assert r.ok, r.failed
    assert math.isnan(r.polyc_expansion_measured) and math.isnan(r.polyc_expansion_simulated)
    assert r.notes and r.notes[0].startswith("phasing not checked: the exhaust valve opens at 71 deg")
    # the other checks still run: a gain error is still refused
    g = pl.assess(th, 1.3 * p, v, th, p, v, (-150.0, -60.0), -90.0, 30.0, pl.PlausibilityConfig(), evo_deg=71.0)
    assert any(f.startswith("gain") for f in g.failed)


def test_noise_level_recovered_and_refused():
    th, p, v = _polytropic()
    rng = np.random.default_rng(3)
    for s in (2e3, 20e3):
        r = _assess(p + rng.normal(0.0, s, p.size), p, th, v)
        assert r.noise_rms_pa == pytest.approx(s, rel=0.1)       # white noise of RMS s is measured as s
    assert any(f.startswith("noise") for f in r.failed)
    assert pl.noise_rms(th, p, (-300.0, -60.0)) < 10.0             # a smooth trace: curvature only


def test_disabled_and_bad_config():
    th, p, v = _polytropic()
    assert _assess(1.3 * p, p, th, v, enabled=False).ok
    with pytest.raises(ValueError, match="unknown"):
        pl.PlausibilityConfig.from_dict({"nosuch": 1})


# ------------------------------------------------------------------ the estimator hook
@pytest.fixture(scope="module")
def case8():
    """A case-8 window from the core simulation (the estimator's own model: clean = exact) and
    the estimator."""
    from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
    from residual_estimator_ros.estimate.synthetic import synthetic_window
    from residual_estimator_ros.physics.engine_config import load_engine
    from residual_estimator_ros.testcell.cases import load_cases

    eng = load_engine("gm42_l6")
    w, truth = synthetic_window(eng, load_cases("gm42_l6")["8"], offset_pa=40e3)
    est = ResidualEstimator(eng, EstimatorConfig(compute_sigma=False))
    clean = est.estimate(w)
    return est, w, truth, clean


def test_clean_window_converges(case8):
    _est, _w, truth, clean = case8
    assert clean.converged and not clean.suspect, clean.status
    assert abs(clean.rgf - truth.rgf) < 0.01
    assert clean.noise_rms_pa < 100.0 and clean.pressure_residual_rms_pa < 3e3


@pytest.mark.parametrize("kind", ["tdc_shift_10deg", "gain_1.3", "noise_50kpa"])
def test_wrong_data_is_refused(case8, kind):
    est, w, _truth, clean = case8
    p = np.asarray(w.pressure_pa, dtype=float)
    rng = np.random.default_rng(15)
    bad = {"tdc_shift_10deg": np.roll(p, 20), "gain_1.3": 1.3 * p,
           "noise_50kpa": p + rng.normal(0.0, 50e3 / math.sqrt(3.0), p.size)}[kind]   # 50 kPa per cycle, 3 cycles
    e = est.estimate(dataclasses.replace(w, pressure_pa=bad))
    assert not e.converged and math.isnan(e.rgf) and math.isnan(e.rgf_sigma), (kind, e.status)
    # refused for the data, not for a solver failure: the check is named (or the solve fails)
    want = {"tdc_shift_10deg": "phasing", "gain_1.3": "gain", "noise_50kpa": "noise"}[kind]
    assert (e.suspect and want in e.status) or not e.suspect, e.status
    assert e.suspect or "not converged" in e.status or "impossible" in e.status, e.status


def test_fallback_is_not_kept_between_windows(case8):
    est, w, _truth, clean = case8
    warm = dataclasses.replace(clean, solver_state=dataclasses.replace(clean.solver_state,
                                                                       overrides={"resid_mode": "c"}))
    e = est.estimate(w, warm=warm)
    assert e.converged and "fallback" not in e.status and "kept" not in e.status, e.status


def test_sigma_is_each_windows_own(case8):
    from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator

    est, w, _truth, _clean = case8
    est2 = ResidualEstimator(est.engine, EstimatorConfig(compute_sigma=True))
    e1 = est2.estimate(w)
    e2 = est2.estimate(dataclasses.replace(w, first_cycle=11, last_cycle=20), warm=e1)
    assert e1.converged and e2.converged
    assert not e2.sigma_reused and 0.0 < e2.rgf_sigma < 0.1


def test_stalled_solve_is_not_converged(case8):
    from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator

    est, w, _truth, _clean = case8
    # a pressure tolerance no simulation can meet: whatever the solver does, never "converged"
    tight = ResidualEstimator(est.engine, EstimatorConfig(compute_sigma=False, tol_pressure_pa=1e-6,
                                                          fallbacks=(), max_iter=4))
    e = tight.estimate(w)
    assert not e.converged and math.isnan(e.rgf)
    assert "stalled" in e.status or "not converged" in e.status
