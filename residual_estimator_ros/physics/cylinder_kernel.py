"""Numba kernel of the single-cylinder simulation (crank-angle loop).

State vector X (float64, NX): gas blocks of NB = 5 [m_air, m_fuel, m_burned,
m_fresh, U or H]: the cylinder (CYL, U), the intake and exhaust imaginary pipes
("slugs", INT / EXH, H), the intake upstream store (UPS, H), the intake runner
cells (RUN + NB k, k = 0 at the valve .. Q_NCELL - 1; H, except cell 0 with
column inertia: U, the port at its own pressure), the runner column's mass flow
(COL, kg/s), the exhaust runner cells 1 .. Q_NECELL - 1 (EXR, H; cell 0 is EXH), then
flow/energy accumulators (integrated with the same Heun weights,
so every balance closes to round-off by construction of the scheme, and the tests
check the balances against independently computed traces). m_fresh tags gas that
came from the intake boundary in the current cycle (reset at firing TDC);
residual = trapped - fresh. Intake side: Q_NCELL > 0 the runner cells
(``_intake_runner``: plug-flow column, wall heat all cycle, optional column
inertia), Q_NCELL = 0 the mixed pipe (supply order on forward flow: pipe store,
upstream store, boundary; the last two pass the port wall, ``_port_effectiveness``).
Exhaust side: Q_NECELL <= 1 the mixed exhaust pipe (backflow from its store, then from the
far field); Q_NECELL > 1 the exhaust runner, Q_NECELL stores of Q_VEXH / Q_NECELL in flow
order (valve flow enters cell 0, each cell's overflow the next, the last one's the far field;
backflow returns cell 0 first, then cell 1, ...: last out, first back), every stored parcel
cooling to the exhaust port wall (``_exhaust_runner_backflow``, ``_exhaust_runner_wall_heat``).
See single_cylinder.py for the model.

Building blocks of this kernel (all rates per second): ``cylinder_thermo`` (T, p, R,
gamma, h from the conserved state), ``valves.valve_mdot`` (signed valve flow),
``add_stream_flux`` (mass/enthalpy bookkeeping of a flow between two volumes),
``cylinder_closed_rates`` (work, Woschni wall heat, Wiebe conversion, blowby). They are
the core's own: the multi-cylinder test cell (testcell.kernel) integrates its cylinders
with its own scheme on tabulated gas properties and does not call them; what the two
share is listed in the testcell.kernel docstring (physics.heat_transfer's Woschni
correlation and wall-heat sum, valves.orifice_mdot, physics.gas data).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .borrow import borrow as _borrow   # not reference-counted views for the crank loop
from .gas import BURNED, R_mass, T_cp_from_h, T_cp_from_u, stream_h
from .heat_transfer import (WOSCHNI_C2_COMBUSTION, cylinder_wall_heat, gas_viscosity, pipe_h, woschni_h_from_factor,
                            woschni_velocity)
from .valves import orifice_mdot, valve_mdot

# ---- state layout (blocks of 5: [m_air, m_fuel, m_burned, m_fresh, U or H])
CYL, INT, EXH, UPS = 0, 5, 10, 15   # UPS: intake upstream store (overflow of the intake pipe / runner)
RUN = 20          # intake runner cells, RUN + NB * k, k = 0 (valve end) .. Q_NCELL - 1 (far end)
NB = 5            # size of a gas block
NCELL_MAX = 8     # most runner cells the layout holds
COL = RUN + NB * NCELL_MAX   # runner column mass flow into cell 0, kg/s (inertia on; + towards the valve)
# exhaust runner cells k = 1 .. Q_NECELL - 1 at EXR + NB * (k - 1) (cell 0 is the EXH block), H
EXR = COL + 1
NECELL_MAX = 8    # most exhaust runner cells the layout holds (EXH included)
NSTATE = EXR + NB * (NECELL_MAX - 1)
A_W, A_QC, A_QI, A_QE = NSTATE, NSTATE + 1, NSTATE + 2, NSTATE + 3
A_QP = NSTATE + 4   # port wall heat to the gas flowing through the intake pipe (mixed-pipe model only)
A_IB = NSTATE + 5   # 5: drawn from intake boundary into the system (a, f, b, fresh, H)
A_EB = A_IB + 5     # 5: drawn from exhaust far field into the cylinder
A_BB = A_EB + 5     # 5: blowby out of the cylinder
A_INJ = A_BB + 5    # 2: DI fuel in (m, H)
A_SRC = A_INJ + 2   # 2: burned-gas source (m, H), signed
A_IVF = A_SRC + 2   # 2: intake valve port -> cylinder (m, H)
A_IVR = A_IVF + 2   # 2: intake valve cylinder -> port (m, H)
A_EVF = A_IVR + 2   # 5: exhaust valve cylinder -> port (a, f, b, fresh, H)
A_EVR = A_EVF + 5   # 2: exhaust valve port -> cylinder (m, H)
A_BURN = A_EVR + 2  # fuel converted
A_BBI = A_BURN + 1  # integral of m (p - p_cc)+ dt over the closed period (blowby calibration)
NX = A_BBI + 1

# ---- point profiles (index = grid point)
P_V, P_DV, P_AL, P_AIF, P_AIR, P_AEF, P_AER, P_C1, P_C2, P_CLOSED, P_PINT, P_PEXH, P_DPINT, P_DPEXH = range(14)
NPROF = 14  # P_PINT/P_PEXH: boundary pressures (Pa), P_DP*: their d/dtheta (Pa/deg)
# ---- interval increments (index = step)
I_BURN, I_INJ, I_SRC = 0, 1, 2
NINC = 3

# ---- parameters
(Q_OMEGA, Q_PINT, Q_TINT, Q_PEXH, Q_YF0, Q_YF1, Q_YF2, Q_TLINER, Q_THEAD, Q_TPISTON, Q_TWI, Q_TWE,
 Q_HTC, Q_HTI, Q_HTE, Q_BORE, Q_SP, Q_VD, Q_AHEAD, Q_APISTON, Q_DI_PORT, Q_DE_PORT, Q_VINT, Q_VEXH,
 Q_HMIN, Q_KBB, Q_PCC, Q_AFR, Q_ETA, Q_MFUEL_REF, Q_MINJ, Q_HFUEL, Q_SRCMODE, Q_SRCKG, Q_YE0, Q_YE1,
 Q_YE2, Q_ZE, Q_TE, Q_IDX_IVC, Q_IDX_TDC, Q_DI, Q_STEP, Q_NSTEP, Q_HFRESH, Q_RFRESH, Q_GFRESH,
 Q_HE, Q_CPFRESH, Q_APORT_I, Q_RE, Q_GE, Q_CPE, Q_KPORT, Q_CBORE, Q_NCELL, Q_TW_FAR, Q_HMIN_RUN,
 Q_KCOL, Q_UPS_AT_TINT, Q_UPS_MIX_KG, Q_NECELL, Q_TC_CELL, Q_HTE_FAR) = range(64)
NPAR = 64
# Q_TINT: temperature of the fresh charge at the intake boundary (K; with port fuel the mix of the
# air at the measured t_int with the evaporated fuel, physics.port_fuel); Q_HFRESH / Q_RFRESH /
# Q_GFRESH / Q_CPFRESH: its h (J/kg), R, gamma and cp (J/kg/K) there; Q_APORT_I: wall area of the intake pipe,
# 4 V / D (m^2); Q_RE/Q_GE/Q_CPE: R, gamma, cp of the exhaust far-field gas (constant over a
# cycle); Q_KPORT: pipe correlation for the fresh charge, h = Q_KPORT mdot^0.8 (W/m^2/K, mdot kg/s);
# Q_CBORE: Woschni bore factor 3.26 B^-0.2; Q_NCELL: intake runner cells (0: the mixed intake pipe);
# Q_TW_FAR: runner wall temperature at its far (boundary) end, K (Q_TWI at the valve, linear between);
# Q_HMIN_RUN: floor of the runner cells' wall HT coefficient, W/m^2/K; Q_KCOL: A/L of the
# runner column (m; A^2 / V_int), 0 = no column inertia; Q_UPS_AT_TINT > 0: gas the runner draws
# back from the upstream store enters at the manifold temperature Q_TINT (mixed into the manifold
# whose temperature is measured; the enthalpy difference is booked as A_QP), else at its own;
# Q_UPS_MIX_KG > 0 (and Q_UPS_AT_TINT = 0): the mixing plenum, gas drawn back from the store
# enters at the temperature of its mix with Q_UPS_MIX_KG of manifold gas at Q_TINT (the
# heat it leaves with that gas booked as A_QP); 0 = the adiabatic store, -> infinity = Q_UPS_AT_TINT;
# Q_NECELL: exhaust runner cells (stores of Q_VEXH / Q_NECELL each, in flow order; 1 = the mixed
# exhaust pipe, the model before 2026-12-18; see _exhaust_runner_backflow); Q_TC_CELL: the exhaust
# runner cell whose gas the thermocouple traces (T_TEP, T_RHOEP, T_CPEP, T_MSE) show (0 = cell 0);
# Q_HTE_FAR: HT multiplier of the exhaust runner cells beyond the thermocouple's cell (Q_HTE up to it)

SRC_NONE, SRC_INT_BACKFLOW, SRC_NVO, SRC_LATE_EVC = 0, 1, 2, 3
EPS_M = 1e-13  # kg: a slug lighter than this is empty
LAMBDA_DT_MAX = 1.0  # substep target of the valve-flow stiffness estimate (Heun limit 2)
TAU_RUN_STEPS = 4.0  # runner cells relax to their volume within this many crank steps (Heun-stable)
# ---- runner-cell scratch (cs[NCS * k + ...], one rhs evaluation)
CS_M, CS_T, CS_R, CS_G, CS_CP, CS_V, CS_H, CS_Z = range(8)
NCS = 8   # CS_V: specific volume R T / p (m^3/kg); CS_H: specific enthalpy (J/kg)
NTG = 4 + NCELL_MAX + NECELL_MAX - 1   # temperature guesses: cylinder, intake pipe, exhaust pipe, upstream
# store, intake runner cells, exhaust runner cells 1.. (TG_EXR + k - 1)
TG_EXR = 4 + NCELL_MAX

# ---- traces
(T_P, T_T, T_M, T_MDI, T_MDE, T_TEP, T_RHOEP, T_CPEP, T_TIP, T_MSI, T_MSE, T_YB, T_Q, T_P0, T_M0) = range(15)
NTRACE = 15   # T_P0 / T_M0: pressure (Pa) and mass (kg) of runner cell 0 (the port; inertia on)


@njit(cache=True, inline="always")
def cylinder_thermo(m_a, m_f, m_b, U, V, C, T_guess, y_out):
    """(T K, p Pa, R J/kg/K, gamma, h J/kg) of a volume from its stream masses
    and internal energy; y_out receives the mass fractions."""
    m = m_a + m_f + m_b
    y_out[0] = m_a / m
    y_out[1] = m_f / m
    y_out[2] = m_b / m
    u = U / m
    T, cp = T_cp_from_u(u, y_out, C, T_guess)
    R = R_mass(y_out, C)
    return T, m * R * T / V, R, cp / (cp - R), u + R * T


@njit(cache=True, inline="always")
def add_stream_flux(D, i_from, i_to, mdot, y, z, h):
    """Move gas at rate mdot (kg/s >= 0) of mass fractions y, fresh fraction z
    and specific enthalpy h from block i_from to block i_to of D (each block
    [m_a, m_f, m_b, m_fresh, U or H]); a negative index means 'outside'."""
    if i_from >= 0:
        for j in range(3):
            D[i_from + j] -= mdot * y[j]
        D[i_from + 3] -= mdot * z
        D[i_from + 4] -= mdot * h
    if i_to >= 0:
        for j in range(3):
            D[i_to + j] += mdot * y[j]
        D[i_to + 3] += mdot * z
        D[i_to + 4] += mdot * h


@njit(cache=True, inline="always")
def cylinder_closed_rates(D, i_cyl, y_c, z_c, m, T, p, V, dv_dt, h_c, c1, c2_on, sp_mean, vd, c_bore,
                          ref, a_liner, t_liner, a_head, t_head, a_piston, t_piston, ht_mult,
                          conv_rate, afr, bb_rate):
    """Add to D (per second) the piston work, Woschni wall heat, Wiebe
    conversion of fuel+air to burned gas (conv_rate kg fuel/s, at constant U:
    formation enthalpies release the heat) and blowby (bb_rate kg/s) of the
    cylinder block at i_cyl. ref = [p_ivc, V_ivc, T_ivc, gamma_ivc]; c_bore =
    woschni_bore_factor(bore).
    Returns (work rate W, wall heat W)."""
    work = p * dv_dt
    D[i_cyl + 4] -= work
    c2 = WOSCHNI_C2_COMBUSTION if c2_on > 0.0 else 0.0
    w = woschni_velocity(c1, c2, sp_mean, vd, ref[2], ref[0], ref[1], ref[3], p, V)
    hw = ht_mult * woschni_h_from_factor(c_bore, p, T, w)
    q = cylinder_wall_heat(hw, T, a_liner, t_liner, a_head, t_head, a_piston, t_piston)
    D[i_cyl + 4] -= q
    if conv_rate > 0.0:
        D[i_cyl + 1] -= conv_rate
        D[i_cyl + 0] -= afr * conv_rate
        D[i_cyl + 2] += (1.0 + afr) * conv_rate
    if bb_rate > 0.0:
        for j in range(3):
            D[i_cyl + j] -= bb_rate * y_c[j]
        D[i_cyl + 3] -= bb_rate * z_c
        D[i_cyl + 4] -= bb_rate * h_c
    return work, q


@njit(cache=True, inline="always")
def _slug_state(X, i0, C, tg, k, y):
    """(m, T, h, z, R, gamma, cp) of a slug block; m <= EPS_M -> m = 0."""
    m = X[i0] + X[i0 + 1] + X[i0 + 2]
    if m <= EPS_M:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for j in range(3):
        y[j] = X[i0 + j] / m
    h = X[i0 + 4] / m
    T, cp = T_cp_from_h(h, y, C, tg[k])
    tg[k] = T
    R = R_mass(y, C)
    return m, T, h, X[i0 + 3] / m, R, cp / (cp - R), cp


@njit(cache=True, inline="always")
def _store_share(m_store, mdot, dt_step):
    """Share of an inflow taken from a store of mass m_store (kg): 1 while
    the store holds more than two full steps of the flow, then linear to 0."""
    if m_store <= 0.0:
        return 0.0
    m_blend = 2.0 * mdot * dt_step
    if m_store >= m_blend:
        return 1.0
    return m_store / m_blend


@njit(cache=True, inline="always")
def _port_effectiveness(mdot, t_in, cp_in, par):
    """Heat-exchanger effectiveness of the intake pipe's wall for gas flowing
    through it at mdot (kg/s > 0): eps = 1 - exp(-NTU), NTU = h A / (mdot cp),
    h the pipe correlation x the intake HT multiplier, A = 4 V / D the pipe's
    wall area. Tends to 1 as the flow stops (h >= h_min), 0 with multiplier 0."""
    hA = par[Q_HTI] * pipe_h(mdot, par[Q_DI_PORT], t_in, cp_in, par[Q_HMIN]) * par[Q_APORT_I]
    if hA <= 0.0:
        return 0.0
    return -np.expm1(-hA / (mdot * cp_in))


@njit(cache=True, inline="always")
def _fresh_through_port(md_f, par):
    """(mdot, T_out) of boundary gas alone flowing through the intake pipe into
    the cylinder; md_f is the valve flow of unheated boundary gas. The pipe
    correlation at the fixed inlet state is h = K_port mdot^0.8 (>= h_min); the
    orifice flow scales with 1/sqrt(T_upstream); eps and the flow are made
    consistent by one fixed-point pass from md_f."""
    T_tf = par[Q_TINT]
    if par[Q_HTI] <= 0.0:
        return md_f, T_tf
    hq = par[Q_KPORT] * np.exp(0.8 * np.log(md_f))
    c_ntu = par[Q_HTI] * par[Q_APORT_I] / (md_f * par[Q_CPFRESH])
    dT = par[Q_TWI] - T_tf
    T_out = T_tf - np.expm1(-c_ntu * (hq if hq > par[Q_HMIN] else par[Q_HMIN])) * dT
    r = np.sqrt(T_tf / T_out)          # flow ratio heated / unheated
    # h at the heated flow: hq r^0.8, with r^0.8 to third order in (r - 1)
    e = r - 1.0
    h2 = hq * (1.0 + e * (0.8 - 0.08 * e))
    T_out = T_tf - np.expm1(-c_ntu / r * (h2 if h2 > par[Q_HMIN] else par[Q_HMIN])) * dT
    return md_f * np.sqrt(T_tf / T_out), T_out


@njit(cache=True, _nrt=False)   # no allocation; no refcounting of its array arguments (see _borrow)
def _intake_from_stores(X, D, pc, p_c, T_c, R_c, g_c, md_f, ms_i, T_si, h_si, z_si, R_si, g_si, C, par, tg,
                        y_i, yb_i, y_u, y_p):
    """Forward intake flow while a store holds gas (not inlined: off the hot
    path). Supply order: intake-pipe store (share w), then the stream through
    the pipe from the upstream store (share s of the rest) and the boundary,
    heated by the port wall. Adds the fluxes to D; returns (mdot, T at the valve)."""
    om = par[Q_OMEGA]
    p_i = pc[P_PINT]
    T_tf = par[Q_TINT]
    dt_step = par[Q_STEP] / om
    w = _store_share(ms_i, md_f, dt_step)
    if w >= 1.0:
        md_i = valve_mdot(p_i, T_si, R_si, g_si, p_c, T_c, R_c, g_c, pc[P_AIF], pc[P_AIR], True)
        add_stream_flux(D, INT, CYL, md_i, y_i, z_si, h_si)
        D[A_IVF] += md_i
        D[A_IVF + 1] += md_i * h_si
        return md_i, T_si
    ms_u, T_su, h_su, z_su, R_su, g_su, cp_su = _slug_state(X, UPS, C, tg, 3, y_u)
    s = _store_share(ms_u, (1.0 - w) * md_f, dt_step)
    # the stream entering the pipe: upstream store share s, boundary 1 - s
    y_in = yb_i
    h_in = par[Q_HFRESH]
    T_in = T_tf
    cp_in = par[Q_CPFRESH]
    R_in = par[Q_RFRESH]
    g_in = par[Q_GFRESH]
    z_in = 1.0
    if s > 0.0:
        for j in range(3):
            y_p[j] = s * y_u[j] + (1.0 - s) * yb_i[j]
        y_in = y_p
        h_in = s * h_su + (1.0 - s) * h_in
        T_in = s * T_su + (1.0 - s) * T_in
        cp_in = s * cp_su + (1.0 - s) * cp_in
        R_in = s * R_su + (1.0 - s) * R_in
        g_in = s * g_su + (1.0 - s) * g_in
        z_in = s * z_su + (1.0 - s)
    # outlet of a pipe at uniform wall temperature, cp at the inlet; eps from the
    # unheated flow, then once more from the flow of the heated mixture
    eps = _port_effectiveness((1.0 - w) * md_f, T_in, cp_in, par)
    T_out = T_in + eps * (par[Q_TWI] - T_in)
    T_ui = w * T_si + (1.0 - w) * T_out
    md_i = valve_mdot(p_i, T_ui, w * R_si + (1.0 - w) * R_in, w * g_si + (1.0 - w) * g_in,
                      p_c, T_c, R_c, g_c, pc[P_AIF], pc[P_AIR], True)
    if eps > 0.0 and md_i > 0.0:
        eps = _port_effectiveness((1.0 - w) * md_i, T_in, cp_in, par)
        T_out = T_in + eps * (par[Q_TWI] - T_in)
        # the orifice flow at the refined upstream temperature (same R, gamma): 1/sqrt(T) scaling
        T_u2 = w * T_si + (1.0 - w) * T_out
        md_i *= np.sqrt(T_ui / T_u2)
        T_ui = T_u2
    h_out = h_in + cp_in * (T_out - T_in)
    if w > 0.0:
        add_stream_flux(D, INT, CYL, w * md_i, y_i, z_si, h_si)
    q = (1.0 - w) * md_i
    if s > 0.0:
        add_stream_flux(D, UPS, -1, s * q, y_u, z_su, h_su)
    if s < 1.0:
        add_stream_flux(D, -1, A_IB, (1.0 - s) * q, yb_i, 1.0, par[Q_HFRESH])
    add_stream_flux(D, -1, CYL, q, y_in, z_in, h_out)
    D[A_QP] += q * (h_out - h_in)
    D[A_IVF] += md_i
    D[A_IVF + 1] += w * md_i * h_si + q * h_out
    return md_i, T_ui


@njit(cache=True, inline="always")
def _cell_flux(D, i_from, i_to, mdot, X, m_from):
    """Move gas at rate mdot (kg/s >= 0) from block i_from of X (mass m_from > 0, its own
    composition, fresh fraction and enthalpy) to block i_to of D (< 0: outside)."""
    f = mdot / m_from
    for j in range(NB):
        D[i_from + j] -= f * X[i_from + j]
        if i_to >= 0:
            D[i_to + j] += f * X[i_from + j]


@njit(cache=True, inline="always")
def _port_flux(D, i_to, mdot, X, m0, h0):
    """Move gas at rate mdot (kg/s >= 0) out of the port cell (runner cell 0 with inertia,
    whose block holds U) to block i_to of D: its composition and fresh fraction, and its
    specific enthalpy h0 (J/kg) off its internal energy."""
    f = mdot / m0
    for j in range(4):
        D[RUN + j] -= f * X[RUN + j]
        D[i_to + j] += f * X[RUN + j]
    D[RUN + 4] -= mdot * h0
    D[i_to + 4] += mdot * h0


@njit(cache=True, inline="always")
def _column_friction(W, rho, T, par):
    """Wall friction of the runner column on its mass flow W (kg/s): the rate of change of W
    it causes, 2 c_f W |W| / (rho A D) (Fanning c_f: the larger of laminar 16/Re and
    Blasius 0.0791 Re^-0.25; both vanish smoothly with W)."""
    d = par[Q_DI_PORT]
    area = 0.25 * np.pi * d * d
    aw = abs(W)
    if aw <= 0.0:
        return 0.0
    re = aw * d / (area * gas_viscosity(T))
    cf = 16.0 / re
    cb = 0.0791 * np.exp(-0.25 * np.log(re))
    if cb > cf:
        cf = cb
    return 2.0 * cf * W * aw / (rho * area * d)


@njit(cache=True, inline="always")
def _critical_flux(p0, T0, R, g, par):
    """Critical (choked) mass flow (kg/s) of gas at rest at p0 (Pa), T0 (K), R, gamma through
    the runner's cross-section (Q_DI_PORT): the orifice law into vacuum (always choked); 0 for a
    port without gas."""
    if p0 <= 0.0 or T0 <= 0.0 or g <= 1.0:
        return 0.0
    area = 0.25 * np.pi * par[Q_DI_PORT] * par[Q_DI_PORT]
    return orifice_mdot(p0, T0, R, g, 0.0, area)


@njit(cache=True, inline="always")
def _plenum_return_t(m_u, T_u, cp_u, par):
    """Temperature (K) at which gas drawn back from the upstream store (m_u kg at T_u K, cp_u
    J/kg/K) re-enters the runner: the manifold temperature with Q_UPS_AT_TINT; else the
    mixing-cup temperature of the store's gas with the mixing plenum's Q_UPS_MIX_KG of manifold
    gas at Q_TINT (fresh charge, cp Q_CPFRESH): T_u for a plenum of no mass, Q_TINT for an
    infinite one."""
    if par[Q_UPS_AT_TINT] > 0.0:
        return par[Q_TINT]
    c_u = m_u * cp_u
    c_p = par[Q_UPS_MIX_KG] * par[Q_CPFRESH]
    return (c_u * T_u + c_p * par[Q_TINT]) / (c_u + c_p)


@njit(cache=True, _nrt=False)   # no allocation (see _rhs)
def _intake_runner(X, D, pc, p_c, T_c, R_c, g_c, h_c, y_c, z_c, C, par, tg, cs, y, yb_i, y_u, aux):
    """Intake side as a runner of Q_NCELL plug-flow cells of the intake-pipe volume (cell 0 at the
    valve), always full. Cells at the boundary pressure keep their volume V/N: the volume flux
    through each face follows, cell by cell from the valve, from the cell's volume balance
    (heat expands, a pressure rise compresses, a drift from V/N relaxes within TAU_RUN_STEPS
    crank steps), each face carrying the gas of its upwind cell. With column inertia (Q_KCOL >
    0) cell 0 is the port, a fixed volume V/N at its own pressure p_0 (its block holds U, not
    H), and the flow from cell 1 into it is the column's state W: dW/dt = A/L (p_boundary -
    p_0) - wall friction (a Helmholtz resonator of the runner column on the port volume); the
    valve then sees p_0. The column's flow out of the port is capped at the critical flux of
    the port's gas (it cannot draw the port below vacuum). At the far end gas enters from the
    upstream store first, then from the boundary (fresh charge at t_int, drawn into A_IB), and
    leaves into the upstream store. Every cell exchanges wall heat with the runner wall all
    cycle, h = pipe correlation at the mass flow through its valve-side face (>= h_min) x the
    intake HT multiplier over its share A/N of the wall (wall temperature linear from the
    port's at the valve to Q_TW_FAR at the far end), and cells at the boundary pressure get V
    dp for its change (dH = dQ + V dp). Adds the fluxes to D; aux[T_P0], aux[T_M0] get the port
    state; returns (valve flow kg/s, T of the gas at the valve K, burned mass in the runner
    kg)."""
    om = par[Q_OMEGA]
    nc = int(par[Q_NCELL])
    p = pc[P_PINT]
    dpdt = pc[P_DPINT] * om
    vc = par[Q_VINT] / nc
    a_c = par[Q_APORT_I] / nc
    inertia = par[Q_KCOL] > 0.0
    m_burned = 0.0
    p0 = p
    for k in range(nc):
        i0 = RUN + NB * k
        o = NCS * k
        if k == 0 and inertia:
            m = X[i0] + X[i0 + 1] + X[i0 + 2]
            if m > EPS_M:
                T, p0, R, g, h = cylinder_thermo(X[i0], X[i0 + 1], X[i0 + 2], X[i0 + 4], vc, C, tg[4], y)
                tg[4] = T
                cp = g * R / (g - 1.0)
                z = X[i0 + 3] / m
            else:
                m = 0.0
        else:
            m, T, h, z, R, g, cp = _slug_state(X, i0, C, tg, 4 + k, y)
        if m <= 0.0:   # only before a cold start has filled the cells
            T, h, z, R, g, cp = par[Q_TINT], par[Q_HFRESH], 1.0, par[Q_RFRESH], par[Q_GFRESH], par[Q_CPFRESH]
        cs[o + CS_M] = m
        cs[o + CS_T] = T
        cs[o + CS_R] = R
        cs[o + CS_G] = g
        cs[o + CS_CP] = cp
        cs[o + CS_V] = R * T / p
        cs[o + CS_H] = h
        cs[o + CS_Z] = z
        m_burned += X[i0 + 2]
    aux[T_P0] = p0
    aux[T_M0] = cs[CS_M]
    md = valve_mdot(p0, cs[CS_T], cs[CS_R], cs[CS_G], p_c, T_c, R_c, g_c, pc[P_AIF], pc[P_AIR], True)
    vf = 0.0      # volume flux through the current face towards the valve, m^3/s (at p)
    if md > 0.0:
        if inertia and cs[CS_M] > 0.0:
            _port_flux(D, CYL, md, X, cs[CS_M], cs[CS_H])
        elif cs[CS_M] > 0.0:
            _cell_flux(D, RUN, CYL, md, X, cs[CS_M])
        D[A_IVF] += md
        D[A_IVF + 1] += md * cs[CS_H]
        vf = md * cs[CS_V]
    elif md < 0.0:
        add_stream_flux(D, CYL, RUN, -md, y_c, z_c, h_c)
        D[A_IVR] -= md
        D[A_IVR + 1] -= md * h_c
        vf = md * R_c * T_c / p
    g_face = md   # mass flow through the valve-side face of cell k, towards the valve
    tau = TAU_RUN_STEPS * par[Q_STEP] / om
    dt_step = par[Q_STEP] / om
    k0 = 0
    if inertia:
        # the port: wall heat into U, no V dp (fixed volume); the column flow into it
        T = cs[CS_T]
        hp = par[Q_HTI] * pipe_h(abs(md), par[Q_DI_PORT], T, cs[CS_CP], par[Q_HMIN_RUN])
        q = hp * a_c * (par[Q_TWI] + (par[Q_TW_FAR] - par[Q_TWI]) * 0.5 / nc - T)
        D[RUN + 4] += q
        D[A_QI] += q
        W = X[COL]
        D[COL] = par[Q_KCOL] * (p - p0) - _column_friction(W, p / (cs[NCS + CS_R] * cs[NCS + CS_T]),
                                                         cs[NCS + CS_T], par)
        if nc > 1:
            if W > 0.0:
                if cs[NCS + CS_M] > 0.0:
                    _cell_flux(D, RUN + NB, RUN, W, X, cs[NCS + CS_M])
                vf = W * cs[NCS + CS_V]
            else:
                # gas leaves the port at most at the critical (sonic) flux of its own state: a
                # column carried on by its inertia cannot pull the port below vacuum (the lumped
                # column has no other bound; seen at a diesel NVO backflow with the column flow
                # twice the valve's, the port drawn to 0.3 mg / 3 kPa and then round-off)
                W = -min(-W, _critical_flux(p0, cs[CS_T], cs[CS_R], cs[CS_G], par))
                if cs[CS_M] > 0.0:
                    _port_flux(D, RUN + NB, -W, X, cs[CS_M], cs[CS_H])
                vf = W * cs[CS_V]
        g_face = W
        k0 = 1
    for k in range(k0, nc):
        i0 = RUN + NB * k
        o = NCS * k
        T = cs[o + CS_T]
        g = cs[o + CS_G]
        hp = par[Q_HTI] * pipe_h(abs(g_face), par[Q_DI_PORT], T, cs[o + CS_CP], par[Q_HMIN_RUN])
        t_wall = par[Q_TWI] + (par[Q_TW_FAR] - par[Q_TWI]) * (k + 0.5) / nc
        q = hp * a_c * (t_wall - T)
        Vk = cs[o + CS_M] * cs[o + CS_V]
        D[i0 + 4] += q + Vk * dpdt
        D[A_QI] += q
        # volume balance of cell k at its volume: what enters at the far face
        vf += (Vk * dpdt - (g - 1.0) * q) / (g * p) - (Vk - vc) / tau
        if k + 1 < nc:
            j0 = i0 + NB
            if vf > 0.0:       # the column moves towards the valve: cell k+1 -> cell k
                g_face = vf / cs[o + NCS + CS_V]
                if cs[o + NCS + CS_M] > 0.0:
                    _cell_flux(D, j0, i0, g_face, X, cs[o + NCS + CS_M])
            else:              # pushed back: cell k -> cell k+1
                g_face = vf / cs[o + CS_V]
                if cs[o + CS_M] > 0.0:
                    _cell_flux(D, i0, j0, -g_face, X, cs[o + CS_M])
        elif vf > 0.0:
            # the far end: the upstream store first, then the boundary
            v_f = par[Q_RFRESH] * par[Q_TINT] / p
            g_f = vf / v_f
            ms_u, T_su, h_su, z_su, R_su, g_su, cp_su = _slug_state(X, UPS, C, tg, 3, y_u)
            sh = _store_share(ms_u, g_f, dt_step)
            gq = g_f
            if sh > 0.0:
                T_r, h_r = T_su, h_su
                if par[Q_UPS_AT_TINT] > 0.0 or par[Q_UPS_MIX_KG] > 0.0:
                    T_r = _plenum_return_t(ms_u, T_su, cp_su, par)
                    h_r = (y_u[0] * stream_h(T_r, C, 0) + y_u[1] * stream_h(T_r, C, 1)
                           + y_u[2] * stream_h(T_r, C, 2))
                gq = vf / (sh * R_su * T_r / p + (1.0 - sh) * v_f)
                add_stream_flux(D, UPS, -1, sh * gq, y_u, z_su, h_su)
                add_stream_flux(D, -1, i0, sh * gq, y_u, z_su, h_r)
                D[A_QP] += sh * gq * (h_r - h_su)
            if sh < 1.0:
                add_stream_flux(D, -1, i0, (1.0 - sh) * gq, yb_i, 1.0, par[Q_HFRESH])
                add_stream_flux(D, -1, A_IB, (1.0 - sh) * gq, yb_i, 1.0, par[Q_HFRESH])
        elif cs[o + CS_M] > 0.0:
            _cell_flux(D, i0, UPS, -vf / cs[o + CS_V], X, cs[o + CS_M])
    return md, cs[CS_T], m_burned


@njit(cache=True, _nrt=False)   # no allocation (see _rhs)
def _exhaust_runner_backflow(X, D, pc, p_c, T_c, R_c, g_c, md_e, ms_e, T_se, R_se, g_se, h_se, z_se, y_e, yb_e,
                             C, par, tg, cs, y):
    """Exhaust backflow into the cylinder (md_e >= 0 kg/s, the valve flow at the state of cell 0 or
    of the far field) drawn from the exhaust runner's Q_NECELL cells in flow order: cell 0 (the
    gas that left last, EXH) first, then cell 1, ..., then the far field (Q_TE); each store blends
    smoothly into the next as it runs empty (_store_share on the flow still to be supplied). The
    valve flow is re-evaluated at the blend's T, R, gamma unless cell 0 supplies it all. Cell 0's
    state (ms_e kg, T_se, R_se, g_se, h_se, z_se, composition y_e) is the caller's; y: scratch (3).
    Adds the fluxes to D; returns the valve flow (kg/s)."""
    ne = int(par[Q_NECELL])
    dt = par[Q_STEP] / par[Q_OMEGA]
    o0 = NCS * NCELL_MAX
    r = 1.0
    tb = 0.0
    rb = 0.0
    gb = 0.0
    for k in range(ne):
        if k == 0:
            m, T, R, g, h = ms_e, T_se, R_se, g_se, h_se
        else:
            m, T, h, z, R, g, cp = _slug_state(X, EXR + NB * (k - 1), C, tg, TG_EXR + k - 1, y)
        f = r * _store_share(m, r * md_e, dt) if m > 0.0 else 0.0
        o = o0 + NCS * k
        cs[o + CS_Z] = f      # share of the valve flow from cell k
        cs[o + CS_M] = m
        cs[o + CS_H] = h
        tb += f * T
        rb += f * R
        gb += f * g
        r -= f
    if r < 1e-15:
        r = 0.0
    if cs[o0 + CS_Z] < 1.0:
        tb += r * par[Q_TE]
        rb += r * par[Q_RE]
        gb += r * par[Q_GE]
        md_e = valve_mdot(pc[P_PEXH], tb, rb, gb, p_c, T_c, R_c, g_c, pc[P_AEF], pc[P_AER], False)
    hsum = 0.0
    for k in range(ne):
        o = o0 + NCS * k
        f = cs[o + CS_Z]
        if f <= 0.0:
            continue
        if k == 0:
            add_stream_flux(D, EXH, CYL, f * md_e, y_e, z_se, h_se)
        else:
            _cell_flux(D, EXR + NB * (k - 1), CYL, f * md_e, X, cs[o + CS_M])
        hsum += f * cs[o + CS_H]
    if r > 0.0:
        q = r * md_e
        add_stream_flux(D, -1, CYL, q, yb_e, par[Q_ZE], par[Q_HE])
        add_stream_flux(D, -1, A_EB, q, yb_e, par[Q_ZE], par[Q_HE])
        hsum += r * par[Q_HE]
    D[A_EVR] += md_e
    D[A_EVR + 1] += md_e * hsum
    return md_e


@njit(cache=True, _nrt=False)   # no allocation (see _rhs)
def _exhaust_runner_wall_heat(X, D, pc, md_e, C, par, tg, y):
    """Wall heat of the exhaust runner cells 1 .. Q_NECELL - 1 (cell 0's, the EXH block, is the
    mixed pipe's): each stored parcel exchanges heat with the exhaust port wall (Q_TWE) over its
    lateral area 4 V / D (V its volume at P_exh, D = Q_DE_PORT), h = pipe correlation at the valve
    flow (the runner column moves with it; >= h_min) x the exhaust HT multiplier (Q_HTE up to the
    thermocouple's cell Q_TC_CELL, Q_HTE_FAR beyond it), and gets V dp for
    a boundary-pressure change (dH = dQ + V dp). y: scratch (3). Returns (m kg, T K, R, cp) of
    cell Q_TC_CELL (m = 0: empty or cell 0)."""
    p = pc[P_PEXH]
    ktc = int(par[Q_TC_CELL])
    m_tc, t_tc, r_tc, cp_tc = 0.0, 0.0, 0.0, 0.0
    dpdt = pc[P_DPEXH] * par[Q_OMEGA]
    for k in range(1, int(par[Q_NECELL])):
        i0 = EXR + NB * (k - 1)
        m, T, h, z, R, g, cp = _slug_state(X, i0, C, tg, TG_EXR + k - 1, y)
        if m <= 0.0:
            continue
        if k == ktc:
            m_tc, t_tc, r_tc, cp_tc = m, T, R, cp
        vs = m * R * T / p
        mult = par[Q_HTE] if k <= ktc else par[Q_HTE_FAR]
        hp = mult * pipe_h(abs(md_e), par[Q_DE_PORT], T, cp, par[Q_HMIN])
        qe = hp * 4.0 * vs / par[Q_DE_PORT] * (par[Q_TWE] - T)
        D[i0 + 4] += qe + vs * dpdt
        D[A_QE] += qe
    return m_tc, t_tc, r_tc, cp_tc


# _nrt=False: the rhs allocates nothing, so it is compiled without the runtime's
# reference counting (its 15 array arguments cost a call each way per evaluation
# otherwise); inline="always" would do the same but triples run_cycle's compile time
@njit(cache=True, _nrt=False)
def _rhs(X, pc, conv_deg, inj_deg, src_deg, C, par, ref, tg, D, aux, y_c, y_i, y_e, yb_i, yb_e, y_u, y_p, cs):
    """dX/dt (per second; run_cycle scales by dt/dtheta) for the profile column
    pc (NPROF values at the evaluation angle) with the interval rates given. y_*: mass-fraction scratch
    (3 each; separate arrays, not views of one, so the hot loop creates none)
    of the cylinder, the intake pipe, the exhaust pipe, the upstream store and
    the stream through the intake pipe; yb_i / yb_e hold the (per-cycle
    constant) fresh charge and exhaust far-field compositions; cs: runner-cell scratch
    (NCS x NCELL_MAX)."""
    for k in range(NX):
        D[k] = 0.0
    om = par[Q_OMEGA]
    m = X[0] + X[1] + X[2]
    V = pc[P_V]
    T_c, p_c, R_c, g_c, h_c = cylinder_thermo(X[0], X[1], X[2], X[4], V, C, tg[0], y_c)
    tg[0] = T_c
    z_c = X[3] / m
    # ---------------- intake side: the runner cells (Q_NCELL > 0), or the mixed
    # pipe (Q_NCELL = 0). Mixed pipe: gas flowing into the cylinder comes from the
    # intake pipe's store of backflow first, then from the upstream store (gas
    # that overflowed the pipe), then from the boundary; as a store runs empty
    # (less than about two steps of flow) the supply blends smoothly into the
    # next source, so no store overshoots below zero and the switch is
    # continuous. Gas from the upstream store and the boundary flows through
    # the pipe and exchanges heat with its wall (effectiveness eps).
    nc = int(par[Q_NCELL])
    aux[T_P0] = pc[P_PINT]     # the port's state (the runner with inertia sets its own)
    aux[T_M0] = 0.0
    m_u = X[UPS] + X[UPS + 1] + X[UPS + 2]
    p_i = pc[P_PINT]
    T_tf = par[Q_TINT]
    md_i = 0.0
    i_ib = INT      # block the intake-backflow source hook acts on
    if nc > 0:
        # the runner model (_intake_runner); ms_i is the runner's burned gas (trace)
        md_i, T_ui, ms_i = _intake_runner(X, D, pc, p_c, T_c, R_c, g_c, h_c, y_c, z_c, C, par, tg, cs, y_i,
                                          yb_i, y_u, aux)
        T_si = T_ui
        cp_si = cs[CS_CP]
        R_si = cs[CS_R]
        i_ib = RUN
    else:
        ms_i, T_si, h_si, z_si, R_si, g_si, cp_si = _slug_state(X, INT, C, tg, 1, y_i)
        T_ui = T_si if ms_i > 0.0 else T_tf
        if p_i >= p_c:
            # store shares and port effectiveness from the flow of boundary gas (continuous
            # in the pressures whatever the stores hold); the flow itself from the state
            # arriving at the valve
            md_f = valve_mdot(p_i, T_tf, par[Q_RFRESH], par[Q_GFRESH], p_c, T_c, R_c, g_c, pc[P_AIF], pc[P_AIR], True)
            if md_f > 0.0:
                if ms_i > 0.0 or m_u > EPS_M:
                    md_i, T_ui = _intake_from_stores(X, D, pc, p_c, T_c, R_c, g_c, md_f, ms_i, T_si, h_si, z_si, R_si,
                                                     g_si, C, par, tg, y_i, yb_i, y_u, y_p)
                else:
                    # boundary gas alone (most of the intake event)
                    md_i, T_out = _fresh_through_port(md_f, par)
                    T_ui = T_out
                    h_out = par[Q_HFRESH] + par[Q_CPFRESH] * (T_out - T_tf)
                    add_stream_flux(D, -1, A_IB, md_i, yb_i, 1.0, par[Q_HFRESH])
                    add_stream_flux(D, -1, CYL, md_i, yb_i, 1.0, h_out)
                    D[A_QP] += md_i * (h_out - par[Q_HFRESH])
                    D[A_IVF] += md_i
                    D[A_IVF + 1] += md_i * h_out
        else:
            md_i = valve_mdot(p_i, T_tf, par[Q_RFRESH], par[Q_GFRESH], p_c, T_c, R_c, g_c, pc[P_AIF], pc[P_AIR], True)
            add_stream_flux(D, CYL, INT, -md_i, y_c, z_c, h_c)
            D[A_IVR] -= md_i
            D[A_IVR + 1] -= md_i * h_c
    # ---------------- exhaust side (far field = last cycle's mean exhaust gas)
    ms_e, T_se, h_se, z_se, R_se, g_se, cp_se = _slug_state(X, EXH, C, tg, 2, y_e)
    if ms_e > 0.0:
        T_ue, R_ue, g_ue = T_se, R_se, g_se
    else:
        T_ue, R_ue, g_ue = par[Q_TE], par[Q_RE], par[Q_GE]
    md_e = valve_mdot(pc[P_PEXH], T_ue, R_ue, g_ue, p_c, T_c, R_c, g_c, pc[P_AEF], pc[P_AER], False)
    if md_e >= 0.0 and par[Q_NECELL] > 1.0:
        # the exhaust runner: last out, first back
        md_e = _exhaust_runner_backflow(X, D, pc, p_c, T_c, R_c, g_c, md_e, ms_e, T_se, R_se, g_se, h_se, z_se,
                                        y_e, yb_e, C, par, tg, cs, y_p)
    elif md_e >= 0.0:
        w = _store_share(ms_e, md_e, par[Q_STEP] / om)
        if 0.0 < w < 1.0:
            md_e = valve_mdot(pc[P_PEXH], w * T_se + (1.0 - w) * par[Q_TE], w * R_se + (1.0 - w) * par[Q_RE],
                              w * g_se + (1.0 - w) * par[Q_GE], p_c, T_c, R_c, g_c, pc[P_AEF],
                              pc[P_AER], False)
        if w > 0.0:
            add_stream_flux(D, EXH, CYL, w * md_e, y_e, z_se, h_se)
        if w < 1.0:
            q = (1.0 - w) * md_e
            add_stream_flux(D, -1, CYL, q, yb_e, par[Q_ZE], par[Q_HE])
            add_stream_flux(D, -1, A_EB, q, yb_e, par[Q_ZE], par[Q_HE])
        D[A_EVR] += md_e
        D[A_EVR + 1] += md_e * (w * h_se + (1.0 - w) * par[Q_HE])
    else:
        add_stream_flux(D, CYL, EXH, -md_e, y_c, z_c, h_c)
        add_stream_flux(D, -1, A_EVF, -md_e, y_c, z_c, h_c)
    # ---------------- closed-cycle terms
    bb = 0.0
    if pc[P_CLOSED] > 0.0 and p_c > par[Q_PCC]:
        bbi = m * (p_c - par[Q_PCC])
        D[A_BBI] += bbi
        bb = par[Q_KBB] * bbi
    # prescribed Wiebe conversion, faded out smoothly when fuel (DI: not yet
    # injected) or air runs short, so the cycle map stays continuous
    conv = 0.0
    if conv_deg > 0.0 and X[1] > 0.0 and X[0] > 0.0:
        m_lim = 1e-4 * m
        f_f = X[1] / m_lim if X[1] < m_lim else 1.0
        f_a = X[0] / (par[Q_AFR] * m_lim) if X[0] < par[Q_AFR] * m_lim else 1.0
        conv = conv_deg * om * f_f * f_a
    a_l = pc[P_AL]
    work, q = cylinder_closed_rates(D, CYL, y_c, z_c, m, T_c, p_c, V, pc[P_DV] * om, h_c,
                                    pc[P_C1], pc[P_C2], par[Q_SP], par[Q_VD], par[Q_CBORE], ref,
                                    a_l, par[Q_TLINER], par[Q_AHEAD], par[Q_THEAD], par[Q_APISTON],
                                    par[Q_TPISTON], par[Q_HTC], conv, par[Q_AFR], bb)
    D[A_W] += work
    D[A_QC] += q
    D[A_BURN] += conv
    if bb > 0.0:
        add_stream_flux(D, -1, A_BB, bb, y_c, z_c, h_c)
    # ---------------- DI fuel
    if inj_deg > 0.0:
        r = inj_deg * om
        D[CYL + 1] += r
        D[CYL + 3] += r
        D[CYL + 4] += r * par[Q_HFUEL]
        D[A_INJ] += r
        D[A_INJ + 1] += r * par[Q_HFUEL]
    # ---------------- burned-gas source / sink (residual mode a)
    if src_deg != 0.0:
        s = src_deg * om
        mode = int(par[Q_SRCMODE])
        if mode == SRC_INT_BACKFLOW:
            if s > 0.0:
                hb = stream_h(T_c, C, BURNED)
            else:
                hb = stream_h(T_si, C, BURNED) if X[i_ib + 2] > 0.0 else 0.0
                if X[i_ib + 2] <= 0.0:
                    s = 0.0
            D[i_ib + 2] += s
            D[i_ib + 4] += s * hb
        else:
            if s > 0.0 and mode == SRC_LATE_EVC:
                hb = stream_h(T_ue, C, BURNED)
            else:
                hb = stream_h(T_c, C, BURNED)
            if s < 0.0 and X[CYL + 2] <= 0.0:
                s = 0.0
            D[CYL + 2] += s
            D[CYL + 4] += s * hb
        D[A_SRC] += s
        D[A_SRC + 1] += s * hb
    # ---------------- imaginary-pipe wall heat transfer (the runner cells' is in _intake_runner)
    if nc == 0 and ms_i > 0.0:
        vs = ms_i * R_si * T_si / pc[P_PINT]
        hp = par[Q_HTI] * pipe_h(abs(md_i), par[Q_DI_PORT], T_si, cp_si, par[Q_HMIN])
        qi = hp * 4.0 * vs / par[Q_DI_PORT] * (par[Q_TWI] - T_si)
        # dH = dQ + V dp + h dm for a volume at the (possibly varying) boundary pressure
        D[INT + 4] += qi + vs * pc[P_DPINT] * om
        D[A_QI] += qi
    if m_u > EPS_M and pc[P_DPINT] != 0.0:
        # the upstream store is adiabatic (runner gas away from the port wall): V dp only
        ms_u, T_su, h_su, z_su, R_su, g_su, cp_su = _slug_state(X, UPS, C, tg, 3, y_u)
        D[UPS + 4] += ms_u * R_su * T_su / pc[P_PINT] * pc[P_DPINT] * om
    if ms_e > 0.0:
        vs = ms_e * R_se * T_se / pc[P_PEXH]
        hp = par[Q_HTE] * pipe_h(abs(md_e), par[Q_DE_PORT], T_se, cp_se, par[Q_HMIN])
        qe = hp * 4.0 * vs / par[Q_DE_PORT] * (par[Q_TWE] - T_se)
        D[EXH + 4] += qe + vs * pc[P_DPEXH] * om
        D[A_QE] += qe
    m_tc = 0.0
    if par[Q_NECELL] > 1.0:
        m_tc, t_tc, r_tc, cp_tc = _exhaust_runner_wall_heat(X, D, pc, md_e, C, par, tg, y_p)
    aux[T_P] = p_c
    aux[T_T] = T_c
    aux[T_M] = m
    aux[T_MDI] = md_i
    aux[T_MDE] = md_e
    aux[T_TEP] = T_ue
    aux[T_RHOEP] = pc[P_PEXH] / (R_ue * T_ue)
    aux[T_CPEP] = cp_se if ms_e > 0.0 else par[Q_CPE]
    aux[T_TIP] = T_ui
    aux[T_MSI] = ms_i
    aux[T_MSE] = ms_e
    if m_tc > 0.0:
        # the thermocouple's cell of the exhaust runner
        aux[T_TEP] = t_tc
        aux[T_RHOEP] = pc[P_PEXH] / (r_tc * t_tc)
        aux[T_CPEP] = cp_tc
        aux[T_MSE] = m_tc
    aux[T_YB] = y_c[2]
    aux[T_Q] = q


@njit(cache=True, inline="always")
def _clip_negative(X, i0, acc_in):
    """Negative stream masses of a store (a store emptied within a step) are
    re-booked as drawn from the boundary (acc_in block of X)."""
    neg = False
    for j in range(3):
        if X[i0 + j] < 0.0:
            neg = True
    if neg:
        m = X[i0] + X[i0 + 1] + X[i0 + 2]
        if m <= EPS_M:
            for j in range(5):
                X[acc_in + j] -= X[i0 + j]
                X[i0 + j] = 0.0
            return
        for j in range(3):
            if X[i0 + j] < 0.0:
                X[acc_in + j] -= X[i0 + j]
                X[i0 + j] = 0.0


@njit(cache=True, inline="always")
def _project_slug(X, i0, acc_in, ovf, dest, cap_p, cap_v, C, tg, k, y):
    """Keep a slug physical after a full step: negative stream masses are
    re-booked as drawn from the boundary; mass above the pipe capacity
    p V / (R T) overflows (ovf[0:5] counts it) into block dest of X (the
    intake upstream store), or out of the system if dest < 0 (exhaust far
    field). y: scratch (3)."""
    _clip_negative(X, i0, acc_in)
    m = X[i0] + X[i0 + 1] + X[i0 + 2]
    if m <= EPS_M:
        return
    for j in range(3):
        y[j] = X[i0 + j] / m
    # capacity at the slug temperature of the last rhs evaluation (saves a
    # Newton solve per step; only moves the overflow instant, not the balance)
    T = tg[k]
    cap = cap_p * cap_v / (R_mass(y, C) * T)
    if m > cap:
        f = (m - cap) / m
        for j in range(5):
            d = f * X[i0 + j]
            ovf[j] += d
            X[i0 + j] -= d
            if dest >= 0:
                X[dest + j] += d


@njit(cache=True, inline="always")
def _n_substeps(aux, pc, par, h):
    """Stiffness number z = lambda * dt of the valve-flow coupling for one
    crank step: lambda ~ gamma p/m * sum dmdot/dp_cyl, with the orifice
    conductance dmdot/dp ~ A_eff sqrt(rho / (2 dp)) (sqrt law) or the slope
    A_eff sqrt(2 rho / dp_lin) of the linearised band below dp_lin = 0.2 % p, plus
    |mdot|/p for choked outflow. Independent of the flow's current size, so a
    flow reversal (mdot ~ 0, largest slope) is not mistaken for non-stiff."""
    p = aux[T_P]
    m = aux[T_M]
    rho = m / pc[P_V]
    g = 0.0
    g_i = 0.0
    for k, pb, a1, a2 in ((T_MDI, aux[T_P0], pc[P_AIF], pc[P_AIR]), (T_MDE, pc[P_PEXH], pc[P_AEF], pc[P_AER])):
        a = a1 if a1 > a2 else a2
        if a > 0.0:
            dp = abs(pb - p)
            dmin = 2e-3 * (pb if pb > p else p)
            if dp < dmin:
                gk = a * np.sqrt(2.0 * rho / dmin)       # slope of the linear band
            else:
                gk = a * np.sqrt(0.5 * rho / dp)         # d/d(dp) of A sqrt(2 rho dp)
            gk += abs(aux[k]) / p
            g += gk
            if k == T_MDI:
                g_i = gk
    lam = 1.4 * p / m * g
    m0 = aux[T_M0]
    if par[Q_KCOL] > 0.0 and m0 > 0.0:
        # the port volume (runner cell 0): its valve coupling and the column's Helmholtz frequency
        lam += 1.4 * aux[T_P0] / m0 * g_i + np.sqrt(par[Q_KCOL] * 1.4 * aux[T_P0] / m0)
    return lam * h / par[Q_OMEGA]


@njit(cache=True, inline="always")
def _substeps(z, nsub_arr, i):
    """Substep count of step i from the stiffness number z = lambda h. The
    count is kept in nsub_arr (carried from run to run) and changed only when
    z/n leaves [0.5, 2] x LAMBDA_DT_MAX (hysteresis; Heun is stable to 2), so
    the discretisation does not flip with small state changes (a flipping count breaks cyclic convergence
    and makes finite-difference Jacobians noisy)."""
    n = nsub_arr[i]
    if n < 1 or z / n > 2.0 * LAMBDA_DT_MAX or (n > 1 and z / n < 0.5 * LAMBDA_DT_MAX):
        n = int(np.ceil(z / LAMBDA_DT_MAX))
        if n < 1:
            n = 1
        if n > 400:
            n = 400
        nsub_arr[i] = n
    return n


@njit(cache=True)
def run_cycle(X, prof, inc, C, par, tr, ivc_out, ovf_int, ovf_exh, nsub_arr):
    """Integrate one cycle (grid points 0..n) with Heun's method.

    X: state at the cycle start (accumulators are zeroed here), updated in
    place to the state at the cycle end. tr[NTRACE, n+1] receives the traces;
    ivc_out[9] = [m_a, m_f, m_b, m_fresh, U, T, p, V, m_inj_so_far] at IVC;
    ovf_int[5] the gas overflowing the intake pipe into the upstream store
    (it stays in the system), ovf_exh[5] the gas overflowing the exhaust pipe
    to the far field; nsub_arr (int64,
    n) the substep counts per step (0 = not yet set; updated in place)."""
    n = int(par[Q_NSTEP])
    h = par[Q_STEP]
    for k in range(NSTATE, NX):
        X[k] = 0.0
    for k in range(5):
        ovf_int[k] = 0.0
        ovf_exh[k] = 0.0
    # all scratch in one owned buffer; the loop works on borrowed
    # (not reference-counted) views of it and of the arguments (see _borrow)
    o_tg = 3 * NX + 2 * NTRACE + 2 * NPROF
    o_cs = o_tg + NTG + 4 + 24
    work = np.zeros(o_cs + NCS * (NCELL_MAX + NECELL_MAX) + 5)
    wb = _borrow(work)
    D1 = wb[0:NX]
    D2 = wb[NX:2 * NX]
    Xp = wb[2 * NX:3 * NX]
    o = 3 * NX
    aux = wb[o:o + NTRACE]
    aux2 = wb[o + NTRACE:o + 2 * NTRACE]
    o += 2 * NTRACE
    c0 = wb[o:o + NPROF]
    c1 = wb[o + NPROF:o + 2 * NPROF]
    tg = wb[o_tg:o_tg + NTG]
    ref = wb[o_tg + NTG:o_tg + NTG + 4]
    cs = wb[o_cs:o_cs + NCS * (NCELL_MAX + NECELL_MAX)]
    ovf_run = wb[o_cs + NCS * (NCELL_MAX + NECELL_MAX):o_cs + NCS * (NCELL_MAX + NECELL_MAX) + 5]  # sink
    o = o_tg + NTG + 4
    y_c, y_i, y_e, y_u = wb[o:o + 3], wb[o + 3:o + 6], wb[o + 6:o + 9], wb[o + 9:o + 12]
    y_p, y, yb_i, yb_e = wb[o + 12:o + 15], wb[o + 15:o + 18], wb[o + 18:o + 21], wb[o + 21:o + 24]
    tg[0], tg[1], tg[2], tg[3] = 800.0, 350.0, 800.0, 400.0
    for k in range(4, NTG):
        tg[k] = 350.0 if k < TG_EXR else 800.0
    ref[0], ref[1], ref[2], ref[3] = 1e5, 1e-4, 300.0, 1.35
    yb_i[0], yb_i[1], yb_i[2] = par[Q_YF0], par[Q_YF1], par[Q_YF2]
    yb_e[0], yb_e[1], yb_e[2] = par[Q_YE0], par[Q_YE1], par[Q_YE2]
    X = _borrow(X)
    prof = _borrow(prof)
    inc = _borrow(inc)
    C = _borrow(C)
    par = _borrow(par)
    tr = _borrow(tr)
    ivc_out = _borrow(ivc_out)
    ovf_int = _borrow(ovf_int)
    ovf_exh = _borrow(ovf_exh)
    nsub_arr = _borrow(nsub_arr)
    idx_ivc = int(par[Q_IDX_IVC])
    idx_tdc = int(par[Q_IDX_TDC])
    nc = int(par[Q_NCELL])
    ne = int(par[Q_NECELL])
    v_ecell = par[Q_VEXH] / ne if ne > 1 else par[Q_VEXH]
    m_fuel_ref = par[Q_MFUEL_REF]
    for i in range(n):
        if i == idx_ivc:
            T, p, R, g, hh = cylinder_thermo(X[0], X[1], X[2], X[4], prof[P_V, i], C, tg[0], y)
            ivc_out[0] = X[0]
            ivc_out[1] = X[1]
            ivc_out[2] = X[2]
            ivc_out[3] = X[3]
            ivc_out[4] = X[4]
            ivc_out[5] = T
            ivc_out[6] = p
            ivc_out[7] = prof[P_V, i]
            ivc_out[8] = X[A_INJ]
            ref[0] = p
            ref[1] = prof[P_V, i]
            ref[2] = T
            ref[3] = g
            if par[Q_DI] == 0.0:
                m_fuel_ref = X[1]
        if i == idx_tdc:
            X[3] = 0.0
        conv = par[Q_ETA] * m_fuel_ref * inc[I_BURN, i] / h
        inj = par[Q_MINJ] * inc[I_INJ, i] / h
        src = par[Q_SRCKG] * inc[I_SRC, i] / h
        for k in range(NPROF):
            c0[k] = prof[k, i]
        _rhs(X, c0, conv, inj, src, C, par, ref, tg, D1, aux, y_c, y_i, y_e, yb_i, yb_e, y_u, y_p, cs)
        for k in range(NTRACE):
            tr[k, i] = aux[k]
        nsub = _substeps(_n_substeps(aux, c0, par, h), nsub_arr, i)
        hs = h / nsub / par[Q_OMEGA]     # substep in seconds (the rhs is per second)
        for j in range(nsub):
            f1 = (j + 1.0) / nsub
            for k in range(NPROF):
                c1[k] = prof[k, i] + f1 * (prof[k, i + 1] - prof[k, i])
            if j > 0:
                _rhs(X, c0, conv, inj, src, C, par, ref, tg, D1, aux2, y_c, y_i, y_e, yb_i, yb_e, y_u, y_p, cs)
            for k in range(NX):
                Xp[k] = X[k] + hs * D1[k]
            _rhs(Xp, c1, conv, inj, src, C, par, ref, tg, D2, aux2, y_c, y_i, y_e, yb_i, yb_e, y_u, y_p, cs)
            for k in range(NX):
                X[k] += 0.5 * hs * (D1[k] + D2[k])
            if nc == 0:
                _project_slug(X, INT, A_IB, ovf_int, UPS, c1[P_PINT], par[Q_VINT], C, tg, 1, y)
            else:
                for k in range(nc):
                    _clip_negative(X, RUN + NB * k, A_IB)
            _clip_negative(X, UPS, A_IB)
            if ne <= 1:
                _project_slug(X, EXH, A_EB, ovf_exh, -1, c1[P_PEXH], par[Q_VEXH], C, tg, 2, y)
            else:
                # exhaust runner: each cell's overflow moves on to the next, the last one's to the far field
                _project_slug(X, EXH, A_EB, ovf_run, EXR, c1[P_PEXH], v_ecell, C, tg, 2, y)
                for k in range(1, ne):
                    i0 = EXR + NB * (k - 1)
                    if k + 1 < ne:
                        _project_slug(X, i0, A_EB, ovf_run, i0 + NB, c1[P_PEXH], v_ecell, C, tg, TG_EXR + k - 1, y)
                    else:
                        _project_slug(X, i0, A_EB, ovf_exh, -1, c1[P_PEXH], v_ecell, C, tg, TG_EXR + k - 1, y)
            for k in range(NPROF):
                c0[k] = c1[k]
    for k in range(NPROF):
        c0[k] = prof[k, n]
    _rhs(X, c0, 0.0, 0.0, 0.0, C, par, ref, tg, D1, aux, y_c, y_i, y_e, yb_i, yb_e, y_u, y_p, cs)
    for k in range(NTRACE):
        tr[k, n] = aux[k]
