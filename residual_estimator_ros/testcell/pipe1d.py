"""Quasi-1-D unsteady compressible pipe flow: conservative finite volumes, MUSCL-Hancock + HLLC.

Every pipe of the test cell lives in one set of flat arrays (cells of all pipes
back to back), so one numba call advances the whole network by one time step.

Per cell the conserved state per unit volume is
``q = [rho, rho*u, rho*E, rho*Y_air, rho*Y_fuel]`` (burned = rho - the others),
E = e(T, Y) + u^2/2 with e the sensible internal energy of the tabulated
temperature-dependent mixture (gasmix). The scheme:

* MUSCL-Hancock (van Leer limited slopes of rho, u, p, Y; half-step predictor
  in primitive form with the cell's local gamma), second order in space and time;
* HLLC approximate Riemann solver at interior faces (Davis wave speeds);
* quasi-1-D area change: face areas in the fluxes and p*dA in the momentum
  equation (exactly well balanced for gas at rest);
* wall friction (Fanning, laminar/Blasius) and wall heat transfer (Reynolds-
  Colburn analogy) as explicit sources, each with a multiplier;
* pipe ends: a wall, or an orifice of effective area into a 0-D volume
  (cylinder, plenum, collector, reservoir). The end solver couples the exact
  wave curve of the pipe-end state (shock or rarefaction) with an isentropic
  nozzle into / out of the volume (constant-pressure jet), both flow
  directions, choking at the orifice and sonic limit at the pipe end. The same
  flux is applied to pipe and volume, so mass, species and energy are conserved
  to round-off. Its root finder starts with secant steps from the face pressure
  extrapolated (cubic) from the end's last four steps and the residual's slope extrapolated
  from its last three roots; where they leave the search interval, from a narrow bracket
  around the linearly extrapolated pressure, then the full interval: the same root to the
  finder's tolerance (1e-12 relative) in fewer residual evaluations (2.5 per flowing end at
  GM case 8, 6.6 from the full interval).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import llvmlite.binding as llvm
import numpy as np
from numba import njit

from ..physics.valves import orifice_mdot
from .gasmix import mix_e_cv

# The cell sweeps read and write many rows of W and the scratch array; LLVM vectorises a loop
# only after run-time checks that its arrays do not overlap, and by default gives up beyond 8
# such checks ("too many memory checks needed"), which leaves most sweeps scalar. The limits
# raised here (process-wide, before anything is compiled) only let it emit the checks: the
# vector code computes every value with the same operations (no fast-math), so results are
# unchanged, in the test cell and in anything else numba compiles in this process.
VECTORISER_MEMORY_CHECKS = 1000
llvm.set_option("", f"-runtime-memory-check-threshold={VECTORISER_MEMORY_CHECKS}")
llvm.set_option("", f"-vectorize-memory-check-threshold={VECTORISER_MEMORY_CHECKS}")

NQ = 5      # conserved variables per cell
NW = 13     # primitive record (rows of W, NW x NC): rho, u, p, ya, yf, a, gamma, e_off, R, cp, T, de/dya, de/dyf
NW_BUF = NW + 2   # rows of the W buffer compute_primitives fills: the record, then two rows of its scratch
# warm-start record of a pipe end (a row of end_pf): the face pressure of its last PF_NP steps
# (Pa, newest first; 0: none) and the residual's slope at its last PF_NS roots (0: not known)
PF_NP = 4
PF_NS = 3
PF_S = PF_NP   # column of the newest slope
NPF = PF_NP + PF_NS
PR_GAS = 0.71  # Prandtl number used for wall heat transfer
PR_COLBURN = PR_GAS ** (-2.0 / 3.0)  # Colburn factor Pr^(-2/3)
# Reynolds number where the laminar 16/Re and Blasius 0.0791 Re^-0.25 friction factors cross
RE_LAMINAR_BLASIUS = (16.0 / 0.0791) ** (4.0 / 3.0)


# ---------------------------------------------------------------------------
# primitives and time step
# ---------------------------------------------------------------------------
@njit(cache=True, _nrt=False, error_model="numpy")
def compute_primitives(q, Tc, W, par, R, cvt, et):
    """Fill the primitive record W (NW_BUF, NC: one row per quantity, one column per cell; the
    last NW_BUF - NW rows are scratch) from q; Tc (the previous temperature) is the start of
    the table search and gets the new temperature.

    The gasmix formulas (mix_t_from_e, mix_e_cv, mix_r, stream_e_diff) fused: this is the
    hottest loop of the test cell (every cell, every step). cv is piecewise linear in T, so
    within table interval j the mixture's e(T) is a quadratic, inverted in closed form (the
    root that Newton's iteration of gasmix.mix_t_from_e converges to, to round-off): the
    interval is found by comparing e with the node energies from the previous T's interval
    (a scalar sweep, which parks the cell's state and that interval's table entries in W), then
    one square root, and the same table entries give every property at the result (a sweep
    without branches, which the compiler vectorises)."""
    if W.shape[0] < NW_BUF or W.shape[1] < q.shape[0]:
        raise ValueError("compute_primitives: W must have NW_BUF rows and a column per cell")
    nc = q.shape[0]
    t0 = par[0]
    dtt = par[1]
    inv_dtt = 1.0 / dtt
    n = int(par[2])
    nbad = 0
    for i in range(nc):
        rho = q[i, 0]
        inv = 1.0 / rho
        u = q[i, 1] * inv
        ya = q[i, 3] * inv
        yf = q[i, 4] * inv
        yb = 1.0 - ya - yf
        e = q[i, 2] * inv - 0.5 * u * u
        W[10, i] = rho
        W[11, i] = u
        W[12, i] = ya
        W[13, i] = yf
        W[14, i] = e
        if not (e == e and ya == ya and yf == yf):
            nbad += 1            # NaN state: NaN out below (the divergence guard stops the cycle)
            continue
        T = Tc[i]
        if T < 100.0 or T > 5000.0 or T != T:
            T = 800.0
        x = (T - t0) * inv_dtt
        if x < 0.0:
            x = 0.0
        j = int(x)
        if j > n - 2:
            j = n - 2
        # table interval holding e: [node j, node j + 1) (the last one extrapolates upwards,
        # the first one linearly downwards, as gasmix does)
        for _ in range(n):
            e0 = ya * et[0, j] + yf * et[1, j] + yb * et[2, j]
            if e < e0 and j > 0:
                j -= 1
                continue
            e1 = ya * et[0, j + 1] + yf * et[1, j + 1] + yb * et[2, j + 1]
            if e >= e1 and j < n - 2:
                j += 1
                continue
            break
        # the interval's table entries and start, parked in W's rows until the second sweep
        # overwrites them (a sweep with look-ups at a computed index does not vectorise)
        W[0, i] = cvt[0, j]
        W[1, i] = cvt[1, j]
        W[2, i] = cvt[2, j]
        W[3, i] = cvt[0, j + 1]
        W[4, i] = cvt[1, j + 1]
        W[5, i] = cvt[2, j + 1]
        W[6, i] = et[0, j]
        W[7, i] = et[1, j]
        W[8, i] = et[2, j]
        W[9, i] = t0 + j * dtt
    for i in range(nc):
        cva0 = W[0, i]
        cvf0 = W[1, i]
        cvb0 = W[2, i]
        dcva = W[3, i] - cva0
        dcvf = W[4, i] - cvf0
        dcvb = W[5, i] - cvb0
        eta = W[6, i]
        etf = W[7, i]
        etb = W[8, i]
        t_j = W[9, i]
        rho = W[10, i]
        u = W[11, i]
        ya = W[12, i]
        yf = W[13, i]
        e = W[14, i]
        inv = 1.0 / rho
        yb = 1.0 - ya - yf
        cv0 = ya * cva0 + yf * cvf0 + yb * cvb0
        de = e - (ya * eta + yf * etf + yb * etb)
        below = de < 0.0
        # below the table (j = 0): e linear in T with cv of the first node; in it,
        # e0 + cv0 d + k d^2 / 2 = e with k = dcv / dtt: d = 2 de / (cv0 + cv(T)),
        # cv(T) = sqrt(cv0^2 + 2 k de) (no cancellation at k -> 0)
        k = (ya * dcva + yf * dcvf + yb * dcvb) * inv_dtt
        disc = cv0 * cv0 + 2.0 * k * de
        disc = 0.0 if disc < 0.0 else disc
        d = de / cv0 if below else 2.0 * de / (cv0 + math.sqrt(disc))
        T = t0 + d if below else t_j + d
        s = 0.0 if below else d * inv_dtt     # cv held at the first node's below the table
        cva = cva0 + dcva * s
        cvf = cvf0 + dcvf * s
        cvb = cvb0 + dcvb * s
        ea = eta + cva0 * d + 0.5 * dcva * s * d
        ef = etf + cvf0 * d + 0.5 * dcvf * s * d
        eb = etb + cvb0 * d + 0.5 * dcvb * s * d
        cv = ya * cva + yf * cvf + yb * cvb
        r = ya * R[0] + yf * R[1] + yb * R[2]
        cp = cv + r
        gam = cp / cv
        p = rho * r * T
        W[0, i] = rho
        W[1, i] = u
        W[2, i] = p
        W[3, i] = ya
        W[4, i] = yf
        W[5, i] = math.sqrt(gam * p * inv)
        W[6, i] = gam
        W[7, i] = e - cv * T
        W[8, i] = r
        W[9, i] = cp
        W[10, i] = T
        W[11, i] = ea - eb
        W[12, i] = ef - eb
        Tc[i] = T
    if nbad > 0:
        _nan_out(q, Tc, W)


@njit(cache=True, _nrt=False, error_model="numpy")
def _nan_out(q, Tc, W):
    """NaN primitives and temperature for every cell whose energy or composition is NaN."""
    for i in range(q.shape[0]):
        inv = 1.0 / q[i, 0]
        u = q[i, 1] * inv
        e = q[i, 2] * inv - 0.5 * u * u
        if not (e == e and q[i, 3] * inv == q[i, 3] * inv and q[i, 4] * inv == q[i, 4] * inv):
            for v in range(NW):
                W[v, i] = math.nan
            Tc[i] = math.nan


@njit(cache=True, _nrt=False, error_model="numpy")
def stable_dt(W, dxc, cfl):
    """CFL-limited time step (s) over all cells (W: the primitive record, NW x NC)."""
    smax = 0.0
    for i in range(W.shape[1]):
        s = (abs(W[1, i]) + W[5, i]) / dxc[i]
        if s > smax:
            smax = s
    return cfl / smax


@njit(cache=True, _nrt=False, error_model="numpy")
def stable_dt_pipes(W, dxc, pipe_c0, pipe_n, cfl):
    """stable_dt of a network whose cells are uniform within each pipe (PipeNetwork), bit for
    bit: the largest |u| + a of each pipe divided once by its dx (a correctly rounded division
    by a positive number keeps the order, so the largest quotient is the quotient of the
    largest), instead of a division per cell."""
    smax = 0.0
    for k in range(pipe_c0.shape[0]):
        c0 = pipe_c0[k]
        wmax = 0.0
        for i in range(c0, c0 + pipe_n[k]):
            w = abs(W[1, i]) + W[5, i]
            if w > wmax:
                wmax = w
        s = wmax / dxc[c0]
        if s > smax:
            smax = s
    return cfl / smax


@njit(cache=True, inline="always")
def _vl(a, b):
    """van Leer limited slope."""
    if a * b <= 0.0:
        return 0.0
    return 2.0 * a * b / (a + b)


# ---------------------------------------------------------------------------
# exact wave curves and the pipe-end / volume boundary
# ---------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _fwave(p, rk, pk, ak, g):
    """Toro's f_K(p): velocity change across the wave from state K to pressure p."""
    if p > pk:
        A = 2.0 / ((g + 1.0) * rk)
        B = (g - 1.0) / (g + 1.0) * pk
        return (p - pk) * math.sqrt(A / (p + B))
    return 2.0 * ak / (g - 1.0) * ((p / pk) ** ((g - 1.0) / (2.0 * g)) - 1.0)


@njit(cache=True, inline="always")
def _rho_behind(p, rk, pk, g):
    if p > pk:
        gg = (g - 1.0) / (g + 1.0)
        x = p / pk
        return rk * (x + gg) / (gg * x + 1.0)
    return rk * (p / pk) ** (1.0 / g)


@njit(cache=True, _nrt=False, error_model="numpy")
def _p_wall(rk, uk, pk, ak, g):
    """Pressure at which the outward velocity uk is brought to rest (wall reflection): the
    root of Toro's f_K(p) = uk. Towards the end (uk > 0) a reflected shock, whose curve
    (p - pk) sqrt(A / (p + B)) = uk is a quadratic in x = p - pk, A x^2 = uk^2 (x + pk + B),
    solved in closed form (both terms positive: no cancellation); away from it a rarefaction."""
    if uk <= 0.0:
        base = 1.0 + 0.5 * (g - 1.0) * uk / ak
        if base < 1e-3:
            base = 1e-3
        return pk * base ** (2.0 * g / (g - 1.0))
    A = 2.0 / ((g + 1.0) * rk)
    B = (g - 1.0) / (g + 1.0) * pk
    return pk + uk * (uk + math.sqrt(uk * uk + 4.0 * A * (pk + B))) / (2.0 * A)


@njit(cache=True, inline="always")
def orifice_flux(p0, T0, pd, r, g):
    """Isentropic nozzle mass flux per unit effective area (kg/s/m^2): the core's orifice_mdot."""
    return orifice_mdot(p0, T0, r, g, pd, 1.0)


@njit(cache=True, _nrt=False, error_model="numpy")
def _g_out(p, rk, uk, pk, ak, g, r, cp, Ap, aout, pv):
    """Outflow residual: pipe-side mass flow minus orifice capacity at face pressure p."""
    rf = _rho_behind(p, rk, pk, g)
    uf = uk - _fwave(p, rk, pk, ak, g)
    Tf = p / (rf * r)
    T0 = Tf + 0.5 * uf * uf / cp
    p0 = p * (T0 / Tf) ** (g / (g - 1.0))
    return rf * uf * Ap - aout * orifice_flux(p0, T0, pv, r, g)


@njit(cache=True, _nrt=False, error_model="numpy")
def _g_in(p, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv):
    """Inflow residual: jet mass flow the pipe accepts at face pressure p minus orifice flow."""
    w = _fwave(p, rk, pk, ak, g) - uk   # inward face speed
    Tf = Tv - 0.5 * w * w / cpv
    if Tf < 0.2 * Tv:
        Tf = 0.2 * Tv
    rf = p / (rv * Tf)
    return rf * w * Ap - ain * orifice_flux(pv, Tv, p, rv, gv)


@njit(cache=True, _nrt=False, error_model="numpy")
def _illinois_out(a, b, fa, fb, rk, uk, pk, ak, g, r, cp, Ap, aout, pv):
    side = 0
    c = a
    for _ in range(60):
        if fb == fa:
            c = 0.5 * (a + b)
            break
        c_old = c
        c = (a * fb - b * fa) / (fb - fa)
        c = min(max(c, min(a, b)), max(a, b))
        if abs(c - c_old) < 1e-12 * c:
            break   # the iterate no longer moves: converged (saves the bracket's last sweeps)
        fc = _g_out(c, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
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
    return c


@njit(cache=True, _nrt=False, error_model="numpy")
def _illinois_in(a, b, fa, fb, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv):
    side = 0
    c = a
    for _ in range(60):
        if fb == fa:
            c = 0.5 * (a + b)
            break
        c_old = c
        c = (a * fb - b * fa) / (fb - fa)
        c = min(max(c, min(a, b)), max(a, b))
        if abs(c - c_old) < 1e-12 * c:
            break   # the iterate no longer moves: converged (saves the bracket's last sweeps)
        fc = _g_in(c, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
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
    return c


@njit(cache=True, inline="always")
def _warm_bracket(pf_hist, a, b):
    """A narrow bracket around this end's face pressure extrapolated from its last two steps,
    half-width the last step's change (at least 1e-7 relative), cut to [a, b]; (0, 0) without
    a history, or when it misses [a, b] or covers all of it (then [a, b] itself is the start).
    The root finder started from it skips the sweeps that narrow [a, b] (~7 residual
    evaluations from [a, b]); where it does not hold the sign change, the part of [a, b] on the
    root's side of it is searched, so the root is the same one to the finder's tolerance."""
    p1 = pf_hist[0]
    p2 = pf_hist[1]
    if p1 <= 0.0 or p2 <= 0.0:
        return 0.0, 0.0
    pp = 2.0 * p1 - p2
    h = abs(p1 - p2)
    if h < 1e-7 * p1:
        h = 1e-7 * p1
    lo = pp - h
    hi = pp + h
    if hi <= a or lo >= b or (lo <= a and hi >= b):
        return 0.0, 0.0
    return max(lo, a), min(hi, b)


SECANT_ITERATIONS = 6   # secant steps from the warm start before the bracketed search takes over


@njit(cache=True, inline="always")
def _secant_start(hist, falls):
    """The secant's first iterate and slope from an end's history: the face pressure
    extrapolated from its last four steps (cubic; quadratic / linear from three / two) and the
    residual slope from its last three roots (quadratic; linear, or the last one), each of
    the residual's sign (falls: the residual falls with p); a higher order whose slope has the
    wrong sign falls back to the last slope. (-1, 0) without two pressures and a slope of that
    sign. The start only changes how many residuals the root costs, not the root (the secant
    stops where its step is below 1e-12 relative)."""
    p1 = hist[0]
    p2 = hist[1]
    p3 = hist[2]
    p4 = hist[3]
    s1 = hist[PF_S]
    s2 = hist[PF_S + 1]
    s3 = hist[PF_S + 2]
    ok1 = s1 < 0.0 if falls else s1 > 0.0
    if p1 <= 0.0 or p2 <= 0.0 or not ok1:
        return -1.0, 0.0
    if p3 <= 0.0:
        x0 = 2.0 * p1 - p2
    elif p4 <= 0.0:
        x0 = 3.0 * p1 - 3.0 * p2 + p3
    else:
        x0 = 4.0 * p1 - 6.0 * p2 + 4.0 * p3 - p4
    s = s1
    ok2 = s2 < 0.0 if falls else s2 > 0.0
    if ok2:
        ok3 = s3 < 0.0 if falls else s3 > 0.0
        se = 3.0 * s1 - 3.0 * s2 + s3 if ok3 else 2.0 * s1 - s2
        if se < 0.0 if falls else se > 0.0:
            s = se
    return x0, s


@njit(cache=True, inline="always")
def _push_history(pf_hist, pf, sl):
    """Append this step's face pressure and residual slope to an end's history."""
    for c in range(PF_NP - 1, 0, -1):
        pf_hist[c] = pf_hist[c - 1]
    pf_hist[0] = pf
    for c in range(PF_S + PF_NS - 1, PF_S, -1):
        pf_hist[c] = pf_hist[c - 1]
    pf_hist[PF_S] = sl


@njit(cache=True, inline="always")
def _clear_history(pf_hist):
    """No flow solved at this end this step: its history starts again."""
    for c in range(NPF):
        pf_hist[c] = 0.0


@njit(cache=True, _nrt=False, error_model="numpy")
def _secant_out(hist, a, b, rk, uk, pk, ak, g, r, cp, Ap, aout, pv):
    """Root of _g_out from this end's extrapolated face pressure and residual slope
    (_secant_start): one slope step, then secant steps, every iterate inside (a, b), stopped as
    the Illinois loop stops (the iterate moves by < 1e-12 relative); two iterates whose
    residuals differ in sign hand over to the Illinois loop with them as its bracket. Returns
    (root, slope of the residual there), or (-1, 0) without a history or slope, or when an
    iterate leaves (a, b) or the iteration stalls (then the bracketed search runs)."""
    x0, s = _secant_start(hist, True)      # the outflow residual falls with p
    if not (a < x0 < b):
        return -1.0, 0.0
    f0 = _g_out(x0, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
    x1 = x0 - f0 / s
    for _ in range(SECANT_ITERATIONS):
        if not (a < x1 < b):
            return -1.0, 0.0
        if abs(x1 - x0) < 1e-12 * x1:
            return x1, s
        f1 = _g_out(x1, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
        if f1 == f0:
            return -1.0, 0.0
        s = (f1 - f0) / (x1 - x0)
        if f0 * f1 < 0.0:                        # a bracket: the Illinois loop from it
            lo, hi, flo, fhi = (x0, x1, f0, f1) if x0 < x1 else (x1, x0, f1, f0)
            return _illinois_out(lo, hi, flo, fhi, rk, uk, pk, ak, g, r, cp, Ap, aout, pv), s
        x0, f0 = x1, f1
        x1 = x1 - f1 / s
    return -1.0, 0.0


@njit(cache=True, _nrt=False, error_model="numpy")
def _secant_in(hist, a, b, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv):
    """_secant_out for _g_in (the inflow residual rises with p)."""
    x0, s = _secant_start(hist, False)
    if not (a < x0 < b):
        return -1.0, 0.0
    f0 = _g_in(x0, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
    x1 = x0 - f0 / s
    for _ in range(SECANT_ITERATIONS):
        if not (a < x1 < b):
            return -1.0, 0.0
        if abs(x1 - x0) < 1e-12 * x1:
            return x1, s
        f1 = _g_in(x1, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
        if f1 == f0:
            return -1.0, 0.0
        s = (f1 - f0) / (x1 - x0)
        if f0 * f1 < 0.0:
            lo, hi, flo, fhi = (x0, x1, f0, f1) if x0 < x1 else (x1, x0, f1, f0)
            return _illinois_in(lo, hi, flo, fhi, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv), s
        x0, f0 = x1, f1
        x1 = x1 - f1 / s
    return -1.0, 0.0


@njit(cache=True, _nrt=False, error_model="numpy")
def _root_out(pf_hist, plo, pw, rk, uk, pk, ak, g, r, cp, Ap, aout, pv):
    """Face pressure of an outflowing end and the residual's slope there (0: not known): the
    root of _g_out in [plo, pw] (the residual falls with p), plo where the orifice cannot take
    what the pipe delivers even at plo (choked), pw where it takes more than the pipe delivers
    at pw. First the secant from the end's history (_secant_out); else from the warm bracket:
    a sign change inside it is the root, otherwise the root lies in the part of [plo, pw]
    beyond the bracket end whose residual has the root's sign, which bounds the search with
    that end's residual already known; else from [plo, pw]."""
    if plo >= pw:
        return pw, 0.0
    pf, sl = _secant_out(pf_hist, plo, pw, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
    if pf > 0.0:
        return pf, sl
    lo, hi = _warm_bracket(pf_hist, plo, pw)
    if lo > 0.0:
        flo = _g_out(lo, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
        if flo > 0.0:
            fhi = _g_out(hi, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
            sl = (fhi - flo) / (hi - lo)
            if fhi < 0.0:
                return _illinois_out(lo, hi, flo, fhi, rk, uk, pk, ak, g, r, cp, Ap, aout, pv), sl
            if hi >= pw:                 # the residual is >= 0 at pw itself
                return pw, 0.0
            ghi = _g_out(pw, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
            if ghi >= 0.0:
                return pw, 0.0
            return _illinois_out(hi, pw, fhi, ghi, rk, uk, pk, ak, g, r, cp, Ap, aout, pv), (ghi - fhi) / (pw - hi)
        if lo <= plo:                    # the residual is <= 0 at plo itself
            return plo, 0.0
        glo = _g_out(plo, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
        if glo <= 0.0:
            return plo, 0.0
        return _illinois_out(plo, lo, glo, flo, rk, uk, pk, ak, g, r, cp, Ap, aout, pv), (flo - glo) / (lo - plo)
    glo = _g_out(plo, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
    if glo <= 0.0:
        return plo, 0.0
    ghi = _g_out(pw, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
    if ghi >= 0.0:
        return pw, 0.0
    return _illinois_out(plo, pw, glo, ghi, rk, uk, pk, ak, g, r, cp, Ap, aout, pv), (ghi - glo) / (pw - plo)


@njit(cache=True, _nrt=False, error_model="numpy")
def _root_in(pf_hist, pw, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv):
    """Face pressure of an inflowing end and the residual's slope there (0: not known): the
    root of _g_in in [pw, pv] (the residual rises with p), pw or pv where the residual does
    not change sign; started as _root_out."""
    pf, sl = _secant_in(pf_hist, pw, pv, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
    if pf > 0.0:
        return pf, sl
    lo, hi = _warm_bracket(pf_hist, pw, pv)
    if lo > 0.0:
        flo = _g_in(lo, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
        if flo < 0.0:
            fhi = _g_in(hi, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
            sl = (fhi - flo) / (hi - lo)
            if fhi > 0.0:
                return _illinois_in(lo, hi, flo, fhi, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv), sl
            if hi >= pv:
                return pv, 0.0
            ghi = _g_in(pv, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
            if ghi <= 0.0:
                return pv, 0.0
            sl = (ghi - fhi) / (pv - hi)
            return _illinois_in(hi, pv, fhi, ghi, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv), sl
        if lo <= pw:
            return pw, 0.0
        glo = _g_in(pw, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
        if glo >= 0.0:
            return pw, 0.0
        return _illinois_in(pw, lo, glo, flo, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv), (flo - glo) / (lo - pw)
    glo = _g_in(pw, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
    if glo >= 0.0:
        return pw, 0.0
    ghi = _g_in(pv, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
    if ghi <= 0.0:
        return pv, 0.0
    return _illinois_in(pw, pv, glo, ghi, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv), (ghi - glo) / (pv - pw)


@njit(cache=True, _nrt=False, error_model="numpy")
def end_flux(Wi, dirn, Ap, aout, ain, pv, Tv, rv, gv, cpv, yav, yfv, hv, par, R, cvt, et, F, pf_hist):
    """Flux (x-direction, per unit pipe area) at a pipe end coupled to a 0-D volume.

    Wi: primitive record of the end cell; dirn = +1 at a right end, -1 at a left end;
    Ap: pipe face area (m^2); aout/ain: effective orifice areas (m^2) for flow out of
    the pipe into the volume / from the volume into the pipe; volume state p, T, R,
    gamma, cp, composition and specific enthalpy hv (J/kg). F gets the 5 fluxes.
    pf_hist (NPF): this end's face pressure (Pa) of the last PF_NP steps (0: none) and the
    residual's slope at the last PF_NS roots (0: not known), the warm start of the root finder
    (_secant_start, _warm_bracket); updated here.
    Returns the mass flow into the volume (kg/s).
    """
    rk = Wi[0]
    uk = dirn * Wi[1]   # outward velocity
    pk = Wi[2]
    ak = Wi[5]
    g = Wi[6]
    r = Wi[8]
    cp = Wi[9]
    ya = Wi[3]
    yf = Wi[4]
    if aout <= 0.0 and ain <= 0.0:
        pw = _p_wall(rk, uk, pk, ak, g)
        _clear_history(pf_hist)
        F[0] = 0.0
        F[1] = pw
        F[2] = 0.0
        F[3] = 0.0
        F[4] = 0.0
        return 0.0
    if uk >= ak:  # supersonic outflow: the end state leaves unchanged
        _clear_history(pf_hist)
        m = rk * uk
        e, cv = mix_e_cv(Wi[10], ya, yf, par, cvt, et)
        h0 = e + r * Wi[10] + 0.5 * uk * uk
        F[0] = dirn * m
        F[1] = m * uk + pk
        F[2] = dirn * m * h0
        F[3] = dirn * m * ya
        F[4] = dirn * m * yf
        return m * Ap
    pw = _p_wall(rk, uk, pk, ak, g)
    if pw > pv and aout > 0.0:
        # outflow; the end face cannot be faster than sonic (transonic rarefaction)
        as_ = 2.0 / (g + 1.0) * (ak + 0.5 * (g - 1.0) * uk)
        ps = pk * (as_ / ak) ** (2.0 * g / (g - 1.0))
        plo = max(pv, ps)
        pf, sl = _root_out(pf_hist, plo, pw, rk, uk, pk, ak, g, r, cp, Ap, aout, pv)
        _push_history(pf_hist, pf, sl)
        rf = _rho_behind(pf, rk, pk, g)
        uf = uk - _fwave(pf, rk, pk, ak, g)
        if uf < 0.0:
            uf = 0.0
        Tf = pf / (rf * r)
        e, cv = mix_e_cv(Tf, ya, yf, par, cvt, et)
        h0 = e + r * Tf + 0.5 * uf * uf
        m = rf * uf
        F[0] = dirn * m
        F[1] = m * uf + pf
        F[2] = dirn * m * h0
        F[3] = dirn * m * ya
        F[4] = dirn * m * yf
        return m * Ap
    if pw < pv and ain > 0.0:
        pf, sl = _root_in(pf_hist, pw, rk, uk, pk, ak, g, Ap, ain, pv, Tv, rv, gv, cpv)
        _push_history(pf_hist, pf, sl)
        w = _fwave(pf, rk, pk, ak, g) - uk
        if w < 0.0:
            w = 0.0
        Tf = Tv - 0.5 * w * w / cpv
        if Tf < 0.2 * Tv:
            Tf = 0.2 * Tv
        rf = pf / (rv * Tf)
        m = rf * w      # inward mass flux per unit area
        F[0] = -dirn * m
        F[1] = m * w + pf
        F[2] = -dirn * m * hv   # stagnation enthalpy of the volume gas is carried in
        F[3] = -dirn * m * yav
        F[4] = -dirn * m * yfv
        return -m * Ap
    # no flow possible in the favoured direction (that orifice is shut): wall
    _clear_history(pf_hist)
    F[0] = 0.0
    F[1] = pw
    F[2] = 0.0
    F[3] = 0.0
    F[4] = 0.0
    return 0.0


# ---------------------------------------------------------------------------
# one step of all pipes
# ---------------------------------------------------------------------------
# rows of the sweep scratch (pipes_step's scr, shape (NSCR, NC)): the MUSCL-Hancock face
# states at the left and right face of each cell, the interior face fluxes (row S_F + v: flux
# v through the face between cell i and i + 1), and per cell dt / (2 dx), dt / volume, the
# momentum and energy sources and the wall heat over the step. Each sweep is one loop over
# all cells without calls or branches, so that it vectorises.
S_WL = 0
S_WR = 5
S_F = 10
S_C = 15
S_DTV = 16
S_SM = 17
S_SE = 18
S_QW = 19
NSCR = 20


def sweep_scratch(n_cells: int) -> np.ndarray:
    """The scratch array pipes_step needs for a network of n_cells cells."""
    return np.zeros((NSCR, n_cells))


@njit(cache=True, inline="always")
def _face_states(W, S, i, c):
    """MUSCL-Hancock half-step states at the left and right face of cell i (van Leer limited
    slopes of rho, u, p, ya, yf, the primitive predictor with the cell's sound speed, c =
    dt / (2 dx)) into S rows S_WL... and S_WR...; the cell's own state on both faces where a
    face density or pressure would be non-positive (selects, not branches: the loop
    vectorises)."""
    rho = W[0, i]
    u = W[1, i]
    p = W[2, i]
    ya = W[3, i]
    yf = W[4, i]
    dr = _vl(rho - W[0, i - 1], W[0, i + 1] - rho)
    du = _vl(u - W[1, i - 1], W[1, i + 1] - u)
    dp = _vl(p - W[2, i - 1], W[2, i + 1] - p)
    dya = _vl(ya - W[3, i - 1], W[3, i + 1] - ya)
    dyf = _vl(yf - W[4, i - 1], W[4, i + 1] - yf)
    a2 = W[5, i] * W[5, i]
    rb = rho - c * (u * dr + rho * du)
    ub = u - c * (u * du + dp / rho)
    pb = p - c * (rho * a2 * du + u * dp)
    yab = ya - c * u * dya
    yfb = yf - c * u * dyf
    l0 = rb - 0.5 * dr
    l2 = pb - 0.5 * dp
    r0 = rb + 0.5 * dr
    r2 = pb + 0.5 * dp
    bad = (l0 <= 0.0) | (r0 <= 0.0) | (l2 <= 0.0) | (r2 <= 0.0)
    S[S_WL, i] = rho if bad else l0
    S[S_WL + 1, i] = u if bad else ub - 0.5 * du
    S[S_WL + 2, i] = p if bad else l2
    S[S_WL + 3, i] = ya if bad else yab - 0.5 * dya
    S[S_WL + 4, i] = yf if bad else yfb - 0.5 * dyf
    S[S_WR, i] = rho if bad else r0
    S[S_WR + 1, i] = u if bad else ub + 0.5 * du
    S[S_WR + 2, i] = p if bad else r2
    S[S_WR + 3, i] = ya if bad else yab + 0.5 * dya
    S[S_WR + 4, i] = yf if bad else yfb + 0.5 * dyf


@njit(cache=True, inline="always")
def _hllc_face(W, S, i):
    """HLLC flux through the face between cells i and i + 1 (Davis wave speeds; gamma and e_off
    per side, e_off corrected for the reconstructed composition) into S rows S_F... Branch-free:
    the side (left / right state and wave speed) and star-or-not are selected, which gives the
    textbook four-case flux operation for operation."""
    rl = S[S_WR, i]
    ul = S[S_WR + 1, i]
    pl = S[S_WR + 2, i]
    yal = S[S_WR + 3, i]
    yfl = S[S_WR + 4, i]
    rr = S[S_WL, i + 1]
    ur = S[S_WL + 1, i + 1]
    pr = S[S_WL + 2, i + 1]
    yar = S[S_WL + 3, i + 1]
    yfr = S[S_WL + 4, i + 1]
    gl = W[6, i]
    gr = W[6, i + 1]
    eol = W[7, i] + W[11, i] * (yal - W[3, i]) + W[12, i] * (yfl - W[4, i])
    eor = W[7, i + 1] + W[11, i + 1] * (yar - W[3, i + 1]) + W[12, i + 1] * (yfr - W[4, i + 1])
    al = math.sqrt(gl * pl / rl)
    ar = math.sqrt(gr * pr / rr)
    El = pl / ((gl - 1.0) * rl) + eol + 0.5 * ul * ul
    Er = pr / ((gr - 1.0) * rr) + eor + 0.5 * ur * ur
    sl = min(ul - al, ur - ar)
    sr = max(ul + al, ur + ar)
    ss = (pr - pl + rl * ul * (sl - ul) - rr * ur * (sr - ur)) / (rl * (sl - ul) - rr * (sr - ur))
    left_sup = sl >= 0.0
    right_sup = sr <= 0.0
    use_l = left_sup | ((not right_sup) & (ss >= 0.0))
    star = (not left_sup) & (not right_sup)
    r = rl if use_l else rr
    u = ul if use_l else ur
    p = pl if use_l else pr
    ya = yal if use_l else yar
    yf = yfl if use_l else yfr
    E = El if use_l else Er
    s = sl if use_l else sr
    m = r * u
    c = r * (s - u) / (s - ss)
    Es = E + (ss - u) * (ss + p / (r * (s - u)))
    f0 = m + s * (c - r) if star else m
    f1 = m * u + p + s * (c * ss - m) if star else m * u + p
    f2 = u * (r * E + p) + s * (c * Es - r * E) if star else u * (r * E + p)
    S[S_F, i] = f0
    S[S_F + 1, i] = f1
    S[S_F + 2, i] = f2
    S[S_F + 3, i] = f0 * ya
    S[S_F + 4, i] = f0 * yf


@njit(cache=True, inline="always")
def _cell_sources(W, S, i, dt, dxc, areac, aLc, aRc, dhc, twc, fmc, htc):
    """Cell i's dt / volume, its momentum source (p dA and wall friction, Fanning) and energy
    source (wall heat transfer, Colburn analogy) per unit volume, and the wall heat over the
    step (J), into S rows S_DTV, S_SM, S_SE, S_QW."""
    dx = dxc[i]
    dtv = dt / (areac[i] * dx)    # dt / cell volume: one division for the five updates
    al = aLc[i]
    ar = aRc[i]
    rho = W[0, i]
    u = W[1, i]
    p = W[2, i]
    T = W[10, i]
    dh = dhc[i]
    # Sutherland viscosity inside Re (one division); the laminar / Blasius maximum picked by Re
    # against their crossing instead of computing both
    au = abs(u)
    re = rho * au * dh * (T + 110.4) / (1.458e-6 * T * math.sqrt(T))
    cf_lam = 16.0 / re
    cf_turb = 0.0791 / math.sqrt(math.sqrt(re))
    cf = (cf_lam if re < RE_LAMINAR_BLASIUS else cf_turb) if re > 1.0 else 0.0
    tau = 0.5 * cf * rho * u * au
    hcoef = 0.5 * cf * rho * au * W[9, i] * PR_COLBURN * htc[i]
    perim_per_area = 4.0 / dh
    S[S_DTV, i] = dtv
    S[S_SM, i] = p * (ar - al) - fmc[i] * tau * perim_per_area * (areac[i] * dx)
    se = hcoef * (twc[i] - T) * perim_per_area
    S[S_SE, i] = se
    S[S_QW, i] = dt * se * (areac[i] * dx)


@njit(cache=True, inline="always")
def _cell_update(q, S, i, dt, src, al, ar, fl0, fl1, fl2, fl3, fl4, fr0, fr1, fr2, fr3, fr4):
    """Finite-volume update of cell i with its left / right face fluxes (per unit area; face
    areas al, ar), its sources (_cell_sources) and the external source."""
    dtv = S[S_DTV, i]
    q[i, 0] += -dtv * (ar * fr0 - al * fl0) + dt * src[i, 0]
    q[i, 1] += -dtv * (ar * fr1 - al * fl1 - S[S_SM, i])
    q[i, 2] += -dtv * (ar * fr2 - al * fl2) + dt * (S[S_SE, i] + src[i, 2])
    q[i, 3] += -dtv * (ar * fr3 - al * fl3) + dt * src[i, 3]
    q[i, 4] += -dtv * (ar * fr4 - al * fl4) + dt * src[i, 4]


@njit(cache=True, _nrt=False, error_model="numpy")   # allocates nothing: no reference counting of its arrays
def pipes_step(q, W, dt, dxc, areac, aLc, aRc, dhc, twc, fmc, htc,
               pipe_c0, pipe_n, end_vol, end_aout, end_ain,
               vol_st, par, R, cvt, et, end_F, src, scr, end_pf):
    """Advance every pipe by dt (s). W (NW, NC) must hold the primitives of q.

    end_vol[2*k], end_vol[2*k+1]: volume index of pipe k's left/right end (-1 = wall);
    end_aout/end_ain: effective areas (m^2) per end; vol_st (NV, 9): volume state rows
    [p, T, R, gamma, cp, ya, yf, h, unused]; end_F (2*npipe, 5) receives the end fluxes
    in the x direction per unit area; src (NC, 5) is an external source per unit volume
    and time (fuel injection), added to the cell update; scr (NSCR, NC) is scratch
    (sweep_scratch).
    Returns the wall heat into the gas over the step (J, all pipes; for the engine's energy
    balance); volume fluxes are end_F * face area * dirn (positive into the volume).

    The sweeps run over the cells of all pipes back to back on the transposed primitives
    (structure of arrays, no per-cell calls, selects instead of branches), so that the
    compiler vectorises them; a pipe's end cells get first-order face states (no slope across
    the end) and the end solver's fluxes, in scalar code. Every flux and update is the same
    operation sequence as cell by cell, so the result does not depend on the order.
    """
    nc = q.shape[0]
    npipe = pipe_c0.shape[0]
    if end_pf.shape[0] < 2 * npipe or end_pf.shape[1] < NPF:
        raise ValueError("pipes_step: end_pf must have a row per pipe end and NPF columns")
    S = scr
    for k in range(npipe):               # dt / (2 dx) of each pipe's cells
        c = 0.5 * dt / dxc[pipe_c0[k]]
        for i in range(pipe_c0[k], pipe_c0[k] + pipe_n[k]):
            S[S_C, i] = c
    for i in range(1, nc - 1):           # face states (a pipe's end cells are redone below)
        _face_states(W, S, i, S[S_C, i])
    for k in range(npipe):               # end cells: no slope across the pipe end (first order)
        for i in (pipe_c0[k], pipe_c0[k] + pipe_n[k] - 1):
            for v in range(5):
                S[S_WL + v, i] = W[v, i]
                S[S_WR + v, i] = W[v, i]
    for i in range(nc - 1):              # interior faces (those between two pipes are not used)
        _hllc_face(W, S, i)
    for k in range(npipe):               # pipe ends: the coupled wave-curve / nozzle solver
        for side in range(2):
            e = 2 * k + side
            i = pipe_c0[k] + (pipe_n[k] - 1 if side == 1 else 0)
            dirn = 1.0 if side == 1 else -1.0
            area = aRc[i] if side == 1 else aLc[i]
            vv = end_vol[e]
            if vv < 0:
                end_flux(W[:, i], dirn, area, 0.0, 0.0, 1.0, 1.0, 1.0, 1.4, 1.0, 0.0, 0.0, 0.0,
                         par, R, cvt, et, end_F[e], end_pf[e])
            else:
                end_flux(W[:, i], dirn, area, end_aout[e], end_ain[e],
                         vol_st[vv, 0], vol_st[vv, 1], vol_st[vv, 2], vol_st[vv, 3], vol_st[vv, 4],
                         vol_st[vv, 5], vol_st[vv, 6], vol_st[vv, 7], par, R, cvt, et, end_F[e], end_pf[e])
    for i in range(nc):
        _cell_sources(W, S, i, dt, dxc, areac, aLc, aRc, dhc, twc, fmc, htc)
    for k in range(npipe):
        c0 = pipe_c0[k]
        n = pipe_n[k]
        for i in range(c0 + 1, c0 + n - 1):
            _cell_update(q, S, i, dt, src, aLc[i], aRc[i],
                         S[S_F, i - 1], S[S_F + 1, i - 1], S[S_F + 2, i - 1], S[S_F + 3, i - 1],
                         S[S_F + 4, i - 1], S[S_F, i], S[S_F + 1, i], S[S_F + 2, i], S[S_F + 3, i],
                         S[S_F + 4, i])
        eL = 2 * k
        i = c0
        _cell_update(q, S, i, dt, src, aLc[i], aRc[i],
                     end_F[eL, 0], end_F[eL, 1], end_F[eL, 2], end_F[eL, 3], end_F[eL, 4],
                     S[S_F, i], S[S_F + 1, i], S[S_F + 2, i], S[S_F + 3, i], S[S_F + 4, i])
        eR = 2 * k + 1
        i = c0 + n - 1
        _cell_update(q, S, i, dt, src, aLc[i], aRc[i],
                     S[S_F, i - 1], S[S_F + 1, i - 1], S[S_F + 2, i - 1], S[S_F + 3, i - 1], S[S_F + 4, i - 1],
                     end_F[eR, 0], end_F[eR, 1], end_F[eR, 2], end_F[eR, 3], end_F[eR, 4])
    qwall_j = 0.0
    for i in range(nc):                  # summed in cell order (the energy balance's round-off)
        qwall_j += S[S_QW, i]
    return qwall_j


# ---------------------------------------------------------------------------
# Python-side network description
# ---------------------------------------------------------------------------
@dataclass
class PipeSpec:
    """One pipe: geometry (m), wall state, and which volumes its ends connect to.

    d_in_m / d_out_m: diameter at the left / right end (linear taper);
    t_wall_k: wall temperature (K); friction_mult, ht_mult: multipliers (-);
    left_vol / right_vol: names of 0-D volumes, None for a closed end.
    """

    name: str
    length_m: float
    d_in_m: float
    d_out_m: float
    t_wall_k: float
    left_vol: str | None
    right_vol: str | None
    friction_mult: float = 1.0
    ht_mult: float = 1.0
    n_cells: int = 0          # filled by PipeNetwork


@dataclass
class PipeNetwork:
    """Flat-array layout of a set of pipes for the numba kernels."""

    pipes: list[PipeSpec]
    dx_target_m: float
    vol_index: dict[str, int]
    dxc: np.ndarray = field(init=False)
    areac: np.ndarray = field(init=False)
    aLc: np.ndarray = field(init=False)
    aRc: np.ndarray = field(init=False)
    dhc: np.ndarray = field(init=False)
    twc: np.ndarray = field(init=False)
    fmc: np.ndarray = field(init=False)
    htc: np.ndarray = field(init=False)
    xc: np.ndarray = field(init=False)
    pipe_c0: np.ndarray = field(init=False)
    pipe_n: np.ndarray = field(init=False)
    end_vol: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        if self.dx_target_m <= 0:
            raise ValueError(f"dx_target_m must be > 0, got {self.dx_target_m}")
        cols: dict[str, list] = {k: [] for k in ("dx", "a", "al", "ar", "dh", "tw", "fm", "ht", "x")}
        c0, nn, ev = [], [], []
        ncell = 0
        for p in self.pipes:
            if p.length_m <= 0 or p.d_in_m <= 0 or p.d_out_m <= 0:
                raise ValueError(f"pipe {p.name}: length and diameters must be > 0")
            n = max(2, int(round(p.length_m / self.dx_target_m)))
            p.n_cells = n
            dx = p.length_m / n
            xf = np.linspace(0.0, p.length_m, n + 1)
            df = p.d_in_m + (p.d_out_m - p.d_in_m) * xf / p.length_m
            af = 0.25 * np.pi * df**2
            xm = 0.5 * (xf[1:] + xf[:-1])
            dm = p.d_in_m + (p.d_out_m - p.d_in_m) * xm / p.length_m
            cols["dx"] += [dx] * n
            cols["a"] += list(0.25 * np.pi * dm**2)
            cols["al"] += list(af[:-1])
            cols["ar"] += list(af[1:])
            cols["dh"] += list(dm)
            cols["tw"] += [p.t_wall_k] * n
            cols["fm"] += [p.friction_mult] * n
            cols["ht"] += [p.ht_mult] * n
            cols["x"] += list(xm)
            c0.append(ncell)
            nn.append(n)
            for v in (p.left_vol, p.right_vol):
                if v is not None and v not in self.vol_index:
                    raise ValueError(f"pipe {p.name}: unknown volume {v!r}")
                ev.append(-1 if v is None else self.vol_index[v])
            ncell += n
        self.dxc = np.array(cols["dx"])
        self.areac = np.array(cols["a"])
        self.aLc = np.array(cols["al"])
        self.aRc = np.array(cols["ar"])
        self.dhc = np.array(cols["dh"])
        self.twc = np.array(cols["tw"])
        self.fmc = np.array(cols["fm"])
        self.htc = np.array(cols["ht"])
        self.xc = np.array(cols["x"])
        self.pipe_c0 = np.array(c0, dtype=np.int64)
        self.pipe_n = np.array(nn, dtype=np.int64)
        self.end_vol = np.array(ev, dtype=np.int64)

    @property
    def n_cells(self) -> int:
        return int(self.dxc.size)

    def pipe_index(self, name: str) -> int:
        for k, p in enumerate(self.pipes):
            if p.name == name:
                return k
        raise KeyError(f"no pipe named {name!r}")

    def cell_at(self, name: str, x_m: float) -> int:
        """Global cell index holding position x_m (m from the pipe's left end)."""
        k = self.pipe_index(name)
        p = self.pipes[k]
        if not 0.0 <= x_m <= p.length_m:
            raise ValueError(f"x={x_m} m outside pipe {name} (length {p.length_m} m)")
        j = min(int(x_m / (p.length_m / p.n_cells)), p.n_cells - 1)
        return int(self.pipe_c0[k] + j)


def conserved_from(rho, u, T, ya, yf, par, R, cvt, et) -> np.ndarray:
    """Conserved row q for a primitive state (rho kg/m^3, u m/s, T K, mass fractions)."""
    e, _cv = mix_e_cv(T, ya, yf, par, cvt, et)
    return np.array([rho, rho * u, rho * (e + 0.5 * u * u), rho * ya, rho * yf])
