"""Thin adapter between the estimator and the physics core's single-cylinder simulation.

It maps the estimator's controls (boundary pressures, residual modulation,
exhaust-pipe HT multiplier, burn points) and model assumptions (the
sensitivity-study offsets) onto ``SimInputs``, runs the simulation, and
returns only what the estimator reads (``SimOutput``). Keeping this in one
place means a change of the core's API touches one file.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from residual_estimator_ros.estimate.options import IntakeTemperatureSite
from residual_estimator_ros.physics.single_cylinder import SimInputs, SingleCylinderSim

# nominal low-lift Cd of docs/method.md §3's table: a Cd error d becomes a scale 1 + d / 0.7
CD_LOW_LIFT_NOMINAL = 0.7


@dataclass
class SimOutput:
    """What the estimator uses from one converged simulation."""

    theta_deg: np.ndarray
    p_pa: np.ndarray
    v_m3: np.ndarray
    airflow_kg_s: float
    t_exh_tc_k: float
    rgf: float                  # burned-gas residual (less EGR) at IVC / M_trap: the published RGF
    rgf_no_fuel: float
    burned_gas_fraction: float  # all burned gas (residual + EGR) at IVC / M_trap
    m_air_kg: float
    m_fuel_kg: float
    m_resid_kg: float
    m_egr_kg: float
    t_ivc_k: float
    cyclic_converged: bool
    cyc_residual: float
    state: Any
    # "not fresh this cycle" definition: the core's M_resid (burned gas plus unburned mixture
    # carried over from the previous cycle) / M_trap; 0.1-0.5 % RGF above ``rgf``
    rgf_not_fresh: float = float("nan")
    # fresh charge that leaves through the exhaust valve during the valve overlap (short-
    # circuiting, "blow-through"), fraction of the fresh charge inducted per cycle
    blow_through_fraction: float = 0.0


@dataclass(frozen=True)
class Controls:
    """What the estimator sets in the simulation for one evaluation (SI), from its unknowns."""

    p_int_pa: float                 # intake boundary pressure
    p_exh_pa: float                 # exhaust boundary pressure
    resid_mode: str                 # SimInputs.resid_mode ("none", "a_*", "b", "c", "bc")
    ht_mult_exh_pipe: float         # exhaust imaginary-pipe HT multiplier
    peg_pa: float                   # pegging offset of the measured trace (not a simulation input)
    area_scale: float = 1.0         # backflow effective-area scale, both valves
    source_kg: float = 0.0          # burned-gas source/sink, kg/cycle
    port: dict[str, Any] | None = None   # port-pressure method: boundary traces and pipes (SimInputs fields)


def _wrap180(theta: np.ndarray) -> np.ndarray:
    return (np.asarray(theta, dtype=float) + 360.0) % 720.0 - 360.0


class SimAdapter:
    """Runs ``SingleCylinderSim`` for the estimator and counts the runs."""

    def __init__(self, engine: Any, config: Any):
        self.engine = engine
        self.config = config
        self.sim = SingleCylinderSim(engine, step_deg=config.step_deg)
        self.n_sims = 0
        self.n_cycles = 0          # simulated engine cycles (hardware-independent cost)
        self.warm_max_cycles = 15
        # the runner's overflow returns at the manifold reading, or with its own heat when the
        # reading is the air box's (EstimatorConfig.intake_temperature_site)
        site = getattr(config, "intake_temperature_site", IntakeTemperatureSite.MANIFOLD)
        self._base: SimInputs = self.sim.default_inputs(
            int_store_at_manifold_temperature=site == IntakeTemperatureSite.MANIFOLD)
        self._geom_cache: dict[float, Any] = {}

    # ---- geometry and valve events (from the engine file)
    @property
    def geometry(self):
        return self.engine.geometry

    @property
    def compression_ratio(self) -> float:
        return float(self.geometry.compression_ratio)

    def volume(self, theta_deg: np.ndarray, cr: float) -> np.ndarray:
        """Cylinder volume (m^3) at theta_deg with compression ratio cr."""
        g = self._geom_cache.get(cr)
        if g is None:
            g = self.geometry if cr == self.compression_ratio else self.geometry.with_cr(cr)
            self._geom_cache[cr] = g
        return g.arrays(np.asarray(theta_deg, dtype=float))[0]

    def _int_cam(self, w):
        return self.engine.intake.cam(w.intake_cam or None)

    def _exh_cam(self, w):
        return self.engine.exhaust.cam(w.exhaust_cam or None)

    def valve_events(self, w) -> dict[str, float]:
        """IVO, IVC, EVO, EVC in [0, 720) deg after firing TDC at the window's phases."""
        ic, ec = self._int_cam(w), self._exh_cam(w)
        si, se = -w.intake_phase_deg, w.exhaust_phase_deg   # intake advance moves the cam earlier
        return {"ivo": ic.open_deg(si) % 720.0, "ivc": ic.close_deg(si) % 720.0,
                "evo": ec.open_deg(se) % 720.0, "evc": ec.close_deg(se) % 720.0}

    def blow_through_fraction(self, w, res) -> float:
        """Fresh mass out through the exhaust valve between IVO and EVC / fresh mass inducted."""
        ev = self.valve_events(w)
        if ev["ivo"] > ev["evc"]:
            return 0.0                       # negative overlap: nothing can short-circuit
        th = np.asarray(res.theta_deg, dtype=float) % 720.0
        inside = (th >= ev["ivo"]) & (th <= ev["evc"])
        if not inside.any() or len(th) < 2:
            return 0.0
        out = np.clip(-np.asarray(res.mdot_exh_kg_s, dtype=float), 0.0, None)
        fresh = out * np.clip(1.0 - np.asarray(res.burned_fraction, dtype=float), 0.0, 1.0)
        dth = np.gradient(np.asarray(res.theta_deg, dtype=float))
        dt = np.abs(dth) / (6.0 * w.rpm)
        m_fresh_out = float(np.sum((fresh * dt)[inside]))
        m_fresh_in = float(res.m_air_kg + res.m_fuel_kg) + m_fresh_out
        return m_fresh_out / m_fresh_in if m_fresh_in > 0 else 0.0

    def has_negative_overlap(self, w) -> bool:
        ev = self.valve_events(w)
        return ev["ivo"] > ev["evc"]

    def ivc_deg(self, w, model: dict[str, float]) -> float:
        """IVC in deg after firing TDC, in (-360, 0] (the compression stroke of the trace)."""
        ivc = self.valve_events(w)["ivc"]
        return ivc - 720.0 if ivc > 360.0 else ivc - 0.0

    # ---- simulation
    def inputs(self, w, model: dict[str, float], c: Controls, afr: float,
               burn: tuple[float, float], cr: float) -> SimInputs:
        """SimInputs for the window, the model assumptions and the estimator's controls."""
        base = self._base
        kw: dict[str, Any] = dict(
            rpm=w.rpm, p_int_pa=c.p_int_pa, t_int_k=w.t_int_k, p_exh_pa=c.p_exh_pa,
            intake_phase_deg=w.intake_phase_deg, exhaust_phase_deg=w.exhaust_phase_deg,
            afr=afr, egr_fraction=w.egr_fraction, ca50_deg=burn[0], burn_10_90_deg=burn[1],
            ht_mult_exh_pipe=c.ht_mult_exh_pipe, resid_mode=c.resid_mode,
            resid_source_kg=c.source_kg, backflow_area_scale_int=c.area_scale,
            backflow_area_scale_exh=c.area_scale,
        )
        kw["intake_cam"] = w.intake_cam or None
        kw["exhaust_cam"] = w.exhaust_cam or None
        m = model
        kw["ht_mult_cyl"] = base.ht_mult_cyl + m.get("ht_cyl", 0.0)
        kw["ht_mult_int_pipe"] = base.ht_mult_int_pipe + m.get("ht_int_port", 0.0)
        dtw = m.get("t_wall_cyl", 0.0)
        kw["t_wall_cyl_k"] = base.t_wall_cyl_k + dtw
        kw["t_wall_head_k"] = base.t_wall_head_k + dtw
        kw["t_wall_piston_k"] = base.t_wall_piston_k + dtw
        kw["t_wall_int_port_k"] = base.t_wall_int_port_k + m.get("t_int_port", 0.0)
        kw["t_wall_exh_port_k"] = base.t_wall_exh_port_k + m.get("t_exh_port", 0.0)
        # the engine file's nominal blowby (blowby.nominal_fraction) +/- the perturbation; a
        # perturbation larger than the nominal stops at none
        kw["blowby_fraction"] = max(0.0, base.blowby_fraction + m.get("blowby", 0.0))
        if base.wall_film_fraction is not None and m.get("wall_film_fraction", 0.0) != 0.0:
            # the engine file's port fuel wall-film fraction +/- the perturbation, kept in [0, 1]
            kw["wall_film_fraction"] = min(1.0, max(0.0, base.wall_film_fraction + m["wall_film_fraction"]))
        if m.get("valve_lash", 0.0) != 0.0:
            kw["valve_lash_m"] = self._int_cam(w).lash_m + m["valve_lash"]
        kw["cd_low_lift_scale_int"] = base.cd_low_lift_scale_int + m.get("cd_int_low", 0.0) / CD_LOW_LIFT_NOMINAL
        kw["cd_low_lift_scale_exh"] = base.cd_low_lift_scale_exh + m.get("cd_exh_low", 0.0) / CD_LOW_LIFT_NOMINAL
        if cr != self.compression_ratio:
            kw["compression_ratio"] = cr
        if c.port is not None:
            kw.update(c.port)
            kw["ht_mult_exh_pipe"] = base.ht_mult_exh_pipe + m.get("ht_exh_port", 0.0)
        return dataclasses.replace(base, **kw)

    def run(self, w, model: dict[str, float], c: Controls, afr: float,
            burn: tuple[float, float], cr: float, warm: Any, max_cycles: int | None = None) -> SimOutput:
        """One simulation to cyclic convergence (or ``max_cycles``), warm-started from ``warm``."""
        inp = self.inputs(w, model, c, afr, burn, cr)
        self.n_sims += 1
        # warm-started runs are near their cycle: cap their cost
        if max_cycles is None and warm is not None:
            max_cycles = self.warm_max_cycles
        res = self.sim.run(inp, warm=warm, max_cycles=max_cycles)
        self.n_cycles += int(res.cycles)
        th = _wrap180(res.theta_deg)
        order = np.argsort(th, kind="stable")
        m_egr = float(getattr(res, "m_egr_kg", 0.0))
        blow = self.blow_through_fraction(w, res)
        return SimOutput(
            theta_deg=th[order], p_pa=np.asarray(res.p_pa)[order], v_m3=np.asarray(res.v_m3)[order],
            airflow_kg_s=float(res.airflow_kg_s), t_exh_tc_k=float(res.t_exh_tc_k),
            # burned-stream definition (CO2 sampling, the test-cell truth): burned species at IVC
            # less the EGR share, over the trapped mass (incl. fuel injected after IVC)
            rgf=(float(res.m_burned_ivc_kg) - m_egr) / float(res.m_trap_kg),
            rgf_no_fuel=float(res.rgf_no_fuel),
            burned_gas_fraction=float(res.m_burned_ivc_kg) / float(res.m_trap_kg),
            m_air_kg=float(res.m_air_kg), m_fuel_kg=float(res.m_fuel_kg), m_resid_kg=float(res.m_resid_kg),
            m_egr_kg=m_egr, t_ivc_k=float(res.t_ivc_k),
            # a cycle residual within a few tolerances is converged for the estimator's purpose
            # (the core's adaptive sub-steps can keep it from settling exactly)
            cyclic_converged=bool(res.converged) or float(res.cyc_residual) <= 10.0 * float(res.tolerance),
            cyc_residual=float(res.cyc_residual), state=res.state,
            rgf_not_fresh=float(res.rgf), blow_through_fraction=blow,
        )
