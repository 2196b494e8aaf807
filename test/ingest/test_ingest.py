"""Ingest checks: every bad-input case gives its reason; good data passes."""

import math

import numpy as np
import pytest

from residual_estimator_ros.ingest import IngestConfig, check_averages, check_pressure

from helpers.synth import averages, pressure_cycle

CFG = IngestConfig(n_cylinders=6, theta_step_deg=0.5, theta_start_deg=-360.0)


def test_good_trace_and_averages_pass():
    assert check_pressure(pressure_cycle(1, 3), CFG).ok
    assert check_averages(averages(1), CFG).ok


def _bad(pc, reason):
    r = check_pressure(pc, CFG)
    assert not r.ok and r.reason == reason, (r, reason)
    assert r.detail  # always a human-readable reason
    return r


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_nan_inf_samples(value):
    pc = pressure_cycle(1, 2)
    pc.pressure_pa[700] = value
    r = _bad(pc, "nan_or_inf")
    assert "index 700" in r.detail


def test_wrong_length():
    pc = pressure_cycle(1, 2)
    pc.pressure_pa = pc.pressure_pa[:-1]
    _bad(pc, "wrong_length")


def test_crank_step_mismatch():
    # a 1 deg trace of correct length for 1 deg is still wrong when the config says 0.5 deg
    _bad(pressure_cycle(1, 2, step_deg=1.0), "crank_step_mismatch")


def test_crank_start_mismatch():
    _bad(pressure_cycle(1, 2, start_deg=-180.0), "crank_start_mismatch")


def test_cylinder_out_of_range():
    _bad(pressure_cycle(1, 0), "cylinder_out_of_range")
    _bad(pressure_cycle(1, 7), "cylinder_out_of_range")


def test_speed_invalid():
    _bad(pressure_cycle(1, 1, rpm=math.nan), "speed_invalid")


@pytest.mark.parametrize("scale,unit", [(1e-5, "bar"), (1e-3, "kPa"), (1e-6, "MPa")])
def test_unit_slip(scale, unit):
    pc = pressure_cycle(1, 1)
    pc.pressure_pa = pc.pressure_pa * scale
    r = _bad(pc, "pressure_unit_slip")
    assert unit in r.detail


def test_out_of_range_high_and_pegged_negative():
    pc = pressure_cycle(1, 1)
    pc.pressure_pa = pc.pressure_pa * 1e5  # bar->Pa applied twice
    _bad(pc, "pressure_out_of_range")
    pc = pressure_cycle(1, 1, offset_pa=-1.5e5)
    pc.pegged = True  # absolute trace cannot be negative
    _bad(pc, "pressure_out_of_range")
    pc.pegged = False  # the same values as a relative piezo trace are fine
    assert check_pressure(pc, CFG).ok


@pytest.mark.parametrize("field", ["intake_manifold_pressure_pa", "air_mass_flow_kg_s",
                                   "exhaust_temperature_k", "intake_cam_phase_deg"])
def test_averages_missing(field):
    av = averages(1)
    setattr(av, field, math.nan)
    r = check_averages(av, CFG)
    assert not r.ok and r.reason == "averages_missing" and field in r.detail


def test_optional_average_may_be_nan():
    av = averages(1)
    av.nmep_pa = math.nan
    av.egr_fraction = math.nan
    assert check_averages(av, CFG).ok


@pytest.mark.parametrize("field,value,reason,word", [
    ("intake_manifold_pressure_pa", 0.9, "averages_unit_slip", "bar"),
    ("exhaust_manifold_pressure_pa", 102.0, "averages_unit_slip", "kPa"),
    ("intake_air_temperature_k", 25.0, "averages_unit_slip", "deg C"),
    ("air_mass_flow_kg_s", 30.0, "averages_unit_slip", "g/s"),
    ("intake_manifold_pressure_pa", 9.0e6, "averages_out_of_range", "Pa"),
    ("egr_fraction", 1.5, "averages_out_of_range", "egr"),
    ("engine_speed_rpm", 50000.0, "averages_out_of_range", "rpm"),
])
def test_averages_slips_and_ranges(field, value, reason, word):
    av = averages(1)
    setattr(av, field, value)
    r = check_averages(av, CFG)
    assert not r.ok and r.reason == reason and word in r.detail, r


def test_config_from_dict_ignores_unknown_keys():
    c = IngestConfig.from_dict({"n_cylinders": 4, "theta_step_deg": 1.0, "something_else": 3})
    assert c.n_cylinders == 4 and c.samples_per_trace == 720
    assert np.isclose(c.theta_step_deg, 1.0)


def test_shipped_parameter_files_give_typed_configs():
    from residual_estimator_ros.nodes.common import load_params, node_config_file, sub_dict
    from residual_estimator_ros.window import WindowConfig

    p = load_params("rgf_window", [node_config_file("window")])
    ing = IngestConfig.from_dict(sub_dict(p, "ingest"))
    win = WindowConfig.from_dict(sub_dict(p, "window"))
    for cfg in (ing, win):
        for k, v in vars(cfg).items():
            assert type(v) is type(getattr(type(cfg)(), k)), (k, v)
    assert ing.p_max_pa == 3.0e7 and win.n_cycles == 10
    c = IngestConfig.from_dict({"p_max_pa": "1.0e5", "n_cylinders": 4.0})
    assert c.p_max_pa == 1.0e5 and c.n_cylinders == 4
    with pytest.raises(ValueError):
        IngestConfig.from_dict({"p_max_pa": "lots"})
