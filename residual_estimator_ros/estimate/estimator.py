"""On-line residual estimator, the paper's "cylinder-pressure method" (SPEC.md §2).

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

Uncertainty: dRGF/dx for every input of SPEC §3 by the implicit-function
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

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from residual_estimator_ros.estimate import pegging as peg
from residual_estimator_ros.estimate.simadapter import SimAdapter, SimOutput
from residual_estimator_ros.estimate.uncertainty import (
    apply_perturbation, combine_sigma, default_sigmas, parameters_for)
from residual_estimator_ros.estimate.window import Window
from residual_estimator_ros.physics.heat_release import apparent_heat_release

METHODS = ("cylinder-pressure", "port-pressure")
RESID_MODES = ("a", "b", "c", "bc")
PEGGING = ("polyc", "bdc_map", "exhaust_window", "known")


@dataclass
class EstimatorConfig:
    """Estimator settings (SI; crank angles deg). Engineering choices where SPEC is silent."""

    method: str = "cylinder-pressure"
    resid_mode: str = "bc"
    a_variant: str = "auto"            # "auto" | "a_intake_backflow" | "a_nvo" | "a_late_evc"
    bc_pexh_step_pa: float = 2.0e3     # P_exh change per unit of the b+c control, Pa
    bc_log_area_step: float = 0.25     # ln(backflow area scale) per unit of the b+c control
    bc_max_area_scale: float = 3.0     # the b part of b+c stays within [1/3, 3]
    pegging: str = "polyc"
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
    # largest exhaust-temperature miss accepted when the HT multiplier is held at a bound, K
    t_exh_unmatched_max_k: float = 15.0
    fast_cycles: int = 2        # cycles per simulation in warm-started chord iterations
    fast_max_iter: int = 8
    # model assumptions: offsets/overrides of the simulation's engine-file defaults,
    # keyed as in uncertainty.PARAMETERS ("ca50" deg, "t_wall_cyl" K, "ht_cyl" multiplier, ...)
    model: dict[str, float] = field(default_factory=dict)
    # port-pressure method (SPEC §4 nominal): transducer-to-valve pipe lengths / diameters, m
    port_pipe_length_int_m: float = 0.105
    port_pipe_length_exh_m: float = 0.075
    port_pipe_diameter_int_m: float = 0.047
    port_pipe_diameter_exh_m: float = 0.040
    # tried in order, cold, when the configured set-up fails on a window (config field overrides);
    # the status names the one used. Empty = no fallback.
    fallbacks: tuple[dict, ...] = ({"bc_max_area_scale": 30.0}, {"resid_mode": "c"}, {"resid_mode": "a"})
    compute_sigma: bool = True
    sigmas: dict[str, float] | None = None   # 1-sigma input uncertainties; None = SPEC §3 defaults

    def check(self) -> None:
        """Raise ValueError on an unknown option."""
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.resid_mode not in RESID_MODES:
            raise ValueError(f"resid_mode must be one of {RESID_MODES}, got {self.resid_mode!r}")
        if self.pegging not in PEGGING:
            raise ValueError(f"pegging must be one of {PEGGING}, got {self.pegging!r}")


@dataclass
class Estimate:
    """One estimate; fields mirror msg ResidualEstimate. ``rgf`` is NaN unless converged."""

    first_cycle: int
    last_cycle: int
    cylinder: int
    method: str
    rgf: float
    rgf_sigma: float
    rgf_no_fuel: float
    burned_gas_fraction: float
    trapped_air_kg: float
    trapped_fuel_kg: float
    trapped_residual_kg: float
    temperature_ivc_k: float
    fitted_intake_pressure_pa: float
    fitted_exhaust_pressure_pa: float
    exhaust_ht_multiplier: float
    pegging_offset_pa: float
    polyc_measured: float
    polyc_simulated: float
    airflow_mismatch: float
    pressure_mismatch_pa: float
    exhaust_temperature_mismatch_k: float
    iterations: int
    converged: bool
    status: str
    stamp_s: float = 0.0
    frame_id: str = ""
    # beyond the message
    simulations: int = 0
    sim_cycles: int = 0                     # engine cycles simulated for this estimate
    elapsed_s: float = 0.0
    ca50_deg: float = float("nan")          # burn points used (measured, heat release)
    burn_10_90_deg: float = float("nan")
    backflow_area_scale: float = 1.0
    resid_source_kg: float = 0.0
    rgf_sigma_contributions: dict[str, float] = field(default_factory=dict)
    rgf_last_iterate: float = float("nan")   # diagnostic only when not converged
    max_mismatch_ratio: float = float("nan")  # largest |target mismatch| / tolerance
    sigma_reused: bool = False                # sensitivities taken from the warm-start estimate
    # ``rgf`` is the residual as burned species at IVC (less EGR) / trapped mass: what CO2
    # sampling and the test cell count. ``rgf_not_fresh`` counts unburned mixture carried over
    # from the previous cycle as residual too ("not fresh this cycle"), 0.1-0.5 % RGF more at
    # 2 % unburned; ``rgf_burned`` is kept equal to ``rgf`` for readers of the older field.
    rgf_not_fresh: float = float("nan")
    rgf_burned: float = float("nan")
    solver_state: Any = field(default=None, repr=False, compare=False)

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
    pass


class _Problem:
    """One window + config + model assumptions: maps unknowns to scaled residuals."""

    def __init__(self, est: "ResidualEstimator", window: Window, model: dict[str, float],
                 burn_corr: tuple[float, float] = (0.0, 0.0), fixed_ln_ht: float | None = None):
        self.est, self.cfg, self.w, self.model = est, est.config, window, model
        self.adapter: SimAdapter = est.adapter
        self.fixed_ln_ht = 0.0 if fixed_ln_ht is None else fixed_ln_ht
        cfg, w = self.cfg, window
        self.theta = w.theta_deg()
        self.p_rel = w.mean_trace()
        self.cr = self.adapter.compression_ratio + model.get("compression_ratio", 0.0)
        self.v = self.adapter.volume(self.theta, self.cr)
        self.afr = w.afr_value()
        self.nvo = self.adapter.has_negative_overlap(w)
        ivc = self.adapter.ivc_deg(w, model)          # deg after firing TDC, in (-360, 0)
        self.win = (ivc + cfg.pressure_window_after_ivc_deg, cfg.pressure_window_end_deg)
        if self.win[1] - self.win[0] < cfg.pressure_window_min_deg:
            raise _Failure(f"pressure target window {self.win[0]:.0f}..{self.win[1]:.0f} deg too short "
                           f"(IVC at {ivc:.0f} deg)")
        th0, th1 = self.theta[0], self.theta[-1]
        if not (th0 <= min(self.win[0], cfg.polyc_start_deg) and th1 >= 60.0):
            raise _Failure(f"trace {th0:.0f}..{th1:.0f} deg does not cover compression and combustion")
        self.sel_win = (self.theta >= self.win[0]) & (self.theta <= self.win[1])
        # pegging fixed before the solve for classic methods
        if cfg.pegging == "polyc":
            self.fixed_peg = None
            first_peg = peg.peg_offset_bdc_map(self.theta, self.p_rel, w.map_pa)
        elif cfg.pegging == "bdc_map":
            self.fixed_peg = first_peg = peg.peg_offset_bdc_map(self.theta, self.p_rel, w.map_pa)
        elif cfg.pegging == "exhaust_window":
            if th1 < cfg.exhaust_window_deg[1]:
                raise _Failure("trace does not cover the exhaust-stroke pegging window")
            self.fixed_peg = first_peg = peg.peg_offset_exhaust_window(
                self.theta, self.p_rel, w.pexh_pa, cfg.exhaust_window_deg)
        else:
            self.fixed_peg = first_peg = cfg.known_offset_pa
        self.first_peg = first_peg
        # burn parameters from the measured trace
        self.burn_corr = burn_corr
        self.set_burn_from_measured(first_peg)
        # unknown layout
        self.port = cfg.method == "port-pressure"
        if self.port:
            # SPEC §4: port traces are the boundaries; only the mean intake pressure is fitted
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
            layout = ["p_int"]
        else:
            layout = ["p_int", "resid"]
            if cfg.fit_exhaust_ht and fixed_ln_ht is None:
                layout.append("ln_ht_exh")
            if self.fixed_peg is None:
                layout.append("peg")
        self.layout = tuple(layout)
        self.scale = np.array([{"p_int": 1e3, "resid": self._resid_scale(), "ln_ht_exh": 0.1,
                                "peg": 200.0}[k] for k in layout])
        ln_ht_lo, ln_ht_hi = (math.log(b) for b in cfg.ht_exh_mult_bounds)
        self.lo = np.array([{"p_int": 0.2 * w.map_pa, "resid": self._resid_bounds()[0], "ln_ht_exh": ln_ht_lo,
                             "peg": -2e6}[k] for k in layout])
        self.hi = np.array([{"p_int": 3.0 * w.map_pa + 2e4, "resid": self._resid_bounds()[1], "ln_ht_exh": ln_ht_hi,
                             "peg": 2e6}[k] for k in layout])
        self.tol = np.array([{"p_int": cfg.tol_airflow, "resid": cfg.tol_pressure_pa, "ln_ht_exh": cfg.tol_t_exh_k,
                              "peg": cfg.tol_polyc}[k] for k in layout])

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
    def resid_kind(self) -> str:
        m = self.cfg.resid_mode
        if m == "a" or (m == "b" and self.nvo):
            return "source"
        return {"b": "area", "c": "pexh", "bc": "bc"}[m] if m != "a" else "source"

    def _resid_scale(self) -> float:
        k = self.resid_kind()
        return {"source": 1e-6, "area": 0.05, "pexh": 1e3, "bc": 0.2}[k]

    def _resid_bounds(self) -> tuple[float, float]:
        k = self.resid_kind()
        if k == "source":
            return -2e-3, 2e-3
        if k == "area":
            return -4.0, 3.0
        if k == "pexh":
            return 0.3 * self.w.pexh_pa, 3.0 * self.w.pexh_pa + 5e4
        # P_exh between 0.3x and 3x the measured value; the area part saturates (below)
        return (-0.7 * self.w.pexh_pa / self.cfg.bc_pexh_step_pa, 2.0 * self.w.pexh_pa / self.cfg.bc_pexh_step_pa)

    def source_variant(self) -> str:
        if self.cfg.a_variant != "auto":
            return self.cfg.a_variant
        return "a_nvo" if self.nvo else "a_intake_backflow"

    def initial_u(self) -> np.ndarray:
        vals = {"p_int": float(self.port_int.mean()) if self.port else self.w.map_pa, "resid": self.w.pexh_pa if self.resid_kind() == "pexh" else 0.0,
                "ln_ht_exh": 0.0, "peg": self.first_peg}
        return np.array([vals[k] for k in self.layout])

    def controls(self, u: np.ndarray) -> dict[str, float]:
        """Simulation controls from the unknowns."""
        d = dict(zip(self.layout, u))
        if self.port:
            return {"p_int_pa": d["p_int"], "p_exh_pa": float(self.port_exh.mean()), "area_scale": 1.0,
                    "source_kg": 0.0, "resid_mode": "none", "ht_mult_exh_pipe": 1.0,
                    "peg": self.fixed_peg if self.fixed_peg is not None else self.first_peg,
                    "port": {"trace_theta_deg": self.theta, "p_int_trace_pa": self.port_int,
                             "p_exh_trace_pa": self.port_exh, **self.port_pipes}}
        kind = self.resid_kind()
        c = {"p_int_pa": d["p_int"], "p_exh_pa": self.w.pexh_pa, "area_scale": 1.0, "source_kg": 0.0,
             "resid_mode": {"source": self.source_variant(), "area": "b", "pexh": "c", "bc": "bc"}[kind],
             "ht_mult_exh_pipe": math.exp(d.get("ln_ht_exh", self.fixed_ln_ht))}
        z = d["resid"]
        if kind == "source":
            c["source_kg"] = z
        elif kind == "area":
            c["area_scale"] = math.exp(z)
        elif kind == "pexh":
            c["p_exh_pa"] = z
        else:
            c["p_exh_pa"] = self.w.pexh_pa + z * self.cfg.bc_pexh_step_pa
            # the backflow-area part saturates at bc_max_area_scale: beyond it only P_exh
            # moves (large area factors are unphysical; NVO needs P_exh anyway)
            lim = math.log(self.cfg.bc_max_area_scale)
            c["area_scale"] = math.exp(min(max(z * self.cfg.bc_log_area_step, -lim), lim))
        c["peg"] = d.get("peg", self.fixed_peg)
        return c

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

    def residuals(self, u: np.ndarray, out: SimOutput) -> tuple[np.ndarray, dict[str, float]]:
        c = self.controls(u)
        pg = c["peg"]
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
        info = {"airflow_mismatch": (out.airflow_kg_s - self.w.airflow_cyl_kg_s) / self.w.airflow_cyl_kg_s,
                "pressure_mismatch_pa": win_sim - win_meas,
                "exhaust_temperature_mismatch_k": out.t_exh_tc_k - self.w.t_exh_tc_k,
                "polyc_measured": polyc_meas, "polyc_simulated": polyc_sim, "peg": pg}
        raw = {"p_int": info["airflow_mismatch"], "resid": info["pressure_mismatch_pa"],
               "ln_ht_exh": info["exhaust_temperature_mismatch_k"], "peg": polyc_meas - polyc_sim}
        r = np.array([raw[k] for k in self.layout]) / self.tol
        if not np.all(np.isfinite(r)):
            raise _Failure("simulation or target evaluation gave NaN (trace or inputs unusable)")
        return r, info


BLOW_THROUGH_FLAG = 0.01   # fraction of the fresh charge that flags an estimate (status)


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
        t0 = time.perf_counter()
        self.adapter.n_sims = 0
        self.adapter.n_cycles = 0
        model = dict(self.config.model if model is None else model)
        do_sigma = self.config.compute_sigma if compute_sigma is None else compute_sigma
        probs = window.problems()
        if probs:
            return self._failed(window, "invalid input: " + "; ".join(probs), t0)
        state = warm.solver_state if isinstance(warm, Estimate) else warm
        if not isinstance(state, _SolverState):
            state = None
        try:
            held = state.held_ln_ht if state is not None else None
            prob = _Problem(self, window, model, state.burn_corr if state else (0.0, 0.0), fixed_ln_ht=held)
            if state is not None and state.layout != prob.layout:
                state, held = None, None
                prob = _Problem(self, window, model, (0.0, 0.0))
            if state is not None and "peg" in prob.layout:
                # burn points at the previous window's pegging, not the rough first guess
                prob.set_burn_from_measured(float(state.u[prob.layout.index("peg")]))
            u, r, info, out, jac, iters = self._solve_with_burn_closure(prob, state)
        except _Failure as exc:
            return self._failed(window, str(exc), t0)
        except (ValueError, ArithmeticError, RuntimeError, IndexError) as exc:
            return self._failed(window, f"simulation failed: {exc}", t0)
        if not np.all(np.abs(r) <= self.config.accept_factor) and state is not None:
            # a warm start that ends far off is retried cold once
            held = None
            try:
                prob = _Problem(self, window, model, (0.0, 0.0))
                u, r, info, out, jac, iters2 = self._solve_with_burn_closure(prob, None)
                iters += iters2
            except (_Failure, ValueError, ArithmeticError, RuntimeError, IndexError) as exc:
                return self._failed(window, f"warm start failed and cold retry failed: {exc}", t0)
        ht_note = ""
        if held is not None:
            # the previous window held the HT multiplier at a bound: keep holding only while
            # the thermocouple miss still points beyond that bound and stays within the limit
            miss = info["exhaust_temperature_mismatch_k"]
            beyond = miss > 0 if held > 0 else miss < 0
            if beyond and abs(miss) <= self.config.t_exh_unmatched_max_k:
                ht_note = (f"; exhaust temperature not matched ({miss:+.1f} K, HT multiplier held at its "
                           f"bound {math.exp(held):.3g})")
            else:
                try:
                    prob = _Problem(self, window, model, (0.0, 0.0))
                    u, r, info, out, jac, iters2 = self._solve_with_burn_closure(prob, None)
                    iters += iters2
                except (_Failure, ValueError, ArithmeticError, RuntimeError, IndexError) as exc:
                    return self._failed(window, f"simulation failed: {exc}", t0)
        if "ln_ht_exh" in prob.layout and not np.all(np.abs(r) <= 1.0):
            k = prob.layout.index("ln_ht_exh")
            at_b = u[k] <= prob.lo[k] + 1e-6 or u[k] >= prob.hi[k] - 1e-6
            # at either bound, also when the miss is inside the acceptance band: a
            # multiplier clipped at its bound cannot be reported as a converged unknown
            if at_b and int(np.argmax(np.abs(r))) == k:
                # the thermocouple target is out of the imaginary pipe's reach (it can only
                # remove heat): hold the multiplier at its bound, solve the other targets
                try:
                    p2 = _Problem(self, window, model, prob.burn_corr, fixed_ln_ht=float(u[k]))
                    st2 = _SolverState(np.delete(u, k), None, out.state, prob.burn_corr, p2.layout)
                    u2, r2, info2, out2, jac2, it2 = self._solve_with_burn_closure(p2, st2)
                    iters += it2
                    miss_s = info2["exhaust_temperature_mismatch_k"]
                    miss = abs(miss_s)
                    at_hi = u[k] >= prob.hi[k] - 1e-6
                    if not (miss_s > 0 if at_hi else miss_s < 0):
                        # with the other unknowns re-solved the bound no longer binds (the miss
                        # points inside the range): free the multiplier again from there
                        u3 = np.insert(u2, k, u[k] + (-0.05 if at_hi else 0.05))
                        st3 = _SolverState(u3, None, out2.state, p2.burn_corr, prob.layout)
                        u3, r3, info3, out3, jac3, it3 = self._solve_with_burn_closure(prob, st3)
                        iters += it3
                        if np.all(np.abs(r3) <= 1.0):
                            u, r, info, out, jac = u3, r3, info3, out3, jac3
                            miss = math.inf     # solved inside the range: do not hold
                        # else: the clipped Newton keeps returning to the bound; the held
                        # solution stands if its miss is within the limit (reported)
                    if np.all(np.abs(r2) <= self.config.accept_factor) and miss <= self.config.t_exh_unmatched_max_k:
                        ht_note = (f"; exhaust temperature not matched ({info2['exhaust_temperature_mismatch_k']:+.1f} K,"
                                   f" HT multiplier held at its bound {math.exp(u[k]):.3g})")
                        prob, u, r, info, out, jac = p2, u2, r2, info2, out2, jac2
                except (_Failure, ValueError, ArithmeticError, RuntimeError, IndexError):
                    pass
        worst_ratio = float(np.max(np.abs(r)))
        converged = bool(worst_ratio <= 1.0)
        status = "ok"
        if not converged and worst_ratio <= self.config.accept_factor:
            converged = True
            worst = prob.layout[int(np.argmax(np.abs(r)))]
            status = (f"ok: solver stalled with the {worst} target at {worst_ratio:.1f} x tolerance "
                      f"(accepted up to {self.config.accept_factor:g} x; simulation not smooth there)")
        if not converged:
            worst = prob.layout[int(np.argmax(np.abs(r)))]
            status = (f"not converged after {iters} iterations: target of {worst} off by "
                      f"{abs(r).max():.1f} x tolerance")
        elif not out.cyclic_converged:
            converged, status = False, "simulation not cyclically converged at the solution"
        else:
            at_bound = [k for k, x, lo, hi, rk in zip(prob.layout, u, prob.lo, prob.hi, r)
                        if (x <= lo + 1e-9 * abs(lo) or x >= hi - 1e-9 * abs(hi))
                        # a multiplier that meets its target exactly at the bound is fine
                        and not (k == "ln_ht_exh" and abs(rk) <= 1.0)]
            if at_bound:
                converged, status = False, f"unknown(s) {at_bound} at their bounds: inputs inconsistent"
        if converged and ht_note:
            status += ht_note
        if converged and out.blow_through_fraction > BLOW_THROUGH_FLAG:
            # the meter counts the short-circuited charge as air, the trapped charge does not:
            # the estimate holds only as far as the simulation's overlap flow is right
            status += (f"; blow-through: {100 * out.blow_through_fraction:.1f} % of the fresh charge "
                       f"short-circuits to the exhaust during overlap (estimate less certain)")
        c = prob.controls(u)
        est = Estimate(
            first_cycle=window.first_cycle, last_cycle=window.last_cycle, cylinder=window.cylinder,
            method=self.config.method,
            rgf=out.rgf if converged else float("nan"),
            rgf_sigma=float("nan"), rgf_no_fuel=out.rgf_no_fuel if converged else float("nan"),
            burned_gas_fraction=out.burned_gas_fraction if converged else float("nan"),
            trapped_air_kg=out.m_air_kg, trapped_fuel_kg=out.m_fuel_kg, trapped_residual_kg=out.m_resid_kg,
            temperature_ivc_k=out.t_ivc_k, fitted_intake_pressure_pa=c["p_int_pa"],
            fitted_exhaust_pressure_pa=c["p_exh_pa"], exhaust_ht_multiplier=c["ht_mult_exh_pipe"],
            pegging_offset_pa=c["peg"], polyc_measured=info["polyc_measured"],
            polyc_simulated=info["polyc_simulated"], airflow_mismatch=info["airflow_mismatch"],
            pressure_mismatch_pa=info["pressure_mismatch_pa"],
            exhaust_temperature_mismatch_k=info["exhaust_temperature_mismatch_k"],
            iterations=iters, converged=converged, status=status, stamp_s=window.stamp_s,
            frame_id=window.frame_id, ca50_deg=prob.hr_meas[0], burn_10_90_deg=prob.hr_meas[1],
            backflow_area_scale=c["area_scale"], resid_source_kg=c["source_kg"],
            rgf_last_iterate=out.rgf, max_mismatch_ratio=worst_ratio,
            rgf_burned=out.rgf if converged else float("nan"),
            rgf_not_fresh=out.rgf_not_fresh if converged else float("nan"),
            solver_state=_SolverState(u.copy(), None if jac is None else jac.copy(), out.state,
                                      prob.burn_corr, prob.layout,
                                      held_ln_ht=prob.fixed_ln_ht if (self.config.fit_exhaust_ht and
                                                                      "ln_ht_exh" not in prob.layout and
                                                                      not prob.port) else None),
        )
        op = (window.rpm, window.intake_phase_deg, window.exhaust_phase_deg, window.map_pa)
        est.solver_state.op = op
        if converged and do_sigma:
            try:
                # the input sensitivities change slowly: a warm start at the same operating
                # point (speed within 1 %, cams within 0.5 deg, MAP within 2 %) reuses them
                if (state is not None and state.sens is not None and state.op is not None
                        and abs(op[0] - state.op[0]) <= 0.01 * state.op[0]
                        and abs(op[1] - state.op[1]) <= 0.5 and abs(op[2] - state.op[2]) <= 0.5
                        and abs(op[3] - state.op[3]) <= 0.02 * state.op[3]):
                    sens = state.sens
                    est.sigma_reused = True
                else:
                    sens = self._sensitivities(prob, u, r, out, jac)
                est.solver_state.sens = sens
                sig = self.config.sigmas or default_sigmas(self.config.method, self.engine)
                est.rgf_sigma, est.rgf_sigma_contributions = combine_sigma(sens, sig)
            except (_Failure, ValueError) as exc:
                est.status = f"{est.status}; uncertainty not available: {exc}"
        est.simulations = self.adapter.n_sims
        est.sim_cycles = self.adapter.n_cycles
        est.elapsed_s = time.perf_counter() - t0
        return est

    def _sub(self, overrides: dict) -> "ResidualEstimator":
        """This estimator with some config fields overridden (sharing the simulation)."""
        sub = ResidualEstimator.__new__(ResidualEstimator)
        sub.config = dataclasses.replace(self.config, fallbacks=(), **overrides)
        sub.engine, sub.adapter = self.engine, self.adapter
        return sub

    def _with_fallbacks(self, window: Window, warm, model, compute_sigma) -> Estimate:
        st = warm.solver_state if isinstance(warm, Estimate) else warm
        used = getattr(st, "overrides", None) if isinstance(st, _SolverState) else None
        if used:
            # the previous window needed a fallback: start there, warm
            e = self._sub(used)._estimate_once(window, warm, model, compute_sigma)
            if e.converged:
                e.status = f"{e.status} [fallback {used}, kept from the previous window]"
                e.solver_state.overrides = used
                return e
            warm = None
        est = self._estimate_once(window, warm, model, compute_sigma)
        if est.converged or not self.config.fallbacks or window.problems():
            return est
        t_total, sims, cycles = est.elapsed_s, est.simulations, est.sim_cycles
        for fb in self.config.fallbacks:
            if all(getattr(self.config, k) == v for k, v in fb.items()):
                continue
            e2 = self._sub(fb)._estimate_once(window, None, model, compute_sigma)
            t_total, sims, cycles = t_total + e2.elapsed_s, sims + e2.simulations, cycles + e2.sim_cycles
            if e2.converged:
                e2.status = f"{e2.status} [fallback {fb} after: {est.status}]"
                e2.solver_state.overrides = dict(fb)
                est = e2
                break
        est.elapsed_s, est.simulations, est.sim_cycles = t_total, sims, cycles
        return est

    def sensitivities(self, window: Window, estimate: Estimate) -> dict[str, float]:
        """dRGF/dx for every applicable input (own units) at a converged estimate."""
        st = estimate.solver_state
        prob = _Problem(self, window, dict(self.config.model), st.burn_corr)
        out = prob.run(st.u, st.sim_state)
        r, _ = prob.residuals(st.u, out)
        return self._sensitivities(prob, st.u, r, out, None)

    # ------------------------------------------------------------ internals
    def _failed(self, window: Window, reason: str, t0: float) -> Estimate:
        nan = float("nan")
        return Estimate(window.first_cycle, window.last_cycle, window.cylinder, self.config.method,
                        nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                        nan, 0, False, reason, window.stamp_s, window.frame_id,
                        simulations=self.adapter.n_sims, elapsed_s=time.perf_counter() - t0)

    def _solve_with_burn_closure(self, prob: _Problem, state: _SolverState | None):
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
        return u, r, info, out, jac, total_iters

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
        if "peg" in prob.layout and warm is None:
            # first re-peg (the paper's step): measured polyC := simulated polyC
            k = prob.layout.index("peg")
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
                held = None if ("ln_ht_exh" in prob.layout or not self.config.fit_exhaust_ht) else prob.fixed_ln_ht
                p2 = _Problem(self, w2, m2, prob.burn_corr, fixed_ln_ht=held)
            except _Failure:
                continue
            if p2.layout != prob.layout:
                continue
            # burn points of the perturbed window at the converged pegging (as the nominal's)
            p2.set_burn_from_measured(prob.controls(u)["peg"])
            o2 = p2.run(u, out.state)
            r2, _ = p2.residuals(u, o2)
            dr_dx = (r2 - r) / h
            du_dx = -np.linalg.lstsq(jac_u, dr_dx, rcond=None)[0]
            res[p.name] = (o2.rgf - out.rgf) / h + float(g_u @ du_dx)
        return res
