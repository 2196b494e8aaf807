"""Coarse regularised correction on top of a tabulated calibration (rtmodel.correction): it removes a
regional bias the model has, leaves a model without one unchanged, and refuses bad settings."""

import numpy as np
import pytest

from helpers.rt_helpers import random_model
from residual_estimator_ros.rtmodel.correction import CorrectionSpec, fit_correction
from residual_estimator_ros.rtmodel.fit import FitData


def _points(model, n: int, seed: int, bias=lambda rpm, ip, ep: 0.0 * rpm) -> FitData:
    """Random points in the model's box; true RGF = the model's RGF + bias (RGF fraction)."""
    rng = np.random.default_rng(seed)
    rpm = rng.uniform(model.rpm[0], model.rpm[-1], n)
    ip = rng.uniform(model.intake_phase_deg[0], model.intake_phase_deg[-1], n)
    ep = rng.uniform(model.exhaust_phase_deg[0], model.exhaust_phase_deg[-1], n)
    pi = rng.uniform(4.0e4, 9.0e4, n)
    pe = rng.uniform(1.0e5, 1.1e5, n)
    rgf, _ok = model.evaluate_many(rpm, ip, ep, pi, pe)
    return FitData(rpm, ip, ep, pi, pe, rgf + bias(rpm, ip, ep), [f"p{i}" for i in range(n)])


def _rms(model, d: FitData) -> float:
    pred, _ok = model.evaluate_many(d.rpm, d.intake_phase_deg, d.exhaust_phase_deg, d.p_int_pa, d.p_exh_pa)
    return float(np.sqrt(np.mean((pred - d.rgf) ** 2)))


def test_correction_removes_a_regional_bias_and_generalises():
    base = random_model("flow", seed=3, n=(5, 9, 9))
    # the truth is 2 % RGF higher at high speed and large intake advance, a bias the tables lack
    bias = lambda rpm, ip, ep: 0.02 * ((rpm - 1000.0) / 2000.0) * (ip / 40.0)  # noqa: E731
    fit, val = _points(base, 400, 1, bias), _points(base, 200, 2, bias)
    m = fit_correction(base, fit, CorrectionSpec(3, 3, 3, smooth=0.01, ridge=1e-4))
    before, after = _rms(base, val), _rms(m, val)
    assert before > 0.005 and after < 0.15 * before
    c = m.provenance["correction"]
    assert c["in_sample_after"]["rms"] < c["in_sample_before"]["rms"]
    assert m.calibration_id != base.calibration_id and m.coef.shape == base.coef.shape
    assert np.array_equal(m.coef[..., 1:], base.coef[..., 1:])  # only A0 (the constant term) moves


def test_correction_of_a_model_without_bias_changes_nothing_and_is_pulled_to_zero_without_data():
    base = random_model("flow_log", seed=4, n=(3, 5, 5))
    fit = _points(base, 200, 3)
    m = fit_correction(base, fit, CorrectionSpec(3, 3, 3))
    assert np.max(np.abs(m.coef - base.coef)) < 1e-9
    # a bias only where there are data: the far corner (no points) keeps nearly the uncorrected value
    near = fit.subset((fit.rpm < 1600.0) & (fit.intake_phase_deg < 15.0))
    biased = FitData(near.rpm, near.intake_phase_deg, near.exhaust_phase_deg, near.p_int_pa, near.p_exh_pa,
                     near.rgf * 1.1, near.keys)
    m2 = fit_correction(base, biased, CorrectionSpec(3, 3, 3, smooth=0.01, ridge=0.05))
    d0 = np.abs(m2.coef[0, 0, :, 0] - base.coef[0, 0, :, 0]).max()
    d_far = np.abs(m2.coef[-1, -1, -1, 0] - base.coef[-1, -1, -1, 0])
    # the data ask for ln 1.1 = 0.095 in the log link's A0 near them; the far corner stays put
    assert d0 > 0.07 and d_far < 0.1 * d0


def test_correction_on_a1_follows_a_bias_that_scales_with_the_pressure_ratio():
    """A regional error that grows with Pe/Pi (a trapped-gas term the tables lack): an offset table on
    A0 alone can only shift it by its mean, one on A0 and A1 (basis Pe/Pi) removes it at all pressures."""
    base = random_model("flow", seed=7, n=(5, 9, 9))

    def with_bias(d: FitData) -> FitData:
        extra = 0.015 * (d.intake_phase_deg / 40.0) * (d.p_exh_pa / d.p_int_pa - 1.0)
        return FitData(d.rpm, d.intake_phase_deg, d.exhaust_phase_deg, d.p_int_pa, d.p_exh_pa, d.rgf + extra, d.keys)

    fit, val = with_bias(_points(base, 500, 11)), with_bias(_points(base, 300, 12))
    a0 = fit_correction(base, fit, CorrectionSpec(3, 3, 3, smooth=0.01, ridge=1e-4))
    a01 = fit_correction(base, fit, CorrectionSpec(3, 3, 3, smooth=0.01, ridge=1e-4, coefficients=(0, 1)))
    before, r0, r01 = _rms(base, val), _rms(a0, val), _rms(a01, val)
    assert before > 0.005 and r0 > 0.25 * before and r01 < 0.1 * before
    assert np.array_equal(a01.coef[..., 2], base.coef[..., 2])
    assert not np.array_equal(a01.coef[..., 1], base.coef[..., 1])
    c = a01.provenance["correction"]
    assert set(c["offsets_fit_space"]) == {"A0", "A1"} and c["spec"].endswith("/on A0+A1")
    # the A0-only spec keeps the layout (and so the ids) of the calibrations made before the option
    assert isinstance(a0.provenance["correction"]["offsets_fit_space"], list)


@pytest.mark.parametrize("spec", [CorrectionSpec(1, 3, 3), CorrectionSpec(3, 3, 3, smooth=-1.0),
                                  CorrectionSpec(3, 3, 3, ridge=0.0), CorrectionSpec(3, 3, 3, coefficients=()),
                                  CorrectionSpec(3, 3, 3, coefficients=(0, 0)),
                                  CorrectionSpec(3, 3, 3, coefficients=(0, 3))])
def test_bad_correction_settings_are_refused(spec):
    base = random_model("flow", seed=5)
    with pytest.raises(ValueError, match="correction"):
        fit_correction(base, _points(base, 50, 6), spec)


def test_sparse_normal_equations_agree_with_the_dense_least_squares_of_the_stacked_system():
    """The correction's solver (normal equations, sparse) against numpy's dense least squares of the
    same stacked system [a; sqrt(smooth) d; sqrt(ridge) I] x = [y; 0; 0] on a random problem of the
    shape the fit builds: trilinear rows of a coarse grid, two coefficient blocks."""
    import math

    from scipy import sparse

    from residual_estimator_ros.rtmodel.correction import _differences, _solve_regularised, _trilinear

    rng = np.random.default_rng(7)
    axes = [np.linspace(0.0, 1.0, n) for n in (4, 5, 6)]
    pts = rng.uniform(0.0, 1.0, (300, 3))
    w = _trilinear(axes, pts[:, 0], pts[:, 1], pts[:, 2])
    a = np.hstack([w, w * rng.uniform(0.5, 2.0, (300, 1))])
    y = rng.standard_normal(300)
    d1 = _differences((4, 5, 6))
    assert d1.shape == (3 * 5 * 6 + 4 * 4 * 6 + 4 * 5 * 5, 120) and np.all(abs(d1).sum(axis=1) == 2)
    d = sparse.kron(sparse.identity(2), d1, format="csr")
    smooth_w, ridge_w = 0.3, 1e-3
    x = _solve_regularised(a, y, d, smooth_w, ridge_w)
    m = np.vstack([a, math.sqrt(smooth_w) * d.toarray(), math.sqrt(ridge_w) * np.eye(a.shape[1])])
    ref, *_ = np.linalg.lstsq(m, np.concatenate([y, np.zeros(m.shape[0] - y.size)]), rcond=None)
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))
