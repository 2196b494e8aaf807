"""The estimator node's worker: runs ``estimate/`` on a window, off the executor thread.

Runs in a worker process (default) or thread. It holds the estimator and the
warm-start state per cylinder between windows. No rclpy here, so a spawned
worker process starts quickly. This module is the one place that adapts a
window of ``window/`` to the estimator's ``Window`` (``window_for_cylinder``).
"""

from __future__ import annotations

import math
import sys
import time
import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..window.builder import EnsembleWindow
from .convert import ESTIMATE

_STATE: dict[str, Any] = {}


@dataclass
class CylResult:
    """One cylinder's estimate, without its warm-start state (picklable and small)."""

    estimate: Any                      # estimate.estimator.Estimate
    elapsed_s: float = 0.0

    @property
    def cylinder(self) -> int:
        return int(self.estimate.cylinder)

    @property
    def converged(self) -> bool:
        return bool(self.estimate.converged)

    @property
    def status(self) -> str:
        return str(self.estimate.status)

    @property
    def iterations(self) -> int:
        return int(self.estimate.iterations)


@dataclass
class WindowResult:
    first_cycle: int
    last_cycle: int
    results: list[CylResult] = field(default_factory=list)
    elapsed_s: float = 0.0


def failed_estimate(first_cycle: int, last_cycle: int, cylinder: int, status: str,
                    method: str = "cylinder-pressure"):
    """An Estimate that no solve produced (rejected window, missing trace, error, engine mean
    not formed): every float field of the message NaN, so nothing that is not good is published
    as a number."""
    from ..estimate.estimator import Estimate

    # Estimate's numbers default to NaN; the message's floats are set NaN explicitly all the same
    nan = dict.fromkeys(ESTIMATE.float_attrs(), math.nan)
    return Estimate.failed(status, int(first_cycle), int(last_cycle), int(cylinder), method, **nan)


def init_worker(engine: str, config: dict[str, Any], intake_cam: str = "", exhaust_cam: str = "") -> None:
    """Build the estimator (in the worker). Raises ImportError/ValueError with a clear message."""
    from ..workers import ignore_sigint

    ignore_sigint()  # the node shuts this worker down on Ctrl-C
    try:
        from ..estimate.estimator import EstimatorConfig, ResidualEstimator
        from ..physics.engine_config import load_engine
    except ImportError as exc:
        raise ImportError(f"the residual estimator (residual_estimator_ros.estimate) is not available: {exc}") from exc
    names = EstimatorConfig.__dataclass_fields__
    unknown = sorted(set(config) - set(names))
    if unknown:
        raise ValueError(f"unknown estimator parameter(s): {unknown}")
    cfg = EstimatorConfig(**config)
    _STATE["est"] = ResidualEstimator(load_engine(engine), cfg)
    _warm_up(_STATE["est"].adapter.sim, _STATE["est"], engine)
    _STATE["warm"] = {}
    _STATE["engine"] = engine
    _STATE["cams"] = (intake_cam, exhaust_cam)


def _warm_up(sim: Any, est: Any = None, engine: str = "") -> None:
    """Compile (or load from cache) the numba kernels now, during start-up.

    Otherwise the first windows pay the compilation (a minute on a fresh clone) and the
    windows arriving meanwhile are skipped as 'estimator busy'. With ``est`` one whole
    estimate is run on a synthetic window of the engine's first test-cell case, which
    compiles every kernel of the estimate path (heat-release analysis, thermocouple,
    sensitivities), not only the crank-angle loop; if that is not possible (no case file)
    one cycle of the estimator's own simulation object is run instead."""
    if est is not None:
        try:
            from ..estimate.synthetic import synthetic_window
            from ..testcell.cases import load_cases

            t0 = time.monotonic()
            print("rgf_estimator worker: warm-up 1/2: synthetic window (one simulation) ...", file=sys.stderr,
                  flush=True)
            cases = load_cases(engine)
            w, _truth = synthetic_window(est.engine, next(iter(cases.values())))
            print(f"rgf_estimator worker: warm-up 2/2: one whole estimate (compiles or loads the numba kernels) "
                  f"... ({time.monotonic() - t0:.0f} s so far)", file=sys.stderr, flush=True)
            est.estimate(w)
            print(f"rgf_estimator worker: warm-up done in {time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)
            return
        except Exception as exc:  # warm-up only: the worker works without it, just slower at first
            print(f"rgf_estimator worker: full warm-up skipped ({type(exc).__name__}: {exc})", file=sys.stderr)
    sim.run(sim.default_inputs(), max_cycles=1)


def ping() -> str:
    """Round trip to check that the worker initialised."""
    return _STATE.get("engine", "")


def window_for_cylinder(w: EnsembleWindow, cyl: int, n_cylinders: int, intake_cam: str = "",
                        exhaust_cam: str = ""):
    """Adapter: our ensemble window -> estimate.window.Window of one cylinder.

    The cam lobes fitted to the engine are static build information (not in the
    messages): node parameters, "" = the engine file's default cams."""
    from ..estimate.window import Window

    a = w.averages
    egr = a.egr_fraction if math.isfinite(a.egr_fraction) else 0.0
    # The test cell measures fuel flow; the AFR it implies is what the estimator perturbs for sigma.
    afr = (a.air_mass_flow_kg_s / a.fuel_mass_flow_kg_s
           if math.isfinite(a.fuel_mass_flow_kg_s) and a.fuel_mass_flow_kg_s > 0 else None)
    return Window(theta_start_deg=w.theta_start_deg, theta_step_deg=w.theta_step_deg,
                  pressure_pa=np.asarray(w.pressure_pa[cyl], dtype=np.float64), map_pa=a.intake_manifold_pressure_pa,
                  pexh_pa=a.exhaust_manifold_pressure_pa, t_int_k=a.intake_air_temperature_k,
                  t_exh_tc_k=a.exhaust_temperature_k, airflow_cyl_kg_s=a.air_mass_flow_kg_s / n_cylinders,
                  rpm=a.engine_speed_rpm, intake_phase_deg=a.intake_cam_phase_deg,
                  exhaust_phase_deg=a.exhaust_cam_phase_deg, afr=afr,
                  fuel_flow_cyl_kg_s=a.fuel_mass_flow_kg_s / n_cylinders,
                  egr_fraction=egr, intake_cam=intake_cam, exhaust_cam=exhaust_cam, first_cycle=w.first_cycle,
                  last_cycle=w.last_cycle, cylinder=cyl)


def estimate_window(w: EnsembleWindow, n_cylinders: int, cylinders: list[int],
                    reset_warm: bool = False) -> WindowResult:
    """Estimate every requested cylinder of a window, warm-starting each from its previous estimate
    (``reset_warm``: forget the warm starts first, e.g. after a cycle-counter restart)."""
    est = _STATE["est"]
    if reset_warm:
        _STATE["warm"].clear()
    t0 = time.perf_counter()
    out = WindowResult(w.first_cycle, w.last_cycle)
    for cyl in cylinders:
        if cyl not in w.pressure_pa:
            out.results.append(CylResult(failed_estimate(w.first_cycle, w.last_cycle, cyl,
                                                         f"no trace for cylinder {cyl} in the window")))
            continue
        t1 = time.perf_counter()
        try:
            e = est.estimate(window_for_cylinder(w, cyl, n_cylinders, *_STATE["cams"]), warm=_STATE["warm"].get(cyl))
        except Exception as exc:  # the estimator promises not to raise; never let one window kill the worker
            out.results.append(CylResult(failed_estimate(w.first_cycle, w.last_cycle, cyl,
                                                         f"estimator error: {type(exc).__name__}: {exc}")))
            continue
        if e.converged:
            _STATE["warm"][cyl] = e
        out.results.append(CylResult(dataclasses.replace(e, solver_state=None), time.perf_counter() - t1))
    out.elapsed_s = time.perf_counter() - t0
    return out


def engine_mean(results: list[CylResult], first_cycle: int, last_cycle: int) -> CylResult:
    """Cylinder 0: the mean of the cylinder estimates, failed when any cylinder failed.

    The 1-sigma is the mean of the cylinder sigmas: the dominant input errors
    (air flow, pegging, temperatures) are shared by all cylinders, so they do
    not average out; this is the conservative choice.
    """
    bad = [r for r in results if not r.converged]
    if not results or bad:
        why = "; ".join(f"cyl {r.cylinder}: {r.status}" for r in bad[:3]) or "no cylinders estimated"
        return CylResult(failed_estimate(first_cycle, last_cycle, 0, f"engine mean not formed: {why}"))
    # every float field of the message is averaged; the others stay NaN
    means = {a: float(np.mean([getattr(r.estimate, a) for r in results])) for a in ESTIMATE.float_attrs()}
    mean = dataclasses.replace(failed_estimate(first_cycle, last_cycle, 0, "ok", results[0].estimate.method),
                               converged=True, iterations=max(r.iterations for r in results), **means)
    return CylResult(mean, sum(r.elapsed_s for r in results))
