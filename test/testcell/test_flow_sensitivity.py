"""The physics core's steady flow exponent for the test cell's throttle loop (opt-in,
MultiCylinderEngine.throttle_flow_model).

Independent check of the physics: at low valve overlap the engine breathes as speed-density
(fresh-air flow ~ MAP, n near 1); at high overlap more MAP also means less exhaust
re-breathing, so the flow moves several times as fast as MAP. In the cell the opt-in loop
takes that exponent (clipped to [1, 3]) and converges in fewer cycles than the speed-density
step it replaces at a throttled high-overlap case, to the same point within the convergence
tolerances.
"""

from __future__ import annotations

import pytest

from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics import flow_sensitivity as fs
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine


def _core(case: str):
    op = load_cases("gm42_l6")[case]
    return fs.core_flow_exponent(load_engine("gm42_l6"), op, op.map_pa, 1.02 * 101325.0, 14.5, 298.15)


def test_core_exponent_is_speed_density_at_low_overlap_and_steeper_at_high_overlap():
    low, high = _core("6"), _core("8")     # case 6: small overlap, 8: large overlap (both ~0.9 bar)
    assert 0.9 < low.n_eng < 1.4, low
    assert high.n_eng > 2.5, high
    assert high.airflow_kg_s < low.airflow_kg_s     # re-breathing displaces fresh air


def test_core_exponent_is_none_when_the_core_does_not_converge(monkeypatch):
    monkeypatch.setattr(fs, "CORE_MAX_CYCLES", 1)
    assert _core("8") is None


def test_cell_with_the_core_exponent_converges_faster_to_the_same_point():
    # against the speed-density step (the secant, the cell's default since 2026-12-18, is off in
    # both: with it on, its own estimate replaces the given exponent after two cycles)
    op = load_cases("gm42_l6")["2"]                 # throttled (89 kPa), large overlap
    ref_eng = MultiCylinderEngine.from_config("gm42_l6")
    ref_eng.throttle_secant = False
    ref = ref_eng.run_to_convergence(op)
    eng = MultiCylinderEngine.from_config("gm42_l6")
    eng.throttle_secant = False
    eng.throttle_flow_model = fs.core_flow_exponent
    r = eng.run_to_convergence(op)
    assert ref.converged and r.converged
    assert eng.last_core_n is not None and eng.last_core_n > 3.0     # clipped to 3 in the step
    assert r.cycles < ref.cycles, (r.cycles, ref.cycles)
    tol = eng.cell.convergence
    assert r.rgf_true == pytest.approx(ref.rgf_true, abs=2 * tol.rgf_tol)
    assert r.last.map_pa == pytest.approx(ref.last.map_pa, abs=eng.cell.controllers.map_tol_pa)
