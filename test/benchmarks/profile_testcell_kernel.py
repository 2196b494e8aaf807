"""Where a test-cell step spends its time: CPU cycles per stage of kernel.engine_cycle.

Run: .venv/bin/python test/benchmarks/profile_testcell_kernel.py [case] [--cycles N]
     (default case 8, 8 converging cycles first, then 2 profiled cycles)

The profiled loop is a copy of kernel.engine_cycle's step loop with a cycle-counter read
(llvm.readcyclecounter, a few ns) around each stage; it first checks that it produces
bit-for-bit the state engine_cycle produces, so the profile is of the real code. The
pipe-end boundary solver (pipe1d.end_flux) runs inside pipes_step: its share is measured by
running every pipe end once more on the same inputs, and its branches and root-finder
the branches taken are counted by a copy of its branch logic. Prints a table: stage,
cycles per step, share, ns per call (TSC at its nominal rate), calls per step.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from residual_estimator_ros.physics.borrow import borrow
from residual_estimator_ros.testcell import kernel as K
from residual_estimator_ros.testcell import layout as L
from residual_estimator_ros.testcell import pipe1d as P
from residual_estimator_ros.testcell.cases import load_cases
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

STAGES = ["volume states", "valve areas", "primitives", "channels + recorders", "time step",
          "port injection", "pipes_step", "volume fluxes + wall heat", "cylinders", "divergence guard"]
NST = len(STAGES)


@intrinsic
def _rdtsc(typingctx):
    """The CPU's cycle counter (x86 rdtsc through llvm.readcyclecounter)."""
    def codegen(context, builder, sig, args):
        fn = builder.module.declare_intrinsic("llvm.readcyclecounter", fnty=ir.FunctionType(ir.IntType(64), []))
        return builder.call(fn, [])
    return types.int64(), codegen


@njit
def _ticks() -> int:
    return _rdtsc()


def _tick_rate_per_ns() -> float:
    """The cycle counter's rate (x86: the constant-rate TSC), over a 0.2 s sleep."""
    _ticks()
    t, c = time.perf_counter_ns(), _ticks()
    time.sleep(0.2)
    return (_ticks() - c) / (time.perf_counter_ns() - t)


@njit
def _end_fluxes(pg, ps, gas, vol, F, hist):
    """Every pipe end's flux once more on the same inputs (the work pipes_step does for them;
    on a copy hist of the ends' warm-start history)."""
    pipe_c0, pipe_n, end_vol = pg.pipe_c0, pg.pipe_n, pg.end_vol
    hist[:, :] = ps.end_pf
    W, vol_st = ps.W, vol.vol_st
    par, R, cvt, et = gas.par, gas.R, gas.cvt, gas.et
    for k in range(pipe_c0.shape[0]):
        for side in range(2):
            e = 2 * k + side
            i = pipe_c0[k] if side == 0 else pipe_c0[k] + pipe_n[k] - 1
            a = pg.aLc[i] if side == 0 else pg.aRc[i]
            dirn = -1.0 if side == 0 else 1.0
            v = end_vol[e]
            if v < 0:
                P.end_flux(W[:, i], dirn, a, 0.0, 0.0, 1.0, 1.0, 1.0, 1.4, 1.0, 0.0, 0.0, 0.0, par, R, cvt, et, F,
                           hist[e])
            else:
                P.end_flux(W[:, i], dirn, a, ps.end_aout[e], ps.end_ain[e], vol_st[v, 0], vol_st[v, 1],
                           vol_st[v, 2], vol_st[v, 3], vol_st[v, 4], vol_st[v, 5], vol_st[v, 6], vol_st[v, 7],
                           par, R, cvt, et, F, hist[e])


@njit
def _loop_evals(a, b, fa, fb, outflow, args_out, args_in):
    """Residual evaluations of the Illinois loop (pipe1d._illinois_out / _illinois_in, same
    logic) from the bracket [a, b]."""
    side = 0
    c = a
    n = 0
    for _ in range(60):
        if fb == fa:
            break
        c_old = c
        c = min(max((a * fb - b * fa) / (fb - fa), min(a, b)), max(a, b))
        if abs(c - c_old) < 1e-12 * c:
            break
        n += 1
        if outflow:
            rk, uk, pk, ak, g, r, cp, Ap, aout, pv = args_out
            fc = P._g_out(c, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
        else:
            rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv = args_in
            fc = P._g_in(c, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
        if abs(b - a) < 1e-10 * c or fc == 0.0:
            break
        if fc * fb < 0.0:
            a, fa = b, fb
            b, fb = c, fc
            side = 0
        else:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
    return n


@njit
def _go(c, ao):
    rk, uk, pk, ak, g, r, cp, Ap, aout, pv = ao
    return P._g_out(c, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)


@njit
def _gi(c, ai):
    rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv = ai
    return P._g_in(c, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)


@njit
def _secant_evals(hist, a, b, outflow, ao, ai):
    """Residual evaluations of pipe1d._secant_out / _secant_in (same logic) and whether it
    found the root (True) or handed over to the bracketed search (False)."""
    x0, s = P._secant_start(hist, outflow)
    if not (a < x0 < b):
        return 0, False
    f0 = _go(x0, ao) if outflow else _gi(x0, ai)
    n = 1
    x1 = x0 - f0 / s
    for _ in range(P.SECANT_ITERATIONS):
        if not (a < x1 < b):
            return n, False
        if abs(x1 - x0) < 1e-12 * x1:
            return n, True
        f1 = _go(x1, ao) if outflow else _gi(x1, ai)
        n += 1
        if f1 == f0:
            return n, False
        s = (f1 - f0) / (x1 - x0)
        if f0 * f1 < 0.0:
            lo, hi, flo, fhi = (x0, x1, f0, f1) if x0 < x1 else (x1, x0, f1, f0)
            return n + _loop_evals(lo, hi, flo, fhi, outflow, ao, ai), True
        x0, f0 = x1, f1
        x1 = x1 - f1 / s
    return n, False


@njit
def _evals_out(hist, plo, pw, ao, ai):
    """Residual evaluations of pipe1d._root_out (same logic) and whether its warm bracket was
    available / held the root."""
    if plo >= pw:
        return 0, False, False
    ns, found = _secant_evals(hist, plo, pw, True, ao, ai)
    if found:
        return ns, True, True
    n0, held = _bracket_evals_out(hist, plo, pw, ao, ai)
    return ns + n0, ns > 0 or held, held


@njit
def _bracket_evals_out(hist, plo, pw, ao, ai):
    """Residual evaluations of pipe1d._root_out's bracketed search, and whether its warm
    bracket held the root."""
    lo, hi = P._warm_bracket(hist, plo, pw)
    if lo > 0.0:
        flo = _go(lo, ao)
        if flo > 0.0:
            fhi = _go(hi, ao)
            if fhi < 0.0:
                return 2 + _loop_evals(lo, hi, flo, fhi, True, ao, ai), True
            if hi >= pw:
                return 2, False
            ghi = _go(pw, ao)
            if ghi >= 0.0:
                return 3, False
            return 3 + _loop_evals(hi, pw, fhi, ghi, True, ao, ai), False
        if lo <= plo:
            return 1, False
        glo = _go(plo, ao)
        if glo <= 0.0:
            return 2, False
        return 2 + _loop_evals(plo, lo, glo, flo, True, ao, ai), False
    return _cold_out(plo, pw, ao, ai), False


@njit
def _cold_out(plo, pw, ao, ai):
    """Residual evaluations of the outflow root from the full bracket [plo, pw]."""
    if plo >= pw:
        return 0
    glo = _go(plo, ao)
    if glo <= 0.0:
        return 1
    ghi = _go(pw, ao)
    if ghi >= 0.0:
        return 2
    return 2 + _loop_evals(plo, pw, glo, ghi, True, ao, ai)


@njit
def _evals_in(hist, pw, pv, ao, ai):
    """Residual evaluations of pipe1d._root_in (same logic), warm start used / held."""
    ns, found = _secant_evals(hist, pw, pv, False, ao, ai)
    if found:
        return ns, True, True
    n0, held = _bracket_evals_in(hist, pw, pv, ao, ai)
    return ns + n0, ns > 0 or held, held


@njit
def _bracket_evals_in(hist, pw, pv, ao, ai):
    """Residual evaluations of pipe1d._root_in's bracketed search, warm bracket held."""
    lo, hi = P._warm_bracket(hist, pw, pv)
    if lo > 0.0:
        flo = _gi(lo, ai)
        if flo < 0.0:
            fhi = _gi(hi, ai)
            if fhi > 0.0:
                return 2 + _loop_evals(lo, hi, flo, fhi, False, ao, ai), True
            if hi >= pv:
                return 2, False
            ghi = _gi(pv, ai)
            if ghi <= 0.0:
                return 3, False
            return 3 + _loop_evals(hi, pv, fhi, ghi, False, ao, ai), False
        if lo <= pw:
            return 1, False
        glo = _gi(pw, ai)
        if glo >= 0.0:
            return 2, False
        return 2 + _loop_evals(pw, lo, glo, flo, False, ao, ai), False
    return _cold_in(pw, pv, ao, ai), False


@njit
def _cold_in(pw, pv, ao, ai):
    """Residual evaluations of the inflow root from the full bracket [pw, pv]."""
    glo = _gi(pw, ai)
    if glo >= 0.0:
        return 1
    ghi = _gi(pv, ai)
    if ghi <= 0.0:
        return 2
    return 2 + _loop_evals(pw, pv, glo, ghi, False, ao, ai)


@njit
def _count_ends(pg, ps, vol, cnt):
    """Branch counts of pipe1d.end_flux: cnt = [wall (shut), supersonic, outflow, inflow,
    no flow, warm bracket available, warm bracket holds the root]; cnt[10] / cnt[11]: residual
    evaluations of the flowing ends from the full bracket / as run (warm start)."""
    W, vol_st = ps.W, vol.vol_st
    for k in range(pg.pipe_c0.shape[0]):
        for side in range(2):
            e = 2 * k + side
            i = pg.pipe_c0[k] if side == 0 else pg.pipe_c0[k] + pg.pipe_n[k] - 1
            Ap = pg.aLc[i] if side == 0 else pg.aRc[i]
            dirn = -1.0 if side == 0 else 1.0
            v = pg.end_vol[e]
            aout = ps.end_aout[e] if v >= 0 else 0.0
            ain = ps.end_ain[e] if v >= 0 else 0.0
            Wi = W[:, i]
            rk, uk, pk, ak, g = Wi[0], dirn * Wi[1], Wi[2], Wi[5], Wi[6]
            if aout <= 0.0 and ain <= 0.0:
                cnt[0] += 1
                continue
            if uk >= ak:
                cnt[1] += 1
                continue
            pv, Tv, rv, gv, cpv = vol_st[v, 0], vol_st[v, 1], vol_st[v, 2], vol_st[v, 3], vol_st[v, 4]
            r, cp = Wi[8], Wi[9]
            pw = P._p_wall(rk, uk, pk, ak, g)
            ao = (rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
            ai = (rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
            if pw > pv and aout > 0.0:
                cnt[2] += 1
                as_ = 2.0 / (g + 1.0) * (ak + 0.5 * (g - 1.0) * uk)
                plo = max(pv, pk * (as_ / ak) ** (2.0 * g / (g - 1.0)))
                n_cold = _cold_out(plo, pw, ao, ai)
                n_run, avail, held = _evals_out(ps.end_pf[e], plo, pw, ao, ai)
            elif pw < pv and ain > 0.0:
                cnt[3] += 1
                n_cold = _cold_in(pw, pv, ao, ai)
                n_run, avail, held = _evals_in(ps.end_pf[e], pw, pv, ao, ai)
            else:
                cnt[4] += 1
                continue
            cnt[5] += avail
            cnt[6] += held
            cnt[10] += n_cold
            cnt[11] += n_run


@njit
def _count_newton(q, Tc, par, cvt, et, cnt):
    """Newton iterations (gasmix.mix_t_from_e, the iteration compute_primitives used before
    its closed-form inversion) from the same warm start; Tc is not changed: cnt[7] +=
    iterations, cnt[8] += cells."""
    t0, dtt, n = par[0], par[1], int(par[2])
    for i in range(q.shape[0]):
        rho = q[i, 0]
        inv = 1.0 / rho
        u = q[i, 1] * inv
        ya = q[i, 3] * inv
        yf = q[i, 4] * inv
        yb = 1.0 - ya - yf
        e = q[i, 2] * inv - 0.5 * u * u
        T = Tc[i]
        if T < 100.0 or T > 5000.0 or T != T:
            T = 800.0
        for _ in range(30):
            cnt[7] += 1
            x = max((T - t0) / dtt, 0.0)
            j = min(int(x), n - 2)
            s = x - j
            cv0 = ya * cvt[0, j] + yf * cvt[1, j] + yb * cvt[2, j]
            cv1 = ya * cvt[0, j + 1] + yf * cvt[1, j + 1] + yb * cvt[2, j + 1]
            e0 = ya * et[0, j] + yf * et[1, j] + yb * et[2, j]
            if T < t0:
                ee = e0 + cv0 * (T - t0)
                cv = cv0
            else:
                cv = cv0 + (cv1 - cv0) * s
                ee = e0 + cv0 * s * dtt + 0.5 * (cv1 - cv0) * s * s * dtt
            dT = (e - ee) / cv
            T = max(T + dT, 20.0)
            if abs(dT) < 1e-9 * T:
                break
        cnt[8] += 1


@njit
def profiled_cycle(run, pg, ps, gas, vol, cyl, out, prof, cnt):
    """kernel.engine_cycle's loop with the stages timed: prof[step, stage] counter ticks,
    prof[step, NST] the end fluxes once more; cnt: end_flux branch counts, cnt[9] the steps."""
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
    chv_new = np.zeros((ncyl, L.NCH))
    ech_new = np.zeros(L.NECH)
    ech_old_e = np.zeros(L.NECH)
    mdi = np.zeros(ncyl)
    mde = np.zeros(ncyl)
    Fx = np.zeros(P.NQ)
    hist = np.zeros_like(ps.end_pf)
    omega = run.rpm * 6.0
    phi = phi0
    phi_end = phi0 + 720.0
    nsteps = 0
    erec_next = 0
    while phi < phi_end - 1e-9:
        t0 = _rdtsc()
        K._volume_states(phi, ncyl, cpar, vtab, tstep, vm, vU, vV, vT, vfixed, vol_st, par, R, cvt, et, True)
        t1 = _rdtsc()
        K._valve_areas(phi, cpar, tstep, aif, air_, aef, aer, end_aout, end_ain)
        t2 = _rdtsc()
        _count_newton(q, Tc, par, cvt, et, cnt)
        t2b = _rdtsc()
        P.compute_primitives(q, Tc, W, par, R, cvt, et)
        t3 = _rdtsc()
        K._channels(cpar, cs, vol_st, vm, vT, W, mdi, mde, i_plen, i_coll, chv_new, ech_new)
        K._record(phi, cpar, cs, ctr, ctr_done, done, chv_old, chv_new, rec_next, meta, rec_step)
        erec_next = K._record_engine(phi, phi0, ech_old_e, ech_new, etr, erec_next, rec_step, meta)
        t4 = _rdtsc()
        dt = P.stable_dt_pipes(W, dxc, pipe_c0, pipe_n, run.cfl)
        dt_max = run.dphi_max_deg / omega
        if dt > dt_max:
            dt = dt_max
        rem = (phi_end - phi) / omega
        if dt > rem:
            dt = rem
        t5 = _rdtsc()
        K._port_injection(phi, omega, dt, cpar, cs, areac, dxc, W, src, par, R, cvt, et, eacc)
        t6 = _rdtsc()
        _end_fluxes(pg, ps, gas, vol, Fx, hist)
        t6b = _rdtsc()
        _count_ends(pg, ps, vol, cnt)
        t6c = _rdtsc()
        eacc[L.E_QW] += P.pipes_step(q, W, dt, dxc, areac, aLc, aRc, dhc, twc, fmc, htc, pipe_c0, pipe_n,
                                     end_vol, end_aout, end_ain, vol_st, par, R, cvt, et, endF, src, scr,
                                     end_pf)
        t7 = _rdtsc()
        K._volume_fluxes(dt, ncyl, cpar, cs, aLc, aRc, pipe_c0, pipe_n, end_vol, endF, vm, vU, vfixed,
                         eacc, mdi, mde)
        for v in range(ncyl, vm.shape[0]):
            if vfixed[v] == 0 and vhA[v] > 0.0:
                dq = vhA[v] * (vtw[v] - vT[v]) * dt
                vU[v] += dq
                eacc[L.E_QW] += dq
        phi_new = phi + omega * dt
        t8 = _rdtsc()
        K._cylinders_step(phi, phi_new, dt, tstep, cpar, cs, vtab, altab, vm, vU, vV, vT, vol_st, eacc)
        eacc[L.E_PPLEN] += vol_st[i_plen, L.VS_P] * dt
        eacc[L.E_PCOLL] += vol_st[i_coll, L.VS_P] * dt
        eacc[L.E_TPLEN] += vT[i_plen] * dt
        eacc[L.E_TIME] += dt
        eacc[L.E_STEPS] += 1.0
        phi = phi_new
        nsteps += 1
        t9 = _rdtsc()
        bad = K._diverged(vT, vU, q)
        t10 = _rdtsc()
        row = prof[cnt[9]]
        row[0] = t1 - t0
        row[1] = t2 - t1
        row[2] = t3 - t2b
        row[3] = t4 - t3
        row[4] = t5 - t4
        row[5] = t6 - t5
        row[6] = t7 - t6c
        row[7] = t8 - t7
        row[8] = t9 - t8
        row[9] = t10 - t9
        row[NST] = t6b - t6
        cnt[9] += 1
        if bad:
            meta[L.META_PHI_FAIL] = phi
            return -nsteps
    K._volume_states(phi, ncyl, cpar, vtab, tstep, vm, vU, vV, vT, vfixed, vol_st, par, R, cvt, et, False)
    P.compute_primitives(q, Tc, W, par, R, cvt, et)
    K._channels(cpar, cs, vol_st, vm, vT, W, mdi, mde, i_plen, i_coll, chv_new, ech_new)
    K._record(phi, cpar, cs, ctr, ctr_done, done, chv_old, chv_new, rec_next, meta, rec_step)
    erec_next = K._record_engine(phi, phi0, ech_old_e, ech_new, etr, erec_next, rec_step, meta)
    return nsteps


STATE = ("q", "Tc", "W", "vm", "vU", "vV", "vT", "vol_st", "cs", "eacc", "ctr", "ctr_done", "done", "meta")


def _snapshot(cell) -> dict:
    return {k: getattr(cell, k).copy() for k in STATE + ("scr", "endF", "src", "end_aout", "end_ain", "end_pf",
                                                         "etr", "chv_old", "ech_old", "rec_next")}


def _restore(cell, snap: dict) -> None:
    for k, v in snap.items():
        getattr(cell, k)[...] = v


def main(argv: list[str]) -> int:
    n_conv = 8
    if "--cycles" in argv:
        i = argv.index("--cycles")
        n_conv = int(argv[i + 1])
        argv = argv[:i] + argv[i + 2:]
    case = argv[0] if argv else "8"
    cell = MultiCylinderEngine.from_config("gm42_l6")
    op = load_cases("gm42_l6")[case]
    cell.run_to_convergence(op, max_cycles=n_conv)
    real = K.engine_cycle
    captured = {}

    def profiled(run, pg, ps, gas, vol, cyl, out):
        captured["args"] = (run, pg, ps, gas, vol, cyl, out)
        return profiled_cycle(run, pg, ps, gas, vol, cyl, out, captured["prof"], captured["cnt"])

    # bit-for-bit check: one cycle by engine_cycle and the same cycle by the profiled copy
    snap = _snapshot(cell)
    phi, cyc = cell.phi, cell.cycle
    cell._run_cycle()
    ref = {k: getattr(cell, k).copy() for k in STATE}
    _restore(cell, snap)
    cell.phi, cell.cycle = phi, cyc
    captured["prof"] = np.zeros((40000, NST + 1), dtype=np.int64)
    captured["cnt"] = np.zeros(12, dtype=np.int64)
    K.engine_cycle = profiled
    try:
        cell._run_cycle()                       # compiles, checked against engine_cycle
        same = all(np.array_equal(getattr(cell, k), ref[k], equal_nan=True) for k in STATE)
        captured["prof"][:] = 0
        captured["cnt"][:] = 0
        tc = time.process_time()
        t_ns = time.perf_counter_ns()
        cell._run_cycle()
        cell._run_cycle()
        t_ns = time.perf_counter_ns() - t_ns
        tc = time.process_time() - tc
    finally:
        K.engine_cycle = real
    cnt = captured["cnt"]
    steps = cnt[9]
    per_step = captured["prof"][:steps]
    # a step during which the process lost its core reads ms instead of us: such samples (over
    # 50x the stage's median) are dropped and the stage's mean taken over the others
    prof = np.zeros(NST + 1)
    dropped = 0
    for s in range(NST + 1):
        x = per_step[:, s]
        keep = x < 50 * max(float(np.median(x)), 1000.0)
        dropped += int((~keep).sum())
        prof[s] = x[keep].mean() * steps
    tot = prof[:NST].sum()
    ghz = _tick_rate_per_ns()
    ends = 2 * cell.net.pipe_c0.size
    print(f"case {case}: {cell.net.n_cells} cells, {cell.net.pipe_c0.size} pipes ({ends} ends), "
          f"{steps / 2:.0f} steps per cycle; profiled copy bit-identical to engine_cycle: {same}")
    print(f"two profiled cycles: {tc:.3f} s CPU (with the counting), {t_ns / 1e9:.3f} s wall; counter "
          f"{ghz:.2f} ticks/ns; {dropped} of {steps * (NST + 1)} stage samples dropped as pre-empted; us "
          f"below = ticks / that rate (the end-flux re-run and the counting are outside the total)")
    print("| stage | ticks per step | share | us per step |")
    print("|---|---|---|---|")
    for s in range(NST):
        print(f"| {STAGES[s]} | {prof[s] / steps:.0f} | {prof[s] / tot:.1%} | {prof[s] / steps / ghz / 1e3:.2f} |")
    pe = prof[NST]
    print(f"| (of pipes_step) pipe ends, end_flux x {ends} | {pe / steps:.0f} | {pe / tot:.1%} | "
          f"{pe / steps / ghz / 1e3:.2f} |")
    pc = prof[6] - pe
    print(f"| (of pipes_step) cells: MUSCL-Hancock, HLLC, sources | {pc / steps:.0f} | {pc / tot:.1%} | "
          f"{pc / steps / ghz / 1e3:.2f} |")
    print(f"| total | {tot / steps:.0f} | 100% | {tot / steps / ghz / 1e3:.2f} |")
    names = ["wall (valve shut)", "supersonic", "outflow", "inflow", "no flow", "warm start used (secant or bracket)",
             "warm start found the root"]
    print("end_flux per step: " + ", ".join(f"{n} {c / steps:.2f}" for n, c in zip(names, cnt[:7])))
    nflow = cnt[2] + cnt[3]
    print(f"residual evaluations per flowing end: {cnt[10] / nflow:.2f} from the full bracket, "
          f"{cnt[11] / nflow:.2f} as run with the warm start")
    print(f"temperature from energy: a Newton iteration would take {cnt[7] / cnt[8]:.2f} iterations per cell "
          "(incl. the converged check)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
