"""Estimator options, unknown layouts and failed estimates: the typed forms and the string boundary."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from residual_estimator_ros.estimate.estimator import METHODS, PEGGING, RESID_MODES, Estimate, EstimatorConfig
from residual_estimator_ros.estimate.options import Method, Pegging, ResidMode
from residual_estimator_ros.estimate.unknowns import (
    LAYOUT_CYLINDER_PRESSURE, LN_HT_EXH, P_INT, PEG, RESID, cylinder_pressure_layout)


def test_option_strings_become_enums_and_still_equal_their_strings():
    cfg = EstimatorConfig(method="port-pressure", resid_mode="c", pegging="exhaust_window")
    assert cfg.method is Method.PORT_PRESSURE
    assert cfg.resid_mode is ResidMode.C
    assert cfg.pegging is Pegging.EXHAUST_WINDOW
    # the strings of config files, CLI and ROS parameters keep comparing equal, and print as before
    assert cfg.method == "port-pressure" and f"{cfg.pegging}" == "exhaust_window"
    assert json.dumps(cfg.resid_mode) == '"c"'
    # a fallback's string override (dataclasses.replace) is converted too
    assert dataclasses.replace(cfg, resid_mode="a").resid_mode is ResidMode.A
    assert EstimatorConfig(method=Method.CYLINDER_PRESSURE).method is Method.CYLINDER_PRESSURE


@pytest.mark.parametrize("field, bad, allowed", [("method", "cylinder", METHODS),
                                                  ("resid_mode", "d", RESID_MODES),
                                                  ("pegging", "polyC", PEGGING)])
def test_unknown_option_names_the_allowed_values(field, bad, allowed):
    with pytest.raises(ValueError) as exc:
        EstimatorConfig(**{field: bad})
    msg = str(exc.value)
    assert msg.startswith(f"{field} must be one of") and repr(bad) in msg
    assert all(v in msg for v in allowed)


def test_cli_choices_are_the_enum_values():
    import argparse

    from residual_estimator_ros.estimate.cli_common import add_estimator_options, config_kwargs

    p = argparse.ArgumentParser()
    add_estimator_options(p)
    cfg = EstimatorConfig(**config_kwargs(p.parse_args(["--mode", "b", "--pegging", "known"])))
    assert (cfg.resid_mode, cfg.pegging, cfg.method) == (ResidMode.B, Pegging.KNOWN, Method.CYLINDER_PRESSURE)
    with pytest.raises(SystemExit):
        p.parse_args(["--method", "port"])


def test_layouts():
    assert LAYOUT_CYLINDER_PRESSURE == (P_INT, RESID, LN_HT_EXH, PEG)
    assert cylinder_pressure_layout(fit_ht=True, auto_peg=True) == LAYOUT_CYLINDER_PRESSURE
    assert cylinder_pressure_layout(fit_ht=False, auto_peg=True) == (P_INT, RESID, PEG)
    assert cylinder_pressure_layout(fit_ht=True, auto_peg=False) == (P_INT, RESID, LN_HT_EXH)
    assert cylinder_pressure_layout(fit_ht=False, auto_peg=False) == (P_INT, RESID)


def test_failed_estimate_is_nan_and_not_converged():
    e = Estimate.failed("invalid input: x", 11, 20, 3, "cylinder-pressure", stamp_s=2.5, simulations=4)
    assert not e.converged and e.status == "invalid input: x" and e.iterations == 0
    assert (e.first_cycle, e.last_cycle, e.cylinder, e.stamp_s, e.simulations) == (11, 20, 3, 2.5, 4)
    numbers = [f.name for f in dataclasses.fields(Estimate) if f.type == "float"
               and f.name not in ("stamp_s", "elapsed_s", "backflow_area_scale", "resid_source_kg")]
    assert len(numbers) >= 20
    assert all(math.isnan(getattr(e, n)) for n in numbers), [n for n in numbers if not math.isnan(getattr(e, n))]
