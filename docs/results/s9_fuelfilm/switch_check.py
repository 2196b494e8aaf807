"""GM case 8 and GDI G01, 3 cycles: the test cell of this tree (optionally with port_fuel_model
cell_temperature) -> JSON of the last cycle's truth."""
import dataclasses, json, sys
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine
model = sys.argv[1] if len(sys.argv) > 1 else None
out = {}
for eng, cf, case, truth in [("gm42_l6", None, "8", "independent"), ("gdi16_i4", "config/devsets/gdi16_i4.yaml", "G01", "shared")]:
    cell = MultiCylinderEngine.from_config(eng, truth=truth)
    if model:
        cell.cell = dataclasses.replace(cell.cell, fuel_injection=dataclasses.replace(cell.cell.fuel_injection, port_fuel_model=model))
    c = cell.run_to_convergence(load_cases(eng, cf)[case], max_cycles=3).last
    out[f"{eng}_{case}_{truth}"] = dict(rgf=c.rgf.tolist(), t_ivc_k=c.t_ivc_k.tolist(), nmep_pa=c.nmep_pa.tolist(),
                                       m_trap_kg=c.m_trap_kg.tolist(), energy_in_j=c.energy_in_j,
                                       film_heat_j=getattr(c, "film_heat_j", None), fuel_kg=c.fuel_kg.tolist(),
                                       bal=c.energy_balance_error_j)
print(json.dumps(out))
