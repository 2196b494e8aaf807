"""Smoothness of SingleCylinderSim in its boundary pressures (finite-difference Jacobians).

The estimator differentiates RGF and airflow w.r.t. P_int / P_exh by finite
differences from a shared warm state. A discretisation that changes in steps
with the inputs (adaptive integer sub-step counts, event quantisation, loose
cyclic convergence) shows as scatter around a smooth curve. Reference: a
quadratic fit over 11 points 50 Pa apart; its largest residual is the noise.
Bounds: noise < 0.02 % of RGF and < 0.05 % of airflow (relative), and < 5 % of
the response to one 50 Pa step (the physics' own slope x step, ~0.07 % RGF and
~0.08-0.14 % airflow at case 8). Before the sub-step hysteresis the noise was
~0.16 % of both (the step response itself).
"""

from __future__ import annotations

import numpy as np
import pytest

from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim

STEP_PA = 50.0
NOISE_RGF_REL = 2e-4
NOISE_AIR_REL = 5e-4
NOISE_VS_STEP = 0.05


@pytest.fixture(scope="module", params=["nominal", "overflowing intake pipe"])
def setup(request):
    eng = load_engine("gm42_l6")
    sim = SingleCylinderSim(eng, step_deg=0.5)
    ip, ep = eng.phases_from_events(308, 443)   # docs/method.md §3 case 8 (EIVC+DICP, 1400 rpm, MAP 0.90 bar)
    base = dict(rpm=1400.0, p_int_pa=0.90e5, p_exh_pa=1.01e5, intake_phase_deg=ip, exhaust_phase_deg=ep,
                intake_cam="eivc", afr=14.6, ht_mult_exh_pipe=1.6)
    if request.param != "nominal":
        # the mixed pipe far smaller than the backflow: the overflow into the upstream store and
        # its return must not add noise (the nominal runner pushes its column into that store
        # and draws it back every cycle at case 8)
        base["int_pipe_volume_m3"] = 0.03e-3
        base["int_runner_cells"] = 0
    r0 = sim.run(sim.default_inputs(**base))
    assert r0.converged
    if request.param != "nominal":
        assert r0.balance["m_int_overflow_kg"] > 0.1 * r0.balance["m_int_valve_rev_kg"]
    else:
        assert r0.balance["m_int_upstream_store_kg"] > 0.0     # the runner's column reached the store
    return sim, base, r0


def _noise(d: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(largest residual of a quadratic fit, |slope| x STEP_PA), both relative to mean(y)."""
    c = np.polyfit(d, y, 2)
    res = y - np.polyval(c, d)
    return float(np.abs(res).max() / y.mean()), float(abs(c[1]) * STEP_PA / y.mean())


@pytest.mark.parametrize("field", ["p_int_pa", "p_exh_pa"])
def test_rgf_and_airflow_smooth_in_boundary_pressure(setup, field):
    sim, base, r0 = setup
    d = STEP_PA * np.arange(-5, 6)
    rgf, air = [], []
    for x in d:
        kw = dict(base)
        kw[field] += x
        r = sim.run(sim.default_inputs(**kw), warm=r0.state)   # shared warm state, as the estimator's FD
        assert r.converged
        rgf.append(r.rgf)
        air.append(r.airflow_kg_s)
    n_r, s_r = _noise(d, np.array(rgf))
    n_a, s_a = _noise(d, np.array(air))
    msg = f"{field}: RGF noise {n_r:.2e} (step response {s_r:.2e}), airflow noise {n_a:.2e} ({s_a:.2e})"
    assert n_r < NOISE_RGF_REL, msg
    assert n_a < NOISE_AIR_REL, msg
    assert n_r < NOISE_VS_STEP * s_r, msg
    assert n_a < NOISE_VS_STEP * s_a, msg


def test_result_independent_of_warm_history(setup):
    """The sub-step counts carried in the warm state come from another operating
    point: the converged answer must not remember it (beyond 0.02 % RGF)."""
    sim, base, r0 = setup
    far = sim.run(sim.default_inputs(**{**base, "p_int_pa": 0.80e5}))
    tight = dict(tol=1e-8, max_cycles=100)
    a = sim.run(sim.default_inputs(**base), **tight)
    b = sim.run(sim.default_inputs(**base), warm=far.state, **tight)
    assert a.converged and b.converged
    assert abs(b.rgf / a.rgf - 1.0) < NOISE_RGF_REL
    assert abs(b.airflow_kg_s / a.airflow_kg_s - 1.0) < NOISE_AIR_REL
