"""The runner column cannot draw its port below vacuum (cylinder_kernel._intake_runner).

Found by the 1-sigma of the input-error calibration check at a diesel NVO point: a perturbed
simulation (intake HT multiplier 1.8, backflow areas x3, 50 deg exhaust advance) raised
ZeroDivisionError in the cycle kernel. The NVO backflow (60 g/s, choked at the valve)
accelerated the runner column out of the 50 cm^3 port faster than the valve fed it; the lumped
column had no bound on that outflow, so the port was drawn to 3 kPa and 0.3 mg, its state went
to round-off (T 1e7 K, gamma = 1.0) and cp = gamma R / (gamma - 1) divided by zero. The
column's flow out of the port is now capped at the critical flux of the port's gas. The
inputs and the warm state of the failing simulation are kept in
test/data/physics/diesel_nvo_port_choke_warm_state.npz.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from residual_estimator_ros.physics import cylinder_kernel as K
from residual_estimator_ros.physics.single_cylinder import SimInputs, SimState, SingleCylinderSim

DATA = Path(__file__).resolve().parents[1] / "data" / "physics" / "diesel_nvo_port_choke_warm_state.npz"


def _case() -> tuple[SimInputs, SimState]:
    z = np.load(DATA)
    inp = SimInputs(**json.loads(str(z["inputs"])))
    warm = SimState(x=z["x"].copy(), k_blowby=float(z["k_blowby"]), far_exh=z["far_exh"].copy(),
                    m_fuel_ref=float(z["m_fuel_ref"]), m_inj=float(z["m_inj"]), step_deg=float(z["step_deg"]),
                    nsub=z["nsub"].copy(), last_cycle=z["last_cycle"].copy(),
                    intake_model=tuple(int(v) for v in z["intake_model"]))
    return inp, warm


def test_critical_flux_is_the_textbook_choked_flow():
    """A p0 / sqrt(R T0) x 0.6847 for gamma 1.4 (the critical flow function), 0 without gas."""
    par = np.zeros(K.NPAR)
    par[K.Q_DI_PORT] = 0.032
    area = 0.25 * np.pi * 0.032 ** 2
    p0, t0, r = 1.2e5, 320.0, 287.0
    assert K._critical_flux(p0, t0, r, 1.4, par) == pytest.approx(0.68473 * area * p0 / np.sqrt(r * t0), rel=1e-4)
    # gamma 1.3: sqrt(1.3) (2 / 2.3)^(2.3 / 0.6) = 0.66726
    assert K._critical_flux(p0, t0, r, 1.3, par) == pytest.approx(0.66726 * area * p0 / np.sqrt(r * t0), rel=1e-4)
    assert K._critical_flux(0.0, t0, r, 1.4, par) == 0.0


def test_failing_diesel_nvo_simulation_runs_from_its_warm_state():
    """The simulation that divided by zero (same inputs, same warm state) now converges."""
    inp, warm = _case()
    sim = SingleCylinderSim("diesel05_sc")
    res = sim.run(inp, warm=warm, max_cycles=15)
    assert res.converged
    assert 0.05 < res.m_burned_ivc_kg / res.m_trap_ivc_kg < 0.6
    assert np.all(res.t_k > 250.0) and np.all(res.p_pa > 1.0e4)


def test_failing_diesel_nvo_simulation_converges_cold_with_closed_balances():
    """Cold, the old kernel ran 40 cycles without converging (RGF 0.99). Now it converges, and
    the column cap moves no mass or energy out of the books: the intake side's and the
    cylinder's balances close as at any other point."""
    inp, _ = _case()
    sim = SingleCylinderSim("diesel05_sc")
    res = sim.run(inp)
    assert res.converged and res.cycles < 30
    assert 0.05 < res.m_burned_ivc_kg / res.m_trap_ivc_kg < 0.6
    assert np.all(res.t_k > 250.0)
    assert abs(res.balance["mass_residual_rel"]) < 1e-9
    assert abs(res.balance["energy_residual_rel"]) < 1e-9
