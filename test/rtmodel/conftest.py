"""Shared fixtures of the real-time model tests."""

import pytest

from helpers.rt_helpers import random_model


@pytest.fixture(params=["fox", "fox_ratio", "flow_ratio", "flow", "flow_log"])
def any_model(request):
    return random_model(request.param, seed=3)
