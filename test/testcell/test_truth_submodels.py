"""The independent truth's per-sub-model switch (test-cell file ``independent_truth.shared_sub_models``).

Each sub-model switched back to the shared one must make exactly its own cylinder parameters
(or Cd factors, or the intake-temperature reading) those of the shared truth and leave the
others the independent truth's; all six switched together must give the shared truth's
parameters. The reference is the shared-truth engine built from the same files.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.testcell import layout as L
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.config import TestCellConfig, TruthSubModel
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

ENGINE = "diesel05_sc"
# the columns each sub-model sets in a cylinder's parameter row
COLUMNS = {
    TruthSubModel.HEAT_TRANSFER: (L.C_HT_MODEL, L.C_HTM),
    TruthSubModel.WALL_TEMPERATURES: (L.C_TLINER, L.C_THEAD, L.C_TPIST),
    TruthSubModel.CREVICE: (L.C_V_CREV,),
    TruthSubModel.BLOWBY: (L.C_BB_MODEL, L.C_BB_AREA, L.C_BB),
}


def _engine(truth: str, shared: tuple[str, ...] | None = None) -> MultiCylinderEngine:
    """The engine with its parameters set at a development-set point (no cycle is run)."""
    e = MultiCylinderEngine.from_config(ENGINE, truth=truth, shared_sub_models=shared)
    op = load_cases(ENGINE, config_dir() / "devsets" / f"{ENGINE}.yaml")["DD4"]
    e._set_operating_point(op, ccv=False)
    return e


@pytest.fixture(scope="module")
def reference() -> tuple[MultiCylinderEngine, MultiCylinderEngine]:
    return _engine("shared"), _engine("independent")


def test_independent_truth_differs_from_shared_in_every_switched_part(reference):
    sh, ind = reference
    for m, cols in COLUMNS.items():
        assert not np.array_equal(sh.cpar[:, cols], ind.cpar[:, cols]), m
    assert not np.allclose(sh.aif, ind.aif) and not np.allclose(sh.aef, ind.aef)


@pytest.mark.parametrize("sub", list(TruthSubModel), ids=lambda m: m.value)
def test_one_sub_model_switched_to_shared(reference, sub):
    sh, ind = reference
    e = _engine("independent", (sub.value,))
    assert e.indep is not None and not e.indep.own(sub)
    for m, cols in COLUMNS.items():
        want = sh if m is sub else ind
        np.testing.assert_array_equal(e.cpar[:, cols], want.cpar[:, cols], err_msg=f"{sub.value}: {m.value}")
    want_cd = sh if sub is TruthSubModel.FLOW_BENCH_CD else ind
    for name in ("aif", "air_", "aef", "aer"):
        np.testing.assert_array_equal(getattr(e, name), getattr(want_cd, name), err_msg=name)


def test_all_switched_gives_the_shared_parameters(reference):
    sh, _ = reference
    e = _engine("independent", tuple(m.value for m in TruthSubModel))
    np.testing.assert_array_equal(e.cpar, sh.cpar)
    for name in ("aif", "air_", "aef", "aer"):
        np.testing.assert_array_equal(getattr(e, name), getattr(sh, name))


def test_file_key_read_and_default_unchanged():
    p = config_dir() / "testcell" / f"{ENGINE}.yaml"
    cell = TestCellConfig.load(p)
    assert cell.independent_truth is not None and cell.independent_truth.shared_sub_models == ()
    it = dataclasses.replace(cell.independent_truth, shared_sub_models=(TruthSubModel.CREVICE,))
    eng = MultiCylinderEngine.from_config(ENGINE).eng
    e = MultiCylinderEngine(eng, dataclasses.replace(cell, independent_truth=it), truth="independent")
    assert e.cpar[0, L.C_V_CREV] == 0.0 and not e.indep.own(TruthSubModel.CREVICE)
    assert e.indep.own(TruthSubModel.BLOWBY)


def test_bad_sub_model_names_are_refused():
    with pytest.raises(ValueError, match="shared_sub_models"):
        MultiCylinderEngine.from_config(ENGINE, truth="independent", shared_sub_models=("crevices",))
    with pytest.raises(ValueError, match="independent truth only"):
        MultiCylinderEngine.from_config(ENGINE, truth="shared", shared_sub_models=("crevice",))
    with pytest.raises(ValueError, match="shared_sub_models"):
        TestCellConfig.from_dict({**_cell_dict(), "independent_truth": {
            **_cell_dict()["independent_truth"], "shared_sub_models": ["walls"]}})


def _cell_dict() -> dict:
    import yaml
    return yaml.safe_load((config_dir() / "testcell" / f"{ENGINE}.yaml").read_text())
