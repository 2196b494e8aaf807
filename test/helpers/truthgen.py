"""Truth generator for the estimator tests: synthetic measurements from the core simulation."""

from __future__ import annotations

import numpy as np

OFFSET_PA = 50e3     # unknown piezo offset of the synthetic "measured" traces


def as_published(res):
    """The truth SimResult with ``rgf`` in the published (burned-gas) definition: burned gas at
    IVC less the EGR share over the trapped mass, what ResidualEstimate.rgf reports."""
    import dataclasses

    return dataclasses.replace(res, rgf=(res.m_burned_ivc_kg - res.m_egr_kg) / res.m_trap_kg)

# (name, IVO, EVC, MAP Pa, rpm): docs/method.md §3 cases 8 (EIVC), 19 (DECP), 24 (NVO)
POINTS = {
    "eivc8": (308.0, 443.0, 0.90e5, 1400.0),
    "eivc6": (350.0, 406.0, 0.89e5, 1400.0),
    "decp19": (380.0, 450.0, 0.61e5, 1400.0),
    "nvo24": (395.0, 375.0, 0.33e5, 1200.0),
}


def make_window(engine, sim, point: str, ht_exh: float = 1.6, map_error_pa: float = 2.5e3, egr: float = 0.0):
    """(Window, SimResult): a synthetic measurement from the core simulation at a docs/method.md §3 point.

    The truth run has an exhaust-pipe HT multiplier the estimator does not know
    and the window's MAP is off (it is only an initial guess)."""
    import dataclasses

    from residual_estimator_ros.estimate.window import Window
    from residual_estimator_ros.physics.single_cylinder import SimInputs

    ivo, evc, map_pa, rpm = POINTS[point]
    ip, ep = engine.phases_from_events(ivo, evc)
    base = sim.default_inputs() if hasattr(sim, "default_inputs") else SimInputs()
    inp = dataclasses.replace(base, rpm=rpm, p_int_pa=map_pa, t_int_k=298.15, p_exh_pa=1.01e5,
                              intake_phase_deg=ip, exhaust_phase_deg=ep, afr=14.6, ca50_deg=9.0,
                              burn_10_90_deg=30.0, ht_mult_exh_pipe=ht_exh, egr_fraction=egr)
    res = sim.run(inp)
    th = np.arange(-360.0, 360.0, 0.5)
    tr = (np.asarray(res.theta_deg) + 360.0) % 720.0 - 360.0
    o = np.argsort(tr)
    p = np.interp(th, tr[o], np.asarray(res.p_pa)[o], period=720.0)
    w = Window(theta_start_deg=-360.0, theta_step_deg=0.5, pressure_pa=p - OFFSET_PA,
               map_pa=map_pa + map_error_pa, pexh_pa=1.01e5, t_int_k=298.15, t_exh_tc_k=res.t_exh_tc_k,
               airflow_cyl_kg_s=res.airflow_kg_s, rpm=rpm, intake_phase_deg=ip, exhaust_phase_deg=ep,
               afr=14.6, egr_fraction=egr)
    return w, as_published(res)


def make_port_window(engine, sim, point: str, amp_pa: float = 6e3):
    """(Window, SimResult) for the port-pressure method: pulsating port traces as boundaries.

    Pipes of docs/method.md §4 nominal size between transducer and valve; intake and
    exhaust traces are 3rd-order (six-cylinder firing frequency) waves."""
    import dataclasses

    ivo, evc, map_pa, rpm = POINTS[point]
    ip, ep = engine.phases_from_events(ivo, evc)
    th = np.arange(-360.0, 360.0, 0.5)
    p_int = map_pa + amp_pa * np.sin(np.radians(3 * th) + 0.4)
    p_exh = 1.03e5 + 1.5 * amp_pa * np.sin(np.radians(3 * th) - 1.0)
    pipes = {"int_pipe_volume_m3": 0.25 * np.pi * 0.047 ** 2 * 0.105,
             "exh_pipe_volume_m3": 0.25 * np.pi * 0.040 ** 2 * 0.075,
             "int_port_diameter_m": 0.047, "exh_port_diameter_m": 0.040}
    inp = dataclasses.replace(sim.default_inputs(), rpm=rpm, p_int_pa=map_pa, t_int_k=298.15,
                              p_exh_pa=float(p_exh.mean()), intake_phase_deg=ip, exhaust_phase_deg=ep,
                              afr=14.6, ca50_deg=9.0, burn_10_90_deg=30.0, trace_theta_deg=th,
                              p_int_trace_pa=p_int, p_exh_trace_pa=p_exh, **pipes)
    res = sim.run(inp)
    w, _ = make_window(engine, sim, point, ht_exh=1.0)
    tr = (np.asarray(res.theta_deg) + 360.0) % 720.0 - 360.0
    o = np.argsort(tr)
    p = np.interp(th, tr[o], np.asarray(res.p_pa)[o], period=720.0)
    w = dataclasses.replace(w, pressure_pa=p - OFFSET_PA, t_exh_tc_k=res.t_exh_tc_k,
                            airflow_cyl_kg_s=res.airflow_kg_s, p_int_port_pa=p_int, p_exh_port_pa=p_exh,
                            pexh_pa=float(p_exh.mean()))
    return w, as_published(res)
