"""Domain limit of a smooth calibration: where the fit data support the model.

A smooth calibration (rtmodel.smooth) is one function of physical phaser quantities fitted to
random points; tabulated, it gives a value at every node of the speed x phaser box, including
corners no fit point is near, where the form extrapolates. The limit is stored as the table
model's per-node lower P_int limit (``RtModel.p_int_min_pa``), so the run-time path, the numba
kernels, the C export and the node flag it without change:

* a node is **supported** when its nearest fit point, in the rule's coordinates (``DomainSpace``,
  each scaled by the fit points' range), is no farther than the fit points' own nearest-neighbour
  spacing at the rule's quantile (q = 1: the largest spacing of any fit point to its neighbour).
  An unsupported node's limit is the upper P_int bound: every input there is flagged;
* at a supported node the limit is the lowest P_int of its ``floor_neighbours`` nearest fit points
  (0: the fitted range's lower bound): the mapped domain is not a box (at large overlap only high
  MAP runs), and below the fitted pressures of the neighbourhood the form extrapolates too;
* optionally (``floor_rgf``, issue 11 session 9) that floor applies only where the model's own RGF
  is high: a supported node's limit is lowered to the P_int from which up the model at the node
  (at the upper P_exh bound, where the residual is largest) reads at most ``floor_rgf``. Below it
  the residual is mostly the gas trapped at EVC, which the form's Pe/Pi term carries in pressure;
  on the validation sets no point flagged by the floor with true RGF below 25 % had an unflagged
  error above 1.5 % RGF, while at high RGF the floor and the output limit flag the same points;
* optionally (``floor_rgf_point``, issue 11 session 11) the same idea point by point, at run time: a
  P_int below the node limit is kept, and not flagged, where the model's own RGF at that point (the
  P_int not raised) is at most ``floor_rgf_point``; where the limit is the upper P_int bound (no fit
  point near the speed and phasers) it always flags. Unlike ``floor_rgf`` it sees the actual P_exh and
  is not carried into a table cell by an unsupported corner node's limit (the interpolated limit is
  only the threshold; the model's value decides). It is a field of the calibration
  (``RtModel.floor_rgf_point``), evaluated by the Python path, the numba kernels and the C export.

The rule is chosen on the validation set (``choose_rule``), never on the test set, together with
the output limit (``RtModel.rgf_max``: none, or the fit's RGF cutoff): the fit uses only points
with true RGF up to the cutoff, so a model RGF above it is the regression extrapolated, a limit
the inputs alone do not show.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from enum import Enum
from typing import Any, Sequence

import numpy as np

from .fit import FitData
from .overlap import ValveGear

FLAG_PENALTY_RGF = 0.015  # a flagged validation point counts as this error (issue 11's max-error goal), fraction


class DomainSpace(Enum):
    """Coordinates in which "near the fit data" is measured."""

    PHYSICAL = "physical"  # the smooth form's inputs: speed n, overlap time-area t, volume shares vr, vp
    CAM = "cam"            # the raw inputs: speed, intake advance, exhaust retard


@dataclass(frozen=True)
class DomainRule:
    """How the domain limit is derived from the fit points (see the module docstring)."""

    space: DomainSpace = DomainSpace.PHYSICAL
    support_quantile: float = 1.0  # quantile of the fit points' nearest-neighbour distances, 0..1
    floor_neighbours: int = 8      # fit points whose lowest P_int is a node's limit (0: range bound)
    floor_rgf: float | None = None  # the floor applies only where the model's RGF exceeds this (None: always)
    floor_rgf_point: float | None = None  # at run time, the floor flags only where the model's RGF there exceeds this

    def label(self) -> str:
        tail = "" if self.floor_rgf is None else f"/floor_rgf {self.floor_rgf:g}"
        tail += "" if self.floor_rgf_point is None else f"/floor_rgf_point {self.floor_rgf_point:g}"
        return f"{self.space.value}/q {self.support_quantile:g}/k {self.floor_neighbours}" + tail

    def to_dict(self) -> dict[str, Any]:
        d = {**asdict(self), "space": self.space.value}
        for key in ("floor_rgf", "floor_rgf_point"):  # rules without them keep the dictionary (and files) they had
            if d[key] is None:
                del d[key]
        return d


def coordinates(space: DomainSpace, gear: ValveGear, rpm, ip, ep) -> np.ndarray:
    """(n, d) unscaled coordinates of the points in the rule's space."""
    rpm, ip, ep = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (rpm, ip, ep))
    if space is DomainSpace.CAM:
        return np.column_stack([rpm, ip, ep])
    from .smooth import variables

    v = variables(gear, rpm, ip, ep)
    return np.column_stack([v["n"], v["t"], v["vr"], v["vp"]])


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1))


@dataclass
class DomainLimit:
    """The limit of one rule on one fit set: per-node lower P_int limit and what it came from."""

    rule: DomainRule
    p_int_min_pa: np.ndarray   # (n_rpm, n_ip, n_ep) lower P_int limit per node, Pa
    support_radius: float      # in scaled coordinates (dimensionless)
    n_nodes: int
    n_unsupported: int

    def summary(self) -> dict[str, Any]:
        return {"rule": self.rule.to_dict(), "support_radius": self.support_radius, "n_nodes": self.n_nodes,
                "n_unsupported_nodes": self.n_unsupported,
                "description": "node supported when its nearest fit point (coordinates scaled by the fit "
                               "range) is within the fit points' nearest-neighbour spacing at the quantile; "
                               "limit = lowest P_int of the k nearest fit points (unsupported: upper bound)"
                               + ("" if self.rule.floor_rgf is None else
                                  "; at a supported node no higher than the P_int from which up the model "
                                  "(upper P_exh bound) reads at most floor_rgf")
                               + ("" if self.rule.floor_rgf_point is None else
                                  "; at run time a P_int below a supported limit is not flagged where the "
                                  "model's RGF at the point is at most floor_rgf_point")}


def domain_limit(rule: DomainRule, gear: ValveGear, fit: FitData, axes: Sequence[Sequence[float]],
                 p_int_range_pa: tuple[float, float]) -> DomainLimit:
    """Per-node lower P_int limit of the tabulation axes (rpm, intake, exhaust) from the fit points."""
    if len(fit) < 2:
        raise ValueError("domain limit: needs at least 2 fit points")
    if not 0.0 < rule.support_quantile <= 1.0 or rule.floor_neighbours < 0:
        raise ValueError(f"bad domain rule {rule}")
    xf = coordinates(rule.space, gear, fit.rpm, fit.intake_phase_deg, fit.exhaust_phase_deg)
    scale = xf.max(axis=0) - xf.min(axis=0)
    scale[scale <= 0] = 1.0
    xf = xf / scale
    dff = _distances(xf, xf)
    np.fill_diagonal(dff, np.inf)
    radius = float(np.quantile(dff.min(axis=1), rule.support_quantile))
    rr, ii, ee = np.meshgrid(*axes, indexing="ij")
    xn = coordinates(rule.space, gear, rr.ravel(), ii.ravel(), ee.ravel()) / scale
    d = _distances(xn, xf)
    supported = d.min(axis=1) <= radius
    lo, hi = map(float, p_int_range_pa)
    k = min(rule.floor_neighbours, len(fit))
    if k:
        nearest = np.argpartition(d, k - 1, axis=1)[:, :k]
        floor = fit.p_int_pa[nearest].min(axis=1)
    else:
        floor = np.full(d.shape[0], lo)
    floor = np.clip(np.where(supported, floor, hi), lo, hi)
    return DomainLimit(rule, floor.reshape(rr.shape), radius, int(d.shape[0]), int(np.sum(~supported)))


LOW_RGF_FLOOR_STEP_PA = 500.0  # P_int resolution of the low-RGF floor, Pa (0.5 kPa; the fits' MAPs are ~70 kPa apart)


def low_rgf_floor(model, floor_rgf: float) -> np.ndarray:
    """Per node of a table model: the lowest P_int from which up the model at the node (no domain or
    output limit, P_exh at its upper bound) reads at most ``floor_rgf`` (the upper P_int bound when it
    reads more even there), on a 0.5 kPa grid of P_int, Pa, shape (n_rpm, n_ip, n_ep)."""
    raw = model.tables_only()
    lo, hi = map(float, model.p_int_range_pa)
    ps = np.linspace(lo, hi, int(np.ceil((hi - lo) / LOW_RGF_FLOOR_STEP_PA)) + 1)
    rr, ii, ee = np.meshgrid(model.rpm, model.intake_phase_deg, model.exhaust_phase_deg, indexing="ij")
    rep = lambda a: np.repeat(a.ravel(), ps.size)  # noqa: E731
    rgf, _ok = raw.evaluate_many(rep(rr), rep(ii), rep(ee), np.tile(ps, rr.size),
                                 np.full(rr.size * ps.size, float(model.p_exh_range_pa[1])))
    high = ~(rgf.reshape(rr.size, ps.size) <= floor_rgf)  # NaN counts as high
    # index of the last P_int that reads high; the floor is the next grid P_int (lo when none reads high)
    last = np.where(high.any(axis=1), ps.size - 1 - np.argmax(high[:, ::-1], axis=1), -1)
    return ps[np.minimum(last + 1, ps.size - 1)].reshape(rr.shape)


def relax_floor(limit: DomainLimit, model, floor_rgf: float | None) -> DomainLimit:
    """The limit with its MAP floor applied only where the model reads more than ``floor_rgf`` (see the
    module docstring): a supported node's limit becomes min(floor, low_rgf_floor); unsupported nodes
    (no fit point near these speed and phasers) keep the upper bound. ``None``: the limit unchanged."""
    if floor_rgf is None:
        return limit
    if not 0.0 < floor_rgf < 1.0:
        raise ValueError(f"domain limit: floor_rgf {floor_rgf} outside (0, 1)")
    from .model import UNSUPPORTED_REL

    q = limit.p_int_min_pa
    supported = q < float(model.p_int_range_pa[1]) * (1.0 - UNSUPPORTED_REL)
    out = np.where(supported, np.minimum(q, low_rgf_floor(model, floor_rgf)), q)
    return DomainLimit(replace(limit.rule, floor_rgf=float(floor_rgf)), out, limit.support_radius, limit.n_nodes,
                       limit.n_unsupported)


def flagged_loss(err: np.ndarray, in_range: np.ndarray, penalty: float = FLAG_PENALTY_RGF) -> float:
    """RMS over all points where a flagged point counts as ``penalty`` (RGF fraction): flagging helps
    exactly where the model's error exceeds the penalty, so coverage and accuracy trade at the goal."""
    err = np.asarray(err, dtype=np.float64)
    if err.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.where(np.asarray(in_range, bool), err, penalty) ** 2)))


CANDIDATES: tuple[DomainRule, ...] = tuple(
    DomainRule(sp, q, k) for sp in DomainSpace for q in (0.9, 0.95, 1.0) for k in (0, 4, 8, 12, 20))


def with_limit(model, limit: DomainLimit, rgf_max: float | None = None):
    """Copy of a table model (rtmodel.model.RtModel) with the limit's per-node lower P_int limit, its
    rule's pointwise floor ``floor_rgf_point``, the output limit ``rgf_max`` (fraction; None: none) and a
    new calibration id (the id hashes all three)."""
    from .model import RtModel

    m = RtModel(form=model.form, rpm=model.rpm, intake_phase_deg=model.intake_phase_deg,
                exhaust_phase_deg=model.exhaust_phase_deg, coef=model.coef, p_int_range_pa=model.p_int_range_pa,
                p_exh_range_pa=model.p_exh_range_pa, engine=model.engine, provenance=dict(model.provenance),
                p_int_min_pa=limit.p_int_min_pa, rgf_max=rgf_max, floor_rgf_point=limit.rule.floor_rgf_point)
    m.calibration_id = f"{model.engine or 'engine'}-{model.form}-{m.content_hash()}"
    m.provenance["domain"] = limit.summary()
    if rgf_max is not None:
        m.provenance["output_limit"] = {
            "rgf_max": rgf_max, "description": "a model RGF above the fit's RGF cutoff is flagged (in_range false; "
                                               "value published unclamped)"}
    return m


FLOOR_RGF_CANDIDATES: tuple[float | None, ...] = (None, 0.3)  # low-RGF relaxations of the floor ranked by the fit
# pointwise floors ranked by `fit --floor-rgf-point auto` (session 11; the values session 10's what-if measured)
FLOOR_RGF_POINT_CANDIDATES: tuple[float | None, ...] = (None, 0.2, 0.25, 0.3)


def with_point_floor(limit: DomainLimit, floor_rgf_point: float | None) -> DomainLimit:
    """The same limit with the pointwise floor ``floor_rgf_point`` in its rule (None: none)."""
    if floor_rgf_point is not None and not 0.0 < floor_rgf_point < 1.0:
        raise ValueError(f"domain limit: floor_rgf_point {floor_rgf_point} outside (0, 1)")
    return replace(limit, rule=replace(limit.rule, floor_rgf_point=floor_rgf_point))


def rgf_max_candidates(cutoff: float | None) -> tuple[float | None, ...]:
    """Output limits ``choose_rule`` ranks: none, and the fit's RGF cutoff when there is one."""
    return (None,) if cutoff is None else (None, float(cutoff))


def candidate_label(rule: DomainRule, rgf_max: float | None) -> str:
    """A candidate's name in the comparison: the rule's label, plus the output limit when set."""
    return rule.label() + ("" if rgf_max is None else f"/rgf_max {rgf_max:g}")


def candidate_limits(model, gear: ValveGear, fit: FitData,
                     candidates: Sequence[DomainRule] = CANDIDATES) -> list[DomainLimit]:
    """The limit of every candidate rule on the model's tabulation axes. A limit depends only on the
    fit points and the axes, so models fitted to the same points can share them (``choose_rule``)."""
    axes = (model.rpm.tolist(), model.intake_phase_deg.tolist(), model.exhaust_phase_deg.tolist())
    return [domain_limit(rule, gear, fit, axes, model.p_int_range_pa) for rule in candidates]


def choose_rule(model, gear: ValveGear, fit: FitData, validation: FitData,
                candidates: Sequence[DomainRule] = CANDIDATES,
                limits: Sequence[DomainLimit] | None = None,
                rgf_maxes: Sequence[float | None] = (None,),
                floor_rgfs: Sequence[float | None] = (None,),
                floor_rgf_points: Sequence[float | None] = (None,)) -> tuple[Any, dict[str, Any]]:
    """The candidate (rule, output limit) with the smallest ``flagged_loss`` on the validation set
    (ties: more validation points in range, then more fit points in range, then candidate order, so
    an output limit that flags nothing loses to none); returns the model with that rule's limit and
    output limit, and the comparison of all candidates. ``limits``: the candidates' limits
    precomputed by ``candidate_limits`` on the same fit points and axes; ``rgf_maxes``: the output
    limits tried with every rule (``rgf_max_candidates``); ``floor_rgfs``: the low-RGF relaxations of the
    MAP floor tried with every rule (``relax_floor``; None first, so a relaxation that changes nothing
    loses the tie); ``floor_rgf_points``: the pointwise floors tried with every rule (``with_point_floor``;
    None first, the same tie rule)."""
    from .fit import error_stats, evaluate_on

    if limits is None:
        limits = candidate_limits(model, gear, fit, candidates)
    elif [lim.rule for lim in limits] != list(candidates):
        raise ValueError("choose_rule: the precomputed limits are not those of the candidate rules")
    results: dict[str, dict[str, Any]] = {}
    best = None
    relaxed = [relax_floor(x, model, tau) for tau in floor_rgfs for x in limits]
    pairs = [(with_point_floor(lim, tp), rmax) for tp in floor_rgf_points for lim in relaxed for rmax in rgf_maxes]
    for n, (lim, rmax) in enumerate(pairs):
        rule = lim.rule
        m = with_limit(model, lim, rmax)
        ev, ev_fit = evaluate_on(m, validation), evaluate_on(m, fit)
        loss = flagged_loss(ev["err"], ev["ok"])
        n_in, n_fit_in = int(np.sum(ev["ok"])), int(np.sum(ev_fit["ok"]))
        label = candidate_label(rule, rmax)
        results[label] = {"loss": loss, "validation_in_range": error_stats(ev["err"][ev["ok"]]),
                          "validation_n_in_range": n_in, "validation_n": len(validation),
                          "fit_n_in_range": n_fit_in, "fit_n": len(fit), "rgf_max": rmax,
                          "support_radius": lim.support_radius, "n_unsupported_nodes": lim.n_unsupported}
        key = (round(loss, 12), -n_in, -n_fit_in, n)
        if best is None or key < best[0]:
            best = (key, m, label)
    comparison = {"basis": f"validation, flagged points count as {100 * FLAG_PENALTY_RGF:g} % RGF error",
                  "results": results, "chosen": best[2]}
    return best[1], comparison
