"""Pegging of relative (piezo) cylinder pressure and the compression polytropic exponent.

polyC is the exponent n of p V^n = const over a compression window, from a
least-squares fit of ln p against ln V (docs/method.md §2.2: 30 deg starting 90 deg
BTDC). Adding an offset dp to the trace changes polyC monotonically (a larger
absolute level means a smaller relative pressure rise for the same volume
ratio), so the "polyC pegging" offset that makes the measured polyC equal a
target (the simulation's) is a one-dimensional root.

Classic methods, for comparison (docs/method.md §2.3): pressure at intake BDC equal to
the mean intake manifold pressure; mean pressure over an exhaust-stroke window
equal to the mean exhaust pressure; a known offset (absolute transducer).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

POLYC_START_DEG = -90.0
POLYC_LENGTH_DEG = 30.0


def _window(theta_deg: np.ndarray, start_deg: float, length_deg: float) -> np.ndarray:
    sel = (theta_deg >= start_deg - 1e-9) & (theta_deg <= start_deg + length_deg + 1e-9)
    if np.count_nonzero(sel) < 3:
        raise ValueError(f"trace does not cover the window {start_deg}..{start_deg + length_deg} deg")
    return sel


def polytropic_exponent(
    theta_deg: np.ndarray,
    p_pa: np.ndarray,
    v_m3: np.ndarray,
    start_deg: float = POLYC_START_DEG,
    length_deg: float = POLYC_LENGTH_DEG,
) -> float:
    """Polytropic exponent n (p V^n = const) by log-log regression over the window (deg)."""
    th = np.asarray(theta_deg, dtype=float)
    sel = _window(th, start_deg, length_deg)
    p = np.asarray(p_pa, dtype=float)[sel]
    if np.any(p <= 0.0):
        return float("nan")
    x = np.log(np.asarray(v_m3, dtype=float)[sel])
    y = np.log(p)
    xm = x - x.mean()
    return float(-np.dot(xm, y - y.mean()) / np.dot(xm, xm))


def polyc_peg_offset(
    theta_deg: np.ndarray,
    p_rel_pa: np.ndarray,
    v_m3: np.ndarray,
    target_polyc: float,
    start_deg: float = POLYC_START_DEG,
    length_deg: float = POLYC_LENGTH_DEG,
    max_offset_pa: float = 1.0e6,
) -> float:
    """Offset dp (Pa) such that polyC(p_rel + dp) equals ``target_polyc``.

    Raises ValueError when no offset in the physical range gives the target
    (e.g. a target polyC the trace's shape cannot reach).
    """
    th = np.asarray(theta_deg, dtype=float)
    sel = _window(th, start_deg, length_deg)
    p = np.asarray(p_rel_pa, dtype=float)
    lo = -float(np.min(p[sel])) + 1.0      # keep the window's absolute pressure positive
    hi = lo + max_offset_pa

    def f(dp: float) -> float:
        return polytropic_exponent(th, p + dp, v_m3, start_deg, length_deg) - target_polyc

    # lo makes the smallest sample 1 Pa: the exponent there is huge, so f(lo) > 0
    # for any sensible target; probe upward for the sign change.
    a = lo + 0.5 * 1e3
    fa = f(a)
    if not np.isfinite(fa) or fa < 0.0:
        raise ValueError(f"target polyC {target_polyc:.4f} above what the trace can give")
    b = a
    fb = fa
    while fb > 0.0:
        b = a + 2.0 * (b - a) + 1e3
        if b > hi:
            raise ValueError(f"target polyC {target_polyc:.4f} below what the trace can give")
        fb = f(b)
    return float(brentq(f, a, b, xtol=1e-3, rtol=1e-12))


def peg_offset_bdc_map(
    theta_deg: np.ndarray, p_rel_pa: np.ndarray, map_pa: float,
    theta_bdc_deg: float = -180.0, half_width_deg: float = 2.0,
) -> float:
    """Offset making the mean pressure within +/-half_width of intake BDC equal MAP (Pa)."""
    th = np.asarray(theta_deg, dtype=float)
    sel = _window(th, theta_bdc_deg - half_width_deg, 2.0 * half_width_deg)
    return float(map_pa - np.mean(np.asarray(p_rel_pa, dtype=float)[sel]))


def peg_offset_exhaust_window(
    theta_deg: np.ndarray, p_rel_pa: np.ndarray, p_exh_pa: float,
    window_deg: tuple[float, float] = (270.0, 330.0),
) -> float:
    """Offset making the mean pressure over an exhaust-stroke window equal the exhaust pressure (Pa)."""
    th = np.asarray(theta_deg, dtype=float)
    sel = _window(th, window_deg[0], window_deg[1] - window_deg[0])
    return float(p_exh_pa - np.mean(np.asarray(p_rel_pa, dtype=float)[sel]))
