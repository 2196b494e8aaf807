"""Window checks and the uncertainty registry (no simulation needed)."""

import dataclasses

import numpy as np
import pytest

from residual_estimator_ros.estimate.uncertainty import (
    PARAMETERS, apply_perturbation, combine_sigma, default_sigmas, parameters_for)
from residual_estimator_ros.estimate.window import Window


def _w(**kw):
    base = dict(theta_start_deg=-360.0, theta_step_deg=0.5, pressure_pa=np.linspace(0, 1e5, 1440),
                map_pa=0.9e5, pexh_pa=1.01e5, t_int_k=298.0, t_exh_tc_k=880.0, airflow_cyl_kg_s=4e-3,
                rpm=1400.0, afr=14.6)
    base.update(kw)
    return Window(**base)


def test_window_checks():
    assert _w().problems() == []
    assert any("map_pa" in s or "range" in s for s in _w(map_pa=0.9).problems())   # bar slip
    assert any("NaN" in s for s in _w(pressure_pa=np.full(1440, np.nan)).problems())
    assert any("temperatures" in s for s in _w(t_int_k=25.0).problems())
    assert any("AFR" in s or "fuel" in s for s in _w(afr=None).problems())
    assert _w(afr=None, fuel_flow_cyl_kg_s=4e-3 / 14.5).afr_value() == pytest.approx(14.5)
    two = _w(pressure_pa=np.stack([np.zeros(1440), np.full(1440, 2.0)]))
    assert np.allclose(two.mean_trace(), 1.0)


def test_spec_table_is_complete():
    names = {p.name for p in parameters_for("cylinder-pressure")}
    # docs/method.md §3 has 21 rows; the port fuel's wall-film fraction (physics/port_fuel.py) is added
    assert len(names - {"wall_film_fraction"}) == 21 and "wall_film_fraction" in names
    assert len(parameters_for("port-pressure")) > len(names) - 4
    assert default_sigmas()["pegging"] == 1e3


def test_perturbations_and_combination():
    w = _w()
    w2, m2 = apply_perturbation(w, {}, "airflow", 0.01)
    assert w2.airflow_cyl_kg_s == pytest.approx(4.04e-3) and m2 == {}
    w3, _ = apply_perturbation(w, {}, "transducer_gain", 0.01)
    assert np.allclose(w3.pressure_pa, w.pressure_pa * 1.01)
    w4, _ = apply_perturbation(w, {}, "crank_encoder", 0.5)
    assert w4.theta_start_deg == -359.5
    _, m5 = apply_perturbation(w, {"ca50": 1.0}, "ca50", 2.0)
    assert m5 == {"ca50": 3.0}
    s, c = combine_sigma({"a": 2.0, "b": -1.0}, {"a": 0.2, "b": 0.3})
    assert s == pytest.approx(0.5) and c["b"] == pytest.approx(0.3)
    assert all(p.kind in ("window", "model") for p in PARAMETERS)
    assert dataclasses.is_dataclass(w)


def test_random_input_errors_follow_their_sigmas():
    """The calibration check's draws: one per applicable input, normal with its 1-sigma truncated
    at +/- 2 sigma, the same for the same seed; over many draws, the truncated normal's spread."""
    from residual_estimator_ros.estimate.uncertainty import draw_input_errors

    sig = default_sigmas()
    a = draw_input_errors(np.random.default_rng(7), sig, "cylinder-pressure")
    assert a == draw_input_errors(np.random.default_rng(7), sig, "cylinder-pressure")
    # (the port fuel's wall-film fraction only where the engine runs the film model)
    assert set(a) == {p.name for p in parameters_for("cylinder-pressure") if sig.get(p.name, 0.0) > 0}
    assert a != draw_input_errors(np.random.default_rng(8), sig, "cylinder-pressure")
    rng = np.random.default_rng(1)
    draws = [draw_input_errors(rng, sig, "cylinder-pressure") for _ in range(4000)]
    for name in ("airflow", "t_exh", "compression_ratio"):
        x = np.array([d[name] for d in draws])
        # a normal truncated at +/- 2 sigma: spread 0.8796 sigma, 71.7 % of draws within 1 sigma
        assert np.max(np.abs(x)) <= 2.0 * sig[name], name
        assert np.std(x) == pytest.approx(0.8796 * sig[name], rel=0.05), name
        assert np.mean(np.abs(x) <= sig[name]) == pytest.approx(0.7165, abs=0.03), name
        assert abs(np.mean(x)) < 0.05 * sig[name], name
    assert "t_exh" not in draw_input_errors(rng, {**sig, "t_exh": 0.0}, "cylinder-pressure")


def test_total_sigma_and_its_config():
    from residual_estimator_ros.estimate.estimator import EstimatorConfig
    from residual_estimator_ros.estimate.uncertainty import total_sigma

    assert total_sigma(0.003, 0.004) == pytest.approx(0.005, rel=1e-12)
    assert total_sigma(0.003, 0.0) == 0.003
    assert EstimatorConfig().model_structure_sigma_rgf is None   # None: the engine file's own
    for bad in (-0.01, float("nan"), 1.5):
        with pytest.raises(ValueError, match="model_structure_sigma_rgf"):
            EstimatorConfig(model_structure_sigma_rgf=bad)


def test_structural_sigma_per_engine(tmp_path):
    """Each engine file states its own structural 1-sigma (from its development set); the
    config overrides it, and an engine without one falls back to the GM decision set's."""
    import dataclasses

    import yaml

    from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
    from residual_estimator_ros.estimate.uncertainty import MODEL_STRUCTURE_SIGMA_RGF
    from residual_estimator_ros.paths import config_dir
    from residual_estimator_ros.physics.engine_config import load_engine

    sig = {}
    for name in ("gm42_l6", "diesel05_sc", "gdi16_i4"):
        eng = load_engine(name)
        raw = eng.raw["structural_uncertainty"]
        assert eng.model_structure_sigma_rgf == raw["rgf_sigma"] and 0.0 < eng.model_structure_sigma_rgf < 0.05
        assert raw["source"]   # the file names the set and the run it was measured on
        assert ResidualEstimator(eng).model_structure_sigma_rgf() == eng.model_structure_sigma_rgf
        sig[name] = eng.model_structure_sigma_rgf
    assert sig["gm42_l6"] == MODEL_STRUCTURE_SIGMA_RGF   # the GM figure is also the fallback
    eng = load_engine("gdi16_i4")
    assert ResidualEstimator(eng, EstimatorConfig(model_structure_sigma_rgf=0.02)).model_structure_sigma_rgf() == 0.02
    assert ResidualEstimator(dataclasses.replace(eng, model_structure_sigma_rgf=None)).model_structure_sigma_rgf() \
        == MODEL_STRUCTURE_SIGMA_RGF
    d = yaml.safe_load((config_dir() / "engines" / "gdi16_i4.yaml").read_text())
    for bad in ({"rgf_sigma": -0.01}, {"rgf_sigma": "x"}, {"source": "no value"}, 0.01):
        d["structural_uncertainty"] = bad
        p = tmp_path / "bad.yaml"
        p.write_text(yaml.safe_dump(d))
        with pytest.raises(ValueError, match="structural_uncertainty"):
            load_engine(p)
