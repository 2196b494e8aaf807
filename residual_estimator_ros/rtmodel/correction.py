"""Regularised correction of a tabulated calibration: a coarse table of local offsets on top of it.

The smooth form (rtmodel.smooth) has a few dozen coefficients for the whole domain; what it cannot
follow stays in its residuals as regional biases (docs/rtmodel.md, "Local fitting and correction").
The correction is one offset per node of a coarse (speed, intake, exhaust) grid, interpolated
trilinearly, added to the fine table's A0 (the form's constant term, basis g0 = 1 for every form,
so the offset shifts the fit space: in the log link a relative change of RGF, in the linear link
an absolute one). It is fitted to the model's fit-space residuals at the fit points, weighted as the
form's own fit (RGF units), with neighbour smoothing (``smooth``: differences between adjacent coarse
nodes) and a ridge towards zero (``ridge``): where the fit points are thin the correction stays
near zero and near its neighbours, i.e. the smooth model is kept. The run-time path, the C export
and the node are unchanged (the correction lives in the table's A0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as sparse_linalg

from .fit import FitData, error_stats
from .forms import basis, fit_weights, get_form, to_fit_space
from .model import RtModel


@dataclass(frozen=True)
class CorrectionSpec:
    """Coarse correction grid (nodes per axis over the table's range) and its regularisation."""

    n_rpm: int = 3
    n_intake: int = 3
    n_exhaust: int = 3
    smooth: float = 1.0  # weight of neighbour differences, relative to the data (dimensionless)
    ridge: float = 1e-2  # weight of the offsets themselves (towards the uncorrected model), relative
    # which coefficients get a coarse offset table: (0,) the constant term; (0, 1) also the trapped-gas
    # term A1 (basis g1 = Pe/Pi in the flow forms), i.e. a local correction that changes with the pressures
    coefficients: tuple[int, ...] = (0,)

    def label(self) -> str:
        base = f"{self.n_rpm}x{self.n_intake}x{self.n_exhaust}/smooth {self.smooth:g}/ridge {self.ridge:g}"
        return base if self.coefficients == (0,) else base + "/on " + "+".join(f"A{c}" for c in self.coefficients)


def _hat_weights(x: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """(n, n_nodes) linear-interpolation weights of x on the nodes (x clipped to their range)."""
    x = np.clip(x, nodes[0], nodes[-1])
    j = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    u = (x - nodes[j]) / (nodes[j + 1] - nodes[j])
    w = np.zeros((x.size, nodes.size))
    w[np.arange(x.size), j] = 1.0 - u
    w[np.arange(x.size), j + 1] = u
    return w


def _trilinear(axes: list[np.ndarray], rpm, ip, ep) -> np.ndarray:
    """(n, n_r * n_i * n_e) trilinear weights of the points on the coarse grid (C order)."""
    wr, wi, we = (_hat_weights(np.asarray(v, dtype=np.float64), a) for v, a in zip((rpm, ip, ep), axes))
    return np.einsum("pa,pb,pc->pabc", wr, wi, we).reshape(wr.shape[0], -1)


def _differences(shape: tuple[int, int, int]) -> sparse.csr_matrix:
    """Rows (node - neighbour) along each axis of the coarse grid (sparse: two entries a row)."""
    idx = np.arange(int(np.prod(shape))).reshape(shape)
    lo = np.concatenate([np.moveaxis(idx, ax, 0)[:-1].ravel() for ax in range(3)])
    hi = np.concatenate([np.moveaxis(idx, ax, 0)[1:].ravel() for ax in range(3)])
    rows = np.repeat(np.arange(lo.size), 2)
    vals = np.tile([1.0, -1.0], lo.size)
    return sparse.csr_matrix((vals, (rows, np.column_stack([lo, hi]).ravel())), shape=(lo.size, idx.size))


def _solve_regularised(a: np.ndarray, y: np.ndarray, d: sparse.csr_matrix, smooth_w: float,
                       ridge_w: float) -> np.ndarray:
    """x minimising |a x - y|^2 + smooth_w |d x|^2 + ridge_w |x|^2.

    Solved by its normal equations, sparse: each row of ``a`` touches the 8 coarse nodes around a
    point per block, so the normal matrix is banded, and with ridge_w > 0 it is positive definite. A
    dense least-squares solve of the stacked system cost seconds per candidate at the finer grids
    (thousands of unknowns); this costs milliseconds and agrees with it to round-off (test_rt_correction).
    """
    a_s = sparse.csr_matrix(a)
    normal = a_s.T @ a_s + smooth_w * (d.T @ d) + ridge_w * sparse.identity(a.shape[1], format="csr")
    return np.asarray(sparse_linalg.spsolve(normal.tocsc(), a_s.T @ y))


def fit_correction(model: RtModel, data: FitData, spec: CorrectionSpec) -> RtModel:
    """Copy of the table model with the coarse correction (fitted to ``data``) added to its A0."""
    if min(spec.n_rpm, spec.n_intake, spec.n_exhaust) < 2 or spec.smooth < 0 or spec.ridge <= 0:
        raise ValueError(f"correction: needs >= 2 nodes per axis, smooth >= 0 and ridge > 0 ({spec})")
    coefs = spec.coefficients
    if not coefs or len(set(coefs)) != len(coefs) or not set(coefs) <= {0, 1, 2}:
        raise ValueError(f"correction: coefficients must be distinct indices of A0..A2, not {coefs}")
    f = get_form(model.form)
    axes = [np.linspace(a[0], a[-1], n) for a, n in ((model.rpm, spec.n_rpm), (model.intake_phase_deg,
                                                                              spec.n_intake),
                                                      (model.exhaust_phase_deg, spec.n_exhaust))]
    pred, _ok = model.evaluate_many(data.rpm, data.intake_phase_deg, data.exhaust_phase_deg, data.p_int_pa,
                                    data.p_exh_pa)
    if np.any(~np.isfinite(pred)) or (f.link == "ratio" and np.any(pred >= 1.0)):
        raise ValueError("correction: the model gives no finite fit-space value at some fit points")
    r = to_fit_space(f, data.rgf) - to_fit_space(f, pred)
    sw = np.sqrt(fit_weights(f, data.rgf))
    w = _trilinear(axes, data.rpm, data.intake_phase_deg, data.exhaust_phase_deg)
    g = basis(f, data.p_int_pa, data.p_exh_pa)
    # an offset table per corrected coefficient c, seen at a point through the form's basis g_c; each
    # block scaled by its basis' rms so that one smoothing and ridge weight fit every block
    gs = [float(np.sqrt(np.mean(g[:, c] ** 2))) or 1.0 for c in coefs]
    wc = np.hstack([w * (g[:, [c]] / s_c) for c, s_c in zip(coefs, gs)])
    n, nb = len(data), len(coefs)
    d1 = _differences(tuple(a.size for a in axes))
    d = sparse.kron(sparse.identity(nb), d1, format="csr")
    sol = _solve_regularised(wc * sw[:, None], r * sw, d, spec.smooth * n / max(d1.shape[0], 1),
                             spec.ridge * n / w.shape[1])
    cs = [sol[k * w.shape[1]:(k + 1) * w.shape[1]] / s_c for k, s_c in enumerate(gs)]
    rr, ii, ee = np.meshgrid(model.rpm, model.intake_phase_deg, model.exhaust_phase_deg, indexing="ij")
    wn = _trilinear(axes, rr.ravel(), ii.ravel(), ee.ravel())
    coef = model.coef.copy()
    for c, off in zip(coefs, cs):
        coef[..., c] += (wn @ off).reshape(rr.shape)
    out = RtModel(form=model.form, rpm=model.rpm, intake_phase_deg=model.intake_phase_deg,
                  exhaust_phase_deg=model.exhaust_phase_deg, coef=coef, p_int_range_pa=model.p_int_range_pa,
                  p_exh_range_pa=model.p_exh_range_pa, engine=model.engine, provenance=dict(model.provenance),
                  p_int_min_pa=model.p_int_min_pa, rgf_max=model.rgf_max, floor_rgf_point=model.floor_rgf_point)
    pred2, _ok = out.evaluate_many(data.rpm, data.intake_phase_deg, data.exhaust_phase_deg, data.p_int_pa,
                                   data.p_exh_pa)
    out.provenance["correction"] = correction_summary(spec, axes, cs, pred - data.rgf, pred2 - data.rgf)
    out.calibration_id = f"{model.engine or 'engine'}-{model.form}-{out.content_hash()}"
    return out


def correction_summary(spec: CorrectionSpec, axes: list[np.ndarray], cs: list[np.ndarray], err_before: np.ndarray,
                       err_after: np.ndarray) -> dict[str, Any]:
    if spec.coefficients == (0,):  # the layout of the calibrations made before offsets on A1/A2 existed
        offsets, added = cs[0].tolist(), "A0 of every table node (trilinear in the coarse grid)"
    else:
        offsets = {f"A{c}": o.tolist() for c, o in zip(spec.coefficients, cs)}
        added = ", ".join(f"A{c}" for c in spec.coefficients) + " of every table node (trilinear in the coarse grid)"
    return {"spec": spec.label(), "axes": [a.tolist() for a in axes], "offsets_fit_space": offsets,
            "added_to": added,
            "in_sample_before": error_stats(err_before), "in_sample_after": error_stats(err_after)}


# `rgf rtmodel fit --correction auto` chooses among these on validation: offsets on A0 alone, and (issue
# 11, session 7) finer grids with offsets on A0 and A1, a local correction that changes with Pe/Pi
CANDIDATES: tuple[CorrectionSpec | None, ...] = (None, *(
    CorrectionSpec(*n, smooth=s) for n in ((3, 3, 3), (3, 5, 5), (5, 5, 5), (5, 7, 7)) for s in (0.1, 1.0, 10.0)), *(
    CorrectionSpec(*n, smooth=s, coefficients=(0, 1)) for n in ((5, 7, 7), (7, 10, 11), (9, 13, 15))
    for s in (1.0, 3.0, 10.0)))
