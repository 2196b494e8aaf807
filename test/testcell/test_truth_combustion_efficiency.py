"""The independent truth's own combustion efficiency (test-cell key
``independent_truth.combustion_efficiency``, issue 13 item 1, fourth breathing pass).

Absent (today's files) the truth burns with the engine file's efficiency; stated, the independent
truth burns with its own and the shared truth keeps the engine file's. Out-of-band values are
refused. The kernel's burn, stepped with those parameters, converts that fraction of the charge
and conserves mass.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.testcell import layout as L
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.config import TestCellConfig
from residual_estimator_ros.testcell.engine import MultiCylinderEngine
from residual_estimator_ros.testcell.kernel import _burn

ENGINE = "gm42_l6"


def _cell(eta: float | None) -> TestCellConfig:
    cell = TestCellConfig.load(config_dir() / "testcell" / f"{ENGINE}.yaml")
    it = dataclasses.replace(cell.independent_truth, combustion_efficiency=eta)
    return dataclasses.replace(cell, independent_truth=it)


def _engine(truth: str, eta: float | None) -> MultiCylinderEngine:
    eng = MultiCylinderEngine.from_config(ENGINE).eng
    e = MultiCylinderEngine(eng, _cell(eta), truth=truth)
    e._set_operating_point(load_cases(ENGINE)["8"], ccv=False)
    return e


def test_default_file_states_none_and_burns_the_engine_files_efficiency():
    cell = TestCellConfig.load(config_dir() / "testcell" / f"{ENGINE}.yaml")
    assert cell.independent_truth.combustion_efficiency is None
    e = _engine("independent", None)
    np.testing.assert_array_equal(e.cpar[:, L.C_ETA], e.eng.combustion_efficiency)


def test_stated_efficiency_is_the_independent_truths_only():
    ind = _engine("independent", 0.96)
    sh = _engine("shared", 0.96)
    np.testing.assert_array_equal(ind.cpar[:, L.C_ETA], 0.96)
    np.testing.assert_array_equal(sh.cpar[:, L.C_ETA], sh.eng.combustion_efficiency)


@pytest.mark.parametrize("eta", [0.85, 1.01])
def test_out_of_band_efficiency_refused(eta):
    eng = MultiCylinderEngine.from_config(ENGINE).eng
    with pytest.raises(ValueError, match="combustion_efficiency"):
        MultiCylinderEngine(eng, _cell(eta), truth="independent")


def test_the_burn_converts_the_stated_fraction_and_conserves_mass():
    """The Wiebe burn of the kernel (port fuel, the engine's parameters at case 8, its efficiency
    from the independent truth's key) stepped over the whole burn: fuel and air converted are
    eta x (burned fraction) of what the cylinder held at the start of the burn, at the charge's
    own air/fuel ratio, and air + fuel + burned gas stays the same mass."""
    for eta in (None, 0.95):
        e = _engine("independent", eta)
        want = e.eng.combustion_efficiency if eta is None else eta
        cpar = e.cpar[:1].copy()
        cs = np.zeros((1, L.NCS))
        vm = np.array([[500e-6, 500e-6 / 14.5, 100e-6]])
        m0 = vm.sum()
        ma0, mf0 = vm[0, 0], vm[0, 1]
        vU = np.zeros(1)
        eacc = np.zeros(64)
        th0, dth = cpar[0, L.C_TH0], cpar[0, L.C_DTH]
        for th in np.arange(th0 - 5.0, th0 + dth + 5.0, 0.25):
            _burn(0, float(th), cpar, cs, vm, vU, eacc)
        xb = cs[0, L.XB]
        assert 0.99 < xb <= 1.0
        np.testing.assert_allclose(cs[0, L.QCOMB_FUEL], want * xb * mf0, rtol=1e-12)
        np.testing.assert_allclose(ma0 - vm[0, 0], want * xb * ma0, rtol=1e-12)
        np.testing.assert_allclose(vm.sum(), m0, rtol=1e-14)
