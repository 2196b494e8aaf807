"""The independent truth's cylinder sub-models against closed forms and textbook limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from residual_estimator_ros.testcell.cylinder_models import (
    blowby_orifice_mdot, cd_flow_bench, crevice_mass_kg, hohenberg_h)


def test_hohenberg_reference_value_and_exponents():
    # hand-evaluated: 130 * (0.5e-3)^-0.06 * 30^0.8 * 1500^-0.4 * (10 + 1.4)^0.8
    ref = 130.0 * 0.5e-3 ** -0.06 * 30.0 ** 0.8 * 1500.0 ** -0.4 * 11.4 ** 0.8
    assert hohenberg_h(0.5e-3, 30e5, 1500.0, 10.0) == pytest.approx(ref, rel=1e-12)
    # the correlation's exponents: p^0.8, T^-0.4, V^-0.06
    h0 = hohenberg_h(0.5e-3, 30e5, 1500.0, 10.0)
    assert hohenberg_h(0.5e-3, 60e5, 1500.0, 10.0) / h0 == pytest.approx(2.0 ** 0.8, rel=1e-12)
    assert hohenberg_h(0.5e-3, 30e5, 3000.0, 10.0) / h0 == pytest.approx(2.0 ** -0.4, rel=1e-12)
    assert hohenberg_h(1.0e-3, 30e5, 1500.0, 10.0) / h0 == pytest.approx(2.0 ** -0.06, rel=1e-12)
    # magnitude: peak-combustion h of an SI engine is of order 1e3 W/m^2/K
    assert 300.0 < h0 < 5000.0


def _closed_form_mdot(p0, t0, r, g, pd, a):
    """Heywood (1988) App. C, written out here: choked and subsonic branches."""
    crit = (2.0 / (g + 1.0)) ** (g / (g - 1.0))
    if pd / p0 <= crit:
        return a * p0 / math.sqrt(r * t0) * math.sqrt(g) * (2.0 / (g + 1.0)) ** ((g + 1.0) / (2.0 * (g - 1.0)))
    pr = pd / p0
    return a * p0 / math.sqrt(r * t0) * pr ** (1.0 / g) * math.sqrt(
        2.0 * g / (g - 1.0) * (1.0 - pr ** ((g - 1.0) / g)))


@pytest.mark.parametrize("p_cyl", [1.05e5, 1.5e5, 3e5, 40e5])
def test_blowby_orifice_matches_closed_form(p_cyl):
    a = 2e-6
    got = blowby_orifice_mdot(p_cyl, 1800.0, 290.0, 1.3, 1e5, a)
    assert got == pytest.approx(_closed_form_mdot(p_cyl, 1800.0, 290.0, 1.3, 1e5, a), rel=1e-10)


def test_blowby_limits():
    # no flow without a pressure difference or without an area; never reverse
    assert blowby_orifice_mdot(1e5, 1000.0, 290.0, 1.3, 1e5, 2e-6) == 0.0
    assert blowby_orifice_mdot(0.9e5, 1000.0, 290.0, 1.3, 1e5, 2e-6) == 0.0
    assert blowby_orifice_mdot(40e5, 1000.0, 290.0, 1.3, 1e5, 0.0) == 0.0
    # choked: linear in upstream pressure
    m1 = blowby_orifice_mdot(20e5, 1000.0, 290.0, 1.3, 1e5, 2e-6)
    m2 = blowby_orifice_mdot(40e5, 1000.0, 290.0, 1.3, 1e5, 2e-6)
    assert m2 / m1 == pytest.approx(2.0, rel=1e-12)
    # small dp: incompressible (Bernoulli) limit a sqrt(2 rho dp)
    p0, dp, t, r = 1.0e5 + 10.0, 10.0, 300.0, 287.0
    rho = p0 / (r * t)
    m = blowby_orifice_mdot(p0, t, r, 1.4, p0 - dp, 1e-6)
    assert m == pytest.approx(1e-6 * math.sqrt(2.0 * rho * dp), rel=1e-3)


def test_crevice_mass_is_ideal_gas():
    assert crevice_mass_kg(30e5, 1e-6, 450.0, 287.0) == pytest.approx(30e5 * 1e-6 / (287.0 * 450.0))
    assert crevice_mass_kg(30e5, 0.0, 450.0, 287.0) == 0.0


def test_cd_flow_bench_correction():
    ld = np.array([0.0, 0.1, 0.2, 0.3])
    cd = np.array([0.7, 0.67, 0.55, 0.44])
    out = cd_flow_bench(cd, ld, np.array([0.0, 0.3]), np.array([1.0, 0.94]))
    np.testing.assert_allclose(out, cd * np.array([1.0, 0.98, 0.96, 0.94]))
    # outside the correction's points it is held constant
    out2 = cd_flow_bench(np.array([0.5]), np.array([0.5]), np.array([0.0, 0.3]), np.array([1.0, 0.94]))
    assert out2[0] == pytest.approx(0.5 * 0.94)
