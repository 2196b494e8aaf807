"""Dilution-limited burn of the test cell (combustion.burn_dilution, issues 11 and 13).

References independent of the code: the Metghalchi-Keck dilution factor 1 - 2.06 x^0.77 at
hand-computed values and its zero; the Wiebe function stretched by a flame-speed ratio s is the
reference Wiebe at (theta - theta0) * s; the burn's limits (ratio 1 = the configured burn bit
for bit, ratio <= 0 = no conversion, slower = less burned at any angle); the first law over a
cycle whose burn ends incomplete at EVO.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.physics.combustion import Wiebe
from residual_estimator_ros.testcell import kernel as K
from residual_estimator_ros.testcell import layout as L
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.config import BurnDilutionModel, TestCellConfig
from residual_estimator_ros.testcell.engine import (TESTCELL_DIR, XB_FLAME_LIMIT, MultiCylinderEngine,
                                                    burn_dilution_factor)


def test_dilution_factor_at_hand_values_and_its_zero():
    assert burn_dilution_factor(0.0) == 1.0
    assert burn_dilution_factor(0.1) == pytest.approx(1.0 - 2.06 * math.exp(0.77 * math.log(0.1)), rel=1e-12)
    assert burn_dilution_factor(0.1) == pytest.approx(0.6502, abs=1e-4)
    assert burn_dilution_factor(0.2) == pytest.approx(0.4034, abs=1e-4)
    assert XB_FLAME_LIMIT == pytest.approx(0.3912, abs=1e-4)
    assert burn_dilution_factor(XB_FLAME_LIMIT) == pytest.approx(0.0, abs=1e-12)
    xs = np.linspace(0.0, 0.5, 51)
    f = [burn_dilution_factor(x) for x in xs]
    assert all(b < a for a, b in zip(f, f[1:]))      # monotone: more dilution, slower flame


def test_kernel_ratio_is_the_factor_over_the_reference():
    f_ref = burn_dilution_factor(0.2)
    for x in (0.0, 0.1, 0.2, 0.3, 0.45):
        assert K._flame_speed_ratio.py_func(x, f_ref) == pytest.approx(burn_dilution_factor(x) / f_ref, rel=1e-14)


def _burn_to(theta_end: float, model: int, ratio: float, n: int = 400) -> tuple[float, float]:
    """Burned fraction and fuel burned of one cylinder stepped from -40 deg to theta_end."""
    w = Wiebe.from_ca50(9.0, 30.0, 2.0)
    cpar = np.zeros((1, L.NCPAR))
    cpar[0, [L.C_TH0, L.C_DTH, L.C_WM, L.C_WA, L.C_ETA]] = [w.theta0_deg, w.dtheta_deg, w.m, w.a, 0.98]
    cpar[0, L.C_INJ_MODE] = L.InjectionMode.PORT
    cpar[0, L.C_DIL_MODEL] = model
    cpar[0, L.C_SL_REF] = 0.4
    cs = np.zeros((1, L.NCS))
    cs[0, L.SL_RATIO] = ratio
    vm = np.array([[4e-4, 2.7e-5, 1e-4]])
    vU, eacc = np.zeros(1), np.zeros(L.NEACC)
    for th in np.linspace(-40.0, theta_end, n):
        K._burn.py_func(0, th, cpar, cs, vm, vU, eacc)
    return float(cs[0, L.XB]), float(cs[0, L.QCOMB_FUEL])


def test_ratio_one_is_the_configured_burn_bit_for_bit():
    assert _burn_to(60.0, L.BurnDilution.METGHALCHI_KECK, 1.0) == _burn_to(60.0, L.BurnDilution.NONE, 0.3)


def test_stretched_burn_is_the_reference_wiebe_at_scaled_angle():
    w = Wiebe.from_ca50(9.0, 30.0, 2.0)
    s, th = 0.5, 40.0
    xb, _ = _burn_to(th, L.BurnDilution.METGHALCHI_KECK, s)
    z = (th - w.theta0_deg) * s / w.dtheta_deg
    assert xb == pytest.approx(1.0 - math.exp(-w.a * z ** (w.m + 1.0)), rel=1e-12)


def test_burn_is_monotone_in_dilution_and_misfires_without_flame():
    ratios = [1.5, 1.0, 0.6, 0.3, 0.1, 0.0, -0.2]
    burned = [_burn_to(20.0, L.BurnDilution.METGHALCHI_KECK, r) for r in ratios]
    xbs = [b[0] for b in burned]
    assert all(b < a for a, b in zip(xbs[:5], xbs[1:5]))
    assert burned[5] == (0.0, 0.0) and burned[6] == (0.0, 0.0)


def _cell(ref_xb: float) -> TestCellConfig:
    cfg = TestCellConfig.load(TESTCELL_DIR / "gm42_l6.yaml")
    comb = dataclasses.replace(cfg.combustion, burn_dilution=BurnDilutionModel.METGHALCHI_KECK,
                               dilution_reference_xb=ref_xb)
    return dataclasses.replace(cfg, combustion=comb)


def test_default_is_off():
    assert TestCellConfig.load(TESTCELL_DIR / "gm42_l6.yaml").combustion.burn_dilution is BurnDilutionModel.NONE


def test_reference_beyond_the_flame_limit_is_refused():
    from residual_estimator_ros.physics.engine_config import load_engine
    eng = MultiCylinderEngine(load_engine("gm42_l6"), _cell(0.4))
    with pytest.raises(ValueError, match="dilution_reference_xb"):
        eng.run_to_convergence(load_cases("gm42_l6")["8"], max_cycles=1)


def test_partial_burn_closes_the_energy_balance():
    """Reference dilution 0 at case 8 with a late burn (CA50 40 deg): the flame runs at a fraction
    of the configured speed, the burn is incomplete at EVO, the unburned mixture leaves in the
    exhaust, and the first law still closes to round-off."""
    from residual_estimator_ros.physics.engine_config import load_engine
    op = dataclasses.replace(load_cases("gm42_l6")["8"], ca50_deg=40.0)
    base = MultiCylinderEngine.from_config("gm42_l6").run_to_convergence(op, max_cycles=3).last
    eng = MultiCylinderEngine(load_engine("gm42_l6"), _cell(0.0))
    c = eng.run_to_convergence(op, max_cycles=3).last
    scale = abs(c.energy_in_j) + abs(c.energy_out_j) + abs(c.work_j) + abs(c.heat_to_gas_j)
    assert abs(c.energy_balance_error_j) <= 1e-10 * scale
    assert np.all(base.burn_fraction > 0.999)                    # the configured Wiebe: complete by EVO
    assert np.all(c.burn_fraction < base.burn_fraction) and np.all(c.burn_fraction > 0.5)
    assert np.mean(c.burn_fraction) < 0.995
    assert np.mean(c.gimep_pa) < np.mean(base.gimep_pa)


def test_flame_model_is_refused_for_a_diesel():
    from residual_estimator_ros.physics.engine_config import load_engine
    cfg = TestCellConfig.load(TESTCELL_DIR / "diesel05_sc.yaml")
    cfg = dataclasses.replace(cfg, combustion=dataclasses.replace(
        cfg.combustion, burn_dilution=BurnDilutionModel.METGHALCHI_KECK))
    eng = MultiCylinderEngine(load_engine("diesel05_sc"), cfg)
    with pytest.raises(ValueError, match="premixed"):
        eng.run_to_convergence(load_cases("diesel05_sc", config_dir() / "devsets" / "diesel05_sc.yaml")["DD1"],
                               max_cycles=1)


def test_ca50_held_variant_keeps_the_half_burned_angle():
    """METGHALCHI_KECK_CA50: the stretched burn is half burned at the configured CA50."""
    w = Wiebe.from_ca50(9.0, 30.0, 2.0)
    for s in (1.5, 0.5, 0.2):
        cpar = np.zeros((1, L.NCPAR))
        cpar[0, [L.C_TH0, L.C_DTH, L.C_WM, L.C_WA, L.C_ETA]] = [w.theta0_deg, w.dtheta_deg, w.m, w.a, 1.0]
        cpar[0, L.C_INJ_MODE] = L.InjectionMode.PORT
        cpar[0, L.C_DIL_MODEL] = L.BurnDilution.METGHALCHI_KECK_CA50
        cs = np.zeros((1, L.NCS))
        cs[0, L.SL_RATIO] = s
        vm = np.array([[4e-4, 2.7e-5, 1e-4]])
        K._burn.py_func(0, 9.0, cpar, cs, vm, np.zeros(1), np.zeros(L.NEACC))
        assert cs[0, L.XB] == pytest.approx(0.5, abs=1e-12)
