"""Regression forms of the real-time model: RGF as an analytic function of A0..A2, P_int, P_exh.

Every form is *linear in its coefficients* in a "fit space" s:

    s = A0*g0(P_int, P_exh) + A1*g1(P_int, P_exh) + A2*g2(P_int, P_exh)
    RGF = link(s)

Linearity keeps the per-cell regression an ordinary (weighted) least-squares
problem and makes bilinear interpolation of the coefficient tables identical
to bilinear interpolation of s at fixed pressures.

Candidates (compared on data in docs/rtmodel.md):

``fox``
    The Fox-Cheng-Heywood (1993) shape, RGF space, with a free constant:
    g = (1, (Pi/Pe)^-0.74, (Pi/Pe)^-0.87 * sqrt(|Pe-Pi| / 100 kPa)).
    At fixed speed and phasers Fox's OF/N and phi/r_c are constants, so his
    two terms become A1 and A2.
``fox_ratio``
    The same basis in the ratio space s = M_resid / M_fresh = RGF / (1 - RGF);
    the ratio of masses, not the fraction, is what scales with pressure ratio.
``flow`` / ``flow_ratio``
    Physical basis in ratio space: burned gas trapped at EVC scales with
    P_exh / P_int relative to the fresh charge (temperatures fixed at a given
    speed and cam position, absorbed in A1), and the mass pushed back through
    the overlap scales with the compressible orifice flow function Psi of the
    pressure ratio (choked below the critical ratio), again per unit fresh
    charge: g = (1, Pe/Pi, (Pe/Pi) * Psi(Pi/Pe)); for Pi > Pe the overlap flow
    runs forward (scavenging) and g2 = -Psi(Pe/Pi). ``flow`` uses it in RGF
    space (RGF = M_resid / M_trap with M_trap ~ P_int V_ivc / R T_ivc),
    ``flow_ratio`` in the ratio space.
``flow_log``
    The same basis with a log link, ln RGF = s: RGF then grows geometrically between
    table nodes, as it does with overlap (each degree of overlap adds about the same
    fraction of backflow), where bilinear interpolation of RGF itself lays a chord above the
    convex RGF(phase) curve.

Pressures are in Pa. The link clips RGF to [0, 1] so a fitted form cannot
report a negative or super-unity fraction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FOX_EXP_OVERLAP = -0.87  # Fox et al. 1993, exponent of (p_i/p_e) in the overlap term
FOX_EXP_TRAPPED = -0.74  # Fox et al. 1993, exponent of (p_i/p_e) in the compression-ratio term
DP_REF_PA = 1.0e5  # pressure difference scale of the sqrt(dp) term, Pa (keeps A2 O(0.1))
GAMMA_BACKFLOW = 1.30  # ratio of specific heats of hot burned gas in the overlap flow (engineering choice)


@dataclass(frozen=True)
class Form:
    """One regression form: numeric id (used by the compiled kernels and the C export), name, link."""

    form_id: int
    name: str
    basis_id: int  # 0: Fox basis, 1: trapped + overlap-flow basis
    link: str  # "rgf": RGF = s; "ratio": RGF = s / (1 + s); "log": RGF = exp(s)
    description: str


FORMS: dict[str, Form] = {
    "fox": Form(0, "fox", 0, "rgf", "Fox 1993 basis, RGF space, with constant"),
    "fox_ratio": Form(1, "fox_ratio", 0, "ratio", "Fox 1993 basis, residual-to-fresh mass ratio space"),
    "flow_ratio": Form(2, "flow_ratio", 1, "ratio", "trapped (Pe/Pi) + compressible overlap flow, ratio space"),
    "flow": Form(3, "flow", 1, "rgf", "trapped (Pe/Pi) + compressible overlap flow, RGF space"),
    "flow_log": Form(4, "flow_log", 1, "log", "trapped (Pe/Pi) + compressible overlap flow, log-RGF space"),
}
LINK_CODE = {"rgf": 0, "ratio": 1, "log": 2}   # as the numba kernels and the C export take it
RGF_LOG_FLOOR = 1e-4   # smallest RGF the log link is fitted to (ln 0 does not exist)
FORM_BY_ID: dict[int, Form] = {f.form_id: f for f in FORMS.values()}


def get_form(name: str) -> Form:
    """The form called ``name``; a clear error listing the choices otherwise."""
    try:
        return FORMS[name]
    except KeyError:
        raise ValueError(f"unknown regression form {name!r}; choose one of {sorted(FORMS)}") from None


def _psi_consts(gamma: float) -> tuple[float, float, float]:
    r_crit = (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))
    k = 2.0 / (gamma - 1.0)
    psi_c = math.sqrt(k * (r_crit ** (2.0 / gamma) - r_crit ** ((gamma + 1.0) / gamma)))
    return r_crit, k, psi_c


_PSI_CONSTS = {GAMMA_BACKFLOW: _psi_consts(GAMMA_BACKFLOW)}


def _psi_norm(r: float, gamma: float) -> float:
    """Compressible orifice flow function at downstream/upstream pressure ratio r, 1.0 when choked.

    Psi = sqrt(2/(g-1) (r^(2/g) - r^((g+1)/g))), normalised by its choked value;
    mass flow = Cd A p_up / sqrt(R T_up) * sqrt(g) * Psi_choked * Psi.
    """
    c = _PSI_CONSTS.get(gamma)
    if c is None:
        c = _PSI_CONSTS[gamma] = _psi_consts(gamma)
    r_crit, k, psi_c = c
    rr = r if r > r_crit else r_crit
    if rr >= 1.0:
        return 0.0
    return math.sqrt(k * (rr ** (2.0 / gamma) - rr ** ((gamma + 1.0) / gamma))) / psi_c


def basis_scalar(basis_id: int, p_int_pa: float, p_exh_pa: float) -> tuple[float, float, float]:
    """Basis (g0, g1, g2) of basis family ``basis_id`` at one pressure pair (mirrors the numba and C code)."""
    if basis_id == 0:
        pr = p_int_pa / p_exh_pa
        g1 = pr**FOX_EXP_TRAPPED
        g2 = pr**FOX_EXP_OVERLAP * math.sqrt(abs(p_exh_pa - p_int_pa) / DP_REF_PA)
        return 1.0, g1, g2
    if basis_id == 1:
        ratio = p_exh_pa / p_int_pa
        if p_int_pa <= p_exh_pa:
            g2 = ratio * _psi_norm(p_int_pa / p_exh_pa, GAMMA_BACKFLOW)
        else:
            g2 = -_psi_norm(p_exh_pa / p_int_pa, GAMMA_BACKFLOW)
        return 1.0, ratio, g2
    raise ValueError(f"unknown basis id {basis_id}")


def basis(form: Form | str, p_int_pa: np.ndarray, p_exh_pa: np.ndarray) -> np.ndarray:
    """Basis matrix, shape (n, 3), for arrays of pressures in Pa."""
    f = get_form(form) if isinstance(form, str) else form
    pi = np.asarray(p_int_pa, dtype=np.float64).ravel()
    pe = np.asarray(p_exh_pa, dtype=np.float64).ravel()
    if pi.shape != pe.shape:
        raise ValueError("p_int_pa and p_exh_pa must have the same length")
    return np.array([basis_scalar(f.basis_id, a, b) for a, b in zip(pi, pe)], dtype=np.float64).reshape(-1, 3)


def link_scalar(form_id: int, s: float) -> float:
    """RGF from the fit-space value s (clipped to [0, 1])."""
    link = FORM_BY_ID[form_id].link
    if link == "ratio":
        if s <= 0.0:
            return 0.0
        return s / (1.0 + s)
    if link == "log":
        return math.exp(min(s, 0.0))
    return min(max(s, 0.0), 1.0)


def to_fit_space(form: Form, rgf: np.ndarray) -> np.ndarray:
    """Inverse link: fit-space target for measured RGF (fractions, must be in [0, 1))."""
    rgf = np.asarray(rgf, dtype=np.float64)
    if form.link == "ratio":
        return rgf / (1.0 - rgf)
    if form.link == "log":
        return np.log(np.maximum(rgf, RGF_LOG_FLOOR))
    return rgf.copy()


def fit_weights(form: Form, rgf: np.ndarray) -> np.ndarray:
    """Least-squares row weights so that fit-space residuals count as RGF-space residuals.

    For the ratio link dRGF/ds = 1/(1+s)^2 = (1-RGF)^2, so a fit-space error
    e_s is an RGF error of about (1-RGF)^2 e_s (first order).
    """
    rgf = np.asarray(rgf, dtype=np.float64)
    if form.link == "ratio":
        return (1.0 - rgf) ** 2
    if form.link == "log":
        return np.maximum(rgf, RGF_LOG_FLOOR)      # dRGF/ds = RGF
    return np.ones_like(rgf)
