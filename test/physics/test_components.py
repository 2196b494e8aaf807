"""Geometry, valves, orifice flow and Wiebe against closed forms."""

import numpy as np
import pytest

from residual_estimator_ros.physics.combustion import Wiebe
from residual_estimator_ros.physics.geometry import CylinderGeometry
from residual_estimator_ros.physics.valves import (CamProfile, orifice_mdot,
                                                   orifice_mdot_closed_form, valve_mdot)


def test_slider_crank_volume_and_derivative():
    g = CylinderGeometry(0.093, 0.102, 0.160, 10.0)
    th = np.linspace(-360, 360, 2881)
    v, dv, al = g.arrays(th)
    assert v.min() == pytest.approx(g.clearance_m3, rel=1e-12)
    assert v.max() == pytest.approx(g.clearance_m3 + g.displacement_m3, rel=1e-9)
    # textbook form (Heywood eq. 2.5) for a centred crank
    a, rod = g.stroke_m / 2, g.rod_m
    t = np.deg2rad(th)
    s = a * np.cos(t) + np.sqrt(rod * rod - (a * np.sin(t)) ** 2)
    v_ref = g.clearance_m3 + g.bore_area_m2 * (rod + a - s)
    assert np.allclose(v, v_ref, rtol=1e-12, atol=0)
    assert np.allclose(dv[1:-1], np.gradient(v, th)[1:-1], rtol=0, atol=1e-4 * np.abs(dv).max())


def test_pin_offset_shifts_extremes():
    g = CylinderGeometry(0.093, 0.102, 0.160, 10.0, pin_offset_m=0.002)
    th = np.linspace(-30, 30, 60001)
    v, _, _ = g.arrays(th)
    assert abs(th[np.argmin(v)]) > 0.1


@pytest.mark.parametrize("p_down", [20e3, 52e3, 80e3, 99e3])
def test_orifice_matches_closed_form(p_down):
    for g in (1.4, 1.3):
        m = orifice_mdot(1e5, 300.0, 287.0, g, p_down, 1e-4)
        ref = orifice_mdot_closed_form(1e5, 300.0, 287.0, g, p_down, 1e-4)
        assert m == pytest.approx(ref, rel=1e-12)


def test_choked_value_textbook_number():
    # air, 1 bar, 300 K, A=1 cm^2: mdot* = 0.0234 kg/s (0.6847 A p0 / sqrt(R T0))
    m = orifice_mdot(1e5, 300.0, 287.0, 1.4, 1e4, 1e-4)
    assert m == pytest.approx(0.684731 * 1e-4 * 1e5 / np.sqrt(287.0 * 300.0), rel=1e-5)


def test_valve_flow_direction():
    args = (287.0, 1.4)
    fwd = valve_mdot(1.2e5, 300.0, *args, 1e5, 500.0, *args, 1e-4, 2e-4, True)
    rev = valve_mdot(0.9e5, 300.0, *args, 1e5, 500.0, *args, 1e-4, 2e-4, True)
    assert fwd > 0 and rev < 0
    assert -rev == pytest.approx(orifice_mdot(1e5, 500.0, 287.0, 1.4, 0.9e5, 2e-4))


def test_cam_threshold_events_and_lash():
    cam = CamProfile("eivc", 210.0, 7.0e-3, 465.0)
    th = np.arange(200.0, 720.0, 0.01)
    lift = cam.lift(th)
    above = th[lift > cam.threshold_m]
    assert above[0] == pytest.approx(360.0, abs=0.02)
    assert above[-1] == pytest.approx(570.0, abs=0.02)
    assert lift.max() == pytest.approx(7.0e-3, rel=1e-6)
    # more lash -> shorter event
    above2 = th[cam.lift(th, lash_m=0.12e-3) > cam.threshold_m]
    assert above2[0] > above[0] + 0.5


def test_cam_lift_reference_events_at_ramp_start():
    # cam-lift reference, threshold 0 (GT-Power lift-array events): the cam ramp starts at the
    # quoted event, and the valve leaves its seat once the constant-velocity ramp has taken up
    # the lash, i.e. ramp_deg * lash / ramp_height later (closed form of the ramp)
    cam = CamProfile("eivc", 210.0, 7.0e-3, 465.0, ramp_height_m=0.3e-3, ramp_deg=36.0,
                     lash_m=0.08e-3, threshold_m=0.0, event_reference="cam")
    th = np.arange(300.0, 640.0, 0.005)
    open_ = th[cam.lift(th) > 0.0]
    delay = 36.0 * 0.08 / 0.3
    assert open_[0] == pytest.approx(360.0 + delay, abs=0.01)
    assert open_[-1] == pytest.approx(570.0 - delay, abs=0.01)
    assert cam.lift(th).max() == pytest.approx(7.0e-3, rel=1e-6)
    # a valve-lift threshold of 0 has no crossing: refused
    with pytest.raises(ValueError):
        CamProfile("x", 210.0, 7.0e-3, 465.0, threshold_m=0.0, event_reference="valve")
    with pytest.raises(ValueError):
        CamProfile("x", 210.0, 7.0e-3, 465.0, event_reference="seat")


def test_wiebe_lands_burn_angles():
    w = Wiebe.from_ca50(9.0, 30.0)
    assert w.angle_at(0.5) == pytest.approx(9.0, abs=1e-9)
    assert w.angle_at(0.9) - w.angle_at(0.1) == pytest.approx(30.0, abs=1e-9)
    w3 = Wiebe.from_ca10_50_90(-5.0, 8.0, 28.0)
    for x, ca in ((0.1, -5.0), (0.5, 8.0), (0.9, 28.0)):
        assert w3.angle_at(x) == pytest.approx(ca, abs=1e-8)
        assert w3.fraction(np.array([ca]))[0] == pytest.approx(x, abs=1e-9)


def test_woschni_coefficient_textbook_form():
    """Woschni (1967): h = 3.26 B^-0.2 p^0.8 T^-0.55 w^0.8 (p kPa), evaluated
    directly, against both the plain and the hot-loop (bore factor precomputed) forms."""
    from residual_estimator_ros.physics.heat_transfer import (woschni_bore_factor, woschni_h,
                                                              woschni_h_from_factor)
    for bore, p, t, w in ((0.093, 35e5, 1800.0, 9.0), (0.082, 1.0e5, 330.0, 4.5)):
        ref = 3.26 * bore ** -0.2 * (p / 1e3) ** 0.8 * t ** -0.55 * w ** 0.8
        assert woschni_h(bore, p, t, w) == pytest.approx(ref, rel=1e-12)
        assert woschni_h_from_factor(woschni_bore_factor(bore), p, t, w) == pytest.approx(ref, rel=1e-12)
