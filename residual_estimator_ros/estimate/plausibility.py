"""Plausibility of a converged estimate: is the fitted simulation a believable account of the trace?

The estimator can meet its four targets on data that is wrong in a way the targets do
not see: a crank-angle reference off by degrees (TDC phasing), a transducer gain error,
or a trace so noisy that the compression polytropic exponent (and with it the pegging)
is set by the noise. Each leaves a fingerprint in how the converged simulation and the
pegged measured trace compare *outside* the targets, and the checks here read it:

``noise``       sensor noise of the measured (ensemble-mean) trace, from the spread of
                its second differences over intake and compression (white noise of RMS
                s gives second differences of RMS s sqrt(6)); it sets the standard error
                of the measured polyC. Above ``polyc_se_max`` the pegging is noise.
``phasing``     the polytropic exponent of the expansion (after the burn) of the measured
                trace against the simulation's: a crank reference off by d deg changes
                the measured exponent by about 0.02-0.03 per deg, the model by much less.
                Only a closed cylinder expands polytropically: the window ends
                ``expansion_evo_margin_deg`` before the exhaust valve opens (blowdown bends
                both curves by how well the model's exhaust pressure matches, not by the
                phasing); when less than ``expansion_min_length_deg`` is left (early EVO)
                the check is not made and a note says so.
``shape``       the RMS of simulated - measured pressure over late compression (from the
                start of the pressure target window to ``shape_end_deg``, before the burn):
                a gain or phasing error bends the measured compression away from any
                polytropic curve, so the fit cannot follow it. The limit is a floor
                (model error on clean data) plus a multiple of the noise.
``residual``    the RMS of the fit residual over the pressure target window itself,
                against the same kind of limit.
``imep``        the gross IMEP of the measured trace against the simulation's (both burn
                the measured fuel): a gain error scales the measured work by the gain.

All limits are dataclass fields (engineering choices, set on the 26 intrinsic-study
cases with clean inputs and the three wrong-data cases of the tests, see
test/estimate/test_plausibility.py). The module is pure (numpy only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .pegging import polytropic_exponent


@dataclass
class PlausibilityConfig:
    """Limits of the plausibility checks (units in the names)."""

    enabled: bool = True
    noise_band_deg: tuple[float, ...] = (-300.0, -60.0)   # where the noise is read, deg after firing TDC
    polyc_se_max: float = 0.05              # largest standard error of the measured polyC from noise
                                            # (about 2 % RGF of pegging error through auto-pegging)
    expansion_window_deg: tuple[float, ...] = (70.0, 110.0)   # expansion polytropic window, deg
    polye_mismatch_max: float = 0.06        # |polyE measured - simulated|, dimensionless
    expansion_evo_margin_deg: float = 5.0   # the expansion window ends this far before EVO, deg
    expansion_min_length_deg: float = 15.0  # shorter closed-valve expansion: phasing not checked, deg
    shape_end_deg: float = -20.0            # end of the late-compression shape window, deg
    # the two residual checks catch gross misfits only (a classic pegging method leaves
    # 10-15 kPa of late-compression residual on clean data; phasing and gain are caught above)
    shape_floor_pa: float = 30.0e3          # model-error floor of the shape RMS residual, Pa
    residual_floor_pa: float = 10.0e3       # ... and of the target-window RMS residual, Pa
    noise_factor: float = 3.0               # limits = floor + noise_factor x noise RMS
    imep_mismatch_max: float = 0.12         # |IMEPg measured / simulated - 1|, fraction

    @staticmethod
    def from_dict(d: dict | None) -> "PlausibilityConfig":
        """From a parameter dict (unknown keys raise)."""
        d = dict(d or {})
        unknown = set(d) - set(PlausibilityConfig.__dataclass_fields__)
        if unknown:
            raise ValueError(f"unknown plausibility parameter(s): {sorted(unknown)}")
        return PlausibilityConfig(**d)


@dataclass
class Plausibility:
    """Metrics of one converged estimate and the checks that failed (empty = plausible)."""

    noise_rms_pa: float = math.nan
    polyc_se: float = math.nan
    polyc_expansion_measured: float = math.nan
    polyc_expansion_simulated: float = math.nan
    trace_residual_rms_pa: float = math.nan
    pressure_residual_rms_pa: float = math.nan
    imep_ratio: float = math.nan
    failed: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)   # checks that could not be made, and why

    @property
    def ok(self) -> bool:
        return not self.failed

    def reason(self) -> str:
        return "; ".join(self.failed)


def noise_rms(theta_deg: np.ndarray, p_pa: np.ndarray, band_deg: tuple[float, ...]) -> float:
    """Robust RMS of white noise on a trace from its second differences in ``band_deg``, Pa."""
    sel = (theta_deg >= band_deg[0]) & (theta_deg <= band_deg[1])
    d2 = np.diff(np.asarray(p_pa, dtype=float)[sel], 2)
    if d2.size < 10:
        return math.nan
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return 1.4826 * mad / math.sqrt(6.0)


def polyc_standard_error(theta_deg: np.ndarray, p_pa: np.ndarray, v_m3: np.ndarray, noise_pa: float,
                         start_deg: float, length_deg: float) -> float:
    """Standard error of the log-log polyC regression when every sample carries ``noise_pa``."""
    sel = (theta_deg >= start_deg - 1e-9) & (theta_deg <= start_deg + length_deg + 1e-9)
    p = np.asarray(p_pa, dtype=float)[sel]
    if sel.sum() < 3 or np.any(p <= 0):
        return math.inf
    x = np.log(np.asarray(v_m3, dtype=float)[sel])
    xm = x - x.mean()
    # d ln p = dp / p: the regression slope's variance is sum(xm^2 (s/p)^2) / (sum xm^2)^2
    return float(math.sqrt(np.sum((xm * noise_pa / p) ** 2)) / np.dot(xm, xm))


def _rms_between(theta_deg, p_meas, theta_sim, p_sim, lo_deg: float, hi_deg: float) -> float:
    sel = (theta_deg >= lo_deg) & (theta_deg <= hi_deg)
    if sel.sum() < 3:
        return math.nan
    d = np.interp(theta_deg[sel], theta_sim, p_sim) - p_meas[sel]
    return float(np.sqrt(np.mean(d * d)))


def _imep_gross(theta_deg, p, v) -> float:
    """Gross indicated work over compression and expansion (-180..180 deg) per swept volume, Pa."""
    sel = (theta_deg >= -180.0) & (theta_deg <= 180.0)
    vv = np.asarray(v, dtype=float)[sel]
    w = float(np.trapezoid(np.asarray(p, dtype=float)[sel], vv)) if hasattr(np, "trapezoid") else \
        float(np.trapz(np.asarray(p, dtype=float)[sel], vv))
    return w / float(vv.max() - vv.min())


def expansion_window(cfg: PlausibilityConfig, evo_deg: float = math.inf) -> tuple[float, float]:
    """(start, length) in deg after firing TDC of the expansion window, cut to end
    ``expansion_evo_margin_deg`` before the exhaust valve opens at ``evo_deg`` (the length can
    come out short or negative: then there is no closed-valve expansion to read)."""
    start, end = cfg.expansion_window_deg[0], cfg.expansion_window_deg[1]
    if math.isfinite(evo_deg):
        end = min(end, evo_deg - cfg.expansion_evo_margin_deg)
    return start, end - start


def assess(theta_deg: np.ndarray, p_meas_pa: np.ndarray, v_m3: np.ndarray, theta_sim_deg: np.ndarray,
           p_sim_pa: np.ndarray, v_sim_m3: np.ndarray, target_window_deg: tuple[float, float],
           polyc_start_deg: float, polyc_length_deg: float,
           cfg: PlausibilityConfig | None = None, evo_deg: float = math.inf) -> Plausibility:
    """All metrics and failed checks of a converged fit (pegged measured vs simulated trace).

    ``theta_sim_deg`` may run over any 720 deg range; it is wrapped to -360..360 here."""
    cfg = cfg or PlausibilityConfig()
    th = np.asarray(theta_deg, dtype=float)
    pm = np.asarray(p_meas_pa, dtype=float)
    ts = (np.asarray(theta_sim_deg, dtype=float) + 360.0) % 720.0 - 360.0
    o = np.argsort(ts)
    ts, ps, vs = ts[o], np.asarray(p_sim_pa, dtype=float)[o], np.asarray(v_sim_m3, dtype=float)[o]
    res = Plausibility()
    res.noise_rms_pa = noise_rms(th, pm, cfg.noise_band_deg)
    res.polyc_se = polyc_standard_error(th, pm, v_m3, res.noise_rms_pa, polyc_start_deg, polyc_length_deg)
    e0, e1 = expansion_window(cfg, evo_deg)
    if e1 >= cfg.expansion_min_length_deg:
        try:
            res.polyc_expansion_measured = polytropic_exponent(th, pm, v_m3, e0, e1)
            res.polyc_expansion_simulated = polytropic_exponent(ts, ps, vs, e0, e1)
        except ValueError:
            pass
    else:
        res.notes.append(f"phasing not checked: the exhaust valve opens at {evo_deg:.0f} deg, "
                         f"{max(e1, 0.0):.0f} deg of closed-valve expansion after {e0:.0f} deg")
    res.trace_residual_rms_pa = _rms_between(th, pm, ts, ps, target_window_deg[0], cfg.shape_end_deg)
    res.pressure_residual_rms_pa = _rms_between(th, pm, ts, ps, target_window_deg[0], target_window_deg[1])
    res.imep_ratio = _imep_gross(th, pm, v_m3) / _imep_gross(ts, ps, vs)
    if not cfg.enabled:
        return res
    noise = res.noise_rms_pa if math.isfinite(res.noise_rms_pa) else 0.0
    if not res.polyc_se <= cfg.polyc_se_max:
        res.failed.append(f"noise: trace noise {noise / 1e3:.1f} kPa RMS gives polyC a standard error of "
                          f"{res.polyc_se:.2g} (max {cfg.polyc_se_max:g})")
    d_e = res.polyc_expansion_measured - res.polyc_expansion_simulated
    if e1 >= cfg.expansion_min_length_deg and not abs(d_e) <= cfg.polye_mismatch_max:
        res.failed.append(f"phasing: expansion polytropic exponent measured {res.polyc_expansion_measured:.3f} vs "
                          f"simulated {res.polyc_expansion_simulated:.3f} (max mismatch {cfg.polye_mismatch_max:g}; "
                          f"crank reference / TDC phasing?)")
    lim_shape = cfg.shape_floor_pa + cfg.noise_factor * noise
    if not res.trace_residual_rms_pa <= lim_shape:
        res.failed.append(f"shape: late-compression fit residual {res.trace_residual_rms_pa / 1e3:.1f} kPa RMS "
                          f"> {lim_shape / 1e3:.1f} kPa (gain or phasing error?)")
    lim_res = cfg.residual_floor_pa + cfg.noise_factor * noise
    if not res.pressure_residual_rms_pa <= lim_res:
        res.failed.append(f"residual: target-window fit residual {res.pressure_residual_rms_pa / 1e3:.1f} kPa RMS "
                          f"> {lim_res / 1e3:.1f} kPa")
    if not abs(res.imep_ratio - 1.0) <= cfg.imep_mismatch_max:
        res.failed.append(f"gain: gross IMEP of the trace is {res.imep_ratio:.3f} x the simulation's burning the "
                          f"measured fuel (max {cfg.imep_mismatch_max:g} off; transducer gain?)")
    return res
