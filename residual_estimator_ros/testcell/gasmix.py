"""Tabulated gas properties of the three lumped streams (air, fuel vapour, burned gas).

The test cell's hot loop evaluates internal energy and cv millions of times per
operating point, so the per-stream properties are tabulated once on a uniform
temperature grid (cv piecewise linear in T, e its exact integral, so de/dT = cv
holds exactly and the energy equation stays consistent). The tables are filled
from the physics core's gas module (``residual_estimator_ros.physics.gas``);
see :func:`tables_from_physics`. A calorically perfect gas
(:func:`tables_constant_gamma`) is used by the shock-tube test.

Energies are those of the physics core: absolute, including the heats of
formation, so converting air+fuel into burned gas at constant internal energy
releases the heating value (no separate heat-release term, as in the core).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

T_MIN_K = 150.0   # table range: below, properties are held at the edge (only reached in failures)
T_MAX_K = 3600.0
DT_TABLE_K = 10.0

# stream indices used everywhere in the test cell
AIR, FUEL, BURNED = 0, 1, 2

# Liquid fuel of the fuel-vapour species of physics.gas.FUELS (the test cell's port fuel film):
# latent heat of vaporisation at 298.15 K (J/kg) and normal boiling point (K, at 101325 Pa).
# iso-octane (2,2,4-trimethylpentane, M 114.23 g/mol): dH_vap 35.1 kJ/mol = 3.08e5 J/kg, T_b
# 372.4 K (NIST Chemistry WebBook, SRD 69; Heywood 1988, App. D, lists 308 kJ/kg). n-dodecane
# (M 170.33 g/mol): dH_vap 61.5 kJ/mol = 3.61e5 J/kg, T_b 489.4 K (NIST WebBook). The variation
# of the latent heat between 298 K and the fuel's t_fuel_k (300 K) is < 0.1 % and is neglected.
LIQUID_FUEL = {"gasoline": (3.08e5, 372.4), "diesel": (3.61e5, 489.4)}


@dataclass
class GasTables:
    """Per-stream property tables on T = t0_k + i*dt_k.

    r_j_kgk: gas constant of each stream (J/kg/K), shape (3,);
    cv: specific heat at constant volume (J/kg/K), shape (3, NT);
    e: sensible internal energy (J/kg), shape (3, NT), e(t0) = cv(t0) * t0.
    """

    t0_k: float
    dt_k: float
    r_j_kgk: np.ndarray
    cv: np.ndarray
    e: np.ndarray
    source: str

    def pack(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Arrays for the numba kernels: (par=[t0, dt, n], R, cv, e)."""
        par = np.array([self.t0_k, self.dt_k, float(self.cv.shape[1])])
        return par, self.r_j_kgk.astype(np.float64), self.cv, self.e


def _tables_from_cp(t_grid: np.ndarray, cp: np.ndarray, r: np.ndarray, source: str) -> GasTables:
    cv = cp - r[:, None]
    dt = t_grid[1] - t_grid[0]
    e = np.empty_like(cv)
    e[:, 0] = cv[:, 0] * t_grid[0]
    # exact integral of the piecewise-linear cv: keeps de/dT = cv in the interpolant
    e[:, 1:] = e[:, :1] + np.cumsum(0.5 * (cv[:, 1:] + cv[:, :-1]) * dt, axis=1)
    return GasTables(float(t_grid[0]), float(dt), r.astype(np.float64), cv, e, source)


def tables_constant_gamma(gamma: float = 1.4, r_j_kgk: float = 287.0) -> GasTables:
    """Calorically perfect gas, same for all three streams (shock-tube tests)."""
    t = np.arange(T_MIN_K, T_MAX_K + 0.5 * DT_TABLE_K, DT_TABLE_K)
    r = np.full(3, r_j_kgk)
    cp = np.full((3, t.size), gamma * r_j_kgk / (gamma - 1.0))
    g = _tables_from_cp(t, cp, r, f"constant gamma {gamma}")
    # e = cv T exactly (the cumulative integral is exact for constant cv)
    return g


def tables_from_physics(afr: float, fuel: str = "gasoline") -> GasTables:
    """Tables built from the physics core's NASA-7 stream properties (physics.gas).

    afr: air-fuel mass ratio (sets the burned-gas composition); fuel: "gasoline"|"diesel".
    The table energy of each stream equals the core's u_mass at the table start, so
    energies include heats of formation exactly as in the core.
    """
    from residual_estimator_ros.physics import gas as pg  # the core's gas module

    model = pg.GasModel.build(fuel, afr)
    t = np.arange(T_MIN_K, T_MAX_K + 0.5 * DT_TABLE_K, DT_TABLE_K)
    r = np.empty(3)
    cp = np.empty((3, t.size))
    for k in range(3):
        y = np.zeros(3)
        y[k] = 1.0
        r[k] = pg.R_mass(y, model.C)
        for i, tk in enumerate(t):
            cp[k, i] = pg.cp_mass(float(tk), y, model.C)
    g = _tables_from_cp(t, cp, r, f"physics.gas NASA7 ({fuel}, AFR {afr:g})")
    for k in range(3):
        y = np.zeros(3)
        y[k] = 1.0
        g.e[k] += pg.u_mass(float(t[0]), y, model.C) - g.e[k, 0]
    return g


@njit(cache=True, inline="always")
def mix_r(ya, yf, R):
    """Gas constant of the mixture (J/kg/K); burned fraction = 1 - ya - yf."""
    return ya * R[0] + yf * R[1] + (1.0 - ya - yf) * R[2]


@njit(cache=True, inline="always")
def mix_e_cv(T, ya, yf, par, cvt, et):
    """Sensible internal energy (J/kg) and cv (J/kg/K) of the mixture at T (K)."""
    x = (T - par[0]) / par[1]
    n = int(par[2])
    if x < 0.0:
        x = 0.0
    j = int(x)
    if j > n - 2:
        j = n - 2
    s = x - j
    yb = 1.0 - ya - yf
    cv0 = ya * cvt[0, j] + yf * cvt[1, j] + yb * cvt[2, j]
    cv1 = ya * cvt[0, j + 1] + yf * cvt[1, j + 1] + yb * cvt[2, j + 1]
    e0 = ya * et[0, j] + yf * et[1, j] + yb * et[2, j]
    dT = s * par[1]
    cv = cv0 + (cv1 - cv0) * s
    e = e0 + cv0 * dT + 0.5 * (cv1 - cv0) * s * dT
    if T < par[0]:  # below table: linear extension with the edge cv
        e = e0 + cv0 * (T - par[0])
        cv = cv0
    elif x > n - 1:
        e = e0 + cv0 * dT + 0.5 * (cv1 - cv0) * s * dT
    return e, cv


@njit(cache=True)
def stream_e_diff(T, par, cvt, et):
    """(e_air - e_burned, e_fuel - e_burned) at T (K): de/dY of the mixture, J/kg."""
    ea, _ = mix_e_cv(T, 1.0, 0.0, par, cvt, et)
    ef, _ = mix_e_cv(T, 0.0, 1.0, par, cvt, et)
    eb, _ = mix_e_cv(T, 0.0, 0.0, par, cvt, et)
    return ea - eb, ef - eb


@njit(cache=True)
def mix_t_from_e(e, ya, yf, par, cvt, et, t_guess):
    """Temperature (K) with sensible internal energy e (J/kg); Newton from t_guess."""
    T = t_guess
    if T < 100.0 or T > 5000.0 or T != T:
        T = 800.0
    for _ in range(30):
        ee, cv = mix_e_cv(T, ya, yf, par, cvt, et)
        dT = (e - ee) / cv
        T += dT
        if T < 20.0:
            T = 20.0
        if abs(dT) < 1e-9 * T:
            break
    return T
