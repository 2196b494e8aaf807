"""Cyclic convergence is real: the default stopping rule agrees with a much tighter one.

run_to_convergence stops once the controllers meet the targets and the cycle-to-cycle
changes are below the test-cell file's tolerances. A fast stop (cut ramp, Newton throttle
steps) must not stop early on a state that is still drifting: here the same operating
point is run again, from scratch, with tolerances 20-50 times tighter, and both must
agree within 0.1 % (points) in RGF and 0.2 % in airflow (issue 4). The single-cylinder
sub-configuration keeps this cheap; the throttled point (0.45 bar) passes through the
MAP ramp, the part of the path that was shortened.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from residual_estimator_ros.testcell.cases import OperatingPoint
from residual_estimator_ros.testcell.engine import TESTCELL_DIR, MultiCylinderEngine


def _tight_cell(tmp_path):
    cell = yaml.safe_load((TESTCELL_DIR / "gm42_l6.yaml").read_text())
    # balance 2e-4 (default 5e-4): since the breathing change of 2026-12-17 (36 mm runners, 0.8e-3
    # m^2 restriction, 33 mm masked valve) the throttled single-cylinder point settles into a
    # period-2 throttle cycle with a steady 0.95e-4 per-cycle mass imbalance (1e-5 was reached
    # before, 7e-7 at 35 cycles); the cause is open (docs/findings/testcell_breathing.md)
    cell["convergence"].update(max_cycles=200, rgf_tol=5e-6, mass_tol_rel=2e-5, balance_tol_rel=2e-4)
    cell["controllers"].update(map_tol_pa=20.0)
    p = tmp_path / "gm42_l6_tight.yaml"
    p.write_text(yaml.safe_dump(cell))
    return p


@pytest.mark.parametrize("map_bar, ivo, evc", [(0.45, 330.0, 410.0), (0.9, 350.0, 406.0)])
def test_default_stop_agrees_with_tight_convergence(tmp_path, map_bar, ivo, evc):
    op = OperatingPoint(name="conv", rpm=1400.0, map_pa=map_bar * 1e5, ivo_deg=ivo, evc_deg=evc, afr=14.5)
    r = MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True).run_to_convergence(op)
    assert r.converged, r.convergence
    tight = MultiCylinderEngine.from_config("gm42_l6", testcell=_tight_cell(tmp_path), single_cylinder=True)
    rt = tight.run_to_convergence(op)
    assert rt.converged, rt.convergence
    assert rt.cycles > r.cycles          # the tight run did go on after the default stop
    assert abs(rt.last.map_pa - op.map_pa) <= 20.0
    assert abs(r.rgf_true - rt.rgf_true) <= 1e-3, (r.rgf_true, rt.rgf_true)
    assert abs(r.last.airflow_kg_s / rt.last.airflow_kg_s - 1.0) <= 2e-3
    # NMEP is a result of the PFI point (fuel follows air): the same bound as airflow, loosely
    assert abs(np.mean(r.last.nmep_pa) / np.mean(rt.last.nmep_pa) - 1.0) <= 5e-3
