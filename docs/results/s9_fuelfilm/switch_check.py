"""GM case 8 (independent truth) and GDI G01 (shared truth), 3 cycles from a fresh start: the
last cycle's truth of the test cell of the tree it runs in, as JSON on stdout.

    python switch_check.py [film|cell_temperature]   (no argument: the tree's default)
"""
import dataclasses
import json
import sys

from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

POINTS = [("gm42_l6", None, "8", "independent"), ("gdi16_i4", "config/devsets/gdi16_i4.yaml", "G01", "shared")]


def main(model: str | None) -> None:
    out = {}
    for eng, cases_file, case, truth in POINTS:
        cell = MultiCylinderEngine.from_config(eng, truth=truth)
        if model:
            fi = dataclasses.replace(cell.cell.fuel_injection, port_fuel_model=model)
            cell.cell = dataclasses.replace(cell.cell, fuel_injection=fi)
        c = cell.run_to_convergence(load_cases(eng, cases_file)[case], max_cycles=3).last
        out[f"{eng}_{case}_{truth}"] = dict(
            rgf=c.rgf.tolist(), t_ivc_k=c.t_ivc_k.tolist(), nmep_pa=c.nmep_pa.tolist(),
            m_trap_kg=c.m_trap_kg.tolist(), energy_in_j=c.energy_in_j, film_heat_j=getattr(c, "film_heat_j", None),
            fuel_kg=c.fuel_kg.tolist(), bal=c.energy_balance_error_j)
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
