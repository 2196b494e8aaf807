"""Regression of the coefficient tables from mapping data.

At each calibrated speed all nodes of the (intake, exhaust) phase table are
fitted together in one weighted linear least-squares problem:

* data rows: the model's own prediction at the point - bilinear weights of the
  four surrounding nodes times the form's basis - minus the fit-space target.
  A point need not sit on a node; the fit minimises the error of the
  interpolated model, not of each node alone. Rows are weighted so fit-space
  errors count as RGF errors (forms.fit_weights).
* smoothing rows: lam * (A_node - A_neighbour) * rms(basis) for every pair of
  neighbouring nodes and every coefficient, in RGF-equivalent units. With
  enough data at a node (>= 3 distinct pressure points) the data rows dominate
  and the penalty changes little; where data are thin or missing the penalty
  fills the undetermined directions from the neighbours (a discrete harmonic
  interpolation), so no node is left undetermined.

Data must lie at the calibrated speeds (the model interpolates in speed on the
RGF output, so off-speed data cannot be attributed to one table).
"""

from __future__ import annotations

import math
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .forms import basis, fit_weights, get_form, to_fit_space
from .model import RtModel, _bracket

MIN_POINTS_PER_NODE = 3.0  # bilinear support below which a node counts as "thin" (3 coefficients)


@dataclass
class FitData:
    """Mapping data in arrays: rpm, crank deg, achieved Pa, true RGF fraction."""

    rpm: np.ndarray
    intake_phase_deg: np.ndarray
    exhaust_phase_deg: np.ndarray
    p_int_pa: np.ndarray
    p_exh_pa: np.ndarray
    rgf: np.ndarray
    keys: list[str] | None = None  # sweep keys of the requested points (from records), for membership checks

    def __len__(self) -> int:
        return int(self.rgf.size)

    @classmethod
    def from_records(cls, records: Sequence[dict[str, Any]]) -> "FitData":
        """Usable (ok) sweep records; the last ok record of a key wins."""
        by_key: dict[str, dict[str, Any]] = {}
        for r in records:
            if r.get("ok") and r.get("type", "point") == "point":
                by_key[r["key"]] = r
        rs = list(by_key.values())
        f = lambda k: np.array([r["point"][k] for r in rs], dtype=np.float64)  # noqa: E731
        return cls(f("rpm"), f("intake_phase_deg"), f("exhaust_phase_deg"),
                   np.array([r["p_int_pa"] for r in rs], dtype=np.float64),
                   np.array([r["p_exh_pa"] for r in rs], dtype=np.float64),
                   np.array([r["rgf"] for r in rs], dtype=np.float64), [r["key"] for r in rs])

    def subset(self, mask: np.ndarray) -> "FitData":
        mask = np.asarray(mask)
        keys = None if self.keys is None else [k for k, m in zip(self.keys, mask) if m]
        return FitData(*(getattr(self, k)[mask] for k in
                         ("rpm", "intake_phase_deg", "exhaust_phase_deg", "p_int_pa", "p_exh_pa", "rgf")), keys)


def error_stats(err: np.ndarray) -> dict[str, float]:
    """Error statistics in RGF fraction: n, mean, std, rms, max_abs, fraction within +/-2 % RGF."""
    err = np.asarray(err, dtype=np.float64)
    if err.size == 0:
        return {"n": 0, "mean": math.nan, "std": math.nan, "rms": math.nan, "max_abs": math.nan,
                "frac_within_2pct": math.nan}
    return {"n": int(err.size), "mean": float(err.mean()), "std": float(err.std(ddof=1) if err.size > 1 else 0.0),
            "rms": float(np.sqrt(np.mean(err**2))), "max_abs": float(np.abs(err).max()),
            "frac_within_2pct": float(np.mean(np.abs(err) <= 0.02))}


def _fit_speed(form, ip_g: list[float], ep_g: list[float], d: FitData, lam: float
               ) -> tuple[np.ndarray, dict[str, Any]]:
    """Coefficient table (n_ip, n_ep, 3) at one speed from the data d (all at that speed)."""
    ni, nj = len(ip_g), len(ep_g)
    nunk = ni * nj * 3
    G = basis(form, d.p_int_pa, d.p_exh_pa)
    y = to_fit_space(form, d.rgf)
    sw = np.sqrt(fit_weights(form, d.rgf))
    rows = np.zeros((len(d), nunk))
    support = np.zeros((ni, nj))
    for n in range(len(d)):
        i, ti = _bracket(ip_g, float(d.intake_phase_deg[n]))
        j, tj = _bracket(ep_g, float(d.exhaust_phase_deg[n]))
        i1 = i + 1 if ni > 1 else i
        j1 = j + 1 if nj > 1 else j
        for (a, b), w in (((i, j), (1 - ti) * (1 - tj)), ((i, j1), (1 - ti) * tj),
                          ((i1, j), ti * (1 - tj)), ((i1, j1), ti * tj)):
            if w == 0.0:
                continue
            base = (a * nj + b) * 3
            rows[n, base:base + 3] += w * G[n]
            support[a, b] += w
    rows *= sw[:, None]
    rhs = y * sw
    # Smoothing rows in RGF-equivalent units (rms of weighted basis).
    scale = np.sqrt(np.mean((G * sw[:, None]) ** 2, axis=0))
    scale[scale == 0] = 1.0
    reg = []
    sl = math.sqrt(lam)
    for a in range(ni):
        for b in range(nj):
            for a2, b2 in ((a + 1, b), (a, b + 1)):
                if a2 >= ni or b2 >= nj:
                    continue
                for c in range(3):
                    r = np.zeros(nunk)
                    r[(a * nj + b) * 3 + c] = sl * scale[c]
                    r[(a2 * nj + b2) * 3 + c] = -sl * scale[c]
                    reg.append(r)
    if reg:
        M = np.vstack([rows, np.array(reg)])
        v = np.concatenate([rhs, np.zeros(len(reg))])
    else:
        M, v = rows, rhs
    sol, _res, rank, sv = np.linalg.lstsq(M, v, rcond=None)
    if rank < nunk:
        raise ValueError(f"coefficient tables undetermined (rank {rank} < {nunk}): too few data at this "
                         "speed for the grid, even with smoothing; add pressure points or raise lam")
    info = {"n_points": len(d), "thin_nodes": int(np.sum(support < MIN_POINTS_PER_NODE)),
            "empty_nodes": int(np.sum(support == 0)), "nodes": ni * nj,
            "cond": float(sv[0] / sv[-1]) if sv.size and sv[-1] > 0 else math.inf}
    return sol.reshape(ni, nj, 3), info


def fit_model(data: FitData, rpm: Sequence[float], intake_phase_deg: Sequence[float],
              exhaust_phase_deg: Sequence[float], form: str = "flow_ratio", lam: float = 1e-4,
              engine: str = "", provenance: dict[str, Any] | None = None,
              speed_tol_rpm: float = 1e-3, max_rgf: float | None = None) -> RtModel:
    """Fit all speed tables and return the calibrated model (provenance gets fit statistics).

    ``max_rgf`` (fraction) drops points with a larger true RGF: they mark where
    the engine no longer runs (the paper's map spans 4-40 %), and the per-node
    lower P_int limit then keeps the model out of that region.
    """
    f = get_form(form)
    rpm_g = [float(v) for v in rpm]
    ip_g = [float(v) for v in intake_phase_deg]
    ep_g = [float(v) for v in exhaust_phase_deg]
    if np.any(data.rgf < 0) or np.any(data.rgf >= 1) or not np.all(np.isfinite(data.rgf)):
        raise ValueError("mapping data contain RGF outside [0, 1)")
    n_all = len(data)
    if max_rgf is not None:
        data = data.subset(data.rgf <= max_rgf)
    if len(data) == 0:
        raise ValueError("no usable mapping data")
    tol = 1e-9
    if (data.intake_phase_deg.min() < ip_g[0] - tol or data.intake_phase_deg.max() > ip_g[-1] + tol
            or data.exhaust_phase_deg.min() < ep_g[0] - tol or data.exhaust_phase_deg.max() > ep_g[-1] + tol):
        raise ValueError("mapping data lie outside the phase grid of the tables")
    speed_idx = np.full(len(data), -1)
    for k, s in enumerate(rpm_g):
        speed_idx[np.abs(data.rpm - s) <= speed_tol_rpm] = k
    if np.any(speed_idx < 0):
        bad = sorted(set(data.rpm[speed_idx < 0].tolist()))[:5]
        raise ValueError(f"mapping data at speeds not in the calibration's rpm list: {bad}")
    coef = np.zeros((len(rpm_g), len(ip_g), len(ep_g), 3))
    per_speed = []
    for k, s in enumerate(rpm_g):
        dk = data.subset(speed_idx == k)
        if len(dk) == 0:
            raise ValueError(f"no mapping data at {s:g} rpm")
        try:
            coef[k], info = _fit_speed(f, ip_g, ep_g, dk, lam)
        except ValueError as exc:
            raise ValueError(f"at {s:g} rpm: {exc}") from None
        info["rpm"] = s
        per_speed.append(info)
    p_lo, p_hi = float(data.p_int_pa.min()), float(data.p_int_pa.max())
    plo = np.full(coef.shape[:3], p_hi)  # node without on-node data: mapped only at the top (flagged below)
    for n in range(len(data)):
        k = speed_idx[n]
        i = int(np.argmin(np.abs(np.array(ip_g) - data.intake_phase_deg[n])))
        j = int(np.argmin(np.abs(np.array(ep_g) - data.exhaust_phase_deg[n])))
        if abs(ip_g[i] - data.intake_phase_deg[n]) < 1e-6 and abs(ep_g[j] - data.exhaust_phase_deg[n]) < 1e-6:
            plo[k, i, j] = min(plo[k, i, j], data.p_int_pa[n])
    model = RtModel(form=f.name, rpm=np.array(rpm_g), intake_phase_deg=np.array(ip_g),
                    exhaust_phase_deg=np.array(ep_g), coef=coef, p_int_range_pa=(p_lo, p_hi),
                    p_exh_range_pa=(float(data.p_exh_pa.min()), float(data.p_exh_pa.max())), engine=engine,
                    p_int_min_pa=plo)
    pred, _ok = model.evaluate_many(data.rpm, data.intake_phase_deg, data.exhaust_phase_deg,
                                    data.p_int_pa, data.p_exh_pa)
    err = pred - data.rgf
    for k, info in enumerate(per_speed):
        info.update({f"fit_{key}": v for key, v in error_stats(err[speed_idx == k]).items() if key != "n"})
    prov = dict(provenance or {})
    prov["fit"] = {"form": f.name, "lam": lam, "max_rgf": max_rgf, "n_points_offered": n_all,
                   "n_points_used": len(data), "stats_in_sample": error_stats(err), "per_speed": per_speed,
                   "rgf_range_data": [float(data.rgf.min()), float(data.rgf.max())],
                   "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                   "code_commit": _git_commit()}
    model.provenance = prov
    model.calibration_id = f"{engine or 'engine'}-{f.name}-{model.content_hash()}"
    return model


def evaluate_on(model: RtModel, data: FitData) -> dict[str, Any]:
    """Model error (model - true) on a data set: stats over all points and over in-range points."""
    pred, ok = model.evaluate_many(data.rpm, data.intake_phase_deg, data.exhaust_phase_deg,
                                   data.p_int_pa, data.p_exh_pa)
    err = pred - data.rgf
    return {"all": error_stats(err), "in_range": error_stats(err[ok]), "n_out_of_range": int(np.sum(~ok)),
            "pred": pred, "err": err, "ok": ok}


def compare_forms(train: FitData, test: FitData | None, rpm, ip, ep, forms: Sequence[str],
                  lam: float = 1e-4, max_rgf: float | None = None) -> dict[str, dict[str, Any]]:
    """Fit every form on ``train``; in-sample stats and, if given, held-out stats (in-range points) on ``test``."""
    out: dict[str, dict[str, Any]] = {}
    for name in forms:
        m = fit_model(train, rpm, ip, ep, form=name, lam=lam, max_rgf=max_rgf)
        entry: dict[str, Any] = {"in_sample": m.provenance["fit"]["stats_in_sample"]}
        if test is not None and len(test):
            entry["heldout"] = evaluate_on(m, test)["in_range"]
        out[name] = entry
    return out


def best_form(comparison: dict[str, dict[str, Any]]) -> str:
    """Form with the smallest held-out (else in-sample) RMS error."""
    key = "heldout" if all("heldout" in v for v in comparison.values()) else "in_sample"
    return min(comparison, key=lambda k: comparison[k][key]["rms"])


def _git_commit() -> str:
    """Short hash of the last commit that changed the real-time model's code
    (``residual_estimator_ros/rtmodel/``), with ``+dirty`` when it has uncommitted changes. A data,
    docs or other-package commit (or a merge of one) does not change it, so a re-fit from the same
    code and maps gives the same file byte for byte."""
    pkg = Path(__file__).resolve().parent

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], capture_output=True, text=True, cwd=pkg, timeout=5).stdout.strip()

    try:
        commit = git("log", "-1", "--format=%h", "--", ".")
        return commit + ("+dirty" if commit and git("status", "--porcelain", "--", ".") else "")
    except Exception:
        return ""
