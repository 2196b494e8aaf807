"""The test-cell node's worker: simulates operating points (slow) and caches the records.

Runs in a worker process so the node keeps publishing while the next point of
a schedule converges. No rclpy here. This module is the one place that adapts
``testcell/`` (MultiCylinderEngine, load_cases, SensorConfig, TestCellRecord)
to the node: ``build_point``, ``simulate_point`` and ``StreamPoint.from_record``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..testcell.fingerprint import model_fingerprint

CACHE_VERSION = 1


@dataclass
class StepSpec:
    """One step of a schedule: a case, optional overrides, how long to hold it."""

    case: str
    intake_phase_deg: float | None = None     # None/NaN = the case's own
    exhaust_phase_deg: float | None = None
    map_pa: float | None = None
    duration_s: float = 10.0                  # s of engine time (cycles = duration * rpm / 120)
    rpm: float | None = None                  # DOE step: speed, rev/min (with p_exh_pa)
    p_exh_pa: float | None = None             # DOE step: exhaust pressure target, Pa (with rpm)

    def key(self) -> dict[str, Any]:
        k = {"case": self.case, "ip": self.intake_phase_deg, "ep": self.exhaust_phase_deg, "map": self.map_pa}
        if self.is_doe:  # only then: the cache keys of ordinary steps stay what they were
            k.update(rpm=self.rpm, pexh=self.p_exh_pa)
        return k

    @property
    def is_doe(self) -> bool:
        return self.rpm is not None or self.p_exh_pa is not None


def _opt(v: Any) -> float | None:
    if v is None:
        return None
    v = float(v)
    return None if math.isnan(v) else v


def schedule_from_params(p: dict[str, Any]) -> list[StepSpec]:
    """Parallel arrays schedule.case / .intake_phase_deg / .exhaust_phase_deg / .map_pa / .duration_s."""
    cases = [str(c) for c in p["schedule.case"]]
    n = len(cases)
    if n == 0:
        raise ValueError("schedule.case is empty")

    def arr(name: str, default: float) -> list[float]:
        v = list(p.get(name, []) or [])
        if len(v) == 0:
            return [default] * n
        if len(v) == 1:
            return [float(v[0])] * n
        if len(v) != n:
            raise ValueError(f"{name} has {len(v)} entries, schedule.case has {n}")
        return [float(x) for x in v]

    ip, ep = arr("schedule.intake_phase_deg", math.nan), arr("schedule.exhaust_phase_deg", math.nan)
    mp, du = arr("schedule.map_pa", math.nan), arr("schedule.duration_s", 10.0)
    rpm, pe = arr("schedule.rpm", math.nan), arr("schedule.p_exh_pa", math.nan)
    steps = [StepSpec(c, _opt(a), _opt(b), _opt(m), float(d), _opt(r), _opt(x))
             for c, a, b, m, d, r, x in zip(cases, ip, ep, mp, du, rpm, pe)]
    for n, s in enumerate(steps):
        if s.is_doe and None in (s.rpm, s.p_exh_pa, s.intake_phase_deg, s.exhaust_phase_deg, s.map_pa):
            raise ValueError(f"step {n}: a DOE step (schedule.rpm / schedule.p_exh_pa set) needs speed, both "
                             "phases, MAP and P_exh")
    return steps


def build_point(engine: str, step: StepSpec):
    """Adapter: the testcell OperatingPoint for a schedule step."""
    from ..physics.engine_config import load_engine
    from ..testcell.cases import load_cases

    cases = load_cases(engine)
    if step.is_doe:
        # a DOE step is a mapping point: built exactly as the mapping sweep's test-cell source
        # builds it (template case's cams, AFR, burn; MAP and P_exh controlled, fuel follows air)
        from ..rtmodel.grid import MapPoint
        from ..rtmodel.sources import TestCellSource

        return TestCellSource(engine=engine, template_case=step.case).operating_point(
            MapPoint(step.rpm, step.intake_phase_deg, step.exhaust_phase_deg, step.map_pa, step.p_exh_pa))
    if step.case not in cases:
        raise ValueError(f"case {step.case!r} not in config/cases/{engine}.yaml (have {sorted(cases)[:10]}...)")
    op = cases[step.case]
    if step.intake_phase_deg is not None or step.exhaust_phase_deg is not None:
        ip0, ep0 = op.phases(load_engine(engine))
        op = op.with_(ivo_deg=None, evc_deg=None,
                      intake_phase_deg=ip0 if step.intake_phase_deg is None else step.intake_phase_deg,
                      exhaust_phase_deg=ep0 if step.exhaust_phase_deg is None else step.exhaust_phase_deg)
    if step.map_pa is not None:
        op = op.with_(map_pa=step.map_pa)
    return op


def code_fingerprint() -> str:
    """Hash of the test-cell and physics sources and of the engine/test-cell/case files: a
    cached point is reused only if it was simulated by exactly this model."""
    return model_fingerprint()


def cache_path(cache_dir: Path, engine: str, step: StepSpec, n_cycles: int, step_deg: float,
               sensors: dict[str, Any]) -> Path:
    key = json.dumps({"v": CACHE_VERSION, "engine": engine, "step": step.key(), "n": n_cycles,
                      "deg": step_deg, "sensors": sensors, "code": code_fingerprint()}, sort_keys=True)
    return cache_dir / f"{engine}_{step.case}_{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"


def simulate_point(engine: str, step: StepSpec, n_cycles: int, step_deg: float, sensors: dict[str, Any],
                   cache_dir: str) -> tuple[str, float, bool]:
    """Simulate (or take from the cache) one point; returns (npz path, wall s, from_cache)."""
    from ..testcell.engine import MultiCylinderEngine
    from ..testcell.sensors import SensorConfig

    path = cache_path(Path(cache_dir), engine, step, n_cycles, step_deg, sensors)
    if path.is_file():
        return str(path), 0.0, True
    t0 = time.perf_counter()
    print(f"rgf_testcell: simulating {engine} case {step.case} {step.key()} ({n_cycles} cycles at "
          f"{step_deg} deg) ...", file=sys.stderr, flush=True)
    cell = MultiCylinderEngine.from_config(engine, rec_step_deg=step_deg)
    op = build_point(engine, step)
    # the piezo resolution is the published crank step unless the sensors say otherwise
    sc = SensorConfig(**{"resolution_deg": step_deg, **(sensors or {})})
    # progress lines (one per engine cycle): a first run simulates for minutes before anything streams
    rec = cell.record(op, n_cycles=n_cycles, sensors=sc, progress=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")   # per process: two runs may fill the same cache entry
    rec.save(tmp)
    tmp.replace(path)
    wall = time.perf_counter() - t0
    print(f"rgf_testcell: case {step.case} ready in {wall:.1f} s", file=sys.stderr, flush=True)
    return str(path), wall, False


def _get(rec: Any, name: str, default: Any = None) -> Any:
    if isinstance(rec, dict):
        return rec.get(name, default)
    return getattr(rec, name, default)


@dataclass
class StreamPoint:
    """A recorded point, in the shape the node streams: per cycle, per cylinder."""

    pressure_pa: np.ndarray          # (cycles, cylinders, samples), Pa (relative piezo)
    theta_start_deg: float
    theta_step_deg: float
    averages: dict[str, np.ndarray]  # CycleAverages field -> (cycles,) array
    rgf_true: float                  # engine-mean truth, fraction
    rgf_true_per_cyl: np.ndarray

    @property
    def n_cycles(self) -> int:
        return int(self.pressure_pa.shape[0])

    @staticmethod
    def from_record(rec: Any) -> "StreamPoint":
        """Adapter: a testcell TestCellRecord (or its npz dict) -> StreamPoint."""
        p = np.asarray(_get(rec, "pressure_pa"), dtype=np.float64)
        if p.ndim != 3:
            raise ValueError(f"record pressure_pa must be (cycles, cylinders, samples), got {p.shape}")
        n = p.shape[0]

        def col(name: str, default: float = math.nan) -> np.ndarray:
            v = _get(rec, name, None)
            if v is None:
                return np.full(n, default)
            a = np.asarray(v, dtype=np.float64).reshape(-1)
            return np.full(n, float(a[0])) if a.size == 1 else a[:n]

        av = {
            "engine_speed_rpm": col("rpm"),
            "intake_manifold_pressure_pa": col("map_pa"),
            "exhaust_manifold_pressure_pa": col("pexh_pa"),
            "intake_air_temperature_k": col("t_int_k"),
            "exhaust_temperature_k": col("t_exh_tc_k"),
            "air_mass_flow_kg_s": col("airflow_kg_s"),
            "fuel_mass_flow_kg_s": col("fuel_flow_kg_s"),
            "egr_fraction": col("egr_fraction", 0.0),
            "intake_cam_phase_deg": col("intake_phase_deg", 0.0),
            "exhaust_cam_phase_deg": col("exhaust_phase_deg", 0.0),
            "nmep_pa": col("nmep_pa"),
        }
        truth = _get(rec, "rgf_true", math.nan)
        per = _get(rec, "rgf_true_per_cyl", None)
        return StreamPoint(pressure_pa=p, theta_start_deg=float(_get(rec, "theta_start_deg")),
                           theta_step_deg=float(_get(rec, "theta_step_deg")), averages=av,
                           rgf_true=float(np.mean(truth)),
                           rgf_true_per_cyl=np.asarray(per if per is not None else [], dtype=np.float64))


def load_point(path: str) -> StreamPoint:
    """Adapter: load a saved TestCellRecord (.npz) as a StreamPoint."""
    from ..testcell.sensors import TestCellRecord

    return StreamPoint.from_record(TestCellRecord.load(path))
