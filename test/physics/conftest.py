"""Shared fixtures of the physics tests: the GM engine and its single-cylinder simulation."""

import pytest

from residual_estimator_ros.physics.engine_config import load_engine
from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim


@pytest.fixture(scope="module")
def eng():
    return load_engine("gm42_l6")


@pytest.fixture(scope="module")
def sim(eng):
    return SingleCylinderSim(eng, step_deg=0.5)
