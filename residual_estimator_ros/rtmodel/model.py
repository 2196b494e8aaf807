"""The real-time RGF model: coefficient tables per speed, bilinear in cam phase, linear in speed.

Usage (one call per engine cycle)::

    m = RtModel.load("config/calibration/gm42_l6_demo.json")
    rgf, in_range = m.evaluate(rpm, intake_phase_deg, exhaust_phase_deg, p_int_pa, p_exh_pa)

Every input outside the calibrated range (speed, phaser and pressure limits
stored in the calibration) is clamped to that range and ``in_range`` is False:
the value is the model at the clamped inputs, never an extrapolation. The
mapped domain is not a box: at large valve overlap a low manifold pressure
gives no usable (firing, converged) point, so each node stores the lowest
P_int it was mapped at (``p_int_min_pa``, interpolated like the coefficients);
a lower P_int is raised to it and flagged the same way. Optionally
(``floor_rgf_point``, issue 11 session 11) that floor flags only where the model reads high:
a P_int below it is kept, and not flagged, when the model's own RGF at the point (tables at
the box-clamped inputs, the P_int not raised) is at most ``floor_rgf_point``; above it, and
wherever the limit is the upper P_int bound (no fit point near the speed and phasers), the
floor acts as before.
A calibration may also carry an output limit (``rgf_max``, the highest true RGF
it was fitted to): a model RGF above it is the regression extrapolated, so it is
flagged too (``in_range`` False). The value is then the model's own, not the
limit: above the limit the fitted form reads low (docs/rtmodel.md, "An output
limit"), and a value held at the limit would read lower still.
Non-finite inputs give ``(nan, False)``.
"""

from __future__ import annotations

import hashlib
import json
import math
from bisect import bisect_right
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .forms import (FORMS, LINK_CODE, Form, _psi_norm, get_form, DP_REF_PA, FOX_EXP_OVERLAP, FOX_EXP_TRAPPED,
                    GAMMA_BACKFLOW)

CALIBRATION_FORMAT = "rgf-rtmodel-calibration"
CALIBRATION_VERSION = 1


def _bracket(grid: list[float], x: float) -> tuple[int, float]:
    """Largest i <= n-2 with grid[i] <= x and the fraction t in [0, 1]; x is already clamped."""
    n = len(grid)
    if n == 1:
        return 0, 0.0
    i = bisect_right(grid, x) - 1
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


@dataclass
class RtResult:
    """One real-time model evaluation of one cycle (fields mirror msg RealTimeRgf).

    ``rgf`` is NaN unless ``valid``; ``in_range`` false: an input was clamped to the calibration."""

    cycle: int
    rgf: float = math.nan                     # residual gas fraction, fraction 0..1
    engine_speed_rpm: float = math.nan        # input: engine speed, rev/min
    intake_cam_phase_deg: float = math.nan    # input: intake cam advance, crank deg
    exhaust_cam_phase_deg: float = math.nan   # input: exhaust cam retard, crank deg
    intake_pressure_pa: float = math.nan      # input: intake manifold pressure, Pa
    exhaust_pressure_pa: float = math.nan     # input: exhaust manifold pressure, Pa
    in_range: bool = False
    valid: bool = False
    calibration_id: str = ""
    publisher_id: str = ""                    # "<node>/<token per start>" (guard/stream.py)
    sequence: int = 0                         # message number in the publisher's stream, dimensionless
    stamp_ns: int = 0                         # time of publication, ns
    frame_id: str = ""
    input_stamp_ns: int = 0                   # source stamp of the CycleAverages it came from, ns (0 = none)
    input_to_publish_latency_s: float = math.nan   # stamp_ns - input_stamp_ns, s
    reason: str = ""                          # why not valid ("" when valid)
    # which inputs were clamped (comma-separated input field names, "" when in range; "rgf" when the
    # model's RGF is above the calibration's output limit) and the inputs the model was evaluated at
    # (equal to the inputs unless clamped; NaN when not valid)
    clamped_inputs: str = ""
    model_engine_speed_rpm: float = math.nan        # rev/min
    model_intake_cam_phase_deg: float = math.nan    # crank deg
    model_exhaust_cam_phase_deg: float = math.nan   # crank deg
    model_intake_pressure_pa: float = math.nan      # Pa
    model_exhaust_pressure_pa: float = math.nan     # Pa


# RtResult / RealTimeRgf input field names, in the order of RtModel.evaluate's arguments
RT_INPUTS = ("engine_speed_rpm", "intake_cam_phase_deg", "exhaust_cam_phase_deg", "intake_pressure_pa",
             "exhaust_pressure_pa")


# Clamp reason where the limit is the upper P_int bound: the speed and phasers are outside the mapped domain
OUTSIDE_MAPPED = "speed and phasers outside the mapped domain (P_int limit at its upper bound)"
# A P_int limit this close to the upper bound is "unsupported": the pointwise floor never lifts it (the same
# relative tolerance, applied as p_hi * (1 - UNSUPPORTED_REL), in the Python path, the kernels and the C export)
UNSUPPORTED_REL = 1e-9
# Name and reason of the output-limit entry of RtModel.clamps (the RGF itself, not an input)
RGF_LIMITED = "rgf"
ABOVE_RGF_MAX = "model RGF above the calibration's output limit (published unclamped)"


@dataclass(frozen=True)
class Clamp:
    """One input clamped to the calibrated range: which, from what, to what and why; or (name
    ``RGF_LIMITED``) the model's RGF above the output limit: its value and the limit."""

    name: str          # input field name (RT_INPUTS), or RGF_LIMITED
    value: float       # the input, in its unit (RGF_LIMITED: the model's RGF, fraction)
    clamped_to: float  # the value the model used, same unit (RGF_LIMITED: the limit rgf_max, fraction)
    reason: str        # "below range", "above range", "below the mapped P_int limit", OUTSIDE_MAPPED, ABOVE_RGF_MAX

    def describe(self) -> str:
        if self.name == RGF_LIMITED:
            return f"{self.name} {self.value:.6g} > limit {self.clamped_to:.6g} ({self.reason})"
        return f"{self.name} {self.value:.6g} -> {self.clamped_to:.6g} ({self.reason})"


@dataclass
class RtModel:
    """Calibrated real-time model.

    ``coef`` has shape (n_rpm, n_intake, n_exhaust, 3): A0, A1, A2 at every
    grid node. Pressure limits are in Pa, speeds in rpm, phases in crank deg.
    ``rgf_max``: output limit, fraction (None: none); a model RGF above it is flagged.
    """

    form: str
    rpm: np.ndarray
    intake_phase_deg: np.ndarray
    exhaust_phase_deg: np.ndarray
    coef: np.ndarray
    p_int_range_pa: tuple[float, float]
    p_exh_range_pa: tuple[float, float]
    engine: str = ""
    calibration_id: str = ""
    provenance: dict[str, Any] = field(default_factory=dict)
    p_int_min_pa: np.ndarray | None = None  # (n_rpm, n_ip, n_ep): lowest mapped P_int per node, Pa
    rgf_max: float | None = None            # output limit: highest RGF the calibration answers for, fraction
    floor_rgf_point: float | None = None    # the P_int floor flags only where the model's RGF exceeds this, fraction

    def __post_init__(self) -> None:
        self._form: Form = get_form(self.form)
        self.rpm = np.ascontiguousarray(self.rpm, dtype=np.float64)
        self.intake_phase_deg = np.ascontiguousarray(self.intake_phase_deg, dtype=np.float64)
        self.exhaust_phase_deg = np.ascontiguousarray(self.exhaust_phase_deg, dtype=np.float64)
        self.coef = np.ascontiguousarray(self.coef, dtype=np.float64)
        shape = (self.rpm.size, self.intake_phase_deg.size, self.exhaust_phase_deg.size, 3)
        if self.coef.shape != shape:
            raise ValueError(f"coef shape {self.coef.shape} does not match the grid {shape}")
        for name, g in (("rpm", self.rpm), ("intake_phase_deg", self.intake_phase_deg),
                        ("exhaust_phase_deg", self.exhaust_phase_deg)):
            if g.size < 1 or not np.all(np.isfinite(g)) or np.any(np.diff(g) <= 0):
                raise ValueError(f"grid {name} must be finite and strictly increasing, got {g.tolist()}")
        if not np.all(np.isfinite(self.coef)):
            raise ValueError("coefficient tables contain non-finite values")
        lo_i, hi_i = map(float, self.p_int_range_pa)
        lo_e, hi_e = map(float, self.p_exh_range_pa)
        if not (0 < lo_i <= hi_i and 0 < lo_e <= hi_e):
            raise ValueError(f"bad pressure range p_int {self.p_int_range_pa} Pa, p_exh {self.p_exh_range_pa} Pa")
        self.p_int_range_pa = (lo_i, hi_i)
        self.p_exh_range_pa = (lo_e, hi_e)
        if self.p_int_min_pa is None:
            self.p_int_min_pa = np.full(shape[:3], lo_i)
        self.p_int_min_pa = np.ascontiguousarray(self.p_int_min_pa, dtype=np.float64)
        if self.p_int_min_pa.shape != shape[:3]:
            raise ValueError(f"p_int_min_pa shape {self.p_int_min_pa.shape} does not match the grid {shape[:3]}")
        if np.any(self.p_int_min_pa < lo_i) or np.any(self.p_int_min_pa > hi_i):
            raise ValueError("p_int_min_pa must lie inside p_int_range_pa")
        if self.rgf_max is not None:
            self.rgf_max = float(self.rgf_max)
            if not 0.0 < self.rgf_max <= 1.0:
                raise ValueError(f"rgf_max must be a fraction in (0, 1], got {self.rgf_max!r}")
        if self.floor_rgf_point is not None:
            self.floor_rgf_point = float(self.floor_rgf_point)
            if not 0.0 < self.floor_rgf_point < 1.0:
                raise ValueError(f"floor_rgf_point must be a fraction in (0, 1), got {self.floor_rgf_point!r}")
        if not self.calibration_id:
            self.calibration_id = self.content_hash()
        # Precomputed Python lists for the scalar path (list indexing beats numpy scalar access).
        self._rpm_l = self.rpm.tolist()
        self._ip_l = self.intake_phase_deg.tolist()
        self._ep_l = self.exhaust_phase_deg.tolist()
        self._coef_l = self.coef.ravel().tolist()
        self._plo_l = self.p_int_min_pa.ravel().tolist()
        self._lim = np.array([lo_i, hi_i, lo_e, hi_e])
        self._rmax = math.inf if self.rgf_max is None else self.rgf_max  # the one "above the limit" test: out > _rmax
        # pointwise floor: -inf = none (the kernels' and the C export's convention too); lifted when rgf <= _tau
        self._tau = -math.inf if self.floor_rgf_point is None else self.floor_rgf_point
        self._p_sup = hi_i * (1.0 - UNSUPPORTED_REL)  # a P_int limit at or above it: unsupported, never lifted
        self._fid = self._form.basis_id
        self._link = LINK_CODE[self._form.link]

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, rpm: float, intake_phase_deg: float, exhaust_phase_deg: float,
                 p_int_pa: float, p_exh_pa: float, _floor: bool = True) -> tuple[float, bool]:
        """RGF (fraction) and in_range at one operating point (pure Python, a few microseconds).
        (``_floor`` False, internal: no P_int floor at all, the pointwise floor's raw value.)"""
        rpm, ip, ep = float(rpm), float(intake_phase_deg), float(exhaust_phase_deg)
        pi, pe = float(p_int_pa), float(p_exh_pa)
        if not (math.isfinite(rpm) and math.isfinite(ip) and math.isfinite(ep)
                and math.isfinite(pi) and math.isfinite(pe)):
            return math.nan, False
        ok = True
        rg, ig, eg = self._rpm_l, self._ip_l, self._ep_l
        if rpm < rg[0]: rpm = rg[0]; ok = False  # noqa: E701,E702
        elif rpm > rg[-1]: rpm = rg[-1]; ok = False  # noqa: E701,E702
        if ip < ig[0]: ip = ig[0]; ok = False  # noqa: E701,E702
        elif ip > ig[-1]: ip = ig[-1]; ok = False  # noqa: E701,E702
        if ep < eg[0]: ep = eg[0]; ok = False  # noqa: E701,E702
        elif ep > eg[-1]: ep = eg[-1]; ok = False  # noqa: E701,E702
        lo, hi = self.p_int_range_pa
        if pi < lo: pi = lo; ok = False  # noqa: E701,E702
        elif pi > hi: pi = hi; ok = False  # noqa: E701,E702
        lo, hi = self.p_exh_range_pa
        if pe < lo: pe = lo; ok = False  # noqa: E701,E702
        elif pe > hi: pe = hi; ok = False  # noqa: E701,E702
        i, ti = _bracket(ig, ip)
        j, tj = _bracket(eg, ep)
        k, tk = _bracket(rg, rpm)
        ni, nj, nk = len(ig), len(eg), len(rg)
        i1 = i + 1 if ni > 1 else i
        j1 = j + 1 if nj > 1 else j
        k1 = k + 1 if nk > 1 else k
        w00 = (1.0 - ti) * (1.0 - tj); w01 = (1.0 - ti) * tj  # noqa: E702
        w10 = ti * (1.0 - tj); w11 = ti * tj  # noqa: E702
        # Lower P_int limit of the mapped domain (not a box: high overlap is mapped only at high MAP).
        q = self._plo_l
        n0, n1 = (k * ni + i) * nj, (k * ni + i1) * nj
        m0, m1 = (k1 * ni + i) * nj, (k1 * ni + i1) * nj
        plo = ((1.0 - tk) * (w00 * q[n0 + j] + w01 * q[n0 + j1] + w10 * q[n1 + j] + w11 * q[n1 + j1])
               + tk * (w00 * q[m0 + j] + w01 * q[m0 + j1] + w10 * q[m1 + j] + w11 * q[m1 + j1]))
        if _floor and pi < plo:
            if self._tau > -math.inf and plo < self._p_sup:
                # pointwise floor: the model's own RGF at the unraised P_int decides (inputs already in the box)
                r, _ok = self.evaluate(rpm, ip, ep, pi, pe, False)
                if r <= self._tau:
                    return r, ok and not r > self._rmax
            pi = plo
            ok = False
        if self._fid == 1:
            g1 = pe / pi
            g2 = g1 * _psi_norm(pi / pe, GAMMA_BACKFLOW) if pi <= pe else -_psi_norm(pe / pi, GAMMA_BACKFLOW)
        else:
            pr = pi / pe
            g1 = pr**FOX_EXP_TRAPPED
            g2 = pr**FOX_EXP_OVERLAP * math.sqrt(abs(pe - pi) / DP_REF_PA)
        c = self._coef_l
        out = 0.0
        for kidx, wk in ((k, 1.0 - tk), (k1, tk)):
            b00 = ((kidx * ni + i) * nj + j) * 3
            b01 = ((kidx * ni + i) * nj + j1) * 3
            b10 = ((kidx * ni + i1) * nj + j) * 3
            b11 = ((kidx * ni + i1) * nj + j1) * 3
            s = (w00 * c[b00] + w01 * c[b01] + w10 * c[b10] + w11 * c[b11]
                 + (w00 * c[b00 + 1] + w01 * c[b01 + 1] + w10 * c[b10 + 1] + w11 * c[b11 + 1]) * g1
                 + (w00 * c[b00 + 2] + w01 * c[b01 + 2] + w10 * c[b10 + 2] + w11 * c[b11 + 2]) * g2)
            if self._link == 1:
                r = 0.0 if s <= 0.0 else s / (1.0 + s)
            elif self._link == 2:
                r = math.exp(s if s < 0.0 else 0.0)
            else:
                r = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
            out += wk * r
        if out > self._rmax:
            ok = False
        return out, ok

    def clamps(self, rpm: float, intake_phase_deg: float, exhaust_phase_deg: float,
               p_int_pa: float, p_exh_pa: float) -> tuple[list[Clamp], tuple[float, ...]]:
        """Which inputs :meth:`evaluate` clamps, and the five inputs it evaluates the model at; last,
        an ``RGF_LIMITED`` entry (model RGF and the limit) when the RGF is above ``rgf_max``.

        Empty list exactly when ``evaluate`` says in range (finite inputs); kept apart from
        ``evaluate`` so the per-cycle path pays for it only when an input is out of range."""
        x = [float(v) for v in (rpm, intake_phase_deg, exhaust_phase_deg, p_int_pa, p_exh_pa)]
        if not all(math.isfinite(v) for v in x):
            return [], (math.nan,) * 5
        limits = ((self._rpm_l[0], self._rpm_l[-1]), (self._ip_l[0], self._ip_l[-1]),
                  (self._ep_l[0], self._ep_l[-1]), self.p_int_range_pa, self.p_exh_range_pa)
        out: list[Clamp] = []
        used = list(x)
        for n, (lo, hi) in enumerate(limits):
            if x[n] < lo:
                used[n] = lo
                out.append(Clamp(RT_INPUTS[n], x[n], lo, "below range"))
            elif x[n] > hi:
                used[n] = hi
                out.append(Clamp(RT_INPUTS[n], x[n], hi, "above range"))
        plo = self._p_int_min_at(used[0], used[1], used[2])
        if used[3] < plo and not self._floor_lifted(used, plo):
            out = [c for c in out if c.name != "intake_pressure_pa"]
            # a limit at the upper bound: no mapped point near these speed and phasers at all
            why = (OUTSIDE_MAPPED if plo >= self._p_sup  # unsupported (UNSUPPORTED_REL: interpolation round-off)
                   else "below the mapped P_int limit")
            out.append(Clamp("intake_pressure_pa", x[3], plo, why))
            used[3] = plo
        if self.rgf_max is not None:
            rgf, _ok = self.evaluate(*x)
            if rgf > self._rmax:
                out.append(Clamp(RGF_LIMITED, rgf, self.rgf_max, ABOVE_RGF_MAX))
        return out, tuple(used)

    def _floor_lifted(self, used: list[float], plo: float) -> bool:
        """Pointwise floor: True when a P_int below the limit ``plo`` is kept (not flagged) at the box-clamped
        inputs ``used``, i.e. the limit is supported and the model's own RGF there is at most floor_rgf_point."""
        if self.floor_rgf_point is None or not plo < self._p_sup:
            return False
        r, _ok = self.evaluate(*used, False)
        return r <= self._tau

    def _p_int_min_at(self, rpm: float, ip: float, ep: float) -> float:
        """Lowest mapped P_int at clamped (rpm, phases), interpolated like the coefficients, Pa."""
        ig, eg, rg = self._ip_l, self._ep_l, self._rpm_l
        i, ti = _bracket(ig, ip)
        j, tj = _bracket(eg, ep)
        k, tk = _bracket(rg, rpm)
        q = self.p_int_min_pa
        i1, j1, k1 = min(i + 1, len(ig) - 1), min(j + 1, len(eg) - 1), min(k + 1, len(rg) - 1)
        out = 0.0
        for kk, wk in ((k, 1.0 - tk), (k1, tk)):
            out += wk * ((1 - ti) * (1 - tj) * q[kk, i, j] + (1 - ti) * tj * q[kk, i, j1]
                         + ti * (1 - tj) * q[kk, i1, j] + ti * tj * q[kk, i1, j1])
        return float(out)

    def evaluate_compiled(self, rpm: float, intake_phase_deg: float, exhaust_phase_deg: float,
                          p_int_pa: float, p_exh_pa: float) -> tuple[float, bool]:
        """Same as :meth:`evaluate` through the numba kernel (for comparison and benchmarking)."""
        from .kernels import eval_one

        r, ok = eval_one(self._fid, self._link, self.rpm, self.intake_phase_deg, self.exhaust_phase_deg,
                         self._coef_flat(), self.p_int_min_pa.reshape(-1), self._lim, self._rmax, self._tau, float(rpm),
                         float(intake_phase_deg), float(exhaust_phase_deg), float(p_int_pa), float(p_exh_pa))
        return float(r), bool(ok)

    def _coef_flat(self) -> np.ndarray:
        return self.coef.reshape(-1)

    def evaluate_many(self, rpm, intake_phase_deg, exhaust_phase_deg, p_int_pa, p_exh_pa
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised evaluation (numba); inputs broadcast to one shape; returns (rgf, in_range) arrays."""
        from .kernels import eval_many

        arrs = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64)
                                     for a in (rpm, intake_phase_deg, exhaust_phase_deg, p_int_pa, p_exh_pa)))
        shape = arrs[0].shape
        flat = [np.ascontiguousarray(a).reshape(-1) for a in arrs]
        out = np.empty(flat[0].size)
        ok = np.empty(flat[0].size, dtype=np.bool_)
        eval_many(self._fid, self._link, self.rpm, self.intake_phase_deg, self.exhaust_phase_deg,
                  self._coef_flat(), self.p_int_min_pa.reshape(-1), self._lim, self._rmax, self._tau, *flat,
                  out, ok)
        return out.reshape(shape), ok.reshape(shape)

    # ------------------------------------------------------------------ persistence
    def tables_only(self) -> "RtModel":
        """The same tables and ranges with no domain limit (MAP floor) and no output limit."""
        return RtModel(form=self.form, rpm=self.rpm, intake_phase_deg=self.intake_phase_deg,
                       exhaust_phase_deg=self.exhaust_phase_deg, coef=self.coef, p_int_range_pa=self.p_int_range_pa,
                       p_exh_range_pa=self.p_exh_range_pa, engine=self.engine)

    def content_hash(self) -> str:
        """Short hash of what determines the model's output (form, grids, tables, limits). The output
        limit and the pointwise floor enter only when set, so a calibration without them keeps its id."""
        h = hashlib.sha256()
        h.update(self.form.encode())
        arrays = [self.rpm, self.intake_phase_deg, self.exhaust_phase_deg, self.coef,
                  np.array([*self.p_int_range_pa, *self.p_exh_range_pa]), self.p_int_min_pa]
        if self.rgf_max is not None:
            arrays.append(np.array([self.rgf_max]))
        if self.floor_rgf_point is not None:  # a marker first, so it can never alias an rgf_max
            arrays.append(np.array([-1.0, self.floor_rgf_point]))
        for a in arrays:
            h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
        return h.hexdigest()[:12]

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary (the calibration file's content)."""
        return {
            "format": CALIBRATION_FORMAT,
            "version": CALIBRATION_VERSION,
            "calibration_id": self.calibration_id,
            "engine": self.engine,
            "form": self.form,
            "form_description": FORMS[self.form].description,
            "units": {"rpm": "rev/min", "intake_phase_deg": "crank deg advance",
                      "exhaust_phase_deg": "crank deg retard", "pressure": "Pa", "rgf": "fraction 0..1"},
            "rpm": self.rpm.tolist(),
            "intake_phase_deg": self.intake_phase_deg.tolist(),
            "exhaust_phase_deg": self.exhaust_phase_deg.tolist(),
            "p_int_range_pa": list(self.p_int_range_pa),
            "p_exh_range_pa": list(self.p_exh_range_pa),
            "coef_layout": "coef[rpm][intake_phase][exhaust_phase] = [A0, A1, A2]",
            "coef": self.coef.tolist(),
            "p_int_min_pa_layout": "p_int_min_pa[rpm][intake_phase][exhaust_phase]: lowest mapped P_int, Pa",
            "p_int_min_pa": self.p_int_min_pa.tolist(),
            **({} if self.rgf_max is None else {
                "rgf_max": self.rgf_max,
                "rgf_max_note": "output limit, fraction: a model RGF above it is flagged (in_range false), "
                                "the value published unclamped"}),
            **({} if self.floor_rgf_point is None else {
                "floor_rgf_point": self.floor_rgf_point,
                "floor_rgf_point_note": "pointwise P_int floor, fraction: a P_int below p_int_min_pa is kept and "
                                        "not flagged where the model's RGF at it is at most this (not where the "
                                        "limit is the upper P_int bound)"}),
            "provenance": self.provenance,
        }

    def save(self, path: str | Path) -> Path:
        """Write the calibration JSON file."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RtModel":
        """Model from a calibration dictionary; checks the format and the id."""
        if d.get("format") != CALIBRATION_FORMAT:
            raise ValueError(f"not a real-time model calibration (format={d.get('format')!r})")
        if int(d.get("version", 0)) != CALIBRATION_VERSION:
            raise ValueError(f"unsupported calibration version {d.get('version')!r}")
        m = cls(form=d["form"], rpm=np.array(d["rpm"]), intake_phase_deg=np.array(d["intake_phase_deg"]),
                exhaust_phase_deg=np.array(d["exhaust_phase_deg"]), coef=np.array(d["coef"]),
                p_int_range_pa=tuple(d["p_int_range_pa"]), p_exh_range_pa=tuple(d["p_exh_range_pa"]),
                engine=d.get("engine", ""), calibration_id=d.get("calibration_id", ""),
                provenance=d.get("provenance", {}),
                p_int_min_pa=np.array(d["p_int_min_pa"]) if "p_int_min_pa" in d else None,
                rgf_max=d.get("rgf_max"), floor_rgf_point=d.get("floor_rgf_point"))
        if not m.calibration_id.endswith(m.content_hash()):
            raise ValueError(f"calibration id {m.calibration_id!r} does not match the table content "
                             f"(hash {m.content_hash()}): file edited or corrupted")
        return m

    @classmethod
    def load(cls, path: str | Path) -> "RtModel":
        """Load a calibration JSON file (a bare name is looked up in config/calibration/)."""
        p = Path(path)
        if not p.exists() and not p.suffix and len(p.parts) == 1:
            from residual_estimator_ros.paths import config_dir

            p = config_dir() / "calibration" / f"{path}.json"
        if not p.exists():
            raise FileNotFoundError(f"calibration file not found: {path}")
        return cls.from_dict(json.loads(p.read_text()))
