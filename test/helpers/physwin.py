"""A measured-like window from the core single-cylinder simulation (test helper).

The estimator node is tested on data the estimator can fit: the core simulation
at docs/method.md §3 case 6 (EIVC, 1400 rpm), a piezo offset the estimator must find by
auto-pegging, an exhaust-pipe HT multiplier it must fit.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from residual_estimator_ros.ingest.records import Averages
from residual_estimator_ros.window.builder import EnsembleWindow

OFFSET_PA = 40e3


def case6_window(first_cycle: int = 1, n_cycles: int = 10):
    """(EnsembleWindow of one cylinder, true RGF)."""
    from residual_estimator_ros.physics.engine_config import load_engine
    from residual_estimator_ros.physics.single_cylinder import SimInputs, SingleCylinderSim

    eng = load_engine("gm42_l6")
    sim = SingleCylinderSim(eng, step_deg=0.5)
    ip, ep = eng.phases_from_events(350.0, 406.0)
    base = sim.default_inputs() if hasattr(sim, "default_inputs") else SimInputs()
    inp = dataclasses.replace(base, rpm=1400.0, p_int_pa=0.89e5, t_int_k=298.15, p_exh_pa=1.01e5,
                              intake_phase_deg=ip, exhaust_phase_deg=ep, afr=14.6, ca50_deg=9.0,
                              burn_10_90_deg=30.0, ht_mult_exh_pipe=1.6)
    res = sim.run(inp)
    th = np.arange(-360.0, 360.0, 0.5)
    tr = (np.asarray(res.theta_deg) + 360.0) % 720.0 - 360.0
    o = np.argsort(tr)
    p = np.interp(th, tr[o], np.asarray(res.p_pa)[o], period=720.0) - OFFSET_PA
    av = Averages(cycle=first_cycle + n_cycles - 1, engine_speed_rpm=1400.0, intake_manifold_pressure_pa=0.915e5,
                  exhaust_manifold_pressure_pa=1.01e5, intake_air_temperature_k=298.15,
                  exhaust_temperature_k=float(res.t_exh_tc_k), air_mass_flow_kg_s=float(res.airflow_kg_s),
                  fuel_mass_flow_kg_s=float(res.airflow_kg_s) / 14.6, egr_fraction=0.0, intake_cam_phase_deg=ip,
                  exhaust_cam_phase_deg=ep, nmep_pa=float("nan"))
    w = EnsembleWindow(first_cycle=first_cycle, last_cycle=first_cycle + n_cycles - 1, n_cycles=n_cycles, ok=True,
                       status="ok", theta_start_deg=-360.0, theta_step_deg=0.5, pressure_pa={1: p},
                       pressure_cov={1: 0.0}, pegged=False, averages=av, speed_spread_rpm=0.0,
                       intake_cam_spread_deg=0.0, exhaust_cam_spread_deg=0.0)
    return w, float(res.rgf)
