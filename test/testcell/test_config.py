"""Typed test-cell configuration: every shipped file loads, bad files fail with the key and file."""

from __future__ import annotations

import math

import pytest
import yaml

from residual_estimator_ros.testcell.config import Combustion, Controllers, NmepControl, TestCellConfig
from residual_estimator_ros.testcell.engine import TESTCELL_DIR


def _raw(name: str = "gm42_l6") -> dict:
    return yaml.safe_load((TESTCELL_DIR / f"{name}.yaml").read_text())


@pytest.mark.parametrize("name", sorted(p.stem for p in TESTCELL_DIR.glob("*.yaml")))
def test_shipped_files_load_with_their_values(name):
    raw = _raw(name)
    cfg = TestCellConfig.load(TESTCELL_DIR / f"{name}.yaml")
    assert cfg.source.endswith(f"{name}.yaml")
    # values come through unchanged (spot checks over every section)
    assert cfg.ambient.p_pa == raw["ambient"]["p_pa"]
    assert cfg.grid.dx_m == raw["grid"]["dx_m"]
    assert cfg.intake.runner.length_m == raw["intake"]["runner"]["length_m"]
    assert cfg.intake.throttle.bore_m == raw["intake"]["throttle"]["bore_m"]
    assert cfg.exhaust.restriction_area_m2 == raw["exhaust"]["restriction_area_m2"]
    assert [list(g) for g in cfg.exhaust.groups] == raw["exhaust"]["groups"]
    assert cfg.combustion.afr == raw["combustion"]["afr"]
    assert cfg.convergence.max_cycles == raw["convergence"]["max_cycles"]
    for key, value in raw["controllers"].items():
        assert getattr(cfg.controllers, key) == value


def test_defaults_live_in_the_dataclasses():
    raw = _raw()
    for section in ("fuel_injection", "combustion", "controllers", "convergence"):
        del raw[section]
    del raw["intake"]["runner"]["ht_mult"]
    del raw["exhaust"]["collector"]["t_wall_k"]
    cfg = TestCellConfig.from_dict(raw)
    assert cfg.combustion == Combustion() and cfg.controllers == Controllers()
    assert cfg.controllers.nmep_control is None          # chosen by the engine's injection type
    assert cfg.convergence.max_cycles == 60 and cfg.fuel_injection.pfi_start_deg == 60.0
    assert cfg.intake.runner.ht_mult == 1.0 and cfg.exhaust.collector.t_wall_k == 600.0


@pytest.mark.parametrize("section, key", [("controllers", "map_tol"), ("", "controlers"),
                                          ("intake.plenum", "volume_l")])
def test_unknown_key_is_rejected_naming_key_and_file(tmp_path, section, key):
    raw = _raw()
    d = raw
    for part in filter(None, section.split(".")):
        d = d[part]
    d[key] = 1.0
    p = tmp_path / "cell.yaml"
    p.write_text(yaml.safe_dump(raw))
    dotted = f"{section}.{key}" if section else key
    with pytest.raises(ValueError, match=rf"{p}.*unknown key {dotted}\b"):
        TestCellConfig.load(p)


def test_missing_required_key_and_bad_values_are_rejected():
    raw = _raw()
    del raw["exhaust"]["tailpipe"]["d_out_m"]
    with pytest.raises(ValueError, match=r"missing key exhaust\.tailpipe\.d_out_m"):
        TestCellConfig.from_dict(raw, source="x.yaml")
    raw = _raw()
    raw["controllers"]["nmep_control"] = "spark"
    with pytest.raises(ValueError, match=r"x\.yaml: controllers\.nmep_control = 'spark'"):
        TestCellConfig.from_dict(raw, source="x.yaml")
    raw = _raw()
    raw["convergence"]["max_cycles"] = 12.5
    with pytest.raises(ValueError, match=r"convergence\.max_cycles = 12\.5 is not a valid int"):
        TestCellConfig.from_dict(raw, source="x.yaml")
    raw = _raw()
    raw["grid"]["cfl"] = "fast"
    with pytest.raises(ValueError, match=r"grid\.cfl = 'fast' is not a valid float"):
        TestCellConfig.from_dict(raw, source="x.yaml")
    raw = _raw()
    raw["intake"] = [1, 2]
    with pytest.raises(ValueError, match=r"intake must be a mapping"):
        TestCellConfig.from_dict(raw, source="x.yaml")


def test_nmep_control_is_an_enum():
    raw = _raw()
    raw["controllers"]["nmep_control"] = "fuel"
    assert TestCellConfig.from_dict(raw).controllers.nmep_control is NmepControl.FUEL


def test_single_cylinder_scaling():
    cfg = TestCellConfig.load(TESTCELL_DIR / "gm42_l6.yaml")
    one = cfg.scaled_to_one_cylinder(6)
    assert one.exhaust_groups(1) == [[1]]
    assert one.intake.plenum.volume_m3 == cfg.intake.plenum.volume_m3 / 6
    assert one.exhaust.restriction_area_m2 == cfg.exhaust.restriction_area_m2 / 6
    r = math.sqrt(6)
    assert one.intake.throttle.bore_m == cfg.intake.throttle.bore_m / r
    assert one.intake.inlet_duct.d_out_m == cfg.intake.inlet_duct.d_out_m / r
    assert one.exhaust.tailpipe.d_in_m == cfg.exhaust.tailpipe.d_in_m / r
    # the runners (wave action) stay the engine's
    assert one.intake.runner == cfg.intake.runner and one.exhaust.runner == cfg.exhaust.runner
