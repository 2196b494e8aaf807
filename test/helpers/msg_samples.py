"""One fully populated sample of every project message, shared by the publisher child and the test."""

from __future__ import annotations

import math

import numpy as np


def samples() -> dict[str, object]:
    """Topic name -> message instance with non-default values in every field."""
    from residual_estimator_ros.estimate.estimator import Estimate
    from residual_estimator_ros.ingest.records import Averages, PressureCycle
    from residual_estimator_ros.nodes.convert import ESTIMATE, to_msg
    from residual_estimator_ros.rtmodel.model import RtResult

    p = PressureCycle(cycle=1234, cylinder=5, engine_speed_rpm=1400.0, theta_start_deg=-360.0, theta_step_deg=0.5,
                      pressure_pa=np.linspace(1.0e5, 3.0e6, 1440), pegged=False, sensor_id="kistler-6125C-0042",
                      stamp_ns=12_000_000_000)
    a = Averages(cycle=1234, engine_speed_rpm=1400.0, intake_manifold_pressure_pa=90_000.0,
                 exhaust_manifold_pressure_pa=101_500.0, intake_air_temperature_k=298.15, exhaust_temperature_k=883.15,
                 air_mass_flow_kg_s=0.0123, fuel_mass_flow_kg_s=0.00085, egr_fraction=0.05, intake_cam_phase_deg=30.0,
                 exhaust_cam_phase_deg=12.5, nmep_pa=350_000.0)
    floats = {name: 0.1 + i for i, name in enumerate(ESTIMATE.float_attrs())}
    e = Estimate(first_cycle=1200, last_cycle=1234, cylinder=0, method="port-pressure", iterations=17,
                 converged=True, status="ok", frame_id="cell1", **floats)
    r = RtResult(cycle=1234, rgf=0.187, engine_speed_rpm=1400.0, intake_cam_phase_deg=30.0, exhaust_cam_phase_deg=12.5,
                 intake_pressure_pa=90_000.0, exhaust_pressure_pa=math.nan,  # NaN must survive the wire
                 in_range=True, valid=True, calibration_id="gm42_l6_demo", frame_id="cell1")
    return {"/test/pressure": to_msg(p, frame_id="cell1"), "/test/averages": to_msg(a, frame_id="cell1"),
            "/test/estimate": to_msg(e), "/test/rtrgf": to_msg(r)}
