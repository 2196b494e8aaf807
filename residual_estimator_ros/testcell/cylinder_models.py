"""In-cylinder sub-models of the test cell's *independent* truth (issue 13).

The estimator's single-cylinder simulation uses Woschni heat transfer, a blowby that is a
fixed fraction of the trapped mass, no crevice volume and the engine file's Cd tables.
A real engine does none of this exactly, so the test cell (the stand-in for the real
engine) can run with sub-models of its own, selected by the ``truth`` switch of the
test-cell file (``shared`` = the estimator's sub-models, ``independent`` = these):

* ``hohenberg_h``: Hohenberg (1979) heat-transfer correlation, a different functional
  form from Woschni's (volume instead of bore, no combustion velocity term);
* ``blowby_orifice_mdot``: blowby as a compressible flow from the cylinder through the
  ring-pack leakage area to the crankcase, driven by the instantaneous cylinder
  pressure (choking above the critical pressure ratio), not a fixed fraction;
* ``crevice_mass_kg``: the ring-land / head-gasket crevice, gas at the cylinder pressure
  and the piston temperature (Namazian and Heywood 1982: 1-3 % of the clearance volume);
* ``cd_flow_bench``: the test cell's own valve discharge coefficients, the engine file's
  table times a flow-bench correction that varies with L/D.

All functions are numba-compiled scalars in SI units, called from testcell/kernel.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

HOHENBERG_C = 130.0          # W/m^2/K in Hohenberg's units (V m^3, p bar, T K, Sp m/s)
HOHENBERG_SP_OFFSET = 1.4    # m/s


@njit(cache=True)
def hohenberg_h(v_m3: float, p_pa: float, t_k: float, sp_mean_m_s: float) -> float:
    """Hohenberg heat-transfer coefficient, W/m^2/K:
    h = 130 V^-0.06 (p / 1 bar)^0.8 T^-0.4 (Sp + 1.4)^0.8."""
    return HOHENBERG_C * math.exp(-0.06 * math.log(v_m3) + 0.8 * math.log(p_pa * 1e-5)
                                  - 0.4 * math.log(t_k) + 0.8 * math.log(sp_mean_m_s + HOHENBERG_SP_OFFSET))


@njit(cache=True)
def blowby_orifice_mdot(p_cyl_pa: float, t_cyl_k: float, r_j_kgk: float, gamma: float,
                        p_crank_pa: float, area_eff_m2: float) -> float:
    """Blowby mass flow cylinder -> crankcase, kg/s (>= 0): isentropic flow through the
    effective ring-pack leakage area, choked below the critical pressure ratio."""
    if area_eff_m2 <= 0.0 or p_cyl_pa <= p_crank_pa:
        return 0.0
    g = gamma
    pr = p_crank_pa / p_cyl_pa
    crit = (2.0 / (g + 1.0)) ** (g / (g - 1.0))
    if pr < crit:
        pr = crit
    psi2 = 2.0 * g / (g - 1.0) * (pr ** (2.0 / g) - pr ** ((g + 1.0) / g))
    if psi2 <= 0.0:
        return 0.0
    return area_eff_m2 * p_cyl_pa / math.sqrt(r_j_kgk * t_cyl_k) * math.sqrt(psi2)


@njit(cache=True)
def crevice_mass_kg(p_pa: float, v_crevice_m3: float, t_wall_k: float, r_j_kgk: float) -> float:
    """Mass in the crevice volume: gas at the cylinder pressure and the wall temperature."""
    if v_crevice_m3 <= 0.0:
        return 0.0
    return p_pa * v_crevice_m3 / (r_j_kgk * t_wall_k)


def cd_flow_bench(cd: np.ndarray, l_over_d: np.ndarray, corr_l_over_d: np.ndarray,
                  corr_factor: np.ndarray) -> np.ndarray:
    """The test cell's Cd table: the engine file's Cd times the flow-bench correction
    (linear in L/D between the given points, held constant outside)."""
    f = np.interp(np.asarray(l_over_d, float), np.asarray(corr_l_over_d, float),
                  np.asarray(corr_factor, float))
    return np.asarray(cd, float) * f
