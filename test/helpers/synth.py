"""Synthetic test-cell data for the node-suite tests (test helper, not part of the product).

A fired-cycle-like trace: slider-crank volume, polytropic compression and
expansion with a smooth heat-release bump, flat gas-exchange strokes. Good enough
for ingest/window/record tests, which never judge the physics.
"""

from __future__ import annotations

import numpy as np

from residual_estimator_ros.ingest.records import Averages, PressureCycle

BORE_M, STROKE_M, ROD_M, CR = 0.093, 0.102, 0.16, 10.0


def trace(step_deg: float = 0.5, start_deg: float = -360.0, p_ivc_pa: float = 0.9e5,
          offset_pa: float = -0.2e5, gain: float = 1.0) -> np.ndarray:
    """One cycle of (relative, offset) cylinder pressure in Pa at the given crank grid."""
    n = int(round(720.0 / step_deg))
    th = np.deg2rad(start_deg + step_deg * np.arange(n))
    a = STROKE_M / 2
    x = a * np.cos(th) + np.sqrt(ROD_M**2 - (a * np.sin(th)) ** 2)
    vd = np.pi / 4 * BORE_M**2 * STROKE_M
    vc = vd / (CR - 1)
    v = vc + np.pi / 4 * BORE_M**2 * (ROD_M + a - x)
    deg = np.rad2deg(th)
    p = np.full(n, p_ivc_pa)
    closed = np.abs(deg) <= 180.0
    v_bdc = vc + vd
    p[closed] = p_ivc_pa * (v_bdc / v[closed]) ** 1.32
    burn = 1.0 + 2.0 / (1.0 + np.exp(-(deg - 5.0) / 6.0))
    p[closed] *= np.where(deg[closed] > -30, burn[closed], 1.0)
    p[deg > 180.0] = 1.05e5
    return gain * p + offset_pa


def pressure_cycle(cycle: int, cyl: int, rpm: float = 1400.0, step_deg: float = 0.5,
                   start_deg: float = -360.0, **kw) -> PressureCycle:
    return PressureCycle(cycle=cycle, cylinder=cyl, engine_speed_rpm=rpm, theta_start_deg=start_deg,
                         theta_step_deg=step_deg, pressure_pa=trace(step_deg, start_deg, **kw))


def averages(cycle: int, rpm: float = 1400.0, intake_phase: float = 10.0, exhaust_phase: float = 5.0,
             map_pa: float = 0.9e5) -> Averages:
    return Averages(cycle=cycle, engine_speed_rpm=rpm, intake_manifold_pressure_pa=map_pa,
                    exhaust_manifold_pressure_pa=1.02e5, intake_air_temperature_k=298.15,
                    exhaust_temperature_k=883.0, air_mass_flow_kg_s=0.03, fuel_mass_flow_kg_s=0.002,
                    egr_fraction=0.0, intake_cam_phase_deg=intake_phase, exhaust_cam_phase_deg=exhaust_phase,
                    nmep_pa=3.5e5)
