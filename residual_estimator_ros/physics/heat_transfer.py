"""Wall heat transfer: Woschni (1967, original constants) in the cylinder and a
turbulent pipe-flow correlation for the ports / imaginary pipes.

Woschni: h = 3.26 B^-0.2 p^0.8 T^-0.55 w^0.8 (h W/m^2/K, B m, p kPa, T K,
w m/s), w = C1 Sp + C2 (Vd T_r / (p_r V_r)) (p - p_mot), with
C1 = 6.18 during gas exchange and 2.28 otherwise (no swirl), C2 = 0 during gas
exchange and compression and 3.24e-3 m/s/K during combustion and expansion;
the reference state r is IVC and p_mot = p_r (V_r/V)^gamma_r the motored
pressure from IVC.
"""

from __future__ import annotations

import numpy as np
from numba import njit

WOSCHNI_C1_GAS_EXCHANGE = 6.18
WOSCHNI_C1_CLOSED = 2.28
WOSCHNI_C2_COMBUSTION = 3.24e-3  # m/s/K


@njit(cache=True)
def woschni_velocity(c1, c2, sp_mean, vd, t_r, p_r, v_r, gamma_r, p, v):
    """Woschni characteristic gas velocity, m/s (p in Pa, v in m^3)."""
    w = c1 * sp_mean
    if c2 > 0.0:
        p_mot = p_r * (v_r / v) ** gamma_r
        dp = p - p_mot
        if dp > 0.0:
            w += c2 * vd * t_r / (p_r * v_r) * dp
    return w


@njit(cache=True)
def woschni_h(bore, p, t, w):
    """Woschni heat-transfer coefficient, W/m^2/K (p in Pa)."""
    # one exp/two logs instead of four powers (hot loop)
    return 3.26 * np.exp(0.8 * np.log(p * 1e-3 * w) - 0.55 * np.log(t) - 0.2 * np.log(bore))


@njit(cache=True)
def woschni_bore_factor(bore):
    """3.26 B^-0.2 of the Woschni correlation (B in m), for woschni_h_from_factor."""
    return 3.26 * bore ** -0.2


@njit(cache=True)
def woschni_h_from_factor(c_bore, p, t, w):
    """woschni_h with the bore factor 3.26 B^-0.2 computed once (hot loop), W/m^2/K."""
    return c_bore * np.exp(0.8 * np.log(p * 1e-3 * w) - 0.55 * np.log(t))


@njit(cache=True)
def cylinder_wall_heat(h, t_gas, a_liner, t_liner, a_head, t_head, a_piston, t_piston):
    """Heat flow from gas to the walls, W (positive = loss from the gas)."""
    return h * (a_liner * (t_gas - t_liner) + a_head * (t_gas - t_head) + a_piston * (t_gas - t_piston))


@njit(cache=True)
def gas_viscosity(t):
    """Dynamic viscosity of air / burned gas, Pa s (power-law fit to air,
    mu = 1.716e-5 (T/273.15)^0.7, within ~5 % 250-1500 K)."""
    return 1.716e-5 * (t / 273.15) ** 0.7


@njit(cache=True)
def pipe_h(mdot_abs, d_pipe, t_gas, cp, h_min):
    """Turbulent pipe heat-transfer coefficient (Colburn, Nu = 0.023 Re^0.8 Pr^(1/3)),
    W/m^2/K, with Pr = 0.7 and k = mu cp / Pr; never below h_min (natural /
    residual convection when the flow stops)."""
    if mdot_abs <= 0.0:
        return h_min
    # h = 0.023 Re^0.8 Pr^(1/3) k / D with k = mu cp / Pr, mu = mu0 (T/273.15)^0.7:
    # h = 0.023 Pr^(-2/3) cp (mdot/A)^0.8 mu^0.2 / D^0.2, folded into one exp
    area = 0.25 * np.pi * d_pipe * d_pipe
    g = mdot_abs / area
    h = 0.023 * 0.7 ** (-2.0 / 3.0) * cp * np.exp(0.8 * np.log(g) + 0.2 * np.log(1.716e-5)
                                                  + 0.14 * np.log(t_gas / 273.15) - 0.2 * np.log(d_pipe))
    return h if h > h_min else h_min
