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
    # split_rich plus the second-order terms of the volume shares and the time-area (issue 11 item 3c:
    # the residuals' trend with overlap at the low- and high-overlap ends)
    "split_quad": SmoothSpec((("1", "vr", "vp", "n", "t", "vr*vr", "vp*vp", "n*n", "vr*vp", "t*t"),
                              ("1", "vr", "vp", "vr*n", "vp*n", "n", "vr*vp", "t", "vr*vr", "vp*vp"),
                              ("1", "t", "vp", "vr", "t*n", "n", "sqrt_t", "vr*vp", "t*t", "vp*vp", "vr*vr")),
                             name="split_quad"),
    # non-physical baseline of the same size: quadratic polynomial in the cam angles and speed
    "cam_poly": SmoothSpec((("1", "n", "ip", "ep", "ip*ep", "n*n"),
                            ("1", "ip", "ep", "ip*ep", "ip*ip", "ep*ep", "n"),
                            ("1", "ip", "ep", "ip*ep", "ip*ip", "ep*ep", "n", "ip*n")), name="cam_poly"),
}


@dataclass
class SmoothFit:
    """Fitted smooth model: C per coefficient, and what it was fitted on.

    A local-in-speed fit (``fit_smooth(..., local=LocalSpeed(...))``) holds one C per speed node
    (``coef_nodes``, at ``rpm_nodes``); between nodes C is interpolated linearly in speed, which is
    what the tabulated table model does with the coefficients it holds at those speeds."""

    form: str
    spec: SmoothSpec
    coef: list[np.ndarray]  # per coefficient c: C[c, :] over spec.terms[c] (local fit: at the first node)
    engine: str
    stats: dict[str, Any] = field(default_factory=dict)
    rpm_nodes: np.ndarray | None = None  # local fit: speeds of the node fits, rpm (increasing)
    coef_nodes: list[list[np.ndarray]] | None = None  # local fit: per node, C per coefficient
    bandwidth_rpm: float | None = None  # local fit: Gaussian kernel width in speed, rpm

    def _coef_at(self, coef: list[np.ndarray], var: dict[str, np.ndarray], size: int) -> np.ndarray:
        return np.column_stack([term_values(self.spec.terms[c], var, size) @ coef[c] for c in range(3)])

    def coefficients(self, gear: ValveGear, rpm, ip, ep) -> np.ndarray:
        """(n, 3) coefficients A0..A2 at the points."""
        rpm = np.atleast_1d(np.asarray(rpm, dtype=np.float64))
        var = variables(gear, rpm, np.atleast_1d(ip), np.atleast_1d(ep))
        if self.coef_nodes is None:
            return self._coef_at(self.coef, var, rpm.size)
        nodes = np.asarray(self.rpm_nodes, dtype=np.float64)
        a_nodes = np.stack([self._coef_at(c, var, rpm.size) for c in self.coef_nodes])  # (node, point, 3)
        x = np.clip(rpm, nodes[0], nodes[-1])
        j = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, max(nodes.size - 2, 0))
        if nodes.size == 1:
            return a_nodes[0]
        u = ((x - nodes[j]) / (nodes[j + 1] - nodes[j]))[:, None]
        k = np.arange(rpm.size)
        return (1.0 - u) * a_nodes[j, k] + u * a_nodes[j + 1, k]

    def predict(self, gear: ValveGear, d: FitData) -> np.ndarray:
        """RGF of the smooth function itself (no tabulation) at the data points."""
        from .forms import link_scalar

        f = get_form(self.form)
        a = self.coefficients(gear, d.rpm, d.intake_phase_deg, d.exhaust_phase_deg)
        s = np.sum(a * basis(f, d.p_int_pa, d.p_exh_pa), axis=1)
        return np.array([link_scalar(f.form_id, float(v)) for v in s])


@dataclass(frozen=True)
class LocalSpeed:
    """Local-in-speed fitting: one fit of the term set per speed node, the points weighted by a
    Gaussian kernel in speed, so the coefficients can follow speed-dependent wave tuning (the
    intake and exhaust pipes' resonances move with speed) while staying smooth in the phasers."""

    rpm_nodes: tuple[float, ...]  # speeds of the node fits, rpm (the tabulation's speed axis)
    bandwidth_rpm: float  # kernel standard deviation in speed, rpm (> 0)


def _solve(m: np.ndarray, y: np.ndarray, ridge: float, n_eff: float) -> tuple[np.ndarray, int]:
    """Column-scaled ridge least squares of the (already weighted) system; solution and rank."""
    scale = np.sqrt(np.mean(m**2, axis=0))
    scale[scale == 0] = 1.0
    ms = m / scale
    if ridge > 0:
        ms = np.vstack([ms, math.sqrt(ridge * n_eff) * np.eye(ms.shape[1])])
        y = np.concatenate([y, np.zeros(ms.shape[1])])
    sol, _r, rank, _sv = np.linalg.lstsq(ms, y, rcond=None)
    return sol / scale, int(rank)


def _split(sol: np.ndarray, spec: SmoothSpec) -> list[np.ndarray]:
    out, k = [], 0
    for c in range(3):
        out.append(sol[k:k + len(spec.terms[c])])
        k += len(spec.terms[c])
    return out


def fit_smooth(data: FitData, form: str, spec: SmoothSpec, gear: ValveGear,
               local: LocalSpeed | None = None) -> SmoothFit:
    """Weighted least squares of C on all points at their exact operating points (``local``: one
    such fit per speed node with the points' weights times a Gaussian kernel in speed)."""
    f = get_form(form)
    if len(data) < spec.n_unknowns():
        raise ValueError(f"smooth fit: {len(data)} points for {spec.n_unknowns()} unknowns")
    if local is not None and (not local.rpm_nodes or not local.bandwidth_rpm > 0
                              or np.any(np.diff(local.rpm_nodes) <= 0)):
        raise ValueError(f"smooth fit: bad local-in-speed setting {local}")
    g = basis(f, data.p_int_pa, data.p_exh_pa)
    var = variables(gear, data.rpm, data.intake_phase_deg, data.exhaust_phase_deg)
    blocks = [g[:, [c]] * term_values(spec.terms[c], var, len(data)) for c in range(3)]
    m = np.hstack(blocks)
    y = to_fit_space(f, data.rgf)
    w = fit_weights(f, data.rgf)
    kernels = [np.ones(len(data))] if local is None else [
        np.exp(-0.5 * ((data.rpm - r) / local.bandwidth_rpm) ** 2) for r in local.rpm_nodes]
    sols = []
    for k in kernels:
        sw = np.sqrt(w * k)
        sol, rank = _solve(m * sw[:, None], y * sw, spec.ridge, float(np.sum(k)))
        if rank < m.shape[1]:
            raise ValueError(f"smooth fit: rank {rank} < {m.shape[1]} unknowns (terms not independent on these data)")
        sols.append(_split(sol, spec))
    sf = SmoothFit(f.name, spec, sols[0], gear.engine)
    if local is not None:
        sf.rpm_nodes = np.asarray(local.rpm_nodes, dtype=np.float64)
        sf.coef_nodes = sols
        sf.bandwidth_rpm = float(local.bandwidth_rpm)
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
                   **({} if sf.coef_nodes is None else {"local_speed": {
                       "bandwidth_rpm": sf.bandwidth_rpm, "rpm_nodes": sf.rpm_nodes.tolist(),
                       "kernel": "gaussian in speed, std bandwidth_rpm",
                       "term_coefficients_per_node": [[c.tolist() for c in cn] for cn in sf.coef_nodes]}}),
                   **sf.stats, "code_commit": _git_commit()}
    model.provenance = prov
    model.calibration_id = f"{sf.engine or 'engine'}-{sf.form}-{model.content_hash()}"
    return model


def axis(lo: float, hi: float, step: float) -> list[float]:
    """Evenly spaced axis from lo to hi (both included) with about the given step."""
    n = max(1, int(round((hi - lo) / step)))
    return [float(v) for v in np.linspace(lo, hi, n + 1)]
