"""Grid check of the full six-cylinder test cell at GM cases 8 and 13 (issue 13): halving the pipe
cell size must move the truth by less than the bounds below.

The full study (three grids, Richardson extrapolation, the crank-step cap refined on its own) is
tools/grid_study.py; its results and what they mean are in docs/findings/testcell_grid.md. Measured
on the default 25 mm cells against 12.5 mm: case 8 RGF -0.26 % RGF, NMEP +1.4 %, airflow +1.2 %;
case 13 RGF -0.02 %, NMEP +0.15 %. The bounds are about 1.5 times those, so a change that makes
the scheme markedly more grid-dependent (a first-order slip, a boundary that stops converging)
fails here.
"""

from __future__ import annotations

import numpy as np
import pytest

from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

DX_DEFAULT_M = 0.025   # config/testcell/gm42_l6.yaml grid.dx_m


def _run(case: str, dx_m: float):
    cell = MultiCylinderEngine.from_config("gm42_l6", dx_m=dx_m)
    assert cell.dx_m == dx_m
    r = cell.run_to_convergence(load_cases("gm42_l6")[case], max_cycles=60)
    assert r.converged, r.convergence
    return r


@pytest.mark.slow
@pytest.mark.parametrize("case", ["8", "13"])
def test_halving_the_pipe_cells_moves_the_truth_little(case):
    coarse, fine = _run(case, DX_DEFAULT_M), _run(case, DX_DEFAULT_M / 2)
    assert abs(fine.last.map_pa - coarse.last.map_pa) < 500.0        # same operating point (controlled MAP)
    assert abs(fine.rgf_true - coarse.rgf_true) < 0.004
    nmep_c, nmep_f = np.mean(coarse.last.nmep_pa), np.mean(fine.last.nmep_pa)
    assert abs(nmep_f / nmep_c - 1.0) < 0.02
    assert abs(fine.last.airflow_kg_s / coarse.last.airflow_kg_s - 1.0) < 0.02
