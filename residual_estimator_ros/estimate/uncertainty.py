"""Input parameters of the accuracy studies and linear propagation of their uncertainty.

The registry below is docs/method.md §3's input-error table (plus the port-pressure
method's extra parameters of §4). Each parameter says how a perturbation of
size ``delta`` (in the parameter's own unit) enters the estimator: either as a
change of the measured window (what the instruments report) or as a change of
a model assumption of the estimator's simulation (what the analyst assumes).
The same registry serves

* the sensitivity study (``rgf sensitivity``): re-estimate with +/-delta;
* the 1-sigma RGF uncertainty of every estimate: sigma_RGF^2 = sum_i (dRGF/dx_i sigma_i)^2,
  with dRGF/dx_i from the implicit-function theorem at the converged solution
  (see ``ResidualEstimator._sensitivities``), i.e. a finite-difference Jacobian
  of the converged RGF with respect to each input.

The "error +/-" column of the table is the perturbation of the sensitivity study and the
default 1-sigma value (an engineering choice: the paper quotes them as typical errors, not
as sigma), except where a parameter states its own ``sigma``: the compression ratio of a
production engine is known to about +/-0.1 (tolerance stack of bore, stroke, deck and
chamber volume), not the study's +/-1.0. The engine file overrides any of them in its
``input_uncertainty:`` section (parameter name -> 1-sigma in the parameter's unit).

The published 1-sigma adds, in quadrature, the method's own structural error: what the
estimator misses with perfect inputs, per engine (the engine file's
``structural_uncertainty.rgf_sigma``, measured on that engine's decision or development set;
``MODEL_STRUCTURE_SIGMA_RGF``, the GM figure, for an engine file without one). Without it the 1-sigma
only says how far the inputs can move the estimate, and far fewer than 68 % of the errors
fell inside it on the held-out points.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np

from residual_estimator_ros.physics.port_fuel import WALL_FILM_FRACTION_SIGMA


@dataclass(frozen=True)
class InputParameter:
    """One perturbable input: ``kind`` is "window" or "model"; ``delta`` is docs/method.md §3's error."""

    name: str
    label: str
    delta: float
    unit: str
    kind: str
    methods: tuple[str, ...] = ("cylinder-pressure", "port-pressure")
    delta_autopeg: float | None = None   # docs/method.md §3's auto-pegging table uses another size (encoder 0.2 deg)
    sigma: float | None = None           # default 1-sigma when it differs from the study's delta

    @property
    def default_sigma(self) -> float:
        """1-sigma used for the published uncertainty unless the engine file states one."""
        return self.delta if self.sigma is None else self.sigma

    def study_delta(self, autopeg: bool) -> float:
        """Perturbation size of the sensitivity study."""
        return self.delta_autopeg if (autopeg and self.delta_autopeg is not None) else self.delta


def _w(field_name: str, relative: bool = False) -> Callable:
    def apply(window, d):
        v = getattr(window, field_name)
        return dataclasses.replace(window, **{field_name: v * (1.0 + d) if relative else v + d})
    return apply


def _afr(window, d):
    # A window may give fuel flow instead of AFR: perturb the AFR it implies.
    return dataclasses.replace(window, afr=window.afr_value() + d)


def _pressure_offset(window, d):
    return dataclasses.replace(window, pressure_pa=np.asarray(window.pressure_pa) + d)


def _pressure_gain(window, d):
    return dataclasses.replace(window, pressure_pa=np.asarray(window.pressure_pa) * (1.0 + d))


def _encoder(window, d):
    # the encoder reads theta_true + d: the trace is attributed to angles shifted by d
    return dataclasses.replace(window, theta_start_deg=window.theta_start_deg + d)


def _port_gain(field_name: str) -> Callable:
    def apply(window, d):
        p = getattr(window, field_name)
        if p is None:
            raise ValueError(f"window has no {field_name}: port-pressure parameter not applicable")
        p = np.asarray(p, dtype=float)
        # gain acts on the dynamic part; the mean level is pegged to the manifold mean
        return dataclasses.replace(window, **{field_name: p.mean() + (p - p.mean()) * (1.0 + d)})
    return apply


# (parameter, how a window perturbation is applied); model parameters are keys
# of EstimatorConfig.model (additive offsets / overrides, see estimator.py).
PARAMETERS: tuple[InputParameter, ...] = (
    InputParameter("airflow", "airflow rate", 0.01, "fraction", "window"),
    InputParameter("pegging", "pressure pegging", 1.0e3, "Pa", "window", ("cylinder-pressure",)),
    InputParameter("transducer_gain", "pressure transducer gain", 0.01, "fraction", "window",
                   ("cylinder-pressure",)),
    InputParameter("crank_encoder", "crank encoder", 0.5, "deg", "window", delta_autopeg=0.2),
    InputParameter("t_int", "intake air temperature", 5.0, "K", "window"),
    InputParameter("t_exh", "exhaust temperature", 20.0, "K", "window", ("cylinder-pressure",)),
    InputParameter("intake_cam", "intake cam timing", 1.0, "deg", "window"),
    InputParameter("exhaust_cam", "exhaust cam timing", 1.0, "deg", "window"),
    InputParameter("valve_lash", "effective valve lash", 0.04e-3, "m", "model"),
    InputParameter("p_exh", "exhaust pressure", 1.0e3, "Pa", "window", ("cylinder-pressure",)),
    InputParameter("ca50", "combustion phasing CA50", 2.0, "deg", "model"),
    InputParameter("burn_10_90", "combustion duration 10-90", 10.0, "deg", "model"),
    InputParameter("t_int_port", "intake port surface temperature", 20.0, "K", "model"),
    InputParameter("ht_int_port", "intake port HT coefficient", 0.5, "multiplier", "model"),
    InputParameter("t_wall_cyl", "cylinder wall temperature", 10.0, "K", "model"),
    InputParameter("ht_cyl", "cylinder HT coefficient", 0.1, "multiplier", "model"),
    InputParameter("cd_int_low", "intake port Cd (low lift)", 0.1, "Cd", "model"),
    InputParameter("cd_exh_low", "exhaust port Cd (low lift)", 0.1, "Cd", "model"),
    InputParameter("compression_ratio", "compression ratio", 1.0, "-", "model", sigma=0.1),
    InputParameter("blowby", "blowby", 0.02, "fraction", "model"),
    InputParameter("afr", "air-fuel ratio", 1.0, "ratio", "window"),
    # port injection with the film model only (default_sigmas drops it otherwise): the share of the port
    # fuel that evaporates off the port wall (physics.port_fuel); the study's +/-0.3 spans the
    # literature's 0.2-0.8, the 1-sigma is that range as a uniform distribution
    InputParameter("wall_film_fraction", "port fuel wall-film fraction", 0.3, "fraction", "model",
                   sigma=WALL_FILM_FRACTION_SIGMA),
    # port-pressure method only (docs/method.md §4)
    InputParameter("int_port_gain", "intake port transducer gain", 0.01, "fraction", "window",
                   ("port-pressure",)),
    InputParameter("exh_port_gain", "exhaust port transducer gain", 0.01, "fraction", "window",
                   ("port-pressure",)),
    InputParameter("t_exh_port", "exhaust port surface temperature", 20.0, "K", "model", ("port-pressure",)),
    InputParameter("ht_exh_port", "exhaust port HT coefficient", 0.5, "multiplier", "model",
                   ("port-pressure",)),
    InputParameter("int_pipe_length", "intake pipe length", 10e-3, "m", "model", ("port-pressure",)),
    InputParameter("exh_pipe_length", "exhaust pipe length", 10e-3, "m", "model", ("port-pressure",)),
    InputParameter("int_pipe_diameter", "intake pipe diameter", 5e-3, "m", "model", ("port-pressure",)),
    InputParameter("exh_pipe_diameter", "exhaust pipe diameter", 5e-3, "m", "model", ("port-pressure",)),
)

PARAMETER_BY_NAME = {p.name: p for p in PARAMETERS}

WINDOW_APPLY: dict[str, Callable] = {
    "airflow": _w("airflow_cyl_kg_s", relative=True),
    "pegging": _pressure_offset,
    "transducer_gain": _pressure_gain,
    "crank_encoder": _encoder,
    "t_int": _w("t_int_k"),
    "t_exh": _w("t_exh_tc_k"),
    "intake_cam": _w("intake_phase_deg"),
    "exhaust_cam": _w("exhaust_phase_deg"),
    "p_exh": _w("pexh_pa"),
    "afr": _afr,
    "int_port_gain": _port_gain("p_int_port_pa"),
    "exh_port_gain": _port_gain("p_exh_port_pa"),
}


def parameters_for(method: str) -> list[InputParameter]:
    """Parameters that apply to a method ("cylinder-pressure" or "port-pressure")."""
    return [p for p in PARAMETERS if method in p.methods]


def default_sigmas(method: str = "cylinder-pressure", engine=None) -> dict[str, float]:
    """Default 1-sigma input uncertainties (own units): each parameter's default sigma, then
    the engine file's ``input_uncertainty`` entries (``engine``: an EngineConfig or None)."""
    sig = {p.name: p.default_sigma for p in parameters_for(method)}
    if not _port_film(engine):
        sig.pop("wall_film_fraction", None)   # direct injection (or no film model): no port fuel film
    stated = dict(getattr(engine, "input_sigmas", {}) or {})
    unknown = sorted(set(stated) - set(PARAMETER_BY_NAME))
    if unknown:
        raise ValueError(f"engine file input_uncertainty: unknown parameter(s) {unknown}; "
                         f"known: {sorted(PARAMETER_BY_NAME)}")
    for k, v in stated.items():
        if k in sig:
            if not v >= 0.0:
                raise ValueError(f"engine file input_uncertainty.{k}: must be >= 0, got {v}")
            sig[k] = float(v)
    return sig


def _port_film(engine) -> bool:
    """Whether an engine (EngineConfig; None: the defaults, no film) runs the core's port-fuel film model."""
    return getattr(engine, "injection", None) == "pfi" and getattr(engine, "port_fuel_model", None) == "film"


def apply_perturbation(window, model: dict[str, float], name: str, delta: float):
    """(window', model') with parameter ``name`` perturbed by ``delta`` (its own unit)."""
    p = PARAMETER_BY_NAME[name]
    if p.kind == "window":
        return WINDOW_APPLY[name](window, delta), dict(model)
    m = dict(model)
    m[name] = m.get(name, 0.0) + delta
    return window, m


# 1-sigma of the estimator's structural error, fraction RGF, for an engine file that states no
# structural_uncertainty of its own. Estimated on the GM fit/decision set only: the RMS
# intrinsic error (perfect inputs) over the 26 GM paper cases, independent truth
# (docs/results/intrinsic_gm42_l6.json; 0.0102 with the mixed intake pipe, 0.0057 with the
# intake runner of 2026-12-17, 0.0054 with its wall at 320 K at the plenum end and the store at the
# manifold temperature, 2026-12-18, docs/results/s8_intake/; 0.0060 with the NVO cases on their own
# intake lobe, the same day; 0.0054 with the session-9 estimator and the GM runner's geometry;
# 0.0038 with the port fuel film in the test cell and in the estimator, session 10;
# config/engines/gm42_l6.yaml states the same). The held-out sets check it (coverage), never set it.
MODEL_STRUCTURE_SIGMA_RGF = 0.0038
MODEL_STRUCTURE = "model_structure"   # its key in Estimate.rgf_sigma_contributions


def total_sigma(input_sigma: float, model_sigma: float) -> float:
    """Published 1-sigma RGF: the input part and the structural part in quadrature."""
    return float(np.hypot(input_sigma, model_sigma))


DRAW_TRUNCATION_SIGMAS = 2.0   # draws beyond +/- 2 sigma are drawn again


def _truncated_normal(rng: np.random.Generator) -> float:
    """Standard normal truncated at +/- DRAW_TRUNCATION_SIGMAS (by rejection)."""
    while True:
        x = float(rng.standard_normal())
        if abs(x) <= DRAW_TRUNCATION_SIGMAS:
            return x


def draw_input_errors(rng: np.random.Generator, sigmas: dict[str, float], method: str) -> dict[str, float]:
    """One random error per applicable input, normal with its 1-sigma (own units) truncated at
    +/- 2 sigma, in the registry's order: the inputs of a calibration check of the published
    1-sigma. Truncated because the far tails make inputs that are not physical (a valve lash
    of 0.08 +/- 0.04 mm below zero, an intake-port HT multiplier of 1 +/- 0.5 below zero) and a
    calibration check at 1 sigma does not need them; the spread is then 0.88 sigma."""
    return {p.name: _truncated_normal(rng) * sigmas[p.name] for p in parameters_for(method)
            if sigmas.get(p.name, 0.0) > 0.0}


def combine_sigma(sensitivities: dict[str, float], sigmas: dict[str, float]) -> tuple[float, dict[str, float]]:
    """Linear propagation: (sigma_RGF, per-input contribution |dRGF/dx| sigma_x)."""
    contrib = {k: abs(sensitivities[k]) * sigmas[k] for k in sensitivities if k in sigmas}
    return float(np.sqrt(sum(c * c for c in contrib.values()))), contrib
