"""Exhaust thermocouple: what a real bead reads in pulsating exhaust flow.

Lumped bead energy balance over the cycle-resolved gas state:
  m c dT/dt = h A (T_g - T) - eps sigma A (T^4 - T_w^4) - Q_cond
- convection: sphere in cross flow, Whitaker (1972)
  Nu = 2 + (0.4 Re^0.5 + 0.06 Re^(2/3)) Pr^0.4 (viscosity ratio term omitted);
- radiation to the pipe wall at T_w (gas non-participating);
- conduction along the two lead wires, each a fin immersed in the gas with its
  root at the wall temperature and its tip at the bead; fin h from a cylinder
  in cross flow, Nu = 0.3 + 0.62 Re^0.5 Pr^(1/3) / (1 + (0.4/Pr)^(2/3))^0.25.
The reading is the cycle-mean bead temperature at the periodic steady state
(the bead time constant is seconds, far longer than a cycle, so the cycle-to-
cycle ripple is small but kept).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .engine_config import ThermocoupleSpec
from .heat_transfer import gas_viscosity

SIGMA = 5.670374419e-8
PR = 0.7


@njit(cache=True)
def tc_coefficients(tg, u, rho, cp, tw, d, dw, kw, lw):
    """Per-sample coefficients of the bead balance q(T) = c1 (T_g - T) + c0
    - eps sigma A (T^4 - T_w^4): c1 = h A + 2 g coth(mL), c0 = 2 g (T_w - T_g)
    / sinh(mL) (two wire fins, g = sqrt(h_w P k A)). They depend on the gas
    only, so the periodic solve over T is cheap."""
    n = tg.shape[0]
    c1 = np.empty(n)
    c0 = np.empty(n)
    a = np.pi * d * d
    aw = 0.25 * np.pi * dw * dw
    pw = np.pi * dw
    for i in range(n):
        mu = gas_viscosity(tg[i])
        k = mu * cp[i] / PR
        re = rho[i] * abs(u[i]) * d / mu
        nu = 2.0 + (0.4 * np.sqrt(re) + 0.06 * re ** (2.0 / 3.0)) * PR ** 0.4
        h = nu * k / d
        rew = rho[i] * abs(u[i]) * dw / mu
        nuw = 0.3 + 0.62 * np.sqrt(rew) * PR ** (1.0 / 3.0) / (1.0 + (0.4 / PR) ** (2.0 / 3.0)) ** 0.25
        hw = nuw * k / dw
        ml = np.sqrt(hw * pw / (kw * aw)) * lw
        if ml > 30.0:
            ml = 30.0
        g = np.sqrt(hw * pw * kw * aw)
        c1[i] = h * a + 2.0 * g * np.cosh(ml) / np.sinh(ml)
        c0[i] = 2.0 * g * (tw - tg[i]) / np.sinh(ml)
    return c1, c0


@njit(cache=True)
def tc_cycle(T0, dt, tg, c1, c0, tw, d, rho_b, c_b, eps):
    """Integrate the bead over one cycle (Heun); returns (T_end, T_mean)."""
    mc = rho_b * np.pi * d ** 3 / 6.0 * c_b
    ra = eps * SIGMA * np.pi * d * d
    tw4 = tw ** 4
    T = T0
    acc = 0.0
    n = tg.shape[0]
    for i in range(n - 1):
        k1 = (c1[i] * (tg[i] - T) + c0[i] - ra * (T ** 4 - tw4)) / mc
        Tp = T + dt * k1
        k2 = (c1[i + 1] * (tg[i + 1] - Tp) + c0[i + 1] - ra * (Tp ** 4 - tw4)) / mc
        Tn = T + 0.5 * dt * (k1 + k2)
        acc += 0.5 * (T + Tn) * dt
        T = Tn
    return T, acc / (dt * (n - 1))


def thermocouple_reading(dt_s: float, t_gas_k: np.ndarray, u_gas_m_s: np.ndarray, rho_kg_m3: np.ndarray,
                         cp_j_kgk: np.ndarray, t_wall_k: float, spec: ThermocoupleSpec) -> float:
    """Cycle-mean bead temperature (K) at the periodic steady state for one
    cycle of gas temperature, velocity, density and cp sampled every dt_s."""
    tg = np.ascontiguousarray(t_gas_k, dtype=np.float64)
    u = np.ascontiguousarray(u_gas_m_s, dtype=np.float64)
    rho = np.ascontiguousarray(rho_kg_m3, dtype=np.float64)
    cp = np.ascontiguousarray(cp_j_kgk, dtype=np.float64)
    if not (np.all(np.isfinite(tg)) and np.all(tg > 0)):
        raise ValueError("gas temperature trace must be finite and positive")
    tw = float(t_wall_k)
    c1, c0 = tc_coefficients(tg, u, rho, cp, tw, spec.bead_diameter_m, spec.wire_diameter_m,
                             spec.wire_conductivity_w_mk, spec.immersion_length_m)
    args = (tw, spec.bead_diameter_m, spec.bead_density_kg_m3, spec.bead_cp_j_kgk, spec.emissivity)
    # the cycle map T0 -> T_end is close to affine: secant on F = T_end - T0
    x0 = float(np.mean(tg))
    f0 = tc_cycle(x0, dt_s, tg, c1, c0, *args)[0] - x0
    x1 = x0 - 50.0
    for _ in range(20):
        f1 = tc_cycle(x1, dt_s, tg, c1, c0, *args)[0] - x1
        if abs(f1) < 1e-6 or f1 == f0:
            break
        x0, x1, f0 = x1, x1 - f1 * (x1 - x0) / (f1 - f0), f1
    return float(tc_cycle(x1, dt_s, tg, c1, c0, *args)[1])


@njit(cache=True)
def _merge_oldest(pm, pt, n):
    """Merge the two oldest parcels (mass-weighted temperature) to free a slot."""
    m = pm[0] + pm[1]
    pt[1] = (pm[0] * pt[0] + pm[1] * pt[1]) / m
    pm[1] = m
    for j in range(n - 1):
        pm[j] = pm[j + 1]
        pt[j] = pt[j + 1]
    return n - 1


@njit(cache=True)
def _plug_cycle(pm, pt, n, md, t_in, p_over_r, cp, h_wall, t_wall, t_far, d, v_probe, dt, out_t):
    """One cycle of the column of parcels (pm, pt: mass, K; index 0 the farthest from the
    valve, n-1 at the valve) at constant pressure: outflow (md < 0) pushes a parcel of
    cylinder gas at t_in in at the valve, backflow draws parcels back from the valve end (the
    far field's t_far once the column is drawn empty), every parcel cools to the wall at
    h_wall; out_t[i] is the gas at volume v_probe from the valve. Returns n."""
    nmax = pm.shape[0]
    nt = md.shape[0]
    for i in range(nt):
        dm = md[i] * dt
        if dm > 0.0:
            while dm > 0.0 and n > 0:
                if pm[n - 1] > dm:
                    pm[n - 1] -= dm
                    dm = 0.0
                else:
                    dm -= pm[n - 1]
                    n -= 1
        # wall heat at constant pressure: rho cp dT/dt = 4 h / d (T_w - T)
        for j in range(n):
            k = 4.0 * h_wall[i] * pt[j] / (p_over_r[i] * cp[i] * d)
            pt[j] = t_wall + (pt[j] - t_wall) * np.exp(-k * dt)
        if dm < 0.0:
            # the new parcel entered over the step: on average half a step of wall heat
            if n == nmax:
                n = _merge_oldest(pm, pt, n)
            k = 4.0 * h_wall[i] * t_in[i] / (p_over_r[i] * cp[i] * d)
            pm[n] = -dm
            pt[n] = t_wall + (t_in[i] - t_wall) * np.exp(-0.5 * k * dt)
            n += 1
        # the gas at the probe: walk from the valve end by volume m T / (p / R), linear between
        # the parcels' centres (the far field's gas beyond the column)
        vol = 0.0
        c_prev = 0.0
        t_prev = pt[n - 1] if n > 0 else t_far
        t_probe = t_far
        for j in range(n - 1, -1, -1):
            v_j = pm[j] * pt[j] / p_over_r[i]
            c_j = vol + 0.5 * v_j
            if c_j >= v_probe:
                w = (v_probe - c_prev) / (c_j - c_prev) if c_j > c_prev else 1.0
                t_probe = t_prev + w * (pt[j] - t_prev)
                break
            vol += v_j
            c_prev, t_prev = c_j, pt[j]
        out_t[i] = t_probe
        # parcels far beyond the probe are the manifold's: keep a column of a few probe volumes
        while n > 2:
            v_far = 0.0
            for j in range(n):
                v_far += pm[j] * pt[j] / p_over_r[i]
            if v_far - pm[0] * pt[0] / p_over_r[i] < 4.0 * v_probe:
                break
            for j in range(n - 1):
                pm[j] = pm[j + 1]
                pt[j] = pt[j + 1]
            n -= 1
    return n


def plug_flow_probe_gas(mdot_valve_kg_s: np.ndarray, t_cyl_k: np.ndarray, p_over_r_kg_k_m3: np.ndarray,
                        cp_j_kgk: np.ndarray, h_wall_w_m2k: np.ndarray, t_wall_k: float, t_far_k: float,
                        pipe_diameter_m: float, probe_from_valve_m: float, dt_s: float,
                        n_cycles: int = 3) -> np.ndarray:
    """Gas temperature (K) over one periodic cycle at a probe probe_from_valve_m downstream of
    the exhaust valve, the gas moving as a plug along a pipe of pipe_diameter_m.

    The valve flow (mdot_valve_kg_s, + into the cylinder) pushes cylinder gas (t_cyl_k) into
    the pipe and draws it back; each parcel keeps its place in the column and cools to the wall
    (h_wall_w_m2k per sample) all cycle. So after the exhaust valve opens the probe first sees
    the gas that sat between the valve and the probe, then the blowdown; and late-EVC backflow
    draws the column back past it. p_over_r_kg_k_m3 = p / R of the pipe gas (rho T) per sample.
    Run n_cycles from a column at the cycle-start gas state; returns the last cycle."""
    md = np.ascontiguousarray(mdot_valve_kg_s, dtype=np.float64)
    tin = np.ascontiguousarray(t_cyl_k, dtype=np.float64)
    pr = np.ascontiguousarray(p_over_r_kg_k_m3, dtype=np.float64)
    cp = np.ascontiguousarray(cp_j_kgk, dtype=np.float64)
    hw = np.ascontiguousarray(h_wall_w_m2k, dtype=np.float64)
    if not (md.shape == tin.shape == pr.shape == cp.shape == hw.shape):
        raise ValueError("probe gas traces must have one shape")
    if not (probe_from_valve_m > 0.0 and pipe_diameter_m > 0.0 and np.all(pr > 0.0) and np.all(tin > 0.0)):
        raise ValueError("probe distance, pipe diameter, p/R and gas temperature must be positive")
    v_probe = 0.25 * np.pi * pipe_diameter_m ** 2 * probe_from_valve_m
    nmax = 2048
    pm = np.zeros(nmax)
    pt = np.zeros(nmax)
    # start: a column of 4 probe volumes at the far field's state, in 16 parcels
    m_col = 4.0 * v_probe * pr[0] / t_far_k
    pm[:16] = m_col / 16.0
    pt[:16] = t_far_k
    n = 16
    out = np.empty(md.shape[0])
    for _ in range(max(1, n_cycles)):
        n = _plug_cycle(pm, pt, n, md, tin, pr, cp, hw, float(t_wall_k), float(t_far_k), float(pipe_diameter_m),
                        v_probe, float(dt_s), out)
    return out
