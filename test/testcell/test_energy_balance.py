"""Whole-engine energy balance of the test cell (issue 13): over every cycle, what the reservoirs
and injectors put in, minus what the tailpipe and the blowby take out, minus the piston work,
plus the net wall heat into the gas, equals the change of the energy held in pipes, volumes and
crevices - to round-off, because every flux is applied to both sides of each interface.

The reference is the first law itself, not a number of the code: the accumulators are
independent book-keeping of each exchange (kernel.py, layout E_QW / E_WORK / E_FUEL_E /
E_BB_E), the stored energy is read from the state arrays. Covered: port injection with the
independent truth (Hohenberg heat transfer, crevice, orifice blowby) and with the shared truth
(Woschni, pressure-proportional blowby), direct injection with boost and back pressure (diesel).
"""

from __future__ import annotations

import pytest

from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine


def _scale_j(c) -> float:
    """Magnitude of the cycle's energy exchanges, against which round-off is judged (J)."""
    return abs(c.energy_in_j) + abs(c.energy_out_j) + abs(c.work_j) + abs(c.heat_to_gas_j)


@pytest.mark.parametrize("engine,case,truth", [("gm42_l6", "8", "independent"), ("gm42_l6", "8", "shared"),
                                               ("diesel05_sc", "D8", None)])
def test_every_cycle_closes_the_energy_balance(engine, case, truth):
    cell = MultiCylinderEngine.from_config(engine, truth=truth)
    r = cell.run_to_convergence(load_cases(engine)[case], max_cycles=3)
    c = r.last
    assert abs(c.energy_balance_error_j) <= 1e-10 * _scale_j(c), (c.energy_balance_error_j, _scale_j(c))
    # the parts have the signs of a fired engine: work out, net heat lost to the walls
    assert c.work_j > 0.0 and c.heat_to_gas_j < 0.0


def test_converged_engine_stores_no_energy_from_cycle_to_cycle():
    """At cyclic convergence (case 8, run to the test cell's own criteria) the energy held
    changes by a small fraction of the work per cycle: in = out + work - heat."""
    cell = MultiCylinderEngine.from_config("gm42_l6")
    r = cell.run_to_convergence(load_cases("gm42_l6")["8"], max_cycles=60)
    assert r.converged, r.convergence
    c = r.last
    assert abs(c.energy_balance_error_j) <= 1e-10 * _scale_j(c)
    assert abs(c.storage_energy_change_j) < 0.01 * c.work_j, (c.storage_energy_change_j, c.work_j)
