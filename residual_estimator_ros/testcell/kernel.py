"""The test cell's hot loop: all pipes, 0-D volumes and cylinders advanced together.

One numba call runs one engine cycle (720 crank degrees of cylinder 1, from its
gas-exchange TDC). Each cylinder completes exactly one of its own cycles
(gas-exchange TDC to gas-exchange TDC, i.e. theta -360..360 deg) inside the call;
its traces (on a uniform crank grid) and per-cycle results are written to output
buffers when it completes. All state lives in flat float64 arrays owned by
engine.MultiCylinderEngine, so successive calls continue seamlessly.

Cylinder model (same physics as the core, but with 1-D pipes at the valves):
mass of air / fuel / burned, absolute internal energy (heats of formation
included, so Wiebe conversion of air+fuel to burned gas releases the heating
value), work with a second-order p dV, Woschni heat transfer with the motored
reference at IVC, blowby, valve flows from the pipe-end boundary solver.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics.heat_transfer import woschni_h, woschni_velocity
from .gasmix import mix_e_cv, mix_r, mix_t_from_e
from .pipe1d import compute_primitives, pipes_step, stable_dt

# ---- cylinder state columns (cs) -------------------------------------------------
MA, MF, MB, UU, TT, PP = 0, 1, 2, 3, 4, 5
P_IVC, V_IVC, T_IVC, G_IVC, MA_IVC, MF_IVC, MB_IVC = 6, 7, 8, 9, 10, 11, 12
WORK, XB, MA_C0, MF_C0, FUEL_IN, BB_M, PDT, PDT_PREV, MTRAP_PREV = 13, 14, 15, 16, 17, 18, 19, 20, 21
INT_IN, INT_OUT, EXH_OUT, EXH_IN, QWALL = 22, 23, 24, 25, 26
INT_IN_B, EXH_IN_B, INT_OUT_B, IVC_DONE, PSI_PREV, VOLD = 27, 28, 29, 30, 31, 32
WORK_GROSS, M_EVO, QCOMB_FUEL, MIN_P = 33, 34, 35, 36
NCS = 40

# ---- cylinder parameter columns (cpar) ------------------------------------------
C_OFF, C_TH0, C_DTH, C_WM, C_WA, C_ETA, C_MFUEL, C_INJ_MODE, C_INJ_START, C_INJ_DUR = range(10)
C_BB, C_BORE, C_SP, C_VD, C_TLINER, C_THEAD, C_TPIST, C_HTM, C_AHEAD, C_APIST = range(10, 20)
C_PSI_IVC, C_PSI_EVO, C_HFUEL, C_INT_END, C_EXH_END, C_PORT_CELL, C_PINT_CELL, C_PEXH_CELL = range(20, 28)
C_TC_CELL, C_PCRANK, C_AFR_TAB = 28, 29, 30
NCPAR = 32

# ---- engine accumulators (eacc) ---------------------------------------------------
E_SRC_M, E_SRC_MA, E_SRC_MB, E_SNK_M, E_SNK_MA, E_SNK_MF, E_SNK_MB = range(7)
E_FUEL, E_BB, E_PPLEN, E_PCOLL, E_TIME, E_STEPS, E_TPLEN, E_SNK_E, E_SRC_E = range(7, 16)
NEACC = 20

# ---- per-cylinder trace channels ---------------------------------------------------
CH_P, CH_T, CH_M, CH_MDI, CH_MDE, CH_PIP, CH_PEP, CH_TEXH, CH_UEXH, CH_XB, CH_REXH, CH_CPEXH = range(12)
NCH = 12
# ---- engine trace channels
EC_PPLEN, EC_PCOLL, EC_TPLEN = range(3)
NECH = 3


@njit(cache=True)
def _tab(tab, step, x):
    """Linear interpolation in a 720-deg periodic table with spacing step (deg)."""
    n = tab.shape[0] - 1          # last entry repeats the first (720 == 0)
    s = (x % 720.0) / step
    j = int(s)
    if j >= n:
        j = n - 1
    f = s - j
    return tab[j] * (1.0 - f) + tab[j + 1] * f


@njit(cache=True)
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
    row[0] = m * r * T / V
    row[1] = T
    row[2] = r
    row[3] = (cv + r) / cv
    row[4] = cv + r
    row[5] = ya
    row[6] = yf
    row[7] = e_t + r * T
    return T


@njit(cache=True)
def _channels(cpar, cs, vol_st, vm, vT, W, areac, mdi, mde, i_plen, i_coll, chv, ech):
    """Trace channel values of the current state."""
    for k in range(cs.shape[0]):
        chv[k, CH_P] = vol_st[k, 0]
        chv[k, CH_T] = vT[k]
        chv[k, CH_M] = vm[k, 0] + vm[k, 1] + vm[k, 2]
        chv[k, CH_MDI] = mdi[k]
        chv[k, CH_MDE] = mde[k]
        chv[k, CH_PIP] = W[int(cpar[k, C_PINT_CELL]), 2]
        chv[k, CH_PEP] = W[int(cpar[k, C_PEXH_CELL]), 2]
        ic = int(cpar[k, C_TC_CELL])
        chv[k, CH_TEXH] = W[ic, 10]
        chv[k, CH_UEXH] = W[ic, 1]
        chv[k, CH_REXH] = W[ic, 0]
        chv[k, CH_CPEXH] = W[ic, 9]
        chv[k, CH_XB] = cs[k, XB]
    ech[EC_PPLEN] = vol_st[i_plen, 0]
    ech[EC_PCOLL] = vol_st[i_coll, 0]
    ech[EC_TPLEN] = vT[i_plen]


@njit(cache=True)
def _record(phi, phi0, cpar, cs, vol_st, ctr, ctr_done, done, etr, chv_old, chv_new,
            ech_old, ech_new, rec_next, meta, rec_step):
    """Write the per-cylinder trace samples crossed since the last call; detect cycle ends."""
    ncyl = cs.shape[0]
    nrec = ctr.shape[2]
    if meta[0] == 0.0:
        for k in range(ncyl):
            ps = (phi - cpar[k, C_OFF] - 360.0) % 720.0
            cs[k, PSI_PREV] = ps
            rec_next[k] = nrec  # the first, partial cycle is not recorded
            for c in range(NCH):
                chv_old[k, c] = chv_new[k, c]
        meta[0] = 1.0
        meta[1] = phi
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
            # gas-exchange TDC passed: hand the finished cycle over, reset the accumulators
            for c in range(NCS):
                done[k, c] = cs[k, c]
            for c in range(NCH):
                for j in range(nrec):
                    ctr_done[k, c, j] = ctr[k, c, j]
            done[k, PSI_PREV] = 1.0 if rec_next[k] >= nrec else 0.0   # full trace recorded
            cs[k, PDT_PREV] = cs[k, PDT]
            cs[k, MTRAP_PREV] = cs[k, MA_IVC] + cs[k, MF_IVC] + cs[k, MB_IVC]
            for c in (WORK, WORK_GROSS, FUEL_IN, BB_M, PDT, INT_IN, INT_OUT, EXH_OUT, EXH_IN,
                      QWALL, INT_IN_B, EXH_IN_B, INT_OUT_B, IVC_DONE, XB, M_EVO, QCOMB_FUEL):
                cs[k, c] = 0.0
            cs[k, MIN_P] = 1e12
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
    meta[1] = phi


@njit(cache=True)
def _record_engine(phi, phi0, ech_old, ech_new, etr, erec_next, rec_step, meta):
    """Engine-frame traces over [phi0, phi0 + 720): samples crossed since the previous call."""
    nrec = etr.shape[1]
    if erec_next == 0:
        for c in range(ech_new.shape[0]):
            etr[c, 0] = ech_new[c]
            ech_old[c] = ech_new[c]
        meta[2] = phi
        return 1
    phi_prev = meta[2]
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
    meta[2] = phi
    return erec_next


@njit(cache=True)
def engine_cycle(phi0, rpm, cfl, dphi_max, rec_step,
                 # pipes
                 q, Tc, W, WL, WR, endF, src,
                 dxc, areac, aLc, aRc, dhc, twc, fmc, htc, pipe_c0, pipe_n, end_vol,
                 end_aout, end_ain,
                 # gas
                 par, R, cvt, et,
                 # volumes: masses (NV,3), energy (NV), volume (NV), T (NV), fixed flag, wall hA, wall T
                 vm, vU, vV, vT, vfixed, vhA, vtw, vol_st,
                 # cylinders
                 cs, cpar, tstep, vtab, altab, aif, air_, aef, aer,
                 # engine
                 i_plen, i_coll, eacc,
                 # outputs and recorder state kept between calls
                 ctr, ctr_done, done, etr, chv_old, ech_old, rec_next, meta):
    """Advance the network from engine angle phi0 (deg, cylinder-1 frame) by 720 deg.

    ctr (ncyl, NCH, nrec): per-cylinder traces being filled on psi = theta + 360 in [0, 720);
    ctr_done: the last completed cycle's traces; done (ncyl, NCS): cylinder state at the end
    of each cylinder's last completed cycle (done[k, IVC_DONE] == 2 marks a valid cycle);
    etr (NECH, nrec): engine traces on phi - phi0; chv_old, ech_old, rec_next, meta
    ([initialised, phi_prev]) persist between calls. Returns the number of steps.
    """
    ncyl = cs.shape[0]
    nv = vm.shape[0]
    nrec = ctr.shape[2]
    omega = rpm * 6.0               # deg/s
    phi = phi0
    phi_end = phi0 + 720.0
    nsteps = 0
    chv_new = np.zeros((ncyl, NCH))
    ech_new = np.zeros(NECH)
    ech_old_e = np.zeros(NECH)
    erec_next = 0
    mdi = np.zeros(ncyl)
    mde = np.zeros(ncyl)
    while phi < phi_end - 1e-9:
        # ---- volume states
        for v in range(nv):
            if vfixed[v] == 1:
                continue
            if v < ncyl:
                th = phi - cpar[v, C_OFF]
                vV[v] = _tab(vtab, tstep, th)
            vT[v] = _vol_state_row(vm[v, 0], vm[v, 1], vm[v, 2], vU[v], vT[v], par, R, cvt, et,
                                   vV[v], vol_st[v])
        # ---- valve areas
        for k in range(ncyl):
            th = phi - cpar[k, C_OFF]
            ie = int(cpar[k, C_INT_END])
            ee = int(cpar[k, C_EXH_END])
            end_aout[ie] = _tab(aif, tstep, th)     # intake forward: runner -> cylinder
            end_ain[ie] = _tab(air_, tstep, th)
            end_aout[ee] = _tab(aer, tstep, th)     # exhaust reverse: runner -> cylinder
            end_ain[ee] = _tab(aef, tstep, th)
        compute_primitives(q, Tc, W, par, R, cvt, et)
        _channels(cpar, cs, vol_st, vm, vT, W, areac, mdi, mde, i_plen, i_coll, chv_new, ech_new)
        _record(phi, phi0, cpar, cs, vol_st, ctr, ctr_done, done, etr, chv_old, chv_new,
                ech_old, ech_new, rec_next, meta, rec_step)
        if nsteps == 0:
            erec_next = 0
        erec_next = _record_engine(phi, phi0, ech_old_e, ech_new, etr, erec_next, rec_step, meta)
        # ---- time step
        dt = stable_dt(W, dxc, cfl)
        dt_max = dphi_max / omega
        if dt > dt_max:
            dt = dt_max
        rem = (phi_end - phi) / omega
        if dt > rem:
            dt = rem
        # ---- fuel: port injection sources in the runner cell next to the valve
        for k in range(ncyl):
            mode = int(cpar[k, C_INJ_MODE])
            if mode != 1:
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
                # vapour at the cell temperature (evaporation cooling neglected: engineering choice)
                ef, cvf = mix_e_cv(W[ic, 10], 0.0, 1.0, par, cvt, et)
                hf = ef + R[1] * W[ic, 10]
                src[ic, 0] = rate / vcell
                src[ic, 4] = rate / vcell
                src[ic, 2] = rate * hf / vcell
                cs[k, FUEL_IN] += rate * dt
                eacc[E_FUEL] += rate * dt
        # ---- pipes
        pipes_step(q, W, dt, dxc, areac, aLc, aRc, dhc, twc, fmc, htc, pipe_c0, pipe_n, end_vol,
                   end_aout, end_ain, vol_st, par, R, cvt, et, endF, src, WL, WR)
        # ---- volume fluxes (positive into the volume)
        for k in range(ncyl):
            mdi[k] = 0.0
            mde[k] = 0.0
        npe = end_vol.shape[0]
        for e in range(npe):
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
        # ---- plenum / collector wall heat
        for v in range(ncyl, nv):
            if vfixed[v] == 0 and vhA[v] > 0.0:
                vU[v] += vhA[v] * (vtw[v] - vT[v]) * dt
        # ---- cylinders: work, heat, combustion, blowby
        phi_new = phi + omega * dt
        sp = 0.0
        for k in range(ncyl):
            th_old = phi - cpar[k, C_OFF]
            th_new = phi_new - cpar[k, C_OFF]
            v_old = vV[k]
            v_new = _tab(vtab, tstep, th_new)
            m = vm[k, 0] + vm[k, 1] + vm[k, 2]
            p = vol_st[k, 0]
            T = vT[k]
            g = vol_st[k, 3]
            psi = (th_old - 360.0) % 720.0
            psi_n = (th_new - 360.0) % 720.0
            if p < cs[k, MIN_P]:
                cs[k, MIN_P] = p
            # second-order work: isentropic estimate of the end-of-step pressure
            p_end = p * (v_old / v_new) ** g
            dw = 0.5 * (p + p_end) * (v_new - v_old)
            vU[k] -= dw
            cs[k, WORK] += dw
            if psi >= 180.0 and psi < 540.0:
                cs[k, WORK_GROSS] += dw   # compression + expansion strokes (gross work)
            closed = psi >= cpar[k, C_PSI_IVC] and psi < cpar[k, C_PSI_EVO]
            # IVC: trapped state and Woschni reference
            if closed and cs[k, IVC_DONE] == 0.0:
                cs[k, IVC_DONE] = 1.0
                cs[k, P_IVC] = p
                cs[k, V_IVC] = v_old
                cs[k, T_IVC] = T
                cs[k, G_IVC] = g
                cs[k, MA_IVC] = vm[k, 0]
                cs[k, MF_IVC] = vm[k, 1]
                cs[k, MB_IVC] = vm[k, 2]
            if (not closed) and cs[k, IVC_DONE] == 1.0:
                cs[k, IVC_DONE] = 2.0
                cs[k, M_EVO] = m
            # Woschni
            sp = cpar[k, C_SP]
            if closed:
                c1 = 2.28
                c2 = 3.24e-3 if cs[k, XB] > 0.0 else 0.0
                wv = woschni_velocity(c1, c2, sp, cpar[k, C_VD], cs[k, T_IVC], cs[k, P_IVC],
                                      cs[k, V_IVC], cs[k, G_IVC], p, v_old)
            else:
                wv = 6.18 * sp
            h = woschni_h(cpar[k, C_BORE], p, T, wv) * cpar[k, C_HTM]
            al = _tab(altab, tstep, th_old)
            qw = h * (al * (T - cpar[k, C_TLINER]) + cpar[k, C_AHEAD] * (T - cpar[k, C_THEAD])
                      + cpar[k, C_APIST] * (T - cpar[k, C_TPIST]))
            vU[k] -= qw * dt
            cs[k, QWALL] += qw * dt
            # combustion (Wiebe in theta after firing TDC)
            if closed:
                z = (((th_new + 360.0) % 720.0) - 360.0 - cpar[k, C_TH0]) / cpar[k, C_DTH]
                xb = 0.0
                if z > 0.0:
                    xb = 1.0 - math.exp(-cpar[k, C_WA] * z ** (cpar[k, C_WM] + 1.0))
                if xb > cs[k, XB]:
                    if cs[k, XB] == 0.0:
                        cs[k, MA_C0] = vm[k, 0]
                        cs[k, MF_C0] = vm[k, 1]
                    dx = xb - cs[k, XB]
                    eta = cpar[k, C_ETA]
                    if int(cpar[k, C_INJ_MODE]) == 2:
                        # direct injection: fuel enters as it burns (vapour enthalpy hfuel)
                        dmf_inj = cpar[k, C_MFUEL] * dx
                        vm[k, 1] += dmf_inj
                        vU[k] += dmf_inj * cpar[k, C_HFUEL]
                        cs[k, FUEL_IN] += dmf_inj
                        eacc[E_FUEL] += dmf_inj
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
            # blowby during the closed part, proportional to pressure (previous cycle's integral)
            if closed:
                cs[k, PDT] += p * dt
                if cpar[k, C_BB] > 0.0 and cs[k, PDT_PREV] > 0.0:
                    frac = cpar[k, C_BB] * cs[k, MTRAP_PREV] * (p - cpar[k, C_PCRANK]) * dt / (
                        cs[k, PDT_PREV] * m)
                    if frac > 0.0:
                        if frac > 0.01:
                            frac = 0.01
                        dm = frac * m
                        vU[k] -= frac * m * vol_st[k, 7]
                        vm[k, 0] -= frac * vm[k, 0]
                        vm[k, 1] -= frac * vm[k, 1]
                        vm[k, 2] -= frac * vm[k, 2]
                        cs[k, BB_M] += dm
                        eacc[E_BB] += dm
            vV[k] = v_new
        eacc[E_PPLEN] += vol_st[i_plen, 0] * dt
        eacc[E_PCOLL] += vol_st[i_coll, 0] * dt
        eacc[E_TPLEN] += vT[i_plen] * dt
        eacc[E_TIME] += dt
        eacc[E_STEPS] += 1.0
        phi = phi_new
        nsteps += 1
        # divergence guard: stop with the angle reported instead of propagating NaN
        bad = False
        for v in range(nv):
            if not (vT[v] > 0.0) or not (vU[v] == vU[v]):
                bad = True
        for i in range(q.shape[0]):
            if not (q[i, 0] > 0.0) or not (q[i, 2] == q[i, 2]):
                bad = True
        if bad:
            meta[3] = phi
            return -nsteps
    # final state and record samples up to the end of the call
    for v in range(nv):
        if vfixed[v] == 0:
            vT[v] = _vol_state_row(vm[v, 0], vm[v, 1], vm[v, 2], vU[v], vT[v], par, R, cvt, et,
                                   vV[v], vol_st[v])
    compute_primitives(q, Tc, W, par, R, cvt, et)
    _channels(cpar, cs, vol_st, vm, vT, W, areac, mdi, mde, i_plen, i_coll, chv_new, ech_new)
    _record(phi, phi0, cpar, cs, vol_st, ctr, ctr_done, done, etr, chv_old, chv_new,
            ech_old, ech_new, rec_next, meta, rec_step)
    erec_next = _record_engine(phi, phi0, ech_old_e, ech_new, etr, erec_next, rec_step, meta)
    return nsteps
