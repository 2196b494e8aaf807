"""Data sources: operating points handed to the simulations, and rebuilding a source from provenance."""

import pytest

from residual_estimator_ros.rtmodel.grid import MapPoint
from residual_estimator_ros.rtmodel.sources import (SingleCylinderSource, SyntheticSource, TestCellSource,
                                                    make_source, source_from_description)

P = MapPoint(2000.0, 30.0, 40.0, 0.8e5, 1.05e5)


def test_testcell_operating_point_sets_phasers_map_and_pexh():
    op = TestCellSource().operating_point(P)
    assert (op.rpm, op.intake_phase_deg, op.exhaust_phase_deg) == (2000.0, 30.0, 40.0)
    assert op.map_pa == 0.8e5 and op.pexh_pa == 1.05e5
    assert op.ivo_deg is None and op.evc_deg is None and op.nmep_pa is None
    assert op.intake_cam == "eivc"  # from the template case 8


def test_single_cylinder_inputs_and_bad_override():
    src = SingleCylinderSource(inputs={"afr": 13.0})
    inp = src.sim_inputs(P)
    assert (inp.rpm, inp.p_int_pa, inp.p_exh_pa, inp.intake_phase_deg, inp.exhaust_phase_deg) == \
        (2000.0, 0.8e5, 1.05e5, 30.0, 40.0)
    assert inp.afr == 13.0 and inp.t_wall_cyl_k is not None  # engine-file defaults filled in
    with pytest.raises(ValueError, match="no fields"):
        SingleCylinderSource(inputs={"afr_typo": 13.0}).sim_inputs(P)


@pytest.mark.parametrize("src", [SyntheticSource(noise_std=0.001), SingleCylinderSource(inputs={"afr": 13.0}),
                                 TestCellSource(template_case="9")])
def test_source_rebuilt_from_its_description(src):
    again = source_from_description(src.describe())
    assert type(again) is type(src) and again.describe() == src.describe()


def test_make_source_names():
    assert isinstance(make_source("testcell"), TestCellSource)
    assert isinstance(make_source("single_cylinder"), SingleCylinderSource)
    with pytest.raises(ValueError, match="unknown data source"):
        make_source("dyno")


def test_synthetic_noise_is_reproducible_and_seeded():
    a = SyntheticSource(noise_std=0.01, seed=3)(P).rgf
    assert a == SyntheticSource(noise_std=0.01, seed=3)(P).rgf != SyntheticSource(noise_std=0.01, seed=4)(P).rgf


def test_testcell_meta_carries_the_flow_events_of_the_corner():
    # 2750 rpm, largest overlaps, MAP 0.85 bar (docs/findings/testcell_corner.md): the exhaust
    # re-breathed into the cylinder exceeds the fresh charge, and some cylinder gas is pushed
    # back into the intake port; fresh_rel is 1 - RGF by the definition of the truth
    r = TestCellSource()(MapPoint(2750.0, 73.0, 76.0, 0.85e5, 1.02e5))
    m = r.meta
    assert r.ok and m["converged"]
    assert m["fresh_rel"] == pytest.approx(1.0 - r.rgf, abs=1e-12)
    assert m["exh_backflow_rel"] > m["fresh_rel"] > 0.0
    assert 0.0 < m["int_backflow_rel"] < m["exh_backflow_rel"]
