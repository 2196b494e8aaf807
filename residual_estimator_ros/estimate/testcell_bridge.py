"""Build estimator windows from simulated test-cell records (and their truth).

The test cell (residual_estimator_ros/testcell) records, per cycle and
cylinder, the relative cylinder-pressure trace in that cylinder's own crank
frame plus cycle averages of the engine. A window here is N consecutive
cycles of one cylinder (ensemble-averaged), or of all cylinders ("engine
mean", cylinder 0: all traces averaged, airflow divided by the number of
cylinders).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from residual_estimator_ros.estimate.window import Window


@dataclass
class Truth:
    """What the test cell knows and the estimator does not (fractions 0..1)."""

    rgf: float
    rgf_per_cyl: list[float]
    pegging_offset_pa: float = float("nan")   # true offset of the relative trace, if known
    extra: dict | None = None


def _get(rec: Any, name: str, default: Any = None) -> Any:
    if isinstance(rec, dict):
        return rec.get(name, default)
    return getattr(rec, name, default)


def record_op(rec: Any) -> dict:
    """The operating point stored in a record's metadata ({} if none)."""
    meta = _get(rec, "meta", None) or {}
    return dict(meta.get("op", {})) if isinstance(meta, dict) else {}


def _cycle_avg(rec: Any, name: str, idx: np.ndarray, default: float | None = None) -> float:
    v = _get(rec, name, None)
    if v is None:
        if default is None:
            raise ValueError(f"test-cell record has no {name!r}")
        return default
    a = np.asarray(v, dtype=float)
    return float(a[idx].mean()) if a.ndim >= 1 and a.size > 1 else float(a.reshape(-1)[0])


def window_from_record(rec: Any, cylinder: int = 0, first: int | None = None, last: int | None = None,
                       n_cylinders: int | None = None) -> tuple[Window, Truth]:
    """Window of cycles [first, last] (indices into the record, inclusive) of one cylinder (0 = mean)."""
    p = np.asarray(_get(rec, "pressure_pa"), dtype=float)    # (cycles, cylinders, samples)
    if p.ndim != 3:
        raise ValueError(f"record pressure_pa must be (cycles, cylinders, samples), got {p.shape}")
    n_cyc, n_cyl, _ = p.shape
    n_cylinders = n_cylinders or n_cyl
    first = 0 if first is None else first
    last = n_cyc - 1 if last is None else last
    if not (0 <= first <= last < n_cyc):
        raise ValueError(f"cycle range {first}..{last} outside the record's 0..{n_cyc - 1}")
    idx = np.arange(first, last + 1)
    if cylinder == 0:
        trace = p[idx].reshape(-1, p.shape[2])
    elif 1 <= cylinder <= n_cyl:
        trace = p[idx, cylinder - 1, :]
    else:
        raise ValueError(f"cylinder {cylinder} not in 0..{n_cyl}")
    airflow = _cycle_avg(rec, "airflow_kg_s", idx) / n_cylinders
    fuel = _get(rec, "fuel_flow_kg_s", None)
    # AFR as a cell knows it: metered air over metered fuel (the window's afr_value()); the
    # record's set-point AFR only when the record has no fuel meter
    afr = None
    fuel_cyl = _cycle_avg(rec, "fuel_flow_kg_s", idx) / n_cylinders if fuel is not None else None
    if (fuel_cyl is None or not fuel_cyl > 0) and _get(rec, "afr", None) is not None:
        afr = _cycle_avg(rec, "afr", idx)
        fuel_cyl = None
    cycles = _get(rec, "cycle", None)
    c0 = int(np.asarray(cycles).reshape(-1)[first]) if cycles is not None else first
    c1 = int(np.asarray(cycles).reshape(-1)[last]) if cycles is not None else last
    w = Window(
        theta_start_deg=float(_get(rec, "theta_start_deg")), theta_step_deg=float(_get(rec, "theta_step_deg")),
        pressure_pa=trace.mean(axis=0), map_pa=_cycle_avg(rec, "map_pa", idx),
        pexh_pa=_cycle_avg(rec, "pexh_pa", idx), t_int_k=_cycle_avg(rec, "t_int_k", idx),
        t_exh_tc_k=_cycle_avg(rec, "t_exh_tc_k", idx), airflow_cyl_kg_s=airflow,
        rpm=_cycle_avg(rec, "rpm", idx), intake_phase_deg=_cycle_avg(rec, "intake_phase_deg", idx, 0.0),
        exhaust_phase_deg=_cycle_avg(rec, "exhaust_phase_deg", idx, 0.0), afr=afr, fuel_flow_cyl_kg_s=fuel_cyl,
        egr_fraction=_cycle_avg(rec, "egr_fraction", idx, 0.0),
        intake_cam=str(record_op(rec).get("intake_cam") or _get(rec, "intake_cam", "") or ""),
        exhaust_cam=str(record_op(rec).get("exhaust_cam") or _get(rec, "exhaust_cam", "") or ""),
        first_cycle=c0, last_cycle=c1, cylinder=cylinder,
    )
    for port in ("p_int_port_pa", "p_exh_port_pa"):
        v = _get(rec, port, None)
        if v is not None:
            a = np.asarray(v, dtype=float)
            if a.ndim == 3:
                a = a[idx].reshape(-1, a.shape[2]).mean(axis=0) if cylinder == 0 else a[idx, cylinder - 1].mean(axis=0)
                object.__setattr__(w, port, a)
    per = _get(rec, "rgf_true_per_cyl", None)
    per_l: list[float] = []
    if per is not None:
        pa = np.asarray(per, dtype=float)
        per_l = [float(x) for x in (pa[idx].mean(axis=0) if pa.ndim == 2 else pa.reshape(-1))]
    rgf_t = _get(rec, "rgf_true", None)
    if rgf_t is not None:
        ra = np.asarray(rgf_t, dtype=float)
        rgf_t = float(ra[idx].mean()) if ra.ndim == 1 and ra.shape[0] == n_cyc else float(ra.mean())
    else:
        rgf_t = float("nan")
    truth_rgf = rgf_t if cylinder == 0 else (per_l[cylinder - 1] if per_l else float("nan"))
    # the record's piezo trace is gain * p_true - offset: the pegging offset to add is +offset
    off = _get(rec, "pressure_offset_pa", None)
    off_v = float("nan")
    if off is not None:
        o = np.asarray(off, dtype=float)
        o = o[idx] if o.ndim >= 1 and o.shape[0] == n_cyc else o
        off_v = float(o.mean()) if cylinder == 0 or o.ndim < 2 else float(o[:, cylinder - 1].mean())
    truth = Truth(truth_rgf, per_l, off_v, {"mode": record_op(rec).get("mode", "")})
    return w, truth


def record_case(engine_name: str, case: str, n_cycles: int = 3, perfect: bool = True,
                truth: str | None = None, cases_file: str | None = None,
                shared_sub_models: tuple[str, ...] | None = None) -> Any:
    """Run the simulated test cell to convergence at a case and record n_cycles.

    truth: "independent" (the test cell's own cylinder sub-models) or "shared" (the
    estimator's); None = the test-cell file's ``truth``. shared_sub_models: the independent
    truth's sub-models that run the shared version (testcell.config.TruthSubModel values)."""
    from residual_estimator_ros.testcell.cases import load_cases
    from residual_estimator_ros.testcell.engine import MultiCylinderEngine
    from residual_estimator_ros.testcell.sensors import SensorConfig

    cell = MultiCylinderEngine.from_config(engine_name, truth=truth, shared_sub_models=shared_sub_models)
    op = load_cases(engine_name, cases_file)[str(case)]
    sensors = SensorConfig.perfect() if perfect else SensorConfig()
    return cell.record(op, n_cycles=n_cycles, sensors=sensors)


def load_record(path: str) -> Any:
    """A test-cell record from .npz (TestCellRecord.load if available, else the raw arrays)."""
    try:
        from residual_estimator_ros.testcell.sensors import TestCellRecord
        if hasattr(TestCellRecord, "load"):
            return TestCellRecord.load(path)
    except ImportError:
        pass
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
