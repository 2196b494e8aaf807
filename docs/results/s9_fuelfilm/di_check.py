"""Diesel DD1 (development set, direct injection, independent truth), 3 cycles from a fresh
start: the last cycle's truth of the tree it runs in, as JSON on stdout."""
import json

from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

cell = MultiCylinderEngine.from_config("diesel05_sc", truth="independent")
c = cell.run_to_convergence(load_cases("diesel05_sc", "config/devsets/diesel05_sc.yaml")["DD1"], max_cycles=3).last
print(json.dumps(dict(rgf=c.rgf.tolist(), t_ivc_k=c.t_ivc_k.tolist(), nmep_pa=c.nmep_pa.tolist(),
                      m_trap_kg=c.m_trap_kg.tolist(), energy_in_j=c.energy_in_j, heat_to_gas_j=c.heat_to_gas_j,
                      bal=c.energy_balance_error_j)))
