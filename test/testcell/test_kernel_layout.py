"""The test-cell kernel's array layouts and cylinder sub-model choice."""

from __future__ import annotations

import pytest

from residual_estimator_ros.physics import heat_transfer as ht
from residual_estimator_ros.testcell import kernel as K
from residual_estimator_ros.testcell import layout as L

# layout groups: (name prefix or explicit names, size constant)
_CS = ["MA", "MF", "MB", "P_IVC", "V_IVC", "T_IVC", "G_IVC", "MA_IVC", "MF_IVC", "MB_IVC", "WORK", "XB",
       "MA_C0", "MF_C0", "FUEL_IN", "BB_M", "PDT", "PDT_PREV", "MTRAP_PREV", "INT_IN", "INT_OUT",
       "EXH_OUT", "EXH_IN", "QWALL", "INT_IN_B", "EXH_IN_B", "INT_OUT_B", "IVC_DONE", "PSI_PREV",
       "WORK_GROSS", "M_EVO", "QCOMB_FUEL", "MIN_P", "CREV_MA", "CREV_MF", "CREV_MB", "CREV_H",
       "SL_RATIO"]


def _prefixed(prefix: str) -> list[str]:
    return [n for n, v in vars(L).items() if n.startswith(prefix) and isinstance(v, int)
            and not isinstance(v, bool) and n.isupper()]


@pytest.mark.parametrize("names, size", [
    (_CS, "NCS"), (_prefixed("C_"), "NCPAR"), (_prefixed("E_"), "NEACC"), (_prefixed("CH_"), "NCH"),
    (_prefixed("EC_"), "NECH"), (_prefixed("VS_"), "NVS"), (_prefixed("META_"), "NMETA")])
def test_each_layout_is_dense_and_sized_by_its_last_index(names, size):
    """Columns 0..N-1 each named exactly once: no spare slots, no two names on one column."""
    cols = sorted(getattr(L, n) for n in names)
    assert cols == list(range(getattr(L, size))), (size, cols)


def test_cycle_accumulators_are_cylinder_state_columns():
    assert set(L.CYCLE_ACCUMULATORS) <= set(range(L.NCS))
    assert L.MIN_P not in L.CYCLE_ACCUMULATORS    # reset to +inf-like, not to 0


def test_kernel_uses_the_core_woschni_constants():
    """The test cell's Woschni is the core's correlation, not a copy of its numbers."""
    assert K.WOSCHNI_C1_CLOSED is ht.WOSCHNI_C1_CLOSED
    assert K.WOSCHNI_C1_GAS_EXCHANGE is ht.WOSCHNI_C1_GAS_EXCHANGE
    assert K.WOSCHNI_C2_COMBUSTION is ht.WOSCHNI_C2_COMBUSTION
    assert K.woschni_h is ht.woschni_h and K.cylinder_wall_heat is ht.cylinder_wall_heat


@pytest.mark.parametrize("col", [L.C_HT_MODEL, L.C_BB_MODEL])
def test_unknown_cylinder_submodel_is_refused_with_a_reason(col):
    from residual_estimator_ros.testcell.cases import load_cases
    from residual_estimator_ros.testcell.engine import MultiCylinderEngine

    cell = MultiCylinderEngine.from_config("gm42_l6")
    cell.cpar[2, col] = 7.0
    with pytest.raises(ValueError, match=r"cylinders \[3\].* 7 is not one of"):
        cell.run_to_convergence(load_cases("gm42_l6")["8"], max_cycles=1)
