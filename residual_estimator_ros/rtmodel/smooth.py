"""Coefficients as a smooth low-order function of physical phaser quantities, tabulated finely.

Instead of one free (A0, A1, A2) per table node, each coefficient is a short sum of terms in
physical quantities of the operating point (rtmodel.overlap):

    A_c(rpm, phasers) = sum_m C[c, m] * phi_m(rpm, phasers),   c = 0, 1, 2

with terms such as the overlap time-area t = (overlap area integral / 0.01 m^2 deg) *
(2000 rpm / rpm), the trapped-volume ratio ve = V(EVC) / V(IVC), and the speed n = rpm / 2000.
The model stays linear in C, so the fit is one weighted least-squares problem over all points at
their exact speeds and phasers (no table node, no interpolation inside the fit; random points
anywhere in the domain are usable). The fitted function is then tabulated on a fine grid
(default 250 rpm x 5 deg x 5 deg) into an ordinary RtModel: the real-time evaluation, the C
export and the node do not change, and the tabulation error is part of every validation figure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .fit import FitData, _git_commit, error_stats
from .forms import basis, fit_weights, get_form, to_fit_space
from .model import RtModel
from .overlap import ValveGear

N_REF_RPM = 2000.0  # speed scale of the terms, rpm
OA_REF_M2DEG = 0.01  # overlap-area scale of the terms, m^2 crank deg

# Named variables a term may use (products with '*', e.g. "t*n"); "1" is the constant.
VARIABLES = ("n", "w", "oa", "t", "sqrt_t", "ve", "vr", "vp", "ip", "ep")


def variables(gear: ValveGear, rpm: np.ndarray, ip: np.ndarray, ep: np.ndarray) -> dict[str, np.ndarray]:
    """Dimensionless variables at each point: n = rpm/2000, w = 1/n, oa (overlap area / 0.01 m^2 deg),
    t = oa*w (time-area), sqrt_t, ve = V(EVC)/V(IVC), vr = (clearance + re-breathed volume) / V(IVC),
    vp = pushed-back volume / V(IVC), ip and ep = phaser / 100 deg."""
    rpm = np.asarray(rpm, dtype=np.float64)
    phys = [gear.at(a, b) for a, b in zip(np.asarray(ip, dtype=np.float64), np.asarray(ep, dtype=np.float64))]
    n = rpm / N_REF_RPM
    oa = np.array([p.overlap_area_m2deg for p in phys]) / OA_REF_M2DEG
    t = oa / n
    return {"n": n, "w": 1.0 / n, "oa": oa, "t": t, "sqrt_t": np.sqrt(t),
            "ve": np.array([p.v_evc_rel / p.v_ivc_rel for p in phys]),
            "vr": np.array([(p.v_clearance_rel + p.v_rebreathe_rel) / p.v_ivc_rel for p in phys]),
            "vp": np.array([p.v_pushback_rel / p.v_ivc_rel for p in phys]),
            "ip": np.asarray(ip, dtype=np.float64) / 100.0, "ep": np.asarray(ep, dtype=np.float64) / 100.0}


def term_values(terms: Sequence[str], var: dict[str, np.ndarray], size: int) -> np.ndarray:
    """Matrix (size, n_terms) of the terms ('1' or products of VARIABLES joined by '*')."""
    cols = []
    for term in terms:
        col = np.ones(size)
        if term != "1":
            for name in term.split("*"):
                if name not in var:
                    raise ValueError(f"unknown term variable {name!r} in {term!r}; choose from {VARIABLES}")
                col = col * var[name]
        cols.append(col)
    return np.column_stack(cols)


@dataclass
class SmoothSpec:
    """Terms of each coefficient (A0, A1, A2) and the regularisation."""

    terms: tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]
    ridge: float = 1e-8  # Tikhonov weight on the coefficients, relative to the data (dimensionless)
    name: str = ""

    def n_unknowns(self) -> int:
        return sum(len(t) for t in self.terms)


# Candidate term sets compared in docs/rtmodel.md (names used by `rgf rtmodel fit --smooth NAME`).
SPECS: dict[str, SmoothSpec] = {
    # physical: trapped gas ~ ve (and its speed trend), overlap backflow ~ time-area t
    "overlap": SmoothSpec((("1", "n", "t", "ve"), ("1", "ve", "n", "ve*n", "t"),
                           ("1", "t", "sqrt_t", "t*t", "n", "t*n")), name="overlap"),
    "overlap_rich": SmoothSpec((("1", "n", "t", "ve", "n*n", "t*t"),
                                ("1", "ve", "n", "ve*n", "t", "ve*ve", "n*n"),
                                ("1", "t", "sqrt_t", "t*t", "n", "t*n", "ve", "n*n")), name="overlap_rich"),
    # volume split between the ports: re-breathed (vr) and pushed-back (vp) volumes, plus time-area
    "split": SmoothSpec((("1", "vr", "vp", "n", "t"), ("1", "vr", "vp", "vr*n", "vp*n", "n"),
                         ("1", "t", "vp", "vr", "t*n", "n")), name="split"),
    "split_min": SmoothSpec((("1", "vr", "n"), ("1", "vr", "vp", "n"), ("1", "t", "vp")), name="split_min"),
    "split_rich": SmoothSpec((("1", "vr", "vp", "n", "t", "vr*vr", "vp*vp", "n*n"),
                              ("1", "vr", "vp", "vr*n", "vp*n", "n", "vr*vp", "t"),
                              ("1", "t", "vp", "vr", "t*n", "n", "sqrt_t", "vr*vp")), name="split_rich"),
    # non-physical baseline of the same size: quadratic polynomial in the cam angles and speed
    "cam_poly": SmoothSpec((("1", "n", "ip", "ep", "ip*ep", "n*n"),
                            ("1", "ip", "ep", "ip*ep", "ip*ip", "ep*ep", "n"),
                            ("1", "ip", "ep", "ip*ep", "ip*ip", "ep*ep", "n", "ip*n")), name="cam_poly"),
}


@dataclass
class SmoothFit:
    """Fitted smooth model: C per coefficient, and what it was fitted on."""

    form: str
    spec: SmoothSpec
    coef: list[np.ndarray]  # per coefficient c: C[c, :] over spec.terms[c]
    engine: str
    stats: dict[str, Any] = field(default_factory=dict)

    def coefficients(self, gear: ValveGear, rpm, ip, ep) -> np.ndarray:
        """(n, 3) coefficients A0..A2 at the points."""
        rpm = np.atleast_1d(np.asarray(rpm, dtype=np.float64))
        var = variables(gear, rpm, np.atleast_1d(ip), np.atleast_1d(ep))
        return np.column_stack([term_values(self.spec.terms[c], var, rpm.size) @ self.coef[c] for c in range(3)])

    def predict(self, gear: ValveGear, d: FitData) -> np.ndarray:
        """RGF of the smooth function itself (no tabulation) at the data points."""
        from .forms import link_scalar

        f = get_form(self.form)
        a = self.coefficients(gear, d.rpm, d.intake_phase_deg, d.exhaust_phase_deg)
        s = np.sum(a * basis(f, d.p_int_pa, d.p_exh_pa), axis=1)
        return np.array([link_scalar(f.form_id, float(v)) for v in s])


def fit_smooth(data: FitData, form: str, spec: SmoothSpec, gear: ValveGear) -> SmoothFit:
    """Weighted least squares of C on all points at their exact operating points."""
    f = get_form(form)
    if len(data) < spec.n_unknowns():
        raise ValueError(f"smooth fit: {len(data)} points for {spec.n_unknowns()} unknowns")
    g = basis(f, data.p_int_pa, data.p_exh_pa)
    var = variables(gear, data.rpm, data.intake_phase_deg, data.exhaust_phase_deg)
    blocks = [g[:, [c]] * term_values(spec.terms[c], var, len(data)) for c in range(3)]
    sw = np.sqrt(fit_weights(f, data.rgf))
    m = np.hstack(blocks) * sw[:, None]
    y = to_fit_space(f, data.rgf) * sw
    scale = np.sqrt(np.mean(m**2, axis=0))
    scale[scale == 0] = 1.0
    ms = m / scale
    if spec.ridge > 0:
        ms = np.vstack([ms, math.sqrt(spec.ridge * len(data)) * np.eye(ms.shape[1])])
        y = np.concatenate([y, np.zeros(ms.shape[1])])
    sol, _r, rank, _sv = np.linalg.lstsq(ms, y, rcond=None)
    if rank < ms.shape[1]:
        raise ValueError(f"smooth fit: rank {rank} < {ms.shape[1]} unknowns (terms not independent on these data)")
    sol = sol / scale
    out, k = [], 0
    for c in range(3):
        out.append(sol[k:k + len(spec.terms[c])])
        k += len(spec.terms[c])
    sf = SmoothFit(f.name, spec, out, gear.engine)
    sf.stats = {"in_sample_function": error_stats(sf.predict(gear, data) - data.rgf)}
    return sf


def tabulate(sf: SmoothFit, gear: ValveGear, data: FitData, rpm_axis: Sequence[float],
             ip_axis: Sequence[float], ep_axis: Sequence[float],
             provenance: dict[str, Any] | None = None) -> RtModel:
    """RtModel whose tables hold the smooth function at every node of the given axes.

    The pressure ranges are those of the fitted data; the lower P_int limit is the lowest fitted
    P_int at every node here (rtmodel.domain replaces it by a per-node limit from the fit points)."""
    rr, ii, ee = np.meshgrid(rpm_axis, ip_axis, ep_axis, indexing="ij")
    a = sf.coefficients(gear, rr.ravel(), ii.ravel(), ee.ravel()).reshape(rr.shape + (3,))
    p_lo, p_hi = float(data.p_int_pa.min()), float(data.p_int_pa.max())
    model = RtModel(form=sf.form, rpm=np.asarray(rpm_axis, float), intake_phase_deg=np.asarray(ip_axis, float),
                    exhaust_phase_deg=np.asarray(ep_axis, float), coef=a, p_int_range_pa=(p_lo, p_hi),
                    p_exh_range_pa=(float(data.p_exh_pa.min()), float(data.p_exh_pa.max())), engine=sf.engine)
    pred, _ok = model.evaluate_many(data.rpm, data.intake_phase_deg, data.exhaust_phase_deg,
                                    data.p_int_pa, data.p_exh_pa)
    prov = dict(provenance or {})
    prov["fit"] = {"method": "smooth", "form": sf.form, "terms": [list(t) for t in sf.spec.terms],
                   "term_coefficients": [c.tolist() for c in sf.coef], "ridge": sf.spec.ridge,
                   "spec": sf.spec.name, "n_ref_rpm": N_REF_RPM, "oa_ref_m2deg": OA_REF_M2DEG,
                   "n_points_used": len(data), "stats_in_sample": error_stats(pred - data.rgf),
                   **sf.stats, "code_commit": _git_commit()}
    model.provenance = prov
    model.calibration_id = f"{sf.engine or 'engine'}-{sf.form}-{model.content_hash()}"
    return model


def axis(lo: float, hi: float, step: float) -> list[float]:
    """Evenly spaced axis from lo to hi (both included) with about the given step."""
    n = max(1, int(round((hi - lo) / step)))
    return [float(v) for v in np.linspace(lo, hi, n + 1)]
