"""The test cell's hot loop: all pipes, 0-D volumes and cylinders advanced together.

One numba call (:func:`engine_cycle`) runs one engine cycle (720 crank degrees of cylinder
1, from its gas-exchange TDC). Each cylinder completes exactly one of its own cycles
(gas-exchange TDC to gas-exchange TDC, i.e. theta -360..360 deg) inside the call; its traces
(on a uniform crank grid) and per-cycle results are written to output buffers when it
completes. All state lives in flat arrays owned by engine.MultiCylinderEngine, passed in
seven argument groups (the NamedTuples below; column layouts in :mod:`.layout`), so
successive calls continue seamlessly.

Cylinder model: mass of air / fuel / burned, absolute internal energy (heats of formation
included, so Wiebe conversion of air+fuel to burned gas releases the heating value), work
with a second-order p dV, wall heat, blowby, valve flows from the pipe-end boundary solver
(pipe1d). It is the test cell's own integration of these balances (explicit, on the pipes'
CFL step, tabulated gas properties from gasmix); it does NOT reuse the core's closed-cycle
rates (physics.cylinder_kernel), which integrate a different state with a different scheme.

Shared with the physics core (the same model, called, not copied):
- physics.heat_transfer: the Woschni correlation (woschni_velocity, woschni_h, its
  WOSCHNI_* constants) and cylinder_wall_heat, when cpar[:, C_HT_MODEL] is WOSCHNI;
- physics.valves.orifice_mdot (through pipe1d.orifice_flux) at every pipe end;
- physics.gas NASA-7 stream properties, tabulated once per AFR by gasmix;
- geometry, valve lift / Cd and Wiebe parameters, evaluated in Python into tables.
Not shared (the test cell's own): the 1-D pipes, the 0-D plenum / collector volumes, the
blowby model, port-injection timing and its fuel film (port_fuel_enthalpy), the
recorder. Sub-model choices of the cylinder are the
integer columns C_HT_MODEL and C_BB_MODEL of cpar (layout.CylHeatTransfer, layout.CylBlowby),
dispatched in :func:`_wall_heat_rate` and :func:`_blowby_fraction`: the place to add an
independent correlation (e.g. Hohenberg, Annand) or another blowby model.

Speed: every array is borrowed (physics.borrow) at the top of engine_cycle, and the stages
it calls allocate nothing and are compiled without reference counting (_nrt=False); the
small table / gas-property helpers are inline="always". The pipe data are structure-of-arrays
(W and the sweep scratch one row per quantity), and pipe1d's cell sweeps are loops without
calls or branches that LLVM vectorises. A step (GM case 8: 334 cells, 32 pipe ends, ~2960
steps per cycle) is ~35 % the pipe-end / valve boundary solver (pipe1d.end_flux: exact
wave curve and nozzle, secant steps from the end's face pressure and residual slope
extrapolated from its history, Illinois on a bracket where they fail; scalar, 2.5 residual
evaluations per flowing end), ~27 % pipe-cell updates (pipe1d.pipes_step: MUSCL-Hancock,
HLLC, friction and wall heat), ~22 % primitives (pipe1d.compute_primitives: closed-form
T(e)), ~16 % volumes, cylinders, recorder, time step
(test/benchmarks/profile_testcell_kernel.py measures it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..physics.borrow import borrow
from ..physics.heat_transfer import (WOSCHNI_C1_CLOSED, WOSCHNI_C1_GAS_EXCHANGE, WOSCHNI_C2_COMBUSTION,
                                     cylinder_wall_heat, woschni_h, woschni_velocity)
from .cylinder_models import blowby_orifice_mdot, crevice_mass_kg, hohenberg_h
from .gasmix import mix_e_cv, mix_r
from .layout import (C_BB_AREA, C_V_CREV, CREV_H, CREV_MA, CREV_MB, CREV_MF,
                     BB_M, C_AFR_TAB, C_AHEAD, C_APIST, C_BB, C_BB_MODEL, C_BORE, C_DTH, C_ETA,
                     C_DIL_MODEL, C_EXH_END, C_HFUEL, C_HT_MODEL, C_HTM, C_INJ_DUR, C_INJ_MODE, C_INJ_START,
                     C_INT_END, C_MFUEL, C_OFF, C_PCRANK, C_PEXH_CELL, C_PF_MODEL, C_PF_WALL, C_HFG, C_TBOIL,
                     C_PINT_CELL, C_PORT_CELL,
                     C_PSI_EVO, C_PSI_IVC, C_SL_REF, C_SP, C_TC_CELL, C_TH0, C_THEAD, C_TLINER, C_TPIST, C_VD,
                     C_WA, C_WM, CH_CPEXH, CH_M, CH_MDE, CH_MDI, CH_P, CH_PEP, CH_PIP, CH_REXH, CH_T,
                     CH_TEXH, CH_UEXH, CH_XB, CYCLE_ACCUMULATORS, E_BB, E_BB_E, E_FUEL, E_FUEL_E, E_PCOLL,
                     E_PPLEN, E_QFILM, E_QW, E_WORK,
                     E_SNK_E, E_SNK_M, E_SNK_MA, E_SNK_MB, E_SNK_MF, E_SRC_E, E_SRC_M, E_SRC_MA,
                     E_SRC_MB, E_STEPS, E_TIME, E_TPLEN, EC_PCOLL, EC_PPLEN, EC_TPLEN, EXH_IN,
                     EXH_IN_B, EXH_OUT, FUEL_IN, G_IVC, INT_IN, INT_IN_B, INT_OUT, INT_OUT_B,
                     IVC_DONE, M_EVO, META_INIT, META_PHI_ENG, META_PHI_FAIL, META_PHI_PREV, MA_C0, MA_IVC,
                     MB_IVC, MF_C0, MF_IVC, MIN_P, MTRAP_PREV, NCH, NCS, NECH, P_IVC, PDT,
                     PDT_PREV, PSI_PREV, QCOMB_FUEL, QWALL, SL_RATIO, T_IVC, V_IVC, VS_CP, VS_GAMMA, VS_H,
                     VS_P, VS_R, VS_T, VS_YA, VS_YF, WORK, WORK_GROSS, XB, CylBlowby,
                     CylHeatTransfer, InjectionMode, PortFuelModel)
from .pipe1d import compute_primitives, pipes_step, stable_dt_pipes

_HT_WOSCHNI = int(CylHeatTransfer.WOSCHNI)
_HT_HOHENBERG = int(CylHeatTransfer.HOHENBERG)
_BB_ORIFICE = int(CylBlowby.ORIFICE)
_BB_PRESSURE = int(CylBlowby.PRESSURE_PROPORTIONAL)
_INJ_PORT = int(InjectionMode.PORT)
_INJ_DIRECT = int(InjectionMode.DIRECT)
_PF_CELL_T = int(PortFuelModel.CELL_TEMPERATURE)


# ---------------------------------------------------------------------------
# argument groups (numba types them as named tuples; fields are arrays unless noted)
# ---------------------------------------------------------------------------
class RunSettings(NamedTuple):
    """Scalars of one call."""

    phi0_deg: float        # start angle, cylinder-1 frame
    rpm: float
    cfl: float
    dphi_max_deg: float    # largest step in crank angle
    rec_step_deg: float    # trace grid spacing
    tab_step_deg: float    # spacing of the crank tables (vtab, altab, valve areas)
    i_plen: int            # volume index of the plenum
    i_coll: int            # volume index of the (first) collector


class PipeGeometry(NamedTuple):
    """Fixed per-cell and per-end arrays of pipe1d.PipeNetwork."""

    dxc: np.ndarray
    areac: np.ndarray
    aLc: np.ndarray
    aRc: np.ndarray
    dhc: np.ndarray
    twc: np.ndarray
    fmc: np.ndarray
    htc: np.ndarray
    pipe_c0: np.ndarray
    pipe_n: np.ndarray
    end_vol: np.ndarray


class PipeState(NamedTuple):
    """Pipe state and per-step work arrays: q (NC, NQ) conserved, Tc (NC) temperature guess,
    W (pipe1d.NW_BUF, NC) primitives (a row per quantity), scr (pipe1d.NSCR, NC) the pipe
    sweeps' scratch, endF (2*npipe, NQ) end fluxes, src (NC, NQ) sources, end_aout/end_ain
    (2*npipe) orifice areas per pipe end, end_pf (2*npipe, pipe1d.NPF) each end's face pressure
    of the last four steps and the residual's slope at the last three roots (the end solver's
    warm start)."""

    q: np.ndarray
    Tc: np.ndarray
    W: np.ndarray
    scr: np.ndarray
    endF: np.ndarray
    src: np.ndarray
    end_aout: np.ndarray
    end_ain: np.ndarray
    end_pf: np.ndarray


class GasArrays(NamedTuple):
    """gasmix.GasTables.pack(): par [t0, dt, n], R (3), cv (3, NT), e (3, NT)."""

    par: np.ndarray
    R: np.ndarray
    cvt: np.ndarray
    et: np.ndarray


class Volumes(NamedTuple):
    """0-D volumes (cylinders first, then plenum, collectors, reservoirs): masses vm (NV, 3),
    energy vU, volume vV, temperature vT, fixed flag (reservoir), wall hA and T, and the
    state rows vol_st (NV, NVS) the pipe ends see."""

    vm: np.ndarray
    vU: np.ndarray
    vV: np.ndarray
    vT: np.ndarray
    vfixed: np.ndarray
    vhA: np.ndarray
    vtw: np.ndarray
    vol_st: np.ndarray


class Cylinders(NamedTuple):
    """Cylinder state cs (ncyl, NCS), parameters cpar (ncyl, NCPAR) and crank tables (volume,
    liner area, intake forward / reverse, exhaust forward / reverse effective area)."""

    cs: np.ndarray
    cpar: np.ndarray
    vtab: np.ndarray
    altab: np.ndarray
    aif: np.ndarray
    air_: np.ndarray
    aef: np.ndarray
    aer: np.ndarray


class Outputs(NamedTuple):
    """Accumulators and recorder: eacc (NEACC) over the call; ctr / ctr_done (ncyl, NCH, nrec)
    traces being filled / of the last completed cycle; done (ncyl, NCS) cylinder state at the
    end of its last completed cycle; etr (NECH, nrec) engine traces; chv_old, ech_old, rec_next,
    meta (NMETA) persist between calls."""

    eacc: np.ndarray
    ctr: np.ndarray
    ctr_done: np.ndarray
    done: np.ndarray
    etr: np.ndarray
    chv_old: np.ndarray
    ech_old: np.ndarray
    rec_next: np.ndarray
    meta: np.ndarray


# ---------------------------------------------------------------------------
# small helpers
# ---------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _tab(tab, step, x):
    """Linear interpolation in a 720-deg periodic table with spacing step (deg)."""
    n = tab.shape[0] - 1          # last entry repeats the first (720 == 0)
    s = (x % 720.0) / step
    j = int(s)
    if j >= n:
        j = n - 1
    f = s - j
    return tab[j] * (1.0 - f) + tab[j + 1] * f


@njit(cache=True, _nrt=False)
def _vol_state_row(m_a, m_f, m_b, U, Tg, par, R, cvt, et, V, row):
    """Fill a vol_st row [p, T, R, gamma, cp, ya, yf, h] from masses and energy.

    gasmix.mix_t_from_e and mix_e_cv written out in one pass (one table look-up per Newton
    iterate, none after): called for every volume at every step."""
    m = m_a + m_f + m_b
    ya = m_a / m
    yf = m_f / m
    yb = 1.0 - ya - yf
    e = U / m
    t0 = par[0]
    dtt = par[1]
    n = int(par[2])
    T = Tg
    if T < 100.0 or T > 5000.0 or T != T:
        T = 800.0
    ee = 0.0
    cv = 1.0
    for _ in range(30):
        x = (T - t0) / dtt
        if x < 0.0:
            x = 0.0
        j = int(x)
        if j > n - 2:
            j = n - 2
        s = x - j
        cv0 = ya * cvt[0, j] + yf * cvt[1, j] + yb * cvt[2, j]
        cv1 = ya * cvt[0, j + 1] + yf * cvt[1, j + 1] + yb * cvt[2, j + 1]
        e0 = ya * et[0, j] + yf * et[1, j] + yb * et[2, j]
        if T < t0:
            ee = e0 + cv0 * (T - t0)
            cv = cv0
        else:
            dT_ = s * dtt
            cv = cv0 + (cv1 - cv0) * s
            ee = e0 + cv0 * dT_ + 0.5 * (cv1 - cv0) * s * dT_
        dT = (e - ee) / cv
        T += dT
        if T < 20.0:
            T = 20.0
        if abs(dT) < 1e-9 * T:
            break
    # e and cv at the final T (the last iterate moved T by < 1e-9 relative; re-evaluate exactly)
    e_t, cv = mix_e_cv(T, ya, yf, par, cvt, et)
    r = mix_r(ya, yf, R)
    row[VS_P] = m * r * T / V
    row[VS_T] = T
    row[VS_R] = r
    row[VS_GAMMA] = (cv + r) / cv
    row[VS_CP] = cv + r
    row[VS_YA] = ya
    row[VS_YF] = yf
    row[VS_H] = e_t + r * T
    return T


@njit(cache=True, _nrt=False)
def _volume_states(phi, ncyl, cpar, vtab, tstep, vm, vU, vV, vT, vfixed, vol_st, par, R, cvt, et,
                   set_volume):
    """State rows of every non-reservoir volume; cylinder volumes from the crank table first
    (set_volume False: the final call, volumes are already at the end angle)."""
    for v in range(vm.shape[0]):
        if vfixed[v] == 1:
            continue
        if set_volume and v < ncyl:
            vV[v] = _tab(vtab, tstep, phi - cpar[v, C_OFF])
        vT[v] = _vol_state_row(vm[v, 0], vm[v, 1], vm[v, 2], vU[v], vT[v], par, R, cvt, et,
                               vV[v], vol_st[v])


@njit(cache=True, _nrt=False)
def _valve_areas(phi, cpar, tstep, aif, air_, aef, aer, end_aout, end_ain):
    """Effective valve areas at the cylinder ends of the runners at engine angle phi."""
    for k in range(cpar.shape[0]):
        th = phi - cpar[k, C_OFF]
        ie = int(cpar[k, C_INT_END])
        ee = int(cpar[k, C_EXH_END])
        end_aout[ie] = _tab(aif, tstep, th)     # intake forward: runner -> cylinder
        end_ain[ie] = _tab(air_, tstep, th)
        end_aout[ee] = _tab(aer, tstep, th)     # exhaust reverse: runner -> cylinder
        end_ain[ee] = _tab(aef, tstep, th)


@njit(cache=True, _nrt=False)
def _channels(cpar, cs, vol_st, vm, vT, W, mdi, mde, i_plen, i_coll, chv, ech):
    """Trace channel values of the current state."""
    for k in range(cs.shape[0]):
        chv[k, CH_P] = vol_st[k, VS_P]
        chv[k, CH_T] = vT[k]
        chv[k, CH_M] = vm[k, 0] + vm[k, 1] + vm[k, 2]
        chv[k, CH_MDI] = mdi[k]
        chv[k, CH_MDE] = mde[k]
        chv[k, CH_PIP] = W[2, int(cpar[k, C_PINT_CELL])]
        chv[k, CH_PEP] = W[2, int(cpar[k, C_PEXH_CELL])]
        ic = int(cpar[k, C_TC_CELL])
        chv[k, CH_TEXH] = W[10, ic]
        chv[k, CH_UEXH] = W[1, ic]
        chv[k, CH_REXH] = W[0, ic]
        chv[k, CH_CPEXH] = W[9, ic]
        chv[k, CH_XB] = cs[k, XB]
    ech[EC_PPLEN] = vol_st[i_plen, VS_P]
    ech[EC_PCOLL] = vol_st[i_coll, VS_P]
    ech[EC_TPLEN] = vT[i_plen]


@njit(cache=True, _nrt=False)
def _cycle_done(k, cs, ctr, ctr_done, done, rec_complete):
    """Gas-exchange TDC of cylinder k passed: hand the finished cycle over, reset the
    per-cycle accumulators."""
    for c in range(NCS):
        done[k, c] = cs[k, c]
    for c in range(NCH):
        for j in range(ctr.shape[2]):
            ctr_done[k, c, j] = ctr[k, c, j]
    done[k, PSI_PREV] = 1.0 if rec_complete else 0.0   # full trace recorded
    cs[k, PDT_PREV] = cs[k, PDT]
    cs[k, MTRAP_PREV] = cs[k, MA_IVC] + cs[k, MF_IVC] + cs[k, MB_IVC]
    for c in CYCLE_ACCUMULATORS:
        cs[k, c] = 0.0
    cs[k, MIN_P] = 1e12


@njit(cache=True, _nrt=False)
def _record(phi, cpar, cs, ctr, ctr_done, done, chv_old, chv_new, rec_next, meta, rec_step):
    """Write the per-cylinder trace samples crossed since the last call; detect cycle ends."""
    ncyl = cs.shape[0]
    nrec = ctr.shape[2]
    if meta[META_INIT] == 0.0:
        for k in range(ncyl):
            ps = (phi - cpar[k, C_OFF] - 360.0) % 720.0
            cs[k, PSI_PREV] = ps
            rec_next[k] = nrec  # the first, partial cycle is not recorded
            for c in range(NCH):
                chv_old[k, c] = chv_new[k, c]
        meta[META_INIT] = 1.0
        meta[META_PHI_PREV] = phi
        return
    for k in range(ncyl):
        psi_new = (phi - cpar[k, C_OFF] - 360.0) % 720.0
        psi_old = cs[k, PSI_PREV]
        span = psi_new - psi_old
        wrapped = span < -1e-9
        if wrapped:
            span += 720.0
        while rec_next[k] < nrec:
            d = rec_next[k] * rec_step - psi_old
            if d < -1e-9:
                d += 720.0
            if d > span + 1e-9:
                break
            f = d / span if span > 0 else 1.0
            for c in range(NCH):
                ctr[k, c, rec_next[k]] = chv_old[k, c] * (1.0 - f) + chv_new[k, c] * f
            rec_next[k] += 1
        if wrapped:
            _cycle_done(k, cs, ctr, ctr_done, done, rec_next[k] >= nrec)
            rec_next[k] = 0
            while rec_next[k] < nrec:
                target = rec_next[k] * rec_step
                if target > psi_new + 1e-9:
                    break
                f = 1.0 - (psi_new - target) / span if span > 0 else 1.0
                for c in range(NCH):
                    ctr[k, c, rec_next[k]] = chv_old[k, c] * (1.0 - f) + chv_new[k, c] * f
                rec_next[k] += 1
        cs[k, PSI_PREV] = psi_new
        for c in range(NCH):
            chv_old[k, c] = chv_new[k, c]
    meta[META_PHI_PREV] = phi


@njit(cache=True, _nrt=False)
def _record_engine(phi, phi0, ech_old, ech_new, etr, erec_next, rec_step, meta):
    """Engine-frame traces over [phi0, phi0 + 720): samples crossed since the previous call."""
    nrec = etr.shape[1]
    if erec_next == 0:
        for c in range(ech_new.shape[0]):
            etr[c, 0] = ech_new[c]
            ech_old[c] = ech_new[c]
        meta[META_PHI_ENG] = phi
        return 1
    phi_prev = meta[META_PHI_ENG]
    dphi = phi - phi_prev
    while erec_next < nrec:
        target = phi0 + erec_next * rec_step
        if target > phi + 1e-9:
            break
        f = (target - phi_prev) / dphi if dphi > 0 else 1.0
        for c in range(ech_new.shape[0]):
            etr[c, erec_next] = ech_old[c] * (1.0 - f) + ech_new[c] * f
        erec_next += 1
    for c in range(ech_new.shape[0]):
        ech_old[c] = ech_new[c]
    meta[META_PHI_ENG] = phi
    return erec_next


# ---------------------------------------------------------------------------
# per-step stages of engine_cycle
# ---------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _fuel_vapour_h(T, par, R, cvt, et):
    """Specific enthalpy of fuel vapour at T (J/kg, heats of formation included)."""
    ef, _ = mix_e_cv(T, 0.0, 1.0, par, cvt, et)
    return ef + R[1] * T


@njit(cache=True, inline="always")
def film_temperature_k(t_wall, p, t_boil, h_fg, r_fuel):
    """Temperature of the evaporating port-wall film (K): the wall's, capped at the fuel's
    saturation temperature at the port pressure p (Pa) by Clausius-Clapeyron from its normal
    boiling point t_boil (at 101325 Pa) with the latent heat h_fg (J/kg) and the vapour's gas
    constant r_fuel (J/(kg K)): 1/T_sat = 1/t_boil - r_fuel / h_fg * ln(p / 101325)."""
    t_sat = 1.0 / (1.0 / t_boil - r_fuel / h_fg * math.log(p / 101325.0))
    return t_wall if t_wall < t_sat else t_sat


@njit(cache=True, inline="always")
def port_fuel_enthalpy(cp_k, t_cell, p_cell, t_wall, par, R, cvt, et):
    """Port-injected fuel per kg (cp_k: its cylinder's cpar row): (h_in, h_gas, q_wall), J/kg.

    h_in: what the fuel brings into the engine; h_gas: the energy it adds to the injector cell's
    gas; q_wall: the heat the port wall gives it (h_gas = h_in + q_wall).
    PortFuelModel.CELL_TEMPERATURE: vapour at the cell's gas temperature, no heat booked (the
    sessions <= 9 cell: h_in = h_gas = h_v(t_cell)). PortFuelModel.FILM: liquid at t_fuel_k,
    h_in = h_v(t_fuel_k) - h_fg; the wall-film share f_w evaporates off the port wall and leaves
    as vapour at the film temperature (film_temperature_k), the wall supplying
    h_v(T_film) - h_in; the rest enters the gas as liquid, which evaporates and warms to the cell's
    temperature in its energy balance (latent and sensible heat from the gas)."""
    if int(cp_k[C_PF_MODEL]) == _PF_CELL_T:
        h = _fuel_vapour_h(t_cell, par, R, cvt, et)
        return h, h, 0.0
    h_fg = cp_k[C_HFG]
    h_in = cp_k[C_HFUEL] - h_fg
    fw = cp_k[C_PF_WALL]
    q_wall = 0.0
    if fw > 0.0:
        t_film = film_temperature_k(t_wall, p_cell, cp_k[C_TBOIL], h_fg, R[1]) if h_fg > 0.0 else t_wall
        q_wall = fw * (_fuel_vapour_h(t_film, par, R, cvt, et) - h_in)
    return h_in, h_in + q_wall, q_wall


@njit(cache=True, _nrt=False)
def _port_injection(phi, omega, dt, cpar, cs, areac, dxc, twc, W, src, par, R, cvt, et, eacc):
    """Port-injection fuel sources in the runner cell next to the valve (kg/m^3/s), energy by
    port_fuel_enthalpy; the port wall's heat to the film is booked as wall heat (E_QW, E_QFILM)."""
    for k in range(cpar.shape[0]):
        if int(cpar[k, C_INJ_MODE]) != _INJ_PORT:
            continue
        ic = int(cpar[k, C_PORT_CELL])
        src[ic, 0] = 0.0
        src[ic, 2] = 0.0
        src[ic, 4] = 0.0
        th = (phi - cpar[k, C_OFF]) % 720.0
        d = (th - cpar[k, C_INJ_START]) % 720.0
        if d < cpar[k, C_INJ_DUR]:
            rate = cpar[k, C_MFUEL] / (cpar[k, C_INJ_DUR] / omega)   # kg/s
            vcell = areac[ic] * dxc[ic]
            h_in, h_gas, q_wall = port_fuel_enthalpy(cpar[k], W[10, ic], W[2, ic], twc[ic], par, R, cvt, et)
            src[ic, 0] = rate / vcell
            src[ic, 4] = rate / vcell
            src[ic, 2] = rate * h_gas / vcell
            cs[k, FUEL_IN] += rate * dt
            eacc[E_FUEL] += rate * dt
            eacc[E_FUEL_E] += rate * h_in * dt
            eacc[E_QW] += rate * q_wall * dt
            eacc[E_QFILM] += rate * q_wall * dt


@njit(cache=True, _nrt=False)
def _volume_fluxes(dt, ncyl, cpar, cs, aLc, aRc, pipe_c0, pipe_n, end_vol, endF, vm, vU, vfixed,
                   eacc, mdi, mde):
    """Apply the pipe-end fluxes to the volumes (positive into the volume); book the
    reservoir flows and each cylinder's valve flows."""
    for k in range(ncyl):
        mdi[k] = 0.0
        mde[k] = 0.0
    for e in range(end_vol.shape[0]):
        v = end_vol[e]
        if v < 0:
            continue
        pk = e // 2
        if e % 2 == 0:
            area = aLc[pipe_c0[pk]]
            dirn = -1.0
        else:
            area = aRc[pipe_c0[pk] + pipe_n[pk] - 1]
            dirn = 1.0
        fm = dirn * endF[e, 0] * area
        fa = dirn * endF[e, 3] * area
        ff = dirn * endF[e, 4] * area
        fe = dirn * endF[e, 2] * area
        fb = fm - fa - ff
        if vfixed[v] == 1:
            # reservoir: book-keeping of what enters / leaves the engine
            if v == vfixed.shape[0] - 2:  # source reservoir
                eacc[E_SRC_M] -= fm * dt
                eacc[E_SRC_MA] -= fa * dt
                eacc[E_SRC_MB] -= fb * dt
                eacc[E_SRC_E] -= fe * dt
            else:
                eacc[E_SNK_M] += fm * dt
                eacc[E_SNK_MA] += fa * dt
                eacc[E_SNK_MF] += ff * dt
                eacc[E_SNK_MB] += fb * dt
                eacc[E_SNK_E] += fe * dt
            continue
        vm[v, 0] += fa * dt
        vm[v, 1] += ff * dt
        vm[v, 2] += fb * dt
        vU[v] += fe * dt
        if v < ncyl:
            if e == int(cpar[v, C_INT_END]):
                mdi[v] = fm
                if fm > 0.0:
                    cs[v, INT_IN] += fm * dt
                    cs[v, INT_IN_B] += fb * dt
                else:
                    cs[v, INT_OUT] -= fm * dt
                    cs[v, INT_OUT_B] -= fb * dt
            else:
                mde[v] = fm
                if fm > 0.0:
                    cs[v, EXH_IN] += fm * dt
                    cs[v, EXH_IN_B] += fb * dt
                else:
                    cs[v, EXH_OUT] -= fm * dt


@njit(cache=True, inline="always")
def _wall_heat_rate(cp_k, cs_k, closed, p, T, v, a_liner):
    """Gas-to-wall heat flow (W) of one cylinder by its C_HT_MODEL. cp_k / cs_k: its cpar / cs
    rows; closed: valves shut; v: volume (m^3); a_liner: exposed liner area (m^2). The motored
    reference of Woschni's combustion term is the trapped state at IVC (cs P_IVC ... G_IVC)."""
    model = int(cp_k[C_HT_MODEL])
    if model == _HT_WOSCHNI:
        sp = cp_k[C_SP]
        if closed:
            c2 = WOSCHNI_C2_COMBUSTION if cs_k[XB] > 0.0 else 0.0
            wv = woschni_velocity(WOSCHNI_C1_CLOSED, c2, sp, cp_k[C_VD], cs_k[T_IVC], cs_k[P_IVC],
                                  cs_k[V_IVC], cs_k[G_IVC], p, v)
        else:
            wv = WOSCHNI_C1_GAS_EXCHANGE * sp
        h = woschni_h(cp_k[C_BORE], p, T, wv) * cp_k[C_HTM]
    elif model == _HT_HOHENBERG:
        h = hohenberg_h(v, p, T, cp_k[C_SP]) * cp_k[C_HTM]
    else:
        return math.nan      # unknown model: NaN stops the cycle at the divergence guard
    return cylinder_wall_heat(h, T, a_liner, cp_k[C_TLINER], cp_k[C_AHEAD], cp_k[C_THEAD],
                              cp_k[C_APIST], cp_k[C_TPIST])


@njit(cache=True, inline="always")
def _blowby_fraction(cp_k, cs_k, p, m, dt, T, r, g):
    """Fraction of the cylinder's gas lost to the crankcase in this step (closed part only)
    by its C_BB_MODEL, at most 1 % (T, r, g: gas temperature, gas constant, gamma)."""
    model = int(cp_k[C_BB_MODEL])
    if model == _BB_ORIFICE:
        frac = blowby_orifice_mdot(p, T, r, g, cp_k[C_PCRANK], cp_k[C_BB_AREA]) * dt / m
        return frac if frac < 0.01 else 0.01
    if model == _BB_PRESSURE:
        # C_BB of the previous cycle's trapped mass per cycle, distributed in proportion to
        # (p - p_crank) dt over the previous cycle's integral of p dt
        if cp_k[C_BB] > 0.0 and cs_k[PDT_PREV] > 0.0:
            frac = cp_k[C_BB] * cs_k[MTRAP_PREV] * (p - cp_k[C_PCRANK]) * dt / (cs_k[PDT_PREV] * m)
            if frac > 0.0:
                if frac > 0.01:
                    frac = 0.01
                return frac
        return 0.0
    return math.nan


@njit(cache=True, inline="always")
def _crevice_exchange(k, cp_k, cs_k, vm, vU, vol_st, eacc):
    """Gas between cylinder k and its crevice, so that the crevice holds p V_crev / (R T_piston).
    Gas enters with the cylinder's enthalpy and is cooled to the piston temperature at the
    cylinder gas's cp (the heat counts as wall heat); it returns with the crevice's mean
    enthalpy and composition, so mass, species and energy are conserved."""
    tw = cp_k[C_TPIST]
    r = vol_st[k, VS_R]
    mc = cs_k[CREV_MA] + cs_k[CREV_MF] + cs_k[CREV_MB]
    dm = crevice_mass_kg(vol_st[k, VS_P], cp_k[C_V_CREV], tw, r) - mc
    m = vm[k, 0] + vm[k, 1] + vm[k, 2]
    if dm > 0.0:
        dm = min(dm, 0.01 * m)
        ya = vol_st[k, VS_YA]
        yf = vol_st[k, VS_YF]
        yb = 1.0 - ya - yf
        h = vol_st[k, VS_H]
        q = dm * vol_st[k, VS_CP] * (vol_st[k, VS_T] - tw)
        vU[k] -= dm * h
        cs_k[QWALL] += q
        eacc[E_QW] -= q
        vm[k, 0] -= dm * ya
        vm[k, 1] -= dm * yf
        vm[k, 2] -= dm * yb
        cs_k[CREV_MA] += dm * ya
        cs_k[CREV_MF] += dm * yf
        cs_k[CREV_MB] += dm * yb
        cs_k[CREV_H] += dm * h - q
    elif dm < 0.0 and mc > 0.0:
        f = min(-dm, mc) / mc
        vU[k] += f * cs_k[CREV_H]
        vm[k, 0] += f * cs_k[CREV_MA]
        vm[k, 1] += f * cs_k[CREV_MF]
        vm[k, 2] += f * cs_k[CREV_MB]
        cs_k[CREV_MA] -= f * cs_k[CREV_MA]
        cs_k[CREV_MF] -= f * cs_k[CREV_MF]
        cs_k[CREV_MB] -= f * cs_k[CREV_MB]
        cs_k[CREV_H] -= f * cs_k[CREV_H]


@njit(cache=True, _nrt=False)
def _flame_speed_ratio(x_b, f_ref):
    """Laminar flame speed at burned-gas mass fraction x_b over that at the reference dilution
    (f_ref = 1 - 2.06 x_ref^0.77): the Metghalchi-Keck dilution factor (Rhodes and Keck 1985,
    Heywood 1988 ch. 9), measured to x_b ~ 0.3 and here extrapolated to its zero at x_b = 0.391,
    beyond which the flame does not propagate (ratio <= 0: misfire)."""
    return (1.0 - 2.06 * max(x_b, 0.0) ** 0.77) / f_ref


@njit(cache=True, _nrt=False)
def _burn(k, th_new, cpar, cs, vm, vU, eacc):
    """Wiebe conversion of air + fuel to burned gas in theta after firing TDC (at constant U:
    the heats of formation release the heating value); DI fuel enters as it burns. With a
    dilution model the duration is stretched by the cycle's flame-speed ratio (no burn at <= 0)."""
    dth = cpar[k, C_DTH]
    th0 = cpar[k, C_TH0]
    if cpar[k, C_DIL_MODEL] != 0.0:
        if cs[k, SL_RATIO] <= 0.0:
            return
        dth = dth / cs[k, SL_RATIO]
        if cpar[k, C_DIL_MODEL] == 2.0:
            # CA50 held: the start moves by the change of the 0-50 % angle
            z50 = (math.log(2.0) / cpar[k, C_WA]) ** (1.0 / (cpar[k, C_WM] + 1.0))
            th0 = th0 + z50 * (cpar[k, C_DTH] - dth)
    z = (((th_new + 360.0) % 720.0) - 360.0 - th0) / dth
    xb = 0.0
    if z > 0.0:
        xb = 1.0 - math.exp(-cpar[k, C_WA] * z ** (cpar[k, C_WM] + 1.0))
    if xb > cs[k, XB]:
        if cs[k, XB] == 0.0:
            cs[k, MA_C0] = vm[k, 0]
            cs[k, MF_C0] = vm[k, 1]
        dx = xb - cs[k, XB]
        eta = cpar[k, C_ETA]
        if int(cpar[k, C_INJ_MODE]) == _INJ_DIRECT:
            # direct injection: fuel enters as it burns (vapour enthalpy hfuel)
            dmf_inj = cpar[k, C_MFUEL] * dx
            vm[k, 1] += dmf_inj
            vU[k] += dmf_inj * cpar[k, C_HFUEL]
            cs[k, FUEL_IN] += dmf_inj
            eacc[E_FUEL] += dmf_inj
            eacc[E_FUEL_E] += dmf_inj * cpar[k, C_HFUEL]
            # burn with the air/fuel ratio of the burned-gas tables, so that the
            # products have exactly the tabulated composition (LHV released exactly)
            afr_b = cpar[k, C_AFR_TAB]
            dmf = eta * dmf_inj
            dma = min(vm[k, 0], afr_b * dmf)
        else:
            dmf = eta * dx * cs[k, MF_C0]
            dma = eta * dx * cs[k, MA_C0]
            dmf = min(dmf, vm[k, 1])
            dma = min(dma, vm[k, 0])
        vm[k, 0] -= dma
        vm[k, 1] -= dmf
        vm[k, 2] += dma + dmf
        cs[k, QCOMB_FUEL] += dmf
        cs[k, XB] = xb


@njit(cache=True, _nrt=False)
def _cylinders_step(phi, phi_new, dt, tstep, cpar, cs, vtab, altab, vm, vU, vV, vT, vol_st, eacc):
    """Cylinders over one step: second-order p dV work, IVC / EVO events, wall heat, Wiebe
    combustion and blowby."""
    for k in range(cs.shape[0]):
        cp_k = cpar[k]
        cs_k = cs[k]
        th_old = phi - cp_k[C_OFF]
        th_new = phi_new - cp_k[C_OFF]
        v_old = vV[k]
        v_new = _tab(vtab, tstep, th_new)
        m = vm[k, 0] + vm[k, 1] + vm[k, 2]
        p = vol_st[k, VS_P]
        T = vT[k]
        g = vol_st[k, VS_GAMMA]
        psi = (th_old - 360.0) % 720.0
        if p < cs_k[MIN_P]:
            cs_k[MIN_P] = p
        # second-order work: isentropic estimate of the end-of-step pressure
        p_end = p * (v_old / v_new) ** g
        dw = 0.5 * (p + p_end) * (v_new - v_old)
        vU[k] -= dw
        cs_k[WORK] += dw
        eacc[E_WORK] += dw
        if psi >= 180.0 and psi < 540.0:
            cs_k[WORK_GROSS] += dw   # compression + expansion strokes (gross work)
        closed = psi >= cp_k[C_PSI_IVC] and psi < cp_k[C_PSI_EVO]
        # IVC: trapped state (and the Woschni reference)
        if closed and cs_k[IVC_DONE] == 0.0:
            cs_k[IVC_DONE] = 1.0
            cs_k[P_IVC] = p
            cs_k[V_IVC] = v_old
            cs_k[T_IVC] = T
            cs_k[G_IVC] = g
            cs_k[MA_IVC] = vm[k, 0]
            cs_k[MF_IVC] = vm[k, 1]
            cs_k[MB_IVC] = vm[k, 2]
            if cp_k[C_DIL_MODEL] != 0.0:
                cs_k[SL_RATIO] = _flame_speed_ratio(vm[k, 2] / m, cp_k[C_SL_REF])
        if (not closed) and cs_k[IVC_DONE] == 1.0:
            cs_k[IVC_DONE] = 2.0
            cs_k[M_EVO] = m
        qw = _wall_heat_rate(cp_k, cs_k, closed, p, T, v_old, _tab(altab, tstep, th_old))
        vU[k] -= qw * dt
        cs_k[QWALL] += qw * dt
        eacc[E_QW] -= qw * dt
        if cp_k[C_V_CREV] > 0.0:
            _crevice_exchange(k, cp_k, cs_k, vm, vU, vol_st, eacc)
        if closed:
            _burn(k, th_new, cpar, cs, vm, vU, eacc)
            # blowby during the closed part (state before this step's blowby)
            cs_k[PDT] += p * dt
            frac = _blowby_fraction(cp_k, cs_k, p, m, dt, T, vol_st[k, VS_R], g)
            if frac != 0.0:
                dm = frac * m
                vU[k] -= frac * m * vol_st[k, VS_H]
                eacc[E_BB_E] += frac * m * vol_st[k, VS_H]
                vm[k, 0] -= frac * vm[k, 0]
                vm[k, 1] -= frac * vm[k, 1]
                vm[k, 2] -= frac * vm[k, 2]
                cs_k[BB_M] += dm
                eacc[E_BB] += dm
        vV[k] = v_new


@njit(cache=True, _nrt=False)
def _diverged(vT, vU, q):
    """True if a volume or cell left the physical range (non-positive T / density, NaN)."""
    bad = False
    for v in range(vT.shape[0]):
        if not (vT[v] > 0.0) or not (vU[v] == vU[v]):
            bad = True
    for i in range(q.shape[0]):
        if not (q[i, 0] > 0.0) or not (q[i, 2] == q[i, 2]):
            bad = True
    return bad


# ---------------------------------------------------------------------------
# one engine cycle
# ---------------------------------------------------------------------------
@njit(cache=True)
def engine_cycle(run, pg, ps, gas, vol, cyl, out):
    """Advance the network from engine angle run.phi0_deg (cylinder-1 frame) by 720 deg.

    run: RunSettings; pg: PipeGeometry; ps: PipeState; gas: GasArrays; vol: Volumes;
    cyl: Cylinders; out: Outputs (all updated in place). done[k, IVC_DONE] == 2 marks a valid
    cycle of cylinder k. Returns the number of steps, negative if the state diverged (the
    angle is then in meta[META_PHI_FAIL])."""
    # borrowed (not reference-counted) views of everything the loop touches (physics.borrow)
    dxc, areac, aLc, aRc = borrow(pg.dxc), borrow(pg.areac), borrow(pg.aLc), borrow(pg.aRc)
    dhc, twc, fmc, htc = borrow(pg.dhc), borrow(pg.twc), borrow(pg.fmc), borrow(pg.htc)
    pipe_c0, pipe_n, end_vol = borrow(pg.pipe_c0), borrow(pg.pipe_n), borrow(pg.end_vol)
    q, Tc, W, scr = borrow(ps.q), borrow(ps.Tc), borrow(ps.W), borrow(ps.scr)
    endF, src, end_aout, end_ain = borrow(ps.endF), borrow(ps.src), borrow(ps.end_aout), borrow(ps.end_ain)
    end_pf = borrow(ps.end_pf)
    par, R, cvt, et = borrow(gas.par), borrow(gas.R), borrow(gas.cvt), borrow(gas.et)
    vm, vU, vV, vT = borrow(vol.vm), borrow(vol.vU), borrow(vol.vV), borrow(vol.vT)
    vfixed, vhA, vtw, vol_st = borrow(vol.vfixed), borrow(vol.vhA), borrow(vol.vtw), borrow(vol.vol_st)
    cs, cpar, vtab, altab = borrow(cyl.cs), borrow(cyl.cpar), borrow(cyl.vtab), borrow(cyl.altab)
    aif, air_, aef, aer = borrow(cyl.aif), borrow(cyl.air_), borrow(cyl.aef), borrow(cyl.aer)
    eacc, ctr, ctr_done, done = borrow(out.eacc), borrow(out.ctr), borrow(out.ctr_done), borrow(out.done)
    etr, chv_old = borrow(out.etr), borrow(out.chv_old)
    rec_next, meta = borrow(out.rec_next), borrow(out.meta)
    phi0 = run.phi0_deg
    tstep = run.tab_step_deg
    rec_step = run.rec_step_deg
    i_plen = run.i_plen
    i_coll = run.i_coll
    ncyl = cs.shape[0]
    # all scratch in one owned buffer, used through borrowed views
    work = np.zeros(ncyl * NCH + 2 * NECH + 2 * ncyl)
    wb = borrow(work)
    chv_new = wb[0:ncyl * NCH].reshape((ncyl, NCH))
    o = ncyl * NCH
    ech_new = wb[o:o + NECH]
    ech_old_e = wb[o + NECH:o + 2 * NECH]
    o += 2 * NECH
    mdi = wb[o:o + ncyl]
    mde = wb[o + ncyl:o + 2 * ncyl]
    omega = run.rpm * 6.0               # deg/s
    phi = phi0
    phi_end = phi0 + 720.0
    nsteps = 0
    erec_next = 0
    while phi < phi_end - 1e-9:
        _volume_states(phi, ncyl, cpar, vtab, tstep, vm, vU, vV, vT, vfixed, vol_st, par, R, cvt, et,
                       True)
        _valve_areas(phi, cpar, tstep, aif, air_, aef, aer, end_aout, end_ain)
        compute_primitives(q, Tc, W, par, R, cvt, et)
        _channels(cpar, cs, vol_st, vm, vT, W, mdi, mde, i_plen, i_coll, chv_new, ech_new)
        _record(phi, cpar, cs, ctr, ctr_done, done, chv_old, chv_new, rec_next, meta, rec_step)
        erec_next = _record_engine(phi, phi0, ech_old_e, ech_new, etr, erec_next, rec_step, meta)
        # ---- time step
        dt = stable_dt_pipes(W, dxc, pipe_c0, pipe_n, run.cfl)
        dt_max = run.dphi_max_deg / omega
        if dt > dt_max:
            dt = dt_max
        rem = (phi_end - phi) / omega
        if dt > rem:
            dt = rem
        _port_injection(phi, omega, dt, cpar, cs, areac, dxc, twc, W, src, par, R, cvt, et, eacc)
        eacc[E_QW] += pipes_step(q, W, dt, dxc, areac, aLc, aRc, dhc, twc, fmc, htc, pipe_c0, pipe_n, end_vol,
                   end_aout, end_ain, vol_st, par, R, cvt, et, endF, src, scr, end_pf)
        _volume_fluxes(dt, ncyl, cpar, cs, aLc, aRc, pipe_c0, pipe_n, end_vol, endF, vm, vU, vfixed,
                       eacc, mdi, mde)
        # ---- plenum / collector wall heat
        for v in range(ncyl, vm.shape[0]):
            if vfixed[v] == 0 and vhA[v] > 0.0:
                dq = vhA[v] * (vtw[v] - vT[v]) * dt
                vU[v] += dq
                eacc[E_QW] += dq
        phi_new = phi + omega * dt
        _cylinders_step(phi, phi_new, dt, tstep, cpar, cs, vtab, altab, vm, vU, vV, vT, vol_st, eacc)
        eacc[E_PPLEN] += vol_st[i_plen, VS_P] * dt
        eacc[E_PCOLL] += vol_st[i_coll, VS_P] * dt
        eacc[E_TPLEN] += vT[i_plen] * dt
        eacc[E_TIME] += dt
        eacc[E_STEPS] += 1.0
        phi = phi_new
        nsteps += 1
        # divergence guard: stop with the angle reported instead of propagating NaN
        if _diverged(vT, vU, q):
            meta[META_PHI_FAIL] = phi
            return -nsteps
    # final state and record samples up to the end of the call
    _volume_states(phi, ncyl, cpar, vtab, tstep, vm, vU, vV, vT, vfixed, vol_st, par, R, cvt, et, False)
    compute_primitives(q, Tc, W, par, R, cvt, et)
    _channels(cpar, cs, vol_st, vm, vT, W, mdi, mde, i_plen, i_coll, chv_new, ech_new)
    _record(phi, cpar, cs, ctr, ctr_done, done, chv_old, chv_new, rec_next, meta, rec_step)
    erec_next = _record_engine(phi, phi0, ech_old_e, ech_new, etr, erec_next, rec_step, meta)
    return nsteps
