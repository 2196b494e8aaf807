"""Kernel-level set-up of the core single-cylinder simulation for the physics tests."""

from __future__ import annotations

from residual_estimator_ros.physics import cylinder_kernel as K


def fixed_valve_setup(sim, inp, valve_area_m2: float = 0.0):
    """(gas, profiles, increments, info, cold state) of ``sim`` at the resolved inputs ``inp`` with
    every valve at one fixed effective area (both valves, both directions; 0 = shut), no closed
    period (no blowby) and no burn, injection or burned-gas source."""
    g = sim.gas(inp.fuel, inp.afr)
    prof, inc, info = sim._setup(inp)
    for row in (K.P_AIF, K.P_AIR, K.P_AEF, K.P_AER):
        prof[row] = valve_area_m2
    prof[K.P_CLOSED] = 0.0
    inc[:] = 0.0
    return g, prof, inc, info, sim._cold_state(inp, g, info)
