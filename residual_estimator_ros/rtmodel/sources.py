"""Data sources for the mapping sweep: anything that turns a MapPoint into a true RGF.

A source is a picklable callable ``source(point) -> SourceResult`` with a
``name`` and a ``describe()`` dictionary (recorded as provenance). The sweep
never looks inside: the simulated multi-cylinder test cell, the single-
cylinder simulation and the synthetic analytic source are interchangeable.
Heavy objects (engine models) are built lazily, once per worker process.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .grid import MapPoint


@dataclass
class SourceResult:
    """Truth at one mapping point. Pressures are the *achieved* ones (Pa), which the fit uses."""

    rgf: float  # residual gas fraction M_resid / M_trap at IVC, fraction 0..1
    p_int_pa: float  # achieved intake pressure, Pa
    p_exh_pa: float  # achieved exhaust pressure, Pa
    ok: bool = True  # False: the source did not converge / result not usable
    meta: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class RgfSource(Protocol):
    """Protocol of a mapping data source."""

    name: str

    def __call__(self, point: MapPoint) -> SourceResult: ...

    def describe(self) -> dict[str, Any]: ...


# --------------------------------------------------------------------------- synthetic
@dataclass
class SyntheticSource:
    """Analytic RGF from the Fox-Cheng-Heywood 1993 correlation (development and unit tests only).

    x_r = 1.266 (OF/N) (p_i/p_e)^-0.87 sqrt(|p_e - p_i|) + 0.632 (phi/r_c) (p_i/p_e)^-0.74
    with pressures in kPa, N in rpm and an overlap factor OF (deg/m) that grows
    as overlap^1.5 with the valve overlap in crank degrees, overlap =
    base_overlap + intake advance + exhaust retard (floored at 0). The
    curvature in phase and the 1/N dependence make table interpolation
    inexact, so the source exercises the interpolation error too. Not an
    engine model: never ship a calibration from it.
    """

    base_overlap_deg: float = 10.0  # overlap at parked cams, crank deg
    of_at_40deg: float = 5.0  # overlap factor OF at 40 deg overlap, deg/m (Fox's units)
    phi: float = 1.0  # fuel/air equivalence ratio
    compression_ratio: float = 10.0
    noise_std: float = 0.0  # additive Gaussian noise on RGF, fraction
    seed: int = 0
    name: str = "synthetic_fox"

    def __call__(self, point: MapPoint) -> SourceResult:
        ov = max(0.0, self.base_overlap_deg + point.intake_phase_deg + point.exhaust_phase_deg)
        of = self.of_at_40deg * (ov / 40.0) ** 1.5
        pi_kpa, pe_kpa = point.p_int_pa / 1e3, point.p_exh_pa / 1e3
        pr = pi_kpa / pe_kpa
        xr = (1.266 * (of / point.rpm) * pr**-0.87 * math.sqrt(abs(pe_kpa - pi_kpa))
              + 0.632 * (self.phi / self.compression_ratio) * pr**-0.74)
        if self.noise_std > 0:
            import zlib

            import numpy as np

            # crc32, not hash(): str hashes change between processes (PYTHONHASHSEED)
            rng = np.random.default_rng((zlib.crc32(point.key().encode()), self.seed))
            xr += float(rng.normal(0.0, self.noise_std))
        xr = min(max(xr, 0.0), 0.95)
        return SourceResult(xr, point.p_int_pa, point.p_exh_pa, True, {"overlap_deg": ov})

    def describe(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["kind"] = "synthetic analytic (Fox 1993 correlation), not an engine simulation"
        return d


# --------------------------------------------------------------------------- single-cylinder sim
_SIM_CACHE: dict[tuple, Any] = {}


@dataclass
class SingleCylinderSource:
    """RGF from the physics core's single-cylinder simulation (constant boundary pressures).

    Inputs not given in ``inputs`` (SimInputs field -> value) are the
    simulation's defaults (SimInputs + the engine file's thermal and
    combustion defaults); describe() records the resolved values.
    """

    engine: str = "gm42_l6"
    step_deg: float = 0.5  # crank-angle step, deg
    inputs: dict[str, Any] = field(default_factory=dict)
    name: str = "single_cylinder"

    def _sim(self):
        key = ("sc", self.engine, self.step_deg)
        if key not in _SIM_CACHE:
            from residual_estimator_ros.physics.single_cylinder import SingleCylinderSim

            _SIM_CACHE[key] = SingleCylinderSim(self.engine, step_deg=self.step_deg)
        return _SIM_CACHE[key]

    def sim_inputs(self, point: MapPoint):
        """SimInputs for a mapping point."""
        from residual_estimator_ros.physics.single_cylinder import SimInputs

        names = {f.name for f in dataclasses.fields(SimInputs)}
        unknown = set(self.inputs) - names
        if unknown:
            raise ValueError(f"SingleCylinderSource: SimInputs has no fields {sorted(unknown)}")
        return self._sim().default_inputs(**{**self.inputs, "rpm": point.rpm, "p_int_pa": point.p_int_pa,
                                             "p_exh_pa": point.p_exh_pa,
                                             "intake_phase_deg": point.intake_phase_deg,
                                             "exhaust_phase_deg": point.exhaust_phase_deg})

    def __call__(self, point: MapPoint) -> SourceResult:
        t0 = time.perf_counter()
        res = self._sim().run(self.sim_inputs(point))
        rgf = float(res.rgf)
        ok = bool(res.converged) and math.isfinite(rgf) and 0.0 <= rgf < 1.0
        meta = {"converged": bool(res.converged), "cycles": int(res.cycles),
                "airflow_kg_s": float(res.airflow_kg_s), "t_exh_tc_k": float(res.t_exh_tc_k),
                "imep_net_pa": float(res.imep_net_pa), "volumetric_efficiency": float(res.volumetric_efficiency),
                "wall_s": time.perf_counter() - t0}
        if res.diagnostics:
            meta["diagnostics"] = list(res.diagnostics)
        return SourceResult(rgf, point.p_int_pa, point.p_exh_pa, ok, meta)

    def describe(self) -> dict[str, Any]:
        base = dataclasses.asdict(self._sim().default_inputs(**self.inputs))
        for k in ("rpm", "p_int_pa", "p_exh_pa", "intake_phase_deg", "exhaust_phase_deg"):
            base.pop(k, None)  # set per point
        # None = "engine file / model default": leaving those out keeps a sweep resumable when the
        # simulation gains optional inputs, while every value actually set is still compared.
        base = {k: v for k, v in base.items() if v is not None}
        return {"kind": "physics.single_cylinder.SingleCylinderSim (constant boundary pressures)",
                "engine": self.engine, "step_deg": self.step_deg, "inputs": dict(self.inputs),
                "resolved_inputs": base, "name": self.name}


# --------------------------------------------------------------------------- multi-cylinder test cell
def flow_event_shares(last: Any) -> dict[str, float]:
    """The gas-exchange flows of a test-cell cycle relative to the trapped mass (engine means):
    ``exh_backflow_rel`` exhaust -> cylinder (re-breathing), ``int_backflow_rel`` cylinder ->
    intake (push-back into the port), ``fresh_rel`` = 1 - RGF (fresh charge at IVC). Where the
    re-breathing reaches the trapped mass the fresh charge is a small difference of large flows
    and the truth's RGF moves by ~5 % per kPa of MAP or P_exh (docs/findings/testcell_corner.md);
    recorded per map point so that a study can see that, nothing reads it in the fit."""
    m_trap = float(np.sum(last.m_trap_kg))
    if not m_trap > 0.0:
        return {"exh_backflow_rel": math.nan, "int_backflow_rel": math.nan, "fresh_rel": math.nan}
    return {"exh_backflow_rel": float(np.sum(last.exh_backflow_kg)) / m_trap,
            "int_backflow_rel": float(np.sum(last.int_backflow_kg)) / m_trap,
            "fresh_rel": 1.0 - float(np.sum(last.m_resid_kg)) / m_trap}


@dataclass
class TestCellSource:
    """RGF from the simulated multi-cylinder test cell (1-D wave action) run to cyclic convergence.

    The operating point is a copy of the template case ``template_case`` (cams,
    AFR, burn) with speed, cam phases, MAP (= P_int) and exhaust pressure set
    and no NMEP target. The controllers reach MAP and P_exh within their
    tolerances; the achieved cycle-mean pressures are what the result reports
    and what the fit uses. ``overrides`` replaces further OperatingPoint fields.
    """

    __test__ = False  # not a pytest test class despite the name

    engine: str = "gm42_l6"
    template_case: str = "8"
    overrides: dict[str, Any] = field(default_factory=dict)
    name: str = "testcell"

    def _cell(self):
        key = ("tc", self.engine)
        if key not in _SIM_CACHE:
            from residual_estimator_ros.testcell.engine import MultiCylinderEngine

            _SIM_CACHE[key] = MultiCylinderEngine.from_config(self.engine)
        return _SIM_CACHE[key]

    def operating_point(self, point: MapPoint):
        """OperatingPoint for a mapping point: the template's cams, AFR and burn; MAP and P_exh controlled,
        fuel following the trapped air (no NMEP target), phasers set directly."""
        from residual_estimator_ros.testcell.cases import load_cases

        op = load_cases(self.engine)[self.template_case]
        kw: dict[str, Any] = {"name": f"map:{point.key()}", "rpm": point.rpm, "map_pa": point.p_int_pa,
                              "pexh_pa": point.p_exh_pa, "nmep_pa": None, "ivo_deg": None, "evc_deg": None,
                              "intake_phase_deg": point.intake_phase_deg,
                              "exhaust_phase_deg": point.exhaust_phase_deg}
        kw.update(self.overrides)
        return dataclasses.replace(op, **kw)

    def __call__(self, point: MapPoint) -> SourceResult:
        t0 = time.perf_counter()
        run = self._cell().run_to_convergence(self.operating_point(point))
        rgf = float(run.rgf_true)
        last = run.last
        ok = bool(run.converged) and math.isfinite(rgf) and 0.0 <= rgf < 1.0
        meta = {"converged": bool(run.converged), "cycles": int(run.cycles),
                "nmep_pa": float(last.nmep_pa.mean()), "airflow_kg_s": float(last.airflow_kg_s),
                "rgf_per_cyl": [float(v) for v in last.rgf], "message": run.message,
                **flow_event_shares(last), "wall_s": time.perf_counter() - t0}
        return SourceResult(rgf, float(last.map_pa), float(last.pexh_pa), ok, meta)

    def describe(self) -> dict[str, Any]:
        return {"kind": "testcell.engine.MultiCylinderEngine.run_to_convergence (1-D wave action)",
                "engine": self.engine, "template_case": self.template_case,
                "overrides": self.overrides, "name": self.name}


def make_source(kind: str, engine: str = "gm42_l6", **options: Any) -> RgfSource:
    """Source by name: ``testcell`` (default), ``single_cylinder`` or ``synthetic``."""
    if kind == "testcell":
        return TestCellSource(engine=engine, **options)
    if kind in ("single_cylinder", "sc"):
        return SingleCylinderSource(engine=engine, **options)
    if kind == "synthetic":
        return SyntheticSource(**options)
    raise ValueError(f"unknown data source {kind!r}; choose testcell, single_cylinder or synthetic")


def source_from_description(desc: dict[str, Any]) -> RgfSource:
    """Rebuild a source from its ``describe()`` dictionary (for held-out points in the report)."""
    kind = desc.get("kind", "")
    if kind.startswith("synthetic"):
        fields = {f.name for f in dataclasses.fields(SyntheticSource)}
        return SyntheticSource(**{k: v for k, v in desc.items() if k in fields})
    if kind.startswith("physics.single_cylinder"):
        return SingleCylinderSource(engine=desc["engine"], step_deg=desc["step_deg"],
                                    inputs=dict(desc.get("inputs", {})), name=desc.get("name", "single_cylinder"))
    if kind.startswith("testcell"):
        return TestCellSource(engine=desc["engine"], template_case=desc["template_case"],
                              overrides=desc.get("overrides", {}))
    raise ValueError(f"cannot rebuild a data source from {desc!r}")
