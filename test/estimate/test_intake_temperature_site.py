"""Where the intake air temperature is measured (EstimatorConfig.intake_temperature_site) and
what the core does with it: the runner's overflow returns at the manifold reading (manifold) or
with its own heat (air box, before the plenum). The intrinsic study tells the estimator the
site its truth measures at (docs/findings/intrinsic_error.md, "Diesel shared truth")."""

from __future__ import annotations

import pytest

from residual_estimator_ros.estimate.estimator import EstimatorConfig
from residual_estimator_ros.estimate.options import IntakeTemperatureSite
from residual_estimator_ros.estimate.simadapter import SimAdapter
from residual_estimator_ros.estimate.studies import truth_intake_temperature_site
from residual_estimator_ros.physics.engine_config import load_engine


def test_site_option_parses_and_refuses_unknown_values():
    assert EstimatorConfig().intake_temperature_site is IntakeTemperatureSite.MANIFOLD
    assert EstimatorConfig(intake_temperature_site="air-box").intake_temperature_site is IntakeTemperatureSite.AIR_BOX
    with pytest.raises(ValueError, match="intake_temperature_site"):
        EstimatorConfig(intake_temperature_site="plenum")


@pytest.mark.parametrize(("site", "store_at_reading"), [("manifold", True), ("air-box", False)])
def test_site_sets_how_the_core_returns_the_runner_overflow(site, store_at_reading):
    adapter = SimAdapter(load_engine("diesel05_sc"), EstimatorConfig(intake_temperature_site=site))
    assert adapter._base.int_store_at_manifold_temperature is store_at_reading


def test_study_tells_the_estimator_where_its_truth_measures():
    assert truth_intake_temperature_site("independent", None) == "manifold"
    assert truth_intake_temperature_site("independent", ("crevice",)) == "manifold"
    assert truth_intake_temperature_site("independent", ("manifold_temperature",)) == "air-box"
    assert truth_intake_temperature_site("shared", None) == "air-box"
