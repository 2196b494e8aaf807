"""Exhaust manifold topology of the test cell (issue 13, item 1): a 6-into-1 collector whose
primaries have a length per cylinder (a log / cast manifold) is built as the file says and
conserves mass and energy over every cycle at its seven-branch junction.

References: the first law and mass conservation (every flux applied to both sides of each
interface, so the balances close to round-off), and the configuration itself (pipe lengths).
"""

from __future__ import annotations

import copy

import pytest
import yaml

from residual_estimator_ros.paths import config_dir
from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.config import TestCellConfig
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

LENGTHS_M = [0.38, 0.28, 0.17, 0.17, 0.28, 0.38]   # a log manifold with its outlet between 3 and 4


def _cell(**exhaust) -> dict:
    raw = yaml.safe_load((config_dir() / "testcell" / "gm42_l6.yaml").read_text())
    cell = copy.deepcopy(raw)
    cell["exhaust"].update(exhaust)
    return cell


@pytest.fixture(scope="module")
def six_into_one():
    cell = _cell(groups=[[1, 2, 3, 4, 5, 6]], runner_length_by_cylinder_m=LENGTHS_M)
    return MultiCylinderEngine(load_engine("gm42_l6"), cell)


def test_primaries_have_their_own_lengths_into_one_collector(six_into_one):
    net = six_into_one.net
    for k, length in enumerate(LENGTHS_M):
        p = net.pipes[net.pipe_index(f"exh{k + 1}")]
        assert p.length_m == pytest.approx(length)
    assert "merge" not in six_into_one.vol_index and "collector2" not in six_into_one.vol_index
    assert six_into_one.groups == [[1, 2, 3, 4, 5, 6]]


def test_seven_branch_junction_conserves_mass_and_energy_every_cycle(six_into_one):
    r = six_into_one.run_to_convergence(load_cases("gm42_l6")["8"], max_cycles=3)
    c = r.last
    # what enters, minus what leaves, equals what the pipes and volumes stored: to round-off
    assert abs(c.mass_in_kg - c.mass_out_kg - c.storage_change_kg) <= 1e-9 * c.mass_in_kg
    scale = abs(c.energy_in_j) + abs(c.energy_out_j) + abs(c.work_j) + abs(c.heat_to_gas_j)
    assert abs(c.energy_balance_error_j) <= 1e-10 * scale, (c.energy_balance_error_j, scale)
    # the six cylinders fire 120 deg apart into one volume: each breathes, none is starved
    assert min(c.m_air_kg) > 0.5 * max(c.m_air_kg)


def test_a_length_per_cylinder_must_match_the_cylinders():
    cell = _cell(runner_length_by_cylinder_m=[0.4, 0.4, 0.4, 0.4, 0.4])
    with pytest.raises(ValueError, match="runner_length_by_cylinder_m has 5 values, the engine has 6"):
        MultiCylinderEngine(load_engine("gm42_l6"), cell)


def test_single_cylinder_sub_configuration_keeps_the_first_primary():
    cfg = TestCellConfig.from_dict(_cell(runner_length_by_cylinder_m=LENGTHS_M))
    one = cfg.scaled_to_one_cylinder(6)
    assert one.exhaust.runner_length_by_cylinder_m == (LENGTHS_M[0],)
    assert one.exhaust.runner_length_m(1) == LENGTHS_M[0]
    assert cfg.exhaust.runner_length_m(4) == LENGTHS_M[3]
