"""Physical phaser inputs (rtmodel.overlap) and the smooth-coefficient fit (rtmodel.smooth)."""

import math

import numpy as np
import pytest

from residual_estimator_ros.rtmodel.fit import FitData
from residual_estimator_ros.rtmodel.grid import MapGrid
from residual_estimator_ros.rtmodel.overlap import ValveGear, overlap_integral, series_area
from residual_estimator_ros.rtmodel.smooth import SPECS, SmoothSpec, axis, fit_smooth, tabulate
from residual_estimator_ros.rtmodel.sources import SyntheticSource


def test_series_area_limits():
    # equal areas: A/sqrt(2); one closed: 0; one much larger: the smaller one
    assert series_area(np.array([2.0]), np.array([2.0]))[0] == pytest.approx(2.0 / math.sqrt(2.0))
    assert series_area(np.array([0.0]), np.array([3.0]))[0] == 0.0
    assert series_area(np.array([1e-3]), np.array([1.0]))[0] == pytest.approx(1e-3, rel=1e-6)


def test_overlap_integral_of_two_ramps_against_the_hand_integral():
    # intake opens as a_i = k (t - a) from t = a; exhaust closes as a_e = k (b - t) until t = b.
    # With equal slopes the series area is k u v / sqrt(u^2 + v^2), u = t - a, v = b - t; over
    # [a, b] with L = b - a: integral = k L^2 * I, I = int_0^1 x(1-x)/sqrt(x^2+(1-x)^2) dx, and by
    # hand (x = 1/2 + y, s = x^2 + (1-x)^2 = 1/2 + 2y^2, x(1-x) = 1/4 - y^2 = (1 - s)/2):
    # I = int_{-1/2}^{1/2} (1 - s) / (2 sqrt(s)) dy, closed form below.
    k, a, b = 2e-6, 340.0, 380.0
    th = np.linspace(300.0, 420.0, 240001)
    a_in = np.clip(k * (th - a), 0.0, None)
    a_ex = np.clip(k * (b - th), 0.0, None)
    # int (1/(2 sqrt(1/2+2y^2)) - sqrt(1/2+2y^2)/2) dy from -1/2 to 1/2
    c = math.sqrt(2.0)  # sqrt(1/2 + 2y^2) = sqrt(2) sqrt(y^2 + 1/4)
    h = 0.5
    int_inv = 2.0 * (1.0 / (2.0 * c)) * math.asinh(h / 0.5)  # int dy / (2 c sqrt(y^2+1/4))
    int_sqrt = 2.0 * (c / 2.0) * 0.5 * (h * math.sqrt(h * h + 0.25) + 0.25 * math.asinh(h / 0.5))
    hand = k * (b - a) ** 2 * (int_inv - int_sqrt)
    assert overlap_integral(th, a_in, a_ex) == pytest.approx(hand, rel=1e-6)
    # no overlap -> zero
    assert overlap_integral(th, np.where(th > 400, 1.0, 0.0), np.where(th < 390, 1.0, 0.0)) == 0.0


def test_overlap_integral_rejects_bad_input():
    with pytest.raises(ValueError, match="strictly increasing"):
        overlap_integral(np.array([1.0, 1.0, 2.0]), np.ones(3), np.ones(3))
    with pytest.raises(ValueError, match="shape"):
        overlap_integral(np.array([0.0, 1.0, 2.0]), np.ones(2), np.ones(2))


def test_valve_gear_is_physical_on_the_gm_engine():
    g = ValveGear("gm42_l6")
    parked, mid, big = g.at(0, 0), g.at(40, 50), g.at(80, 75)
    # more overlap, more overlap area; IVO and EVC move one for one with the phasers
    assert 0.0 <= parked.overlap_area_m2deg < mid.overlap_area_m2deg < big.overlap_area_m2deg
    assert mid.ivo_btdc_deg - parked.ivo_btdc_deg == pytest.approx(40.0)
    assert mid.evc_atdc_deg - parked.evc_atdc_deg == pytest.approx(50.0)
    # a later EVC leaves the piston further down: larger cylinder volume at EVC
    assert parked.v_evc_rel < mid.v_evc_rel < big.v_evc_rel < 1.2


def _synthetic(n: int, seed: int) -> FitData:
    grid = MapGrid([1000, 3000], [0, 80], [0, 75], [0.3e5, 0.99e5], [1.0e5, 1.1e5])
    src = SyntheticSource()
    recs = []
    for p in grid.heldout_points(n, seed=seed):
        r = src(p)
        recs.append({"type": "point", "key": p.key(), "point": p.to_dict(), "ok": True, "rgf": r.rgf,
                     "p_int_pa": r.p_int_pa, "p_exh_pa": r.p_exh_pa})
    return FitData.from_records(recs)


def test_smooth_fit_tabulates_into_an_rtmodel_and_generalises():
    fit, val = _synthetic(300, 1), _synthetic(100, 2)
    gear = ValveGear("gm42_l6")
    sf = fit_smooth(fit, "flow_ratio", SPECS["overlap"], gear)
    m = tabulate(sf, gear, fit, axis(1000, 3000, 250), axis(0, 80, 5), axis(0, 75, 5))
    assert m.coef.shape == (9, 17, 16, 3)
    pred, ok = m.evaluate_many(val.rpm, val.intake_phase_deg, val.exhaust_phase_deg, val.p_int_pa, val.p_exh_pa)
    direct = sf.predict(gear, val)
    # tabulation adds little to the smooth function's own error; both are far below the RGF spread
    assert np.sqrt(np.mean((pred[ok] - val.rgf[ok]) ** 2)) < 0.25 * np.std(val.rgf)
    assert np.sqrt(np.mean((pred - direct) ** 2)) < 0.01
    assert m.provenance["fit"]["method"] == "smooth"


def test_smooth_fit_refuses_too_few_points_and_unknown_terms():
    gear = ValveGear("gm42_l6")
    with pytest.raises(ValueError, match="unknowns"):
        fit_smooth(_synthetic(5, 3), "flow_ratio", SPECS["overlap"], gear)
    with pytest.raises(ValueError, match="unknown term variable"):
        fit_smooth(_synthetic(50, 3), "flow_ratio", SmoothSpec((("1", "zz"), ("1",), ("1",))), gear)


def _wave_tuned(base, gear: ValveGear, d: FitData, amplitude: float = 0.25, period_rpm: float = 1000.0) -> FitData:
    """RGF of a smooth fit (so the form can represent it exactly) times a speed oscillation, as pipe-wave
    tuning makes: in the log link an A0 coefficient oscillating in speed, which the form's low-order
    polynomial in n cannot follow."""
    wave = 1.0 + amplitude * np.sin(2.0 * math.pi * (d.rpm - 1000.0) / period_rpm)
    return FitData(d.rpm, d.intake_phase_deg, d.exhaust_phase_deg, d.p_int_pa, d.p_exh_pa,
                   base.predict(gear, d) * wave, d.keys)


def test_local_in_speed_fit_recovers_a_speed_dependent_coefficient_the_global_fit_cannot():
    from residual_estimator_ros.rtmodel.smooth import LocalSpeed

    gear = ValveGear("gm42_l6")
    spec = SPECS["split_rich"]
    f0 = _synthetic(600, 11)
    base = fit_smooth(f0, "flow_log", spec, gear)
    fit, val = _wave_tuned(base, gear, f0), _wave_tuned(base, gear, _synthetic(150, 12))
    axes = (axis(1000, 3000, 125), axis(0, 80, 5), axis(0, 75, 5))

    def val_rms(local):
        m = tabulate(fit_smooth(fit, "flow_log", spec, gear, local=local), gear, fit, *axes)
        pred, _ok = m.evaluate_many(val.rpm, val.intake_phase_deg, val.exhaust_phase_deg, val.p_int_pa, val.p_exh_pa)
        return float(np.sqrt(np.mean((pred - val.rgf) ** 2))), m

    rms_global, _m = val_rms(None)
    rms_local, m_local = val_rms(LocalSpeed(tuple(axes[0]), 80.0))
    # the oscillation is 25 % of RGF; the global form leaves most of it (3.8 % RGF), the local fit
    # follows it up to the linear interpolation between the 125-rpm nodes (0.85 %)
    assert rms_global > 0.025
    assert rms_local < 0.3 * rms_global
    loc = m_local.provenance["fit"]["local_speed"]
    assert loc["bandwidth_rpm"] == 80.0 and loc["rpm_nodes"] == list(axes[0])
    assert len(loc["term_coefficients_per_node"]) == len(axes[0])


def test_local_fit_with_a_very_wide_kernel_is_the_global_fit_and_bad_settings_are_refused():
    from residual_estimator_ros.rtmodel.smooth import LocalSpeed

    fit = _synthetic(200, 13)
    gear = ValveGear("gm42_l6")
    glob = fit_smooth(fit, "flow_ratio", SPECS["split"], gear)
    wide = fit_smooth(fit, "flow_ratio", SPECS["split"], gear, local=LocalSpeed((1000.0, 2000.0, 3000.0), 1e9))
    a_g = glob.coefficients(gear, [1000.0, 1700.0, 3000.0], [10.0, 40.0, 70.0], [5.0, 30.0, 60.0])
    a_w = wide.coefficients(gear, [1000.0, 1700.0, 3000.0], [10.0, 40.0, 70.0], [5.0, 30.0, 60.0])
    assert np.allclose(a_w, a_g, rtol=1e-6, atol=1e-9)
    for bad in (LocalSpeed((1000.0, 2000.0), 0.0), LocalSpeed((2000.0, 1000.0), 100.0), LocalSpeed((), 100.0)):
        with pytest.raises(ValueError, match="local-in-speed"):
            fit_smooth(fit, "flow_ratio", SPECS["split"], gear, local=bad)
