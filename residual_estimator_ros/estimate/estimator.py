"""On-line residual estimator, the paper's "cylinder-pressure method" (docs/method.md §2).

A single-cylinder simulation with constant boundary pressures is driven until
it reproduces four measured quantities; the residual is then read off the
simulation at IVC. Unknowns u and targets r (solved jointly, square system):

=====================  =============================================  ==========================
unknown                meaning                                        target (residual)
=====================  =============================================  ==========================
``p_int``              intake boundary pressure, Pa                   simulated = measured airflow
``resid``              residual-modulation control (mode a/b/c/bc)    simulated = measured mean pressure
                                                                       over an early-compression window
``ln_ht_exh``          ln of the exhaust-pipe HT multiplier           simulated = measured thermocouple T
``peg``                pegging offset added to the relative trace, Pa polyC(measured + peg) = polyC(sim)
=====================  =============================================  ==========================

In code each row is an ``unknowns.Unknown`` (name, scale, bounds, tolerance, initial value,
the mismatch it is matched to), built in ``_Problem._unknown``; the order of the Newton
system is one of the layout tuples of ``estimate/unknowns.py``.

The last row is the paper's auto-pegging: instead of re-pegging the measured
trace after each simulation, the offset is an unknown of the same Newton
system, so the converged point is the same self-consistent airflow / pressure /
temperature / residual set, reached with fewer simulations. With a classic
pegging method the offset is fixed before the solve and the row is dropped.

Residual modulation (``EstimatorConfig.resid_mode``):
  "a"  burned-gas source/sink (kg/cycle): on the cylinder during negative
       overlap when the valve timing has none, else at the intake valve's
       upstream side during intake backflow (``a_variant`` overrides);
  "b"  scale of the intake and exhaust backflow effective areas, exp(u);
       with negative valve overlap the cylinder source of (a) is used instead;
  "c"  the exhaust boundary pressure itself, Pa;
  "bc" one control z: P_exh = P_exh,meas + z * bc_pexh_step_pa and backflow
       area scale exp(z * bc_log_area_step) (default).

Solver: damped Newton on tolerance-scaled residuals in scaled unknowns, with a
finite-difference Jacobian (each column one warm-started simulation) refreshed
when a step fails and Broyden-updated otherwise, bounds by clipping. Warm start
reuses the previous estimate's unknowns, Jacobian and cyclic state: a window
whose inputs changed slightly then needs one or two simulations.

Status rules (never a number presented as good): ``rgf`` is NaN unless
``converged``. "ok" = every target within tolerance; "ok: solver stalled ..." =
the solver stopped within ``accept_factor`` x tolerance because the simulation
is not smooth at that point; "ok; exhaust temperature not matched ..." = the
thermocouple target lies beyond what the exhaust imaginary pipe can do (it only
removes heat), the multiplier is held at its bound and the miss is at most
``t_exh_unmatched_max_k``. Anything else is a failure with its reason.

Uncertainty: dRGF/dx for every input of docs/method.md §3 by the implicit-function
theorem at the solution (one warm simulation per input plus a fresh Jacobian),
combined with the 1-sigma values; reused on warm starts at the same operating
point.

Burn parameters: CA50 and the 10-90 duration of a fast heat-release analysis
of the pegged measured trace; after the solve the same analysis is run on the
simulated trace and the simulation's Wiebe inputs are corrected by the
difference (``burn_closure``), so simulated and measured traces have the same
apparent burn points.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, NamedTuple

import numpy as np

from residual_estimator_ros.estimate import pegging as peg
from residual_estimator_ros.estimate import plausibility as plaus
from residual_estimator_ros.estimate.options import (FallbackChoice, IntakeTemperatureSite, Method, Pegging, ResidMode,
                                                     option_values, parse_option)
from residual_estimator_ros.estimate.simadapter import Controls, SimAdapter, SimOutput
from residual_estimator_ros.estimate.uncertainty import (
    MODEL_STRUCTURE, MODEL_STRUCTURE_SIGMA_RGF, apply_perturbation, combine_sigma, default_sigmas, parameters_for,
    total_sigma)
from residual_estimator_ros.estimate.unknowns import (
    AIRFLOW_MISMATCH, EXHAUST_TEMPERATURE_MISMATCH_K, LAYOUT_PORT_PRESSURE, LN_HT_EXH, P_INT, PEG,
    POLYC_MISMATCH, PRESSURE_MISMATCH_PA, RESID, Unknown, cylinder_pressure_layout)
from residual_estimator_ros.estimate.window import Window
from residual_estimator_ros.physics.heat_release import apparent_heat_release

# the accepted option strings (CLI choices, error messages)
METHODS = option_values(Method)
RESID_MODES = option_values(ResidMode)
PEGGING = option_values(Pegging)

_NAN = float("nan")


@dataclass
class EstimatorConfig:
    """Estimator settings (SI; crank angles deg). Engineering choices where docs/method.md is silent.

    ``method``, ``resid_mode`` and ``pegging`` accept their Enum or its string (config files,
    CLI, ROS parameters) and hold the Enum member after construction."""

    method: Method = Method.CYLINDER_PRESSURE
    resid_mode: ResidMode = ResidMode.BC
    a_variant: str = "auto"            # "auto" | "a_intake_backflow" | "a_nvo" | "a_late_evc"
    bc_pexh_step_pa: float = 2.0e3     # P_exh change per unit of the b+c control, Pa
    bc_log_area_step: float = 0.25     # ln(backflow area scale) per unit of the b+c control
    bc_max_area_scale: float = 3.0     # the b part of b+c stays within [1/3, 3]
    pegging: Pegging = Pegging.POLYC
    known_offset_pa: float = 0.0       # for pegging == "known": offset added to the relative trace, Pa
    polyc_start_deg: float = peg.POLYC_START_DEG
    polyc_length_deg: float = peg.POLYC_LENGTH_DEG
    pressure_window_after_ivc_deg: float = 10.0   # target window starts this long after IVC, deg
    pressure_window_end_deg: float = -60.0        # ... and ends here (deg after firing TDC)
    pressure_window_min_deg: float = 15.0         # shortest usable window, deg
    exhaust_window_deg: tuple[float, float] = (270.0, 330.0)  # classic exhaust-stroke pegging window
    fit_exhaust_ht: bool = True
    # range of the fitted exhaust imaginary-pipe HT multiplier; at a bound the multiplier is
    # held and the thermocouple miss reported (up to t_exh_unmatched_max_k)
    ht_exh_mult_bounds: tuple[float, float] = (math.exp(-3.5), math.exp(3.5))
    burn_closure: bool = True
    burn_closure_tol_deg: float = 0.3
    burn_closure_tol_warm_deg: float = 1.5
    hr_gamma: float | str = "gatowski"
    step_deg: float = 0.5
    # convergence tolerances of the targets
    tol_airflow: float = 1.0e-3        # relative
    tol_pressure_pa: float = 30.0
    tol_t_exh_k: float = 1.0
    tol_polyc: float = 2.0e-4
    max_iter: int = 25
    max_sims: int = 150
    # A simulation that is not smooth in its inputs (integer sub-step counts,
    # event quantisation) can leave the solver stalled just outside the
    # tolerances. A stalled solution within accept_factor x tolerance on every
    # target is accepted, with the status saying so; beyond it the window fails.
    accept_factor: float = 5.0
    # a stalled solution is published as converged only when this is true (default: it is
    # reported, with converged = false and the stall in the status)
    accept_stalled: bool = False
    # ... but a stall is within tolerance when the remaining target miss, carried through the
    # linearised system at the solution (one fresh Jacobian), moves RGF by at most this much:
    # the tolerance is then met where it matters, on the estimate, fraction RGF
    stall_rgf_tol: float = 0.002
    # largest exhaust-temperature miss accepted when the HT multiplier is held at a bound, K
    t_exh_unmatched_max_k: float = 15.0
    fast_cycles: int = 2        # cycles per simulation in warm-started chord iterations
    fast_max_iter: int = 8
    # model assumptions: offsets/overrides of the simulation's engine-file defaults,
    # keyed as in uncertainty.PARAMETERS ("ca50" deg, "t_wall_cyl" K, "ht_cyl" multiplier, ...)
    model: dict[str, float] = field(default_factory=dict)
    # port-pressure method (docs/method.md §4 nominal): transducer-to-valve pipe lengths / diameters, m
    port_pipe_length_int_m: float = 0.105
    port_pipe_length_exh_m: float = 0.075
    port_pipe_diameter_int_m: float = 0.047
    port_pipe_diameter_exh_m: float = 0.040
    # tried in order, cold, when the configured set-up fails on a window (config field overrides);
    # the status names the one used. Empty = no fallback.
    fallbacks: tuple[dict, ...] = ({"bc_max_area_scale": 30.0}, {"resid_mode": "c"}, {"resid_mode": "a"})
    # which converging fallback is taken (options.FallbackChoice): the one closest to the
    # measured cylinder pressure before IVC (default), or the first in order
    fallback_choice: FallbackChoice = FallbackChoice.PRE_IVC_PRESSURE
    # the pre-IVC window, deg relative to IVC (intake stroke near BDC, valve open): the
    # simulated minus the measured mean pressure there is reported (pre_ivc_pressure_mismatch_pa)
    pre_ivc_window_deg: tuple[float, float] = (-30.0, -10.0)
    # where the window's intake air temperature is measured (options.IntakeTemperatureSite):
    # the manifold (default) or the air box before the plenum
    intake_temperature_site: IntakeTemperatureSite = IntakeTemperatureSite.MANIFOLD
    compute_sigma: bool = True
    sigmas: dict[str, float] | None = None   # 1-sigma input uncertainties; None = docs/method.md §3 defaults
    # 1-sigma of the method's structural error, fraction RGF, added in quadrature to the input
    # part. None = the engine file's own (structural_uncertainty.rgf_sigma, from that engine's
    # development set), else uncertainty.MODEL_STRUCTURE_SIGMA_RGF (the GM decision set's)
    model_structure_sigma_rgf: float | None = None
    # an input whose linearised 1-sigma contribution exceeds this (fraction RGF) is re-solved
    # at +/- its 1-sigma (two warm estimates) and the re-solved sensitivity used; inf = never
    sigma_verify_rgf: float = 0.01
    # reuse the previous window's input sensitivities at the same operating point (faster,
    # but the published 1-sigma is then not this window's own): off by default
    reuse_sensitivities: bool = False
    # plausibility checks of a converged fit (estimate/plausibility.py); PlausibilityConfig fields
    plausibility: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.check()

    def check(self) -> None:
        """Convert the option strings to their Enums; ValueError naming the allowed values."""
        self.method = parse_option(Method, self.method, "method")
        self.resid_mode = parse_option(ResidMode, self.resid_mode, "resid_mode")
        self.pegging = parse_option(Pegging, self.pegging, "pegging")
        self.fallback_choice = parse_option(FallbackChoice, self.fallback_choice, "fallback_choice")
        lo, hi = self.pre_ivc_window_deg
        if not lo < hi <= 0.0:
            raise ValueError(f"pre_ivc_window_deg: (start, end) before IVC with start < end <= 0, "
                             f"got {self.pre_ivc_window_deg!r}")
        self.intake_temperature_site = parse_option(IntakeTemperatureSite, self.intake_temperature_site,
                                                    "intake_temperature_site")
        plaus.PlausibilityConfig.from_dict(self.plausibility)
        ms = self.model_structure_sigma_rgf
        if ms is not None and not 0.0 <= ms < 1.0:   # also refuses NaN
            raise ValueError(f"model_structure_sigma_rgf: a 1-sigma fraction RGF in [0, 1), "
                             f"got {self.model_structure_sigma_rgf!r}")


@dataclass
class Estimate:
    """One estimate; fields mirror msg ResidualEstimate. ``rgf`` is NaN unless converged.

    Every number defaults to NaN (a field nobody set never reads as a plausible 0); a failed
    window is ``Estimate.failed(status, ...)``."""

    first_cycle: int
    last_cycle: int
    cylinder: int
    method: str
    rgf: float = _NAN
    rgf_sigma: float = _NAN
    rgf_no_fuel: float = _NAN
    burned_gas_fraction: float = _NAN
    trapped_air_kg: float = _NAN
    trapped_fuel_kg: float = _NAN
    trapped_residual_kg: float = _NAN
    temperature_ivc_k: float = _NAN
    fitted_intake_pressure_pa: float = _NAN
    fitted_exhaust_pressure_pa: float = _NAN
    exhaust_ht_multiplier: float = _NAN
    pegging_offset_pa: float = _NAN
    polyc_measured: float = _NAN
    polyc_simulated: float = _NAN
    airflow_mismatch: float = _NAN
    pressure_mismatch_pa: float = _NAN
    exhaust_temperature_mismatch_k: float = _NAN
    iterations: int = 0
    converged: bool = False
    status: str = ""
    stamp_s: float = 0.0
    frame_id: str = ""
    # beyond the message
    simulations: int = 0
    sim_cycles: int = 0                     # engine cycles simulated for this estimate
    elapsed_s: float = 0.0
    ca50_deg: float = _NAN                  # burn points used (measured, heat release)
    burn_10_90_deg: float = _NAN
    backflow_area_scale: float = 1.0
    resid_source_kg: float = 0.0
    rgf_sigma_contributions: dict[str, float] = field(default_factory=dict)
    rgf_last_iterate: float = _NAN           # diagnostic only when not converged
    max_mismatch_ratio: float = _NAN         # largest |target mismatch| / tolerance
    sigma_reused: bool = False                # sensitivities taken from the warm-start estimate
    rgf_sigma_inputs: float = _NAN            # the inputs' part of rgf_sigma (without the structural part)
    # ``rgf`` is the residual as burned species at IVC (less EGR) / trapped mass: what CO2
    # sampling (docs/method.md §5) and the test cell count. ``rgf_not_fresh`` counts unburned
    # mixture carried over from the previous cycle as residual too ("not fresh this cycle"),
    # 0.1-0.5 % RGF more at 2 % unburned; ``rgf_burned`` is kept equal to ``rgf`` for readers
    # of the older field.
    rgf_not_fresh: float = _NAN
    rgf_burned: float = _NAN
    # plausibility of the fit (estimate/plausibility.py); suspect = a check failed (then
    # converged is false and the status names the check)
    suspect: bool = False
    noise_rms_pa: float = _NAN
    pressure_residual_rms_pa: float = _NAN
    trace_residual_rms_pa: float = _NAN
    polyc_expansion_measured: float = _NAN
    polyc_expansion_simulated: float = _NAN
    # simulated minus measured (pegged) mean cylinder pressure over the pre-IVC window, Pa
    pre_ivc_pressure_mismatch_pa: float = _NAN
    # freshness (set by the node): source stamp of the window's newest input and its age
    input_stamp_ns: int = 0
    input_age_s: float = _NAN
    solver_state: Any = field(default=None, repr=False, compare=False)

    @classmethod
    def failed(cls, status: str, first_cycle: int, last_cycle: int, cylinder: int, method: str,
               **fields: Any) -> "Estimate":
        """A failed estimate: not converged, every number NaN, the reason in ``status``;
        ``fields`` sets others by name (stamp_s, frame_id, simulations, elapsed_s, ...)."""
        return cls(first_cycle, last_cycle, cylinder, method, converged=False, status=status, **fields)

    def as_dict(self) -> dict:
        """Plain dict (JSON-able), without the warm-start state."""
        d = dataclasses.asdict(dataclasses.replace(self, solver_state=None))
        d.pop("solver_state")
        return d


@dataclass
class _SolverState:
    """What a warm start reuses."""

    u: np.ndarray
    jac: np.ndarray | None
    sim_state: Any
    burn_corr: tuple[float, float]
    layout: tuple[str, ...]
    sens: dict[str, float] | None = None
    op: tuple[float, float, float, float] | None = None   # (rpm, intake phase, exhaust phase, MAP)
    overrides: dict | None = None    # config fallback that produced this solution
    held_ln_ht: float | None = None  # ln HT multiplier held at a bound in this solution


class _Failure(Exception):
    """The window cannot be estimated with this set-up; the message is the status."""


class _Abort(Exception):
    """Ends an estimate as failed; the message is the full status."""


# what a simulation or the target evaluation may raise on unusable inputs
_SIM_ERRORS = (ValueError, ArithmeticError, RuntimeError, IndexError)
_SOLVE_ERRORS = (_Failure, *_SIM_ERRORS)


@contextlib.contextmanager
def _failing_as(prefix: str, failure_prefix: str | None = None) -> Iterator[None]:
    """Turn a solve's exceptions into _Abort with status ``prefix + message``
    (``failure_prefix`` instead for the estimator's own _Failure, default the same)."""
    try:
        yield
    except _Failure as exc:
        raise _Abort(f"{prefix if failure_prefix is None else failure_prefix}{exc}") from exc
    except _SIM_ERRORS as exc:
        raise _Abort(f"{prefix}{exc}") from exc


class _ResidKind(Enum):
    """What the residual-modulation unknown moves in the simulation (from ResidMode and NVO)."""

    SOURCE = "source"   # burned-gas source/sink, kg/cycle
    AREA = "area"       # ln of the backflow area scale
    PEXH = "pexh"       # exhaust boundary pressure, Pa
    BC = "bc"           # b+c control, see EstimatorConfig.bc_*


# one Newton unit of the residual-modulation unknown, in its own unit
_RESID_SCALE = {_ResidKind.SOURCE: 1e-6, _ResidKind.AREA: 0.05, _ResidKind.PEXH: 1e3, _ResidKind.BC: 0.2}
# SimInputs.resid_mode per kind (SOURCE: the source variant, see _Problem.source_variant)
_SIM_RESID_MODE = {_ResidKind.AREA: "b", _ResidKind.PEXH: "c", _ResidKind.BC: "bc"}


class _Fit(NamedTuple):
    """One solve's result."""

    u: np.ndarray
    r: np.ndarray
    info: dict[str, float]
    out: SimOutput
    jac: np.ndarray | None
    iters: int


class _Problem:
    """One window + config + model assumptions: maps unknowns to scaled residuals."""

    def __init__(self, est: "ResidualEstimator", window: Window, model: dict[str, float],
                 burn_corr: tuple[float, float] = (0.0, 0.0), fixed_ln_ht: float | None = None):
        self.est, self.cfg, self.w, self.model = est, est.config, window, model
        self.adapter: SimAdapter = est.adapter
        self.fixed_ln_ht = 0.0 if fixed_ln_ht is None else fixed_ln_ht
        self.theta = window.theta_deg()
        self.p_rel = window.mean_trace()
        self.cr = self.adapter.compression_ratio + model.get("compression_ratio", 0.0)
        self.v = self.adapter.volume(self.theta, self.cr)
        self.afr = window.afr_value()
        self.nvo = self.adapter.has_negative_overlap(window)
        self._set_target_window()
        # pegging fixed before the solve for classic methods (fixed_peg None: auto-pegging)
        self.fixed_peg, self.first_peg = self._pegging()
        # burn parameters from the measured trace
        self.burn_corr = burn_corr
        self.set_burn_from_measured(self.first_peg)
        self.port = self.cfg.method == Method.PORT_PRESSURE
        if self.port:
            self._set_port_traces(model)
            layout = LAYOUT_PORT_PRESSURE
        else:
            layout = cylinder_pressure_layout(fit_ht=self.cfg.fit_exhaust_ht and fixed_ln_ht is None,
                                              auto_peg=self.fixed_peg is None)
        self.unknowns = tuple(self._unknown(name) for name in layout)
        self.layout = tuple(x.name for x in self.unknowns)
        self.scale = np.array([x.scale for x in self.unknowns])
        self.lo = np.array([x.bounds[0] for x in self.unknowns])
        self.hi = np.array([x.bounds[1] for x in self.unknowns])
        self.tol = np.array([x.tolerance for x in self.unknowns])

    def _set_target_window(self) -> None:
        """Early-compression pressure target window; checks the trace covers what is used."""
        cfg = self.cfg
        ivc = self.adapter.ivc_deg(self.w, self.model)          # deg after firing TDC, in (-360, 0)
        self.win = (ivc + cfg.pressure_window_after_ivc_deg, cfg.pressure_window_end_deg)
        if self.win[1] - self.win[0] < cfg.pressure_window_min_deg:
            raise _Failure(f"pressure target window {self.win[0]:.0f}..{self.win[1]:.0f} deg too short "
                           f"(IVC at {ivc:.0f} deg)")
        th0, th1 = self.theta[0], self.theta[-1]
        if not (th0 <= min(self.win[0], cfg.polyc_start_deg) and th1 >= 60.0):
            raise _Failure(f"trace {th0:.0f}..{th1:.0f} deg does not cover compression and combustion")
        self.sel_win = (self.theta >= self.win[0]) & (self.theta <= self.win[1])
        lo, hi = (ivc + d for d in cfg.pre_ivc_window_deg)
        self.sel_pre_ivc = (self.theta >= lo) & (self.theta <= hi)

    def _pegging(self) -> tuple[float | None, float]:
        """(fixed offset or None for auto-pegging, first offset), Pa."""
        cfg, w = self.cfg, self.w
        if cfg.pegging == Pegging.POLYC:
            return None, peg.peg_offset_bdc_map(self.theta, self.p_rel, w.map_pa)
        if cfg.pegging == Pegging.BDC_MAP:
            p0 = peg.peg_offset_bdc_map(self.theta, self.p_rel, w.map_pa)
        elif cfg.pegging == Pegging.EXHAUST_WINDOW:
            if self.theta[-1] < cfg.exhaust_window_deg[1]:
                raise _Failure("trace does not cover the exhaust-stroke pegging window")
            p0 = peg.peg_offset_exhaust_window(self.theta, self.p_rel, w.pexh_pa, cfg.exhaust_window_deg)
        else:
            p0 = cfg.known_offset_pa
        return p0, p0

    def _set_port_traces(self, model: dict[str, float]) -> None:
        """docs/method.md §4: the port traces are the boundaries; only the mean intake pressure is fitted."""
        w = self.w
        if w.p_int_port_pa is None or w.p_exh_port_pa is None:
            raise _Failure("port-pressure method needs intake and exhaust port pressure traces")
        pi_tr = np.asarray(w.p_int_port_pa, dtype=float)
        pe_tr = np.asarray(w.p_exh_port_pa, dtype=float)
        if pi_tr.shape != self.theta.shape or pe_tr.shape != self.theta.shape:
            raise _Failure("port pressure traces must be on the cylinder-pressure grid")
        if not (np.all(np.isfinite(pi_tr)) and np.all(np.isfinite(pe_tr))
                and pi_tr.min() > 1e3 and pe_tr.min() > 1e3):
            raise _Failure("port pressure traces invalid (NaN, non-absolute or bar/Pa slip)")
        self.port_int, self.port_exh = pi_tr, pe_tr
        self.port_pipes = self._port_pipes(model)

    def _unknown(self, name: str) -> Unknown:
        """The unknown ``name`` for this window and config: its one definition."""
        cfg, w = self.cfg, self.w
        if name == P_INT:
            p0 = float(self.port_int.mean()) if self.port else w.map_pa
            return Unknown(P_INT, 1e3, (0.2 * w.map_pa, 3.0 * w.map_pa + 2e4), cfg.tol_airflow, p0,
                           AIRFLOW_MISMATCH)
        if name == RESID:
            kind = self.resid_kind()
            z0 = w.pexh_pa if kind is _ResidKind.PEXH else 0.0
            return Unknown(RESID, _RESID_SCALE[kind], self._resid_bounds(), cfg.tol_pressure_pa, z0,
                           PRESSURE_MISMATCH_PA)
        if name == LN_HT_EXH:
            ln_lo, ln_hi = (math.log(b) for b in cfg.ht_exh_mult_bounds)
            return Unknown(LN_HT_EXH, 0.1, (ln_lo, ln_hi), cfg.tol_t_exh_k, 0.0, EXHAUST_TEMPERATURE_MISMATCH_K)
        if name == PEG:
            return Unknown(PEG, 200.0, (-2e6, 2e6), cfg.tol_polyc, self.first_peg, POLYC_MISMATCH)
        raise KeyError(f"no unknown {name!r}")

    def _port_pipes(self, model: dict[str, float]) -> dict[str, float]:
        """Imaginary pipes of the port-pressure method: the transducer-to-valve pipes."""
        c = self.cfg
        li = c.port_pipe_length_int_m + model.get("int_pipe_length", 0.0)
        le = c.port_pipe_length_exh_m + model.get("exh_pipe_length", 0.0)
        di = c.port_pipe_diameter_int_m + model.get("int_pipe_diameter", 0.0)
        de = c.port_pipe_diameter_exh_m + model.get("exh_pipe_diameter", 0.0)
        if min(li, le, di, de) <= 0.0:
            raise _Failure("port pipe dimensions must be positive")
        return {"int_pipe_volume_m3": 0.25 * np.pi * di * di * li, "exh_pipe_volume_m3": 0.25 * np.pi * de * de * le,
                "int_port_diameter_m": di, "exh_port_diameter_m": de}

    # ---- residual modulation
    def resid_kind(self) -> _ResidKind:
        """What the ``resid`` unknown moves: mode b with negative valve overlap uses the source."""
        m = self.cfg.resid_mode
        if m == ResidMode.A or (m == ResidMode.B and self.nvo):
            return _ResidKind.SOURCE
        return {ResidMode.B: _ResidKind.AREA, ResidMode.C: _ResidKind.PEXH, ResidMode.BC: _ResidKind.BC}[m]

    def _resid_bounds(self) -> tuple[float, float]:
        k = self.resid_kind()
        if k is _ResidKind.SOURCE:
            return -2e-3, 2e-3
        if k is _ResidKind.AREA:
            return -4.0, 3.0
        if k is _ResidKind.PEXH:
            return 0.3 * self.w.pexh_pa, 3.0 * self.w.pexh_pa + 5e4
        # P_exh between 0.3x and 3x the measured value; the area part saturates (controls)
        return (-0.7 * self.w.pexh_pa / self.cfg.bc_pexh_step_pa, 2.0 * self.w.pexh_pa / self.cfg.bc_pexh_step_pa)

    def source_variant(self) -> str:
        if self.cfg.a_variant != "auto":
            return self.cfg.a_variant
        return "a_nvo" if self.nvo else "a_intake_backflow"

    def initial_u(self) -> np.ndarray:
        return np.array([x.initial for x in self.unknowns])

    def controls(self, u: np.ndarray) -> Controls:
        """Simulation controls from the unknowns."""
        d = dict(zip(self.layout, u))
        if self.port:
            return Controls(p_int_pa=d[P_INT], p_exh_pa=float(self.port_exh.mean()), resid_mode="none",
                            ht_mult_exh_pipe=1.0,
                            peg_pa=self.fixed_peg if self.fixed_peg is not None else self.first_peg,
                            port={"trace_theta_deg": self.theta, "p_int_trace_pa": self.port_int,
                                  "p_exh_trace_pa": self.port_exh, **self.port_pipes})
        kind = self.resid_kind()
        z = d[RESID]
        p_exh_pa, area_scale, source_kg = self.w.pexh_pa, 1.0, 0.0
        if kind is _ResidKind.SOURCE:
            source_kg = z
        elif kind is _ResidKind.AREA:
            area_scale = math.exp(z)
        elif kind is _ResidKind.PEXH:
            p_exh_pa = z
        else:
            p_exh_pa = self.w.pexh_pa + z * self.cfg.bc_pexh_step_pa
            # the backflow-area part saturates at bc_max_area_scale: beyond it only P_exh
            # moves (large area factors are unphysical; NVO needs P_exh anyway)
            lim = math.log(self.cfg.bc_max_area_scale)
            area_scale = math.exp(min(max(z * self.cfg.bc_log_area_step, -lim), lim))
        return Controls(p_int_pa=d[P_INT], p_exh_pa=p_exh_pa,
                        resid_mode=self.source_variant() if kind is _ResidKind.SOURCE else _SIM_RESID_MODE[kind],
                        ht_mult_exh_pipe=math.exp(d.get(LN_HT_EXH, self.fixed_ln_ht)),
                        peg_pa=d.get(PEG, self.fixed_peg), area_scale=area_scale, source_kg=source_kg)

    # ---- burn
    def set_burn_from_measured(self, peg_pa: float) -> None:
        p_abs = self.p_rel + peg_pa
        hr = apparent_heat_release(self.theta, p_abs, self.v, gamma=self.cfg.hr_gamma,
                                   t_ref_k=self._t_ref_guess())
        if not hr.ok:
            raise _Failure(f"heat release of the measured trace failed: {hr.reason}")
        self.hr_meas = (hr.ca50_deg, hr.burn_10_90_deg)
        self.burn_in = (hr.ca50_deg + self.model.get("ca50", 0.0) + self.burn_corr[0],
                        max(hr.burn_10_90_deg + self.model.get("burn_10_90", 0.0) + self.burn_corr[1], 2.0))

    def _t_ref_guess(self) -> float:
        # charge temperature at -90 deg for the gamma(T) model: an isentropic-ish
        # guess from intake temperature; the burn points barely depend on it
        return self.w.t_int_k + 60.0

    # ---- evaluation
    def run(self, u: np.ndarray, warm: Any, max_cycles: int | None = None) -> SimOutput:
        c = self.controls(u)
        return self.adapter.run(self.w, self.model, c, self.afr, self.burn_in, self.cr, warm, max_cycles)

    def pre_ivc_mismatch_pa(self, u: np.ndarray, out: SimOutput) -> float:
        """Simulated minus measured (pegged at u) mean cylinder pressure over the pre-IVC
        window, Pa; NaN when the trace does not cover it."""
        sel = self.sel_pre_ivc
        if sel.sum() < 2:
            return _NAN
        p_meas = self.p_rel[sel] + self.controls(u).peg_pa
        p_sim = np.interp(self.theta[sel], out.theta_deg, out.p_pa)
        return float(np.mean(p_sim) - np.mean(p_meas))

    def residuals(self, u: np.ndarray, out: SimOutput) -> tuple[np.ndarray, dict[str, float]]:
        """Scaled residuals (layout order) and the target mismatches by name (unknowns module)."""
        pg = self.controls(u).peg_pa
        if self.port and self.fixed_peg is None:
            # cylinder pressure only gives the burn points here; auto-peg it for reporting
            try:
                pg = peg.polyc_peg_offset(self.theta, self.p_rel, self.v, peg.polytropic_exponent(
                    out.theta_deg, out.p_pa, out.v_m3, self.cfg.polyc_start_deg, self.cfg.polyc_length_deg),
                    self.cfg.polyc_start_deg, self.cfg.polyc_length_deg)
            except ValueError:
                pg = self.first_peg
        p_meas = self.p_rel + pg
        win_meas = float(np.mean(p_meas[self.sel_win]))
        win_sim = float(np.mean(np.interp(self.theta[self.sel_win], out.theta_deg, out.p_pa)))
        polyc_meas = peg.polytropic_exponent(self.theta, p_meas, self.v, self.cfg.polyc_start_deg,
                                             self.cfg.polyc_length_deg)
        polyc_sim = peg.polytropic_exponent(out.theta_deg, out.p_pa, out.v_m3, self.cfg.polyc_start_deg,
                                            self.cfg.polyc_length_deg)
        info = {AIRFLOW_MISMATCH: (out.airflow_kg_s - self.w.airflow_cyl_kg_s) / self.w.airflow_cyl_kg_s,
                PRESSURE_MISMATCH_PA: win_sim - win_meas,
                EXHAUST_TEMPERATURE_MISMATCH_K: out.t_exh_tc_k - self.w.t_exh_tc_k,
                POLYC_MISMATCH: polyc_meas - polyc_sim,
                "polyc_measured": polyc_meas, "polyc_simulated": polyc_sim, "peg": pg}
        r = np.array([info[x.residual] for x in self.unknowns]) / self.tol
        if not np.all(np.isfinite(r)):
            raise _Failure("simulation or target evaluation gave NaN (trace or inputs unusable)")
        return r, info


@dataclass
class _Solution:
    """The estimate's current solution; the steps of ``_estimate_once`` refine it in place."""

    prob: _Problem
    fit: _Fit
    iters: int                            # Newton iterations of every solve so far
    state: _SolverState | None = None     # the warm start used (None: cold)
    held_ln_ht: float | None = None       # HT multiplier the warm start held at a bound
    ht_note: str = ""                     # status caveat when the multiplier is held

    def adopt(self, prob: _Problem, fit: _Fit) -> None:
        """Take a new solve's result as the solution."""
        self.prob, self.fit = prob, fit
        self.iters += fit.iters


def _warm_state(warm: "Estimate | _SolverState | None") -> _SolverState | None:
    state = warm.solver_state if isinstance(warm, Estimate) else warm
    return state if isinstance(state, _SolverState) else None


def _same_operating_point(op: tuple[float, float, float, float], ref: tuple | None) -> bool:
    """Speed within 1 %, cams within 0.5 deg, MAP within 2 %."""
    return (ref is not None and abs(op[0] - ref[0]) <= 0.01 * ref[0]
            and abs(op[1] - ref[1]) <= 0.5 and abs(op[2] - ref[2]) <= 0.5
            and abs(op[3] - ref[3]) <= 0.02 * ref[3])


BLOW_THROUGH_FLAG = 0.01   # fraction of the fresh charge that flags an estimate (status)


def _blow_through_note(fraction: float) -> str:
    """Status caveat when the fitted simulation short-circuits fresh charge during overlap:
    the meter counts it as air, the trapped charge does not, so the estimate holds only as far
    as the simulation's overlap flow is right."""
    if not fraction > BLOW_THROUGH_FLAG:
        return ""
    return (f"; blow-through: {100 * fraction:.1f} % of the fresh charge short-circuits to the "
            f"exhaust during overlap (estimate less certain)")


def _setup_name(overrides: dict) -> str:
    """A fallback's config overrides as a short name, e.g. "resid_mode=a"."""
    return ",".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in overrides.items())


@dataclass(frozen=True)
class _Cost:
    """What estimating spent: wall time, simulations and simulated engine cycles (the fallbacks'
    bookkeeping, added to the failed estimate's own)."""

    elapsed_s: float = 0.0
    simulations: int = 0
    sim_cycles: int = 0

    @classmethod
    def of(cls, est: Estimate) -> "_Cost":
        """What ``est`` records it spent."""
        return cls(est.elapsed_s, est.simulations, est.sim_cycles)

    def __add__(self, other: "_Cost") -> "_Cost":
        return _Cost(self.elapsed_s + other.elapsed_s, self.simulations + other.simulations,
                     self.sim_cycles + other.sim_cycles)

    def record_on(self, est: Estimate) -> None:
        """Write this cost into ``est``'s elapsed_s, simulations and sim_cycles."""
        est.elapsed_s, est.simulations, est.sim_cycles = self.elapsed_s, self.simulations, self.sim_cycles


def _held_note(miss_k: float, ln_ht: float) -> str:
    return (f"; exhaust temperature not matched ({miss_k:+.1f} K, HT multiplier held at its "
            f"bound {math.exp(ln_ht):.3g})")


class ResidualEstimator:
    """The on-line residual estimator for one engine (see module docstring)."""

    def __init__(self, engine: Any, config: EstimatorConfig | None = None):
        self.config = config or EstimatorConfig()
        self.config.check()
        self.engine = engine
        self.adapter = SimAdapter(engine, self.config)

    # ------------------------------------------------------------ public
    def estimate(self, window: Window, warm: "Estimate | _SolverState | None" = None,
                 model: dict[str, float] | None = None, compute_sigma: bool | None = None) -> Estimate:
        """Estimate RGF for one window; ``warm`` = previous Estimate of the same cylinder.

        ``model`` overrides ``config.model`` (used by the sensitivity study).
        Never raises for bad data: a failed window comes back with converged=False,
        rgf=NaN and the reason in ``status``. When the configured set-up fails,
        ``config.fallbacks`` are tried (cold) and the status says which one was used.
        """
        return self._with_fallbacks(window, warm, model, compute_sigma)

    def _estimate_once(self, window: Window, warm: "Estimate | _SolverState | None" = None,
                       model: dict[str, float] | None = None, compute_sigma: bool | None = None) -> Estimate:
        """One estimate with the configured set-up, as a sequence of named steps."""
        t0 = time.perf_counter()
        est, sol = self._fit_once(window, warm, model)
        return self._finish(est, sol, compute_sigma, t0)

    def _fit_once(self, window: Window, warm: "Estimate | _SolverState | None",
                  model: dict[str, float] | None) -> tuple[Estimate, "_Solution | None"]:
        """The fit of one estimate with the configured set-up, without its 1-sigma; the solution
        (None when the fit failed) is what ``_finish`` needs for the 1-sigma."""
        t0 = time.perf_counter()
        self.adapter.n_sims = 0
        self.adapter.n_cycles = 0
        model = dict(self.config.model if model is None else model)
        problems = window.problems()
        if problems:
            return self._failed(window, "invalid input: " + "; ".join(problems), t0), None
        try:
            sol = self._first_solve(window, model, _warm_state(warm))
            self._retry_cold_if_far(window, model, sol)
            self._review_held_ht(window, model, sol)
        except _Abort as exc:
            return self._failed(window, str(exc), t0), None
        self._hold_ht_if_out_of_reach(window, model, sol)
        converged, status = self._verdict(sol)
        fit = self._plausibility(sol.prob, sol.fit.u, sol.fit.out)
        suspect = converged and not fit.ok
        if suspect:
            converged, status = False, f"suspect: {fit.reason()} (fit: {status})"
        elif fit.notes:
            status = "; ".join([status, *fit.notes])
        est = self._make_estimate(window, sol, converged, status)
        est.suspect = suspect
        est.noise_rms_pa, est.pressure_residual_rms_pa = fit.noise_rms_pa, fit.pressure_residual_rms_pa
        est.trace_residual_rms_pa = fit.trace_residual_rms_pa
        est.polyc_expansion_measured = fit.polyc_expansion_measured
        est.polyc_expansion_simulated = fit.polyc_expansion_simulated
        est.simulations = self.adapter.n_sims
        est.sim_cycles = self.adapter.n_cycles
        est.elapsed_s = time.perf_counter() - t0
        return est, sol

    def _finish(self, est: Estimate, sol: "_Solution | None", compute_sigma: bool | None, t0: float) -> Estimate:
        """Add the 1-sigma to a converged fit (when asked) and the cost counters since ``t0``."""
        do_sigma = self.config.compute_sigma if compute_sigma is None else compute_sigma
        if sol is not None and est.converged and do_sigma:
            n_sims, n_cycles = self.adapter.n_sims, self.adapter.n_cycles
            self._add_uncertainty(est, sol)
            est.simulations += self.adapter.n_sims - n_sims
            est.sim_cycles += self.adapter.n_cycles - n_cycles
        est.elapsed_s = time.perf_counter() - t0
        return est

    # ---- the steps of _estimate_once
    def _first_solve(self, window: Window, model: dict[str, float], state: _SolverState | None) -> _Solution:
        """Solve warm from ``state`` when its layout fits this window, else cold."""
        with _failing_as("simulation failed: ", failure_prefix=""):
            held = state.held_ln_ht if state is not None else None
            prob = _Problem(self, window, model, state.burn_corr if state is not None else (0.0, 0.0),
                            fixed_ln_ht=held)
            if state is not None and state.layout != prob.layout:
                state, held = None, None
                prob = _Problem(self, window, model, (0.0, 0.0))
            if state is not None and PEG in prob.layout:
                # burn points at the previous window's pegging, not the rough first guess
                prob.set_burn_from_measured(float(state.u[prob.layout.index(PEG)]))
            fit = self._solve_with_burn_closure(prob, state)
        return _Solution(prob, fit, fit.iters, state, held)

    def _solve_cold(self, window: Window, model: dict[str, float], sol: _Solution) -> None:
        prob = _Problem(self, window, model, (0.0, 0.0))
        sol.adopt(prob, self._solve_with_burn_closure(prob, None))

    def _retry_cold_if_far(self, window: Window, model: dict[str, float], sol: _Solution) -> None:
        """A warm start that ends outside the acceptance band is retried cold once."""
        if sol.state is None or np.all(np.abs(sol.fit.r) <= self.config.accept_factor):
            return
        sol.held_ln_ht = None
        with _failing_as("warm start failed and cold retry failed: "):
            self._solve_cold(window, model, sol)

    def _review_held_ht(self, window: Window, model: dict[str, float], sol: _Solution) -> None:
        """The previous window held the HT multiplier at a bound: keep holding only while the
        thermocouple miss still points beyond that bound and stays within the limit, else solve cold."""
        held = sol.held_ln_ht
        if held is None:
            return
        miss = sol.fit.info[EXHAUST_TEMPERATURE_MISMATCH_K]
        beyond = miss > 0 if held > 0 else miss < 0
        if beyond and abs(miss) <= self.config.t_exh_unmatched_max_k:
            sol.ht_note = _held_note(miss, held)
            return
        with _failing_as("simulation failed: "):
            self._solve_cold(window, model, sol)

    def _hold_ht_if_out_of_reach(self, window: Window, model: dict[str, float], sol: _Solution) -> None:
        """The HT multiplier clipped at a bound with the thermocouple target the worst one: the
        target is out of the imaginary pipe's reach (it can only remove heat), so hold the
        multiplier there and solve the other targets. The solution stands when that fails."""
        prob, fit = sol.prob, sol.fit
        if LN_HT_EXH not in prob.layout or np.all(np.abs(fit.r) <= 1.0):
            return
        k = prob.layout.index(LN_HT_EXH)
        at_b = fit.u[k] <= prob.lo[k] + 1e-6 or fit.u[k] >= prob.hi[k] - 1e-6
        # at either bound, also when the miss is inside the acceptance band: a
        # multiplier clipped at its bound cannot be reported as a converged unknown
        if at_b and int(np.argmax(np.abs(fit.r))) == k:
            with contextlib.suppress(*_SOLVE_ERRORS):
                self._solve_ht_held(window, model, sol, k)

    def _solve_ht_held(self, window: Window, model: dict[str, float], sol: _Solution, k: int) -> None:
        prob, u, out = sol.prob, sol.fit.u, sol.fit.out
        at_hi = u[k] >= prob.hi[k] - 1e-6
        p2 = _Problem(self, window, model, prob.burn_corr, fixed_ln_ht=float(u[k]))
        held = self._solve_with_burn_closure(p2, _SolverState(np.delete(u, k), None, out.state, prob.burn_corr,
                                                              p2.layout))
        sol.iters += held.iters
        miss_k = held.info[EXHAUST_TEMPERATURE_MISMATCH_K]
        if not (miss_k > 0 if at_hi else miss_k < 0):
            # with the other unknowns re-solved the bound no longer binds (the miss points
            # inside the range): free the multiplier again from there
            u3 = np.insert(held.u, k, u[k] + (-0.05 if at_hi else 0.05))
            free = self._solve_with_burn_closure(prob, _SolverState(u3, None, held.out.state, p2.burn_corr,
                                                                    prob.layout))
            sol.iters += free.iters
            if np.all(np.abs(free.r) <= 1.0):
                sol.fit = free      # solved inside the range: do not hold
                return
            # else: the clipped Newton keeps returning to the bound; the held solution
            # stands if its miss is within the limit (reported)
        if (np.all(np.abs(held.r) <= self.config.accept_factor)
                and abs(miss_k) <= self.config.t_exh_unmatched_max_k):
            sol.ht_note = _held_note(miss_k, u[k])
            sol.prob, sol.fit = p2, held

    def _verdict(self, sol: _Solution) -> tuple[bool, str]:
        """(converged, status) of the solution (module docstring: status rules)."""
        cfg, prob, r = self.config, sol.prob, sol.fit.r
        worst_ratio = float(np.max(np.abs(r)))
        worst = prob.layout[int(np.argmax(np.abs(r)))]
        if worst_ratio > cfg.accept_factor:
            return False, (f"not converged after {sol.iters} iterations: target of {worst} off by "
                           f"{worst_ratio:.1f} x tolerance")
        if not sol.fit.out.cyclic_converged:
            return False, "simulation not cyclically converged at the solution"
        at_bound = [x.name for x, ux, rx, lo, hi in zip(prob.unknowns, sol.fit.u, r, prob.lo, prob.hi)
                    if (ux <= lo + 1e-9 * abs(lo) or ux >= hi - 1e-9 * abs(hi))
                    # a multiplier that meets its target exactly at the bound is fine
                    and not (x.name == LN_HT_EXH and abs(rx) <= 1.0)]
        if at_bound:
            return False, f"unknown(s) {at_bound} at their bounds: inputs inconsistent"
        note = sol.ht_note + _blow_through_note(sol.fit.out.blow_through_fraction)
        if worst_ratio <= 1.0:
            return True, "ok" + note
        # a stall is converged only when the remaining miss is within tolerance on RGF itself
        d_rgf = self._stall_rgf_error(prob, sol.fit.u, r, sol.fit.out)
        ok = cfg.accept_stalled or abs(d_rgf) <= cfg.stall_rgf_tol
        return ok, (f"{'ok: ' if ok else ''}solver stalled with the {worst} target at {worst_ratio:.1f} x tolerance "
                    f"(simulation not smooth there); the remaining miss moves RGF by {100 * d_rgf:+.3f} % "
                    f"(tolerance {100 * cfg.stall_rgf_tol:g} %)" + (note if ok else ""))

    def _make_estimate(self, window: Window, sol: _Solution, converged: bool, status: str) -> Estimate:
        prob, (u, r, info, out, jac, _) = sol.prob, sol.fit
        c = prob.controls(u)

        def good(x: float) -> float:    # the RGF figures are NaN unless converged
            return x if converged else _NAN

        held = prob.fixed_ln_ht if (self.config.fit_exhaust_ht and LN_HT_EXH not in prob.layout
                                    and not prob.port) else None
        est = Estimate(
            first_cycle=window.first_cycle, last_cycle=window.last_cycle, cylinder=window.cylinder,
            method=self.config.method.value, rgf=good(out.rgf), rgf_no_fuel=good(out.rgf_no_fuel),
            burned_gas_fraction=good(out.burned_gas_fraction),
            trapped_air_kg=out.m_air_kg, trapped_fuel_kg=out.m_fuel_kg, trapped_residual_kg=out.m_resid_kg,
            temperature_ivc_k=out.t_ivc_k, fitted_intake_pressure_pa=c.p_int_pa,
            fitted_exhaust_pressure_pa=c.p_exh_pa, exhaust_ht_multiplier=c.ht_mult_exh_pipe,
            pegging_offset_pa=c.peg_pa, polyc_measured=info["polyc_measured"],
            polyc_simulated=info["polyc_simulated"], airflow_mismatch=info[AIRFLOW_MISMATCH],
            pressure_mismatch_pa=info[PRESSURE_MISMATCH_PA],
            exhaust_temperature_mismatch_k=info[EXHAUST_TEMPERATURE_MISMATCH_K],
            iterations=sol.iters, converged=converged, status=status, stamp_s=window.stamp_s,
            frame_id=window.frame_id, ca50_deg=prob.hr_meas[0], burn_10_90_deg=prob.hr_meas[1],
            backflow_area_scale=c.area_scale, resid_source_kg=c.source_kg,
            rgf_last_iterate=out.rgf, max_mismatch_ratio=float(np.max(np.abs(r))),
            rgf_burned=good(out.rgf), rgf_not_fresh=good(out.rgf_not_fresh),
            solver_state=_SolverState(u.copy(), None if jac is None else jac.copy(), out.state,
                                      prob.burn_corr, prob.layout, held_ln_ht=held),
        )
        est.solver_state.op = (window.rpm, window.intake_phase_deg, window.exhaust_phase_deg, window.map_pa)
        est.pre_ivc_pressure_mismatch_pa = prob.pre_ivc_mismatch_pa(u, out)
        return est

    def _add_uncertainty(self, est: Estimate, sol: _Solution) -> None:
        """1-sigma RGF, this window's own; with ``reuse_sensitivities`` a warm start at the same
        operating point reuses the previous sensitivities (they change slowly)."""
        state = sol.state
        try:
            if (self.config.reuse_sensitivities and state is not None and state.sens is not None
                    and _same_operating_point(est.solver_state.op, state.op)):
                sens = state.sens
                est.sigma_reused = True
            else:
                sens = self._sensitivities(sol.prob, sol.fit.u, sol.fit.r, sol.fit.out, sol.fit.jac)
            sig = self.config.sigmas or default_sigmas(self.config.method, self.engine)
            if not est.sigma_reused:
                sens = self._verified_sensitivities(est, sol, sens, sig)
            est.solver_state.sens = sens
            est.rgf_sigma_inputs, est.rgf_sigma_contributions = combine_sigma(sens, sig)
            ms = self.model_structure_sigma_rgf()
            est.rgf_sigma_contributions[MODEL_STRUCTURE] = ms
            est.rgf_sigma = total_sigma(est.rgf_sigma_inputs, ms)
        except (_Failure, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            # a perturbed simulation can fail where the nominal one converged (seen: a division by
            # zero in the cycle kernel at diesel D5 with random input errors): the estimate stands,
            # its 1-sigma is NaN and the status says why
            est.rgf_sigma, est.rgf_sigma_inputs = _NAN, _NAN
            est.status = f"{est.status}; uncertainty not available: {type(exc).__name__}: {exc}"

    def model_structure_sigma_rgf(self) -> float:
        """The structural 1-sigma used (fraction RGF): the config's, else the engine file's, else
        the GM decision set's (uncertainty.MODEL_STRUCTURE_SIGMA_RGF)."""
        for v in (self.config.model_structure_sigma_rgf, getattr(self.engine, "model_structure_sigma_rgf", None)):
            if v is not None:
                return float(v)
        return MODEL_STRUCTURE_SIGMA_RGF

    def _verified_sensitivities(self, est: Estimate, sol: _Solution, sens: dict[str, float],
                                sig: dict[str, float]) -> dict[str, float]:
        """The linearised sensitivities, with every input whose 1-sigma contribution exceeds
        ``sigma_verify_rgf`` re-computed by warm re-solves at +/- its 1-sigma: near a poorly
        conditioned fit (large overlap, stalls nearby) the implicit-function derivative can be
        tens of times the re-solved one. The status names the inputs re-solved."""
        lim = self.config.sigma_verify_rgf
        out = dict(sens)
        redone = []
        for name, d in sens.items():
            if abs(d) * sig.get(name, 0.0) <= lim:
                continue
            d2 = self._resolved_sensitivity(est, sol, name, sig[name])
            if d2 is not None:
                out[name] = d2
                redone.append(f"{name} {100 * abs(d) * sig[name]:.2f} -> {100 * abs(d2) * sig[name]:.2f} %")
        if redone:
            est.status = f"{est.status}; 1-sigma re-solved (linearised -> re-solved): {', '.join(redone)}"
        return out

    def _resolved_sensitivity(self, est: Estimate, sol: _Solution, name: str, h: float) -> float | None:
        """dRGF/dx of one input from warm re-solves at x +/- h: central when both converge,
        one-sided when one does, None when neither (the linearised value then stands)."""
        rgf: dict[float, float] = {}
        for s in (1.0, -1.0):
            w2, m2 = apply_perturbation(sol.prob.w, sol.prob.model, name, s * h)
            n_sims, n_cycles = self.adapter.n_sims, self.adapter.n_cycles   # _estimate_once resets them
            r = self._estimate_once(w2, est, m2, compute_sigma=False)
            self.adapter.n_sims += n_sims
            self.adapter.n_cycles += n_cycles
            if r.converged:
                rgf[s] = r.rgf
        if len(rgf) == 2:
            return (rgf[1.0] - rgf[-1.0]) / (2.0 * h)
        for s, v in rgf.items():
            return s * (v - est.rgf) / h
        return None

    def _sub(self, overrides: dict) -> "ResidualEstimator":
        """This estimator with some config fields overridden (sharing the simulation)."""
        sub = ResidualEstimator.__new__(ResidualEstimator)
        sub.config = dataclasses.replace(self.config, fallbacks=(), **overrides)
        sub.engine, sub.adapter = self.engine, self.adapter
        return sub

    def _with_fallbacks(self, window: Window, warm, model, compute_sigma) -> Estimate:
        st = warm.solver_state if isinstance(warm, Estimate) else warm
        if isinstance(st, _SolverState) and st.overrides:
            # the previous window needed a fallback: every window starts again from the
            # configured set-up (cold: the fallback's unknowns mean something else)
            warm = None
        est = self._estimate_once(window, warm, model, compute_sigma)
        # a suspect fit gets the fallbacks too: a fit that failed a plausibility check may sit in
        # a wrong basin of the configured set-up (GM case 13 with the port fuel film); a data
        # problem fails the checks in every set-up, and then the suspect estimate is reported
        if est.converged or not self.config.fallbacks or window.problems():
            return est
        first = _Cost.of(est)
        if self.config.fallback_choice == FallbackChoice.PRE_IVC_PRESSURE:
            e2, spent = self._closest_pre_ivc_fallback(window, model, compute_sigma, est)
        else:
            e2, spent = self._first_converging_fallback(window, model, compute_sigma, est)
        if e2 is not None:
            est = e2
        (first + spent).record_on(est)
        return est

    def _fallback_setups(self) -> list[dict]:
        """The configured fallbacks that differ from the configured set-up, in order."""
        return [fb for fb in self.config.fallbacks
                if not all(getattr(self.config, k) == v for k, v in fb.items())]

    @staticmethod
    def _as_fallback(e2: Estimate, fb: dict, failed: Estimate) -> Estimate:
        e2.status = f"{e2.status} [fallback {fb} after: {failed.status}]"
        e2.solver_state.overrides = dict(fb)
        return e2

    def _first_converging_fallback(self, window: Window, model, compute_sigma,
                                   failed: Estimate) -> tuple[Estimate | None, _Cost]:
        """FallbackChoice.FIRST: the first fallback that converges (or a suspect fit, which is
        reported: the data, not the set-up, is the problem); None when none does. Also the
        time, simulations and cycles spent."""
        spent = _Cost()
        for fb in self._fallback_setups():
            e2 = self._sub(fb)._estimate_once(window, None, model, compute_sigma)
            spent += _Cost.of(e2)
            if e2.suspect and not failed.suspect:
                return e2, spent
            if e2.converged:
                return self._as_fallback(e2, fb, failed), spent
        return None, spent

    def _closest_pre_ivc_fallback(self, window: Window, model, compute_sigma,
                                  failed: Estimate) -> tuple[Estimate | None, _Cost]:
        """FallbackChoice.PRE_IVC_PRESSURE: every fallback fitted; of those that converge, the
        one with the smallest |pre-IVC pressure mismatch| (ties and NaN: the earlier one), its
        1-sigma computed for it alone. A suspect fit met before any converged one is reported
        (as FIRST does). Also the time, simulations and cycles spent."""
        spent = _Cost()
        best: tuple[float, Estimate, _Solution, ResidualEstimator, dict] | None = None
        tried = []      # per fallback: its pre-IVC mismatch, kPa, or "n.c."
        for fb in self._fallback_setups():
            sub = self._sub(fb)
            e2, sol = sub._fit_once(window, None, model)
            spent += _Cost.of(e2)
            if e2.suspect and not failed.suspect and best is None:
                return e2, spent
            tried.append(f"{_setup_name(fb)} " + (f"{e2.pre_ivc_pressure_mismatch_pa / 1e3:+.1f}"
                                                  if e2.converged else "n.c."))
            if not e2.converged:
                continue
            miss = abs(e2.pre_ivc_pressure_mismatch_pa)
            miss = miss if math.isfinite(miss) else math.inf
            if best is None or miss < best[0]:
                best = (miss, e2, sol, sub, fb)
        if best is None:
            return None, spent
        _, e2, sol, sub, fb = best
        fit = _Cost.of(e2)      # counted above already
        e2 = sub._finish(e2, sol, compute_sigma, time.perf_counter())    # the 1-sigma, this one only
        spent += _Cost(e2.elapsed_s, e2.simulations - fit.simulations, e2.sim_cycles - fit.sim_cycles)
        e2.status = (f"{e2.status}; chosen by the pre-IVC pressure "
                     f"({e2.pre_ivc_pressure_mismatch_pa / 1e3:+.1f} kPa; tried, kPa: {', '.join(tried)})")
        return self._as_fallback(e2, fb, failed), spent

    def _stall_rgf_error(self, prob: _Problem, u: np.ndarray, r: np.ndarray, out: SimOutput) -> float:
        """RGF change the Newton step from a stalled point would make: dRGF/du (dr/du)^-1 (-r)."""
        try:
            jac_u, g_u = self._fd_jacobian(prob, u, r, out)
            du = np.linalg.lstsq(jac_u, -r, rcond=None)[0]
            d = float(g_u @ du)
        except (_Failure, ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError):
            return math.inf
        return d if math.isfinite(d) else math.inf

    def _plausibility(self, prob: _Problem, u: np.ndarray, out: SimOutput) -> plaus.Plausibility:
        """The plausibility checks of estimate/plausibility.py on this fit (pegged measured trace)."""
        cfg = plaus.PlausibilityConfig.from_dict(self.config.plausibility)
        if prob.port:
            cfg.enabled = False      # the port method does not fit the compression trace
        p_meas = prob.p_rel + prob.controls(u).peg_pa
        try:
            evo_deg = self.adapter.valve_events(prob.w)["evo"]   # after firing TDC, in [0, 720)
            return plaus.assess(prob.theta, p_meas, prob.v, out.theta_deg, out.p_pa, out.v_m3, prob.win,
                                self.config.polyc_start_deg, self.config.polyc_length_deg, cfg, evo_deg=evo_deg)
        except (ValueError, FloatingPointError) as exc:
            return plaus.Plausibility(failed=[f"plausibility not assessable: {exc}"])

    def sensitivities(self, window: Window, estimate: Estimate) -> dict[str, float]:
        """dRGF/dx for every applicable input (own units) at a converged estimate."""
        st = estimate.solver_state
        prob = _Problem(self, window, dict(self.config.model), st.burn_corr)
        out = prob.run(st.u, st.sim_state)
        r, _ = prob.residuals(st.u, out)
        return self._sensitivities(prob, st.u, r, out, None)

    # ------------------------------------------------------------ internals
    def _failed(self, window: Window, reason: str, t0: float) -> Estimate:
        return Estimate.failed(reason, window.first_cycle, window.last_cycle, window.cylinder,
                               self.config.method.value, stamp_s=window.stamp_s, frame_id=window.frame_id,
                               simulations=self.adapter.n_sims, elapsed_s=time.perf_counter() - t0)

    def _solve_with_burn_closure(self, prob: _Problem, state: _SolverState | None) -> _Fit:
        u0 = state.u.copy() if state is not None else prob.initial_u()
        jac = state.jac if state is not None else None
        warm = state.sim_state if state is not None else None
        total_iters = 0
        for _outer in range(4):
            done = False
            if warm is not None and jac is not None:
                # warm start: chord iterations on a few cycles per evaluation, the cyclic
                # convergence of the simulation advancing together with the targets
                u, r, info, out, iters, done = self._newton_fast(prob, u0, jac, warm)
                total_iters += iters
                if not done:
                    u0, warm = u, out.state
            if not done:
                u, r, info, out, jac, iters = self._newton(prob, u0, jac, warm)
                total_iters += iters
            if not (self.config.burn_closure and np.all(np.abs(r) <= 1.0)):
                break
            # apparent burn points of the simulated trace vs the measured one
            hr_s = apparent_heat_release(out.theta_deg, out.p_pa, out.v_m3, gamma=self.config.hr_gamma,
                                         t_ref_k=prob._t_ref_guess())
            if not hr_s.ok:
                break
            # the measured burn points depend (weakly) on the final pegging offset
            prob.set_burn_from_measured(info["peg"])
            # target of the simulated trace's apparent burn points: the measured ones plus
            # any assumed burn error of the model (sensitivity study), so the closure keeps it
            d50 = prob.hr_meas[0] + prob.model.get("ca50", 0.0) - hr_s.ca50_deg
            ddur = prob.hr_meas[1] + prob.model.get("burn_10_90", 0.0) - hr_s.burn_10_90_deg
            # warm starts re-close only on a clear change: trace noise moves the apparent
            # burn points by tenths of a degree, and the residual is insensitive to them
            tol = self.config.burn_closure_tol_deg if state is None else self.config.burn_closure_tol_warm_deg
            old_in = prob.burn_in
            prob.burn_corr = (prob.burn_corr[0] + d50, prob.burn_corr[1] + ddur)
            prob.set_burn_from_measured(info["peg"])
            if abs(d50) < tol and abs(ddur) < 2 * tol and abs(prob.burn_in[0] - old_in[0]) < tol:
                prob.burn_corr = (prob.burn_corr[0] - d50, prob.burn_corr[1] - ddur)
                prob.set_burn_from_measured(info["peg"])
                break
            u0, warm = u, out.state
        return _Fit(u, r, info, out, jac, total_iters)

    def _fd_jacobian(self, prob: _Problem, u: np.ndarray, r: np.ndarray, out: SimOutput,
                     h: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
        """Jacobian of scaled residuals w.r.t. scaled unknowns, and of RGF w.r.t. scaled unknowns."""
        n = u.size
        jac = np.empty((r.size, n))
        g = np.empty(n)
        for j in range(n):
            step = h * prob.scale[j]
            if u[j] + step > prob.hi[j]:
                step = -step
            uj = u.copy()
            uj[j] += step
            oj = prob.run(uj, out.state)
            rj, _ = prob.residuals(uj, oj)
            jac[:, j] = (rj - r) / (step / prob.scale[j])
            g[j] = (oj.rgf - out.rgf) / (step / prob.scale[j])
        return jac, g

    def _newton_fast(self, prob: _Problem, u: np.ndarray, jac: np.ndarray, warm: Any):
        """Chord iterations with the previous Jacobian, ``fast_cycles`` cycles per simulation.

        The simulation's cyclic convergence advances together with the targets.
        Inside the acceptance band the unknowns are held while the cycle settles;
        one more step is then tried and kept only if it improves the targets.
        Returns (u, r, info, out, iterations, done).
        """
        cfg = self.config
        u = np.clip(u, prob.lo, prob.hi)
        out = prob.run(u, warm, cfg.fast_cycles)
        r, info = prob.residuals(u, out)
        best = None        # (norm, u, r, info, out) of a settled in-band point
        for it in range(1, cfg.fast_max_iter + 1):
            in_band = bool(np.all(np.abs(r) <= cfg.accept_factor))
            if out.cyclic_converged and np.all(np.abs(r) <= 1.0):
                return u, r, info, out, it - 1, True
            if in_band and out.cyclic_converged:
                nr = float(np.linalg.norm(r))
                if best is not None and nr >= best[0]:
                    _, u, r, info, out = best
                    return u, r, info, out, it - 1, True     # the step did not help: noise level
                best = (nr, u.copy(), r, info, out)
            if in_band and not out.cyclic_converged:
                out = prob.run(u, out.state, cfg.fast_cycles)   # let the cycle settle first
                r, info = prob.residuals(u, out)
                continue
            ds, *_ = np.linalg.lstsq(jac, -r, rcond=None)
            if np.max(np.abs(ds)) > 10.0:
                break                                      # far off: leave it to full Newton
            u = np.clip(u + ds * prob.scale, prob.lo, prob.hi)
            out = prob.run(u, out.state, cfg.fast_cycles)
            r, info = prob.residuals(u, out)
        if best is not None:
            _, u, r, info, out = best
            return u, r, info, out, cfg.fast_max_iter, True
        return u, r, info, out, cfg.fast_max_iter, False

    def _newton(self, prob: _Problem, u: np.ndarray, jac: np.ndarray | None, warm: Any):
        cfg = self.config
        u = np.clip(u, prob.lo, prob.hi)
        out = prob.run(u, warm)
        if PEG in prob.layout and warm is None:
            # first re-peg (the paper's step): measured polyC := simulated polyC
            k = prob.layout.index(PEG)
            pc_sim = peg.polytropic_exponent(out.theta_deg, out.p_pa, out.v_m3, cfg.polyc_start_deg,
                                             cfg.polyc_length_deg)
            try:
                u[k] = peg.polyc_peg_offset(prob.theta, prob.p_rel, prob.v, pc_sim, cfg.polyc_start_deg,
                                            cfg.polyc_length_deg)
            except ValueError as exc:
                raise _Failure(f"auto-pegging impossible: {exc}") from exc
        r, info = prob.residuals(u, out)
        fresh = False
        iters = 0
        while iters < cfg.max_iter and not np.all(np.abs(r) <= 1.0):
            if self.adapter.n_sims > cfg.max_sims:
                break
            iters += 1
            if jac is None:
                jac, _ = self._fd_jacobian(prob, u, r, out)
                fresh = True
            ds, *_ = np.linalg.lstsq(jac, -r, rcond=None)
            # trust region in scaled unknowns: no single step beyond 25 scale units
            big = np.max(np.abs(ds))
            if big > 25.0:
                ds *= 25.0 / big
            accepted = False
            lam = 1.0
            in_band = bool(np.all(np.abs(r) <= cfg.accept_factor))
            for _ls in range(4):
                un = np.clip(u + lam * ds * prob.scale, prob.lo, prob.hi)
                on = prob.run(un, out.state)
                rn, infon = prob.residuals(un, on)
                if np.linalg.norm(rn) < np.linalg.norm(r):
                    accepted = True
                    break
                if in_band:
                    break     # already within the acceptance band: do not chase simulation noise
                lam *= 0.5
            if accepted:
                dsu = (un - u) / prob.scale
                if np.dot(dsu, dsu) > 0:
                    jac = jac + np.outer(rn - r - jac @ dsu, dsu) / np.dot(dsu, dsu)
                u, r, info, out = un, rn, infon, on
                fresh = False
            elif fresh or in_band:
                break     # no descent with a fresh Jacobian, or only noise left: stop
            else:
                jac = None   # refresh the Jacobian and retry
        return u, r, info, out, jac, iters

    def _sensitivities(self, prob: _Problem, u: np.ndarray, r: np.ndarray, out: SimOutput,
                       jac: np.ndarray | None) -> dict[str, float]:
        """dRGF/dx_i by the implicit-function theorem at the converged solution.

        dRGF/dx = dRGF/dx|_u - dRGF/du (dr/du)^-1 dr/dx|_u; dr/du is a fresh
        finite-difference Jacobian, the x-derivatives one warm simulation each.
        """
        jac_u, g_u = self._fd_jacobian(prob, u, r, out)
        sig = self.config.sigmas or default_sigmas(self.config.method, self.engine)
        res: dict[str, float] = {}
        for p in parameters_for(self.config.method):
            if sig.get(p.name, 0.0) <= 0.0:
                continue
            h = sig[p.name]
            w2, m2 = apply_perturbation(prob.w, prob.model, p.name, h)
            try:
                held = None if (LN_HT_EXH in prob.layout or not self.config.fit_exhaust_ht) else prob.fixed_ln_ht
                p2 = _Problem(self, w2, m2, prob.burn_corr, fixed_ln_ht=held)
            except _Failure:
                continue
            if p2.layout != prob.layout:
                continue
            # burn points of the perturbed window at the converged pegging (as the nominal's)
            p2.set_burn_from_measured(prob.controls(u).peg_pa)
            o2 = p2.run(u, out.state)
            r2, _ = p2.residuals(u, o2)
            dr_dx = (r2 - r) / h
            du_dx = -np.linalg.lstsq(jac_u, dr_dx, rcond=None)[0]
            res[p.name] = (o2.rgf - out.rgf) / h + float(g_u @ du_dx)
        return res
