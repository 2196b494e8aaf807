"""Compiled (numba) evaluation of the real-time model on flat float64 arrays.

Same algorithm as the pure-Python scalar path in ``model.py`` and the exported
C code (``export_c.py``): NaN check, clamp every input to the calibrated box
(flag), bracket each grid axis (largest i <= n-2 with g[i] <= x), raise P_int
to the mapped domain's lower limit (a per-node table interpolated like the
coefficients; flag, unless the pointwise floor ``floor_rgf_point`` keeps it: a
supported limit and the model's own RGF at the unraised P_int at most that
value), bilinear coefficients in (intake, exhaust) phase, form + link at both
bracketing speeds, linear in speed; a result above the output limit
``rgf_max`` (inf: none) is flagged and returned unclamped.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .forms import DP_REF_PA, FOX_EXP_OVERLAP, FOX_EXP_TRAPPED, GAMMA_BACKFLOW
from .model import UNSUPPORTED_REL

_G = GAMMA_BACKFLOW
_R_CRIT = (2.0 / (_G + 1.0)) ** (_G / (_G - 1.0))
_K = 2.0 / (_G - 1.0)
_PSI_C = math.sqrt(_K * (_R_CRIT ** (2.0 / _G) - _R_CRIT ** ((_G + 1.0) / _G)))
_E_TR = FOX_EXP_TRAPPED
_E_OV = FOX_EXP_OVERLAP
_DP = DP_REF_PA
_SUP = 1.0 - UNSUPPORTED_REL


@njit(cache=True)
def _psi_norm(r):
    rr = r if r > _R_CRIT else _R_CRIT
    if rr >= 1.0:
        return 0.0
    return math.sqrt(_K * (rr ** (2.0 / _G) - rr ** ((_G + 1.0) / _G))) / _PSI_C


@njit(cache=True)
def _bracket(grid, x):
    n = grid.shape[0]
    if n == 1:
        return 0, 0.0
    i = 0
    while i < n - 2 and grid[i + 1] <= x:
        i += 1
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


@njit(cache=True)
def _clamp(x, lo, hi):
    if x < lo:
        return lo, False
    if x > hi:
        return hi, False
    return x, True


@njit(cache=True)
def _value(basis_id, link, coef, ni, nj, k, k1, tk, i, i1, j, j1, w00, w01, w10, w11, pi, pe):
    """Form + link at both bracketing speeds, linear in speed, at (pi, pe) already limited."""
    if basis_id == 1:
        ratio = pe / pi
        if pi <= pe:
            g2 = ratio * _psi_norm(pi / pe)
        else:
            g2 = -_psi_norm(pe / pi)
        g1 = ratio
    else:
        pr = pi / pe
        g1 = pr**_E_TR
        g2 = pr**_E_OV * math.sqrt(abs(pe - pi) / _DP)
    out = 0.0
    for kk in range(2):
        kidx = k if kk == 0 else k1
        wk = 1.0 - tk if kk == 0 else tk
        s = 0.0
        for c in range(3):
            a = (w00 * coef[((kidx * ni + i) * nj + j) * 3 + c]
                 + w01 * coef[((kidx * ni + i) * nj + j1) * 3 + c]
                 + w10 * coef[((kidx * ni + i1) * nj + j) * 3 + c]
                 + w11 * coef[((kidx * ni + i1) * nj + j1) * 3 + c])
            g = 1.0 if c == 0 else (g1 if c == 1 else g2)
            s += a * g
        if link == 1:
            r = 0.0 if s <= 0.0 else s / (1.0 + s)
        elif link == 2:
            r = math.exp(s if s < 0.0 else 0.0)
        else:
            r = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        out += wk * r
    return out


@njit(cache=True)
def eval_one(basis_id, link, rpm_g, ip_g, ep_g, coef, plo, lim, rgf_max, floor_rgf_point, rpm, ip, ep, pi, pe):
    """RGF and in-range flag at one point.

    coef is flat (n_rpm*n_ip*n_ep*3); plo flat (n_rpm*n_ip*n_ep), the lowest
    mapped P_int at each node; lim = [pi_lo, pi_hi, pe_lo, pe_hi]; rgf_max the
    output limit, fraction (inf: none); floor_rgf_point the pointwise floor,
    fraction (-inf: none): a P_int below a supported limit is kept, not flagged,
    where the model at it reads at most this.
    """
    if not (math.isfinite(rpm) and math.isfinite(ip) and math.isfinite(ep)
            and math.isfinite(pi) and math.isfinite(pe)):
        return math.nan, False
    rpm, f0 = _clamp(rpm, rpm_g[0], rpm_g[rpm_g.shape[0] - 1])
    ip, f1 = _clamp(ip, ip_g[0], ip_g[ip_g.shape[0] - 1])
    ep, f2 = _clamp(ep, ep_g[0], ep_g[ep_g.shape[0] - 1])
    pi, f3 = _clamp(pi, lim[0], lim[1])
    pe, f4 = _clamp(pe, lim[2], lim[3])
    ok = f0 and f1 and f2 and f3 and f4
    i, ti = _bracket(ip_g, ip)
    j, tj = _bracket(ep_g, ep)
    k, tk = _bracket(rpm_g, rpm)
    ni = ip_g.shape[0]
    nj = ep_g.shape[0]
    nk = rpm_g.shape[0]
    i1 = i + 1 if ni > 1 else i
    j1 = j + 1 if nj > 1 else j
    k1 = k + 1 if nk > 1 else k
    w00 = (1.0 - ti) * (1.0 - tj)
    w01 = (1.0 - ti) * tj
    w10 = ti * (1.0 - tj)
    w11 = ti * tj
    # lower P_int limit of the mapped domain, interpolated like the coefficients
    lo = 0.0
    for kk in range(2):
        kidx = k if kk == 0 else k1
        wk = 1.0 - tk if kk == 0 else tk
        lo += wk * (w00 * plo[(kidx * ni + i) * nj + j] + w01 * plo[(kidx * ni + i) * nj + j1]
                    + w10 * plo[(kidx * ni + i1) * nj + j] + w11 * plo[(kidx * ni + i1) * nj + j1])
    if pi < lo:
        lifted = False
        if floor_rgf_point > -math.inf and lo < lim[1] * _SUP:
            out = _value(basis_id, link, coef, ni, nj, k, k1, tk, i, i1, j, j1, w00, w01, w10, w11, pi, pe)
            lifted = out <= floor_rgf_point
        if not lifted:
            pi = lo
            ok = False
            out = _value(basis_id, link, coef, ni, nj, k, k1, tk, i, i1, j, j1, w00, w01, w10, w11, pi, pe)
    else:
        out = _value(basis_id, link, coef, ni, nj, k, k1, tk, i, i1, j, j1, w00, w01, w10, w11, pi, pe)
    if out > rgf_max:
        ok = False
    return out, ok


@njit(cache=True)
def eval_many(basis_id, link, rpm_g, ip_g, ep_g, coef, plo, lim, rgf_max, floor_rgf_point, rpm, ip, ep, pi, pe, out,
              ok):
    """Vectorised evaluation into out (float64) and ok (bool) arrays of the same length as the inputs."""
    for n in range(rpm.shape[0]):
        r, f = eval_one(basis_id, link, rpm_g, ip_g, ep_g, coef, plo, lim, rgf_max, floor_rgf_point, rpm[n], ip[n],
                        ep[n], pi[n], pe[n])
        out[n] = r
        ok[n] = f


def warm_up() -> None:
    """Compile (or load from the numba cache) both kernels on a 2x2x2 dummy table."""
    g = np.array([0.0, 1.0])
    coef = np.zeros(2 * 2 * 2 * 3)
    plo = np.ones(8)
    lim = np.array([1.0, 2.0, 1.0, 2.0])
    x = np.array([0.5])
    for fid in (0, 1):
        eval_one(fid, True, g, g, g, coef, plo, lim, math.inf, -math.inf, 0.5, 0.5, 0.5, 1.5, 1.5)
        eval_many(fid, True, g, g, g, coef, plo, lim, math.inf, -math.inf, x, x, x, x + 1, x + 1, np.empty(1),
                  np.empty(1, dtype=np.bool_))
