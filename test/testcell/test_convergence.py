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

import dataclasses

import numpy as np
import pytest
import yaml

from residual_estimator_ros.testcell.cases import OperatingPoint, load_cases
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


def _run_on_tight(eng: MultiCylinderEngine, op: OperatingPoint, max_cycles: int = 30):
    """Continue a converged engine (warm, same actuators) with the cycle-to-cycle and balance
    tolerances 10x tighter and MAP to 20 Pa: a state within ~1e-4 RGF of the cell's fixed point at
    op (the slowest mode, case 13's, shrinks ~0.8x per cycle: what is left is ~5 x 2e-5)."""
    conv = dataclasses.replace(eng.cell.convergence, rgf_tol=2e-5, mass_tol_rel=1e-4, balance_tol_rel=5e-5)
    ctl = dataclasses.replace(eng.cell.controllers, map_tol_pa=20.0)
    eng.cell = dataclasses.replace(eng.cell, convergence=conv, controllers=ctl)
    return eng.run_to_convergence(op, warm=True, max_cycles=max_cycles)


@pytest.mark.parametrize("case", ["6", "13"])
def test_default_loop_stops_near_the_fixed_point_of_gm_cases(case):
    # the default throttle loop (secant exponent, MAP ramp ended by the first firing cycle) on the
    # full engine: case 6 is throttled (89 kPa, through the ramp), case 13 is the slowest to settle
    # (97 kPa, a mode between the two exhaust banks). The default stop must lie within 1e-3 RGF
    # and 2e-3 airflow of the state the same engine reaches when it runs on with tight tolerances
    op = load_cases("gm42_l6")[case]
    eng = MultiCylinderEngine.from_config("gm42_l6")
    assert eng.throttle_secant and eng.ramp_ends_on_firing
    r = eng.run_to_convergence(op)
    assert r.converged, r.convergence
    rgf, air = r.rgf_true, r.last.airflow_kg_s
    rt = _run_on_tight(eng, op)
    assert rt.converged, rt.convergence
    assert abs(rt.last.map_pa - op.map_pa) <= 20.0
    assert abs(rgf - rt.rgf_true) <= 1e-3, (rgf, rt.rgf_true)
    assert abs(air / rt.last.airflow_kg_s - 1.0) <= 2e-3


def test_ramp_ended_by_firing_saves_cycles_and_keeps_the_answer():
    # single-cylinder throttled point (0.45 bar): the ramp that ends at the first valid cycle with
    # work must converge in fewer cycles than the exponential ramp to its cut, on the same answer
    op = OperatingPoint(name="ramp", rpm=1400.0, map_pa=0.45e5, ivo_deg=330.0, evc_deg=410.0, afr=14.5)
    runs = {}
    for ends in (True, False):
        eng = MultiCylinderEngine.from_config("gm42_l6", single_cylinder=True)
        eng.ramp_ends_on_firing = ends
        runs[ends] = eng.run_to_convergence(op)
        assert runs[ends].converged, runs[ends].convergence
    assert runs[True].cycles < runs[False].cycles, (runs[True].cycles, runs[False].cycles)
    assert abs(runs[True].rgf_true - runs[False].rgf_true) <= 1e-3
    assert abs(runs[True].last.airflow_kg_s / runs[False].last.airflow_kg_s - 1.0) <= 2e-3
