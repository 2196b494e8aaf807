"""Checks of single test-cell messages, each failure with a reason code and a detail.

Reason codes (stable strings, counted on /diagnostics):

pressure: ``cylinder_out_of_range``, ``speed_invalid``, ``crank_step_mismatch``,
``crank_start_mismatch``, ``wrong_length``, ``nan_or_inf``,
``pressure_unit_slip`` (values that look like bar, kPa or MPa instead of Pa),
``pressure_out_of_range``, ``trace_shape_implausible`` (the trace does not rise over
compression, or its peak is not near firing TDC: sign-inverted, shifted by a wrong
crank reference, or not a cylinder-pressure trace).

averages: ``averages_missing`` (a required field is NaN/inf), ``averages_unit_slip``
(a value that looks like bar instead of Pa, deg C instead of K, g/s instead of
kg/s), ``averages_out_of_range``.

The physical limits are engineering choices for a spark-ignition or diesel test
cell; they are wide on purpose: they catch unit slips and broken channels, not
unusual but real operating points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .records import Averages, CheckResult, PressureCycle


@dataclass
class IngestConfig:
    """What the window node expects from the test cell (units in the names)."""

    n_cylinders: int = 6                 # cylinders numbered 1..n_cylinders, dimensionless
    theta_step_deg: float = 0.5          # expected crank-angle step of the pressure traces, deg
    theta_start_deg: float = -360.0      # expected first angle of a trace, deg after firing TDC
    cycle_length_deg: float = 720.0      # one four-stroke cycle, deg
    angle_tol_deg: float = 1e-6          # tolerance on step/start comparisons, deg
    rpm_min: float = 100.0               # plausible engine speed range, rev/min
    rpm_max: float = 12000.0
    # Cylinder pressure: absolute (pegged) traces must stay inside [p_abs_min_pa, p_max_pa];
    # relative (piezo) traces have an unknown offset, so only |p| <= p_max_pa and the
    # span max-min is checked. A span below p_span_min_pa is a unit slip (bar/kPa).
    p_abs_min_pa: float = 1.0e3          # lowest plausible absolute cylinder pressure, Pa
    p_max_pa: float = 3.0e7              # highest plausible cylinder pressure (300 bar), Pa
    p_span_min_pa: float = 1.0e5         # smallest plausible max-min over a fired or motored cycle, Pa
    # Averages
    required_averages: tuple[str, ...] = (
        "engine_speed_rpm", "intake_manifold_pressure_pa", "exhaust_manifold_pressure_pa",
        "intake_air_temperature_k", "exhaust_temperature_k", "air_mass_flow_kg_s",
        "fuel_mass_flow_kg_s", "intake_cam_phase_deg", "exhaust_cam_phase_deg")
    manifold_p_min_pa: float = 1.0e4     # lowest plausible manifold pressure (0.1 bar), Pa
    manifold_p_max_pa: float = 6.0e5     # highest plausible manifold pressure (6 bar), Pa
    temp_min_k: float = 200.0            # below this a temperature is deg C, not K
    temp_max_k: float = 1600.0           # hottest plausible exhaust thermocouple reading, K
    air_flow_max_kg_s: float = 2.0       # above this an air flow is g/s, not kg/s
    fuel_flow_max_kg_s: float = 0.2      # above this a fuel flow is g/s, not kg/s
    cam_phase_abs_max_deg: float = 120.0 # largest plausible phaser travel, crank deg
    # Trace shape (sign and crank reference): over compression (BDC -> TDC) the pressure must
    # rise by at least compression_rise_min_fraction of the trace span, and the peak must lie
    # in peak_window_deg (a motored trace peaks just before TDC, a fired one 5-40 deg after)
    compression_rise_min_fraction: float = 0.3   # fraction of max - min
    peak_window_deg: tuple[float, ...] = (-20.0, 60.0)  # deg after firing TDC

    @property
    def samples_per_trace(self) -> int:
        """Samples in one cycle's trace at the configured step."""
        return int(round(self.cycle_length_deg / self.theta_step_deg))

    @staticmethod
    def from_dict(d: dict) -> "IngestConfig":
        """Build from a parameter dict, ignoring keys that are not fields."""
        return IngestConfig(**_coerce(IngestConfig(), d))


def _coerce(default, d: dict) -> dict:
    """Known keys of d, each converted to the type of the dataclass default (YAML gives
    '1.0e5' as a string and 10 as an int); a value that does not convert raises ValueError."""
    out = {}
    for k, v in d.items():
        if k not in type(default).__dataclass_fields__:
            continue
        ref = getattr(default, k)
        try:
            if isinstance(ref, bool):
                out[k] = v if isinstance(v, bool) else str(v).lower() in ("1", "true", "yes")
            elif isinstance(ref, (int, float)):
                out[k] = type(ref)(float(v)) if isinstance(ref, float) else int(v)
            elif isinstance(ref, tuple):
                out[k] = tuple(v)
            else:
                out[k] = v
        except (TypeError, ValueError) as exc:
            raise ValueError(f"parameter {k}: {v!r} is not a {type(ref).__name__}") from exc
    return out


def check_pressure(pc: PressureCycle, cfg: IngestConfig) -> CheckResult:
    """Check one pressure cycle; the first failing check gives the reason."""
    where = f"cycle {pc.cycle} cyl {pc.cylinder}"
    if not 1 <= int(pc.cylinder) <= cfg.n_cylinders:
        return CheckResult.bad("cylinder_out_of_range",
                               f"{where}: cylinder {pc.cylinder} not in 1..{cfg.n_cylinders}")
    if not (math.isfinite(pc.engine_speed_rpm) and cfg.rpm_min <= pc.engine_speed_rpm <= cfg.rpm_max):
        return CheckResult.bad("speed_invalid",
                               f"{where}: engine speed {pc.engine_speed_rpm} rpm outside "
                               f"[{cfg.rpm_min}, {cfg.rpm_max}]")
    if not (math.isfinite(pc.theta_step_deg) and abs(pc.theta_step_deg - cfg.theta_step_deg) <= cfg.angle_tol_deg):
        return CheckResult.bad("crank_step_mismatch",
                               f"{where}: crank step {pc.theta_step_deg} deg, config {cfg.theta_step_deg} deg")
    if not (math.isfinite(pc.theta_start_deg)
            and abs(pc.theta_start_deg - cfg.theta_start_deg) <= cfg.angle_tol_deg):
        return CheckResult.bad("crank_start_mismatch",
                               f"{where}: first angle {pc.theta_start_deg} deg, config {cfg.theta_start_deg} deg")
    p = np.asarray(pc.pressure_pa, dtype=np.float64)
    n = cfg.samples_per_trace
    if p.size != n:
        return CheckResult.bad("wrong_length",
                               f"{where}: {p.size} samples, expected {n} for {cfg.cycle_length_deg} deg "
                               f"at {cfg.theta_step_deg} deg")
    bad = ~np.isfinite(p)
    if bad.any():
        return CheckResult.bad("nan_or_inf", f"{where}: {int(bad.sum())} NaN/inf samples "
                                             f"(first at index {int(np.argmax(bad))})")
    pmin, pmax = float(p.min()), float(p.max())
    span = pmax - pmin
    if span < cfg.p_span_min_pa:
        # A fired or motored cycle always swings by more than a bar; a tiny span is
        # a trace sent in bar, kPa or MPa instead of Pa (or a dead channel).
        unit = "MPa or bar" if pmax < 10.0 else "bar" if pmax < 1.0e3 else "kPa" if pmax < 1.0e5 else "a dead channel"
        return CheckResult.bad("pressure_unit_slip",
                               f"{where}: span {span:.4g} 'Pa' (max {pmax:.4g}) is below "
                               f"{cfg.p_span_min_pa:.3g} Pa: values look like {unit}, not Pa")
    if pmax > cfg.p_max_pa or pmin < -cfg.p_max_pa:
        return CheckResult.bad("pressure_out_of_range",
                               f"{where}: pressure [{pmin:.4g}, {pmax:.4g}] Pa beyond +/-{cfg.p_max_pa:.3g} Pa")
    if pc.pegged and pmin < cfg.p_abs_min_pa:
        return CheckResult.bad("pressure_out_of_range",
                               f"{where}: absolute (pegged) pressure down to {pmin:.4g} Pa "
                               f"< {cfg.p_abs_min_pa:.3g} Pa")
    return check_trace_shape(p, pc.theta_start_deg, pc.theta_step_deg, cfg, where)


def check_trace_shape(p: np.ndarray, theta_start_deg: float, theta_step_deg: float, cfg: IngestConfig,
                      where: str = "") -> CheckResult:
    """Sign and crank-reference sanity: compression rises, the peak is near firing TDC."""
    theta = theta_start_deg + theta_step_deg * np.arange(p.size)
    lo, hi = float(cfg.peak_window_deg[0]), float(cfg.peak_window_deg[1])
    if theta[0] > -180.0 or theta[-1] < hi:
        return CheckResult.good()   # the trace does not cover compression: nothing to judge
    span = float(p.max() - p.min())
    p_bdc = float(np.interp(-180.0, theta, p))
    p_tdc = float(np.interp(0.0, theta, p))
    rise = p_tdc - p_bdc
    if rise < cfg.compression_rise_min_fraction * span:
        return CheckResult.bad("trace_shape_implausible",
                               f"{where}: pressure rises {rise:.4g} Pa from BDC to TDC, less than "
                               f"{cfg.compression_rise_min_fraction:g} x the span {span:.4g} Pa "
                               f"(sign-inverted trace or wrong crank reference)")
    peak = float(theta[int(np.argmax(p))])
    if not lo <= peak <= hi:
        return CheckResult.bad("trace_shape_implausible",
                               f"{where}: peak pressure at {peak:.1f} deg, outside {lo:g}..{hi:g} deg "
                               f"after firing TDC (wrong crank reference or not a cylinder trace)")
    return CheckResult.good()


def check_averages(av: Averages, cfg: IngestConfig) -> CheckResult:
    """Check one cycle's averages: required fields present, values physical, no unit slips."""
    where = f"averages cycle {av.cycle}"
    missing = [n for n in cfg.required_averages if not math.isfinite(float(getattr(av, n)))]
    if missing:
        return CheckResult.bad("averages_missing", f"{where}: not measured (NaN/inf): {', '.join(missing)}")
    rpm = av.engine_speed_rpm
    if not cfg.rpm_min <= rpm <= cfg.rpm_max:
        return CheckResult.bad("averages_out_of_range", f"{where}: speed {rpm} rpm outside "
                                                        f"[{cfg.rpm_min}, {cfg.rpm_max}]")
    for name in ("intake_manifold_pressure_pa", "exhaust_manifold_pressure_pa"):
        v = float(getattr(av, name))
        if not math.isfinite(v):
            continue
        if 0.0 < v < 20.0:
            return CheckResult.bad("averages_unit_slip", f"{where}: {name} = {v:.4g}: looks like bar, not Pa")
        if 20.0 <= v < 1.0e3:
            return CheckResult.bad("averages_unit_slip", f"{where}: {name} = {v:.4g}: looks like kPa, not Pa")
        if not cfg.manifold_p_min_pa <= v <= cfg.manifold_p_max_pa:
            return CheckResult.bad("averages_out_of_range",
                                   f"{where}: {name} = {v:.4g} Pa outside "
                                   f"[{cfg.manifold_p_min_pa:.3g}, {cfg.manifold_p_max_pa:.3g}] Pa")
    for name in ("intake_air_temperature_k", "exhaust_temperature_k"):
        v = float(getattr(av, name))
        if not math.isfinite(v):
            continue
        if v < cfg.temp_min_k:
            return CheckResult.bad("averages_unit_slip", f"{where}: {name} = {v:.4g}: looks like deg C, not K")
        if v > cfg.temp_max_k:
            return CheckResult.bad("averages_out_of_range", f"{where}: {name} = {v:.4g} K > {cfg.temp_max_k} K")
    for name, vmax in (("air_mass_flow_kg_s", cfg.air_flow_max_kg_s),
                       ("fuel_mass_flow_kg_s", cfg.fuel_flow_max_kg_s)):
        v = float(getattr(av, name))
        if not math.isfinite(v):
            continue
        if v < 0.0:
            return CheckResult.bad("averages_out_of_range", f"{where}: {name} = {v:.4g} kg/s is negative")
        if v > vmax:
            return CheckResult.bad("averages_unit_slip",
                                   f"{where}: {name} = {v:.4g} > {vmax} kg/s: looks like g/s, not kg/s")
    egr = float(av.egr_fraction)
    if math.isfinite(egr) and not 0.0 <= egr < 1.0:
        return CheckResult.bad("averages_out_of_range", f"{where}: egr_fraction = {egr:.4g} not in [0, 1)")
    for name in ("intake_cam_phase_deg", "exhaust_cam_phase_deg"):
        v = float(getattr(av, name))
        if math.isfinite(v) and abs(v) > cfg.cam_phase_abs_max_deg:
            return CheckResult.bad("averages_out_of_range",
                                   f"{where}: {name} = {v:.4g} deg beyond +/-{cfg.cam_phase_abs_max_deg} deg")
    return CheckResult.good()
