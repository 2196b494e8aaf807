"""Test helper: a test-cell record written as a combustion analyzer would, with asammdf directly.

Independent of the import code: the angle domain is one group on a crank-angle master
(MDF4 sync type angle, radians, cumulative), the cycle domain another on a cycle master,
in the units of such exports (bar, kPa, deg C, kg/h, %). The layout matches
config/exchange/kibox_like.yaml; the CSV writer matches config/exchange/csv_0_720.yaml.
"""

from __future__ import annotations

import csv
import zlib
from pathlib import Path

import numpy as np

from residual_estimator_ros.testcell.sensors import RECORD_ARRAYS, TestCellRecord

# record field -> (channel, unit, SI -> unit)
CYCLE_CHANNELS = {
    "rpm": ("CD/SPEED", "rpm", lambda v: v),
    "map_pa": ("CD/MAP", "kPa", lambda v: v / 1e3),
    "pexh_pa": ("CD/PEXH", "kPa", lambda v: v / 1e3),
    "t_int_k": ("CD/T_INT", "degC", lambda v: v - 273.15),
    "t_exh_tc_k": ("CD/T_EXH", "degC", lambda v: v - 273.15),
    "airflow_kg_s": ("CD/AIRFLOW", "kg/h", lambda v: v * 3600.0),
    "fuel_flow_kg_s": ("CD/FUELFLOW", "kg/h", lambda v: v * 3600.0),
    "egr_fraction": ("CD/EGR", "%", lambda v: v * 100.0),
    "intake_phase_deg": ("CD/CAM_INT", "deg", lambda v: v),
    "exhaust_phase_deg": ("CD/CAM_EXH", "deg", lambda v: v),
    "nmep_pa": ("CD/NMEP", "bar", lambda v: v / 1e5),
}


def _record(trace: np.ndarray, av: dict[str, float], n_cycles: int, ncyl: int, first_cycle: int, seed: int,
            truth: float = float("nan")) -> TestCellRecord:
    rng = np.random.default_rng(seed)
    ns = trace.size
    dims = {"c": n_cycles, "n": ncyl, "s": ns}
    arrays = {k: np.zeros([dims[d] for d in v]) for k, v in RECORD_ARRAYS.items()}
    arrays["cycle"] = np.arange(first_cycle, first_cycle + n_cycles, dtype=np.int64)
    arrays["pressure_pa"] = trace[None, None, :] + rng.normal(0.0, 200.0, (n_cycles, ncyl, ns))
    for k, v in av.items():
        arrays[k] = np.full(n_cycles, float(v))
    arrays["map_pa"] = arrays["map_pa"] + rng.normal(0.0, 50.0, n_cycles)
    arrays["rgf_true"][:] = truth
    return TestCellRecord(engine="gm42_l6", case="synthetic", n_cylinders=ncyl, theta_start_deg=-360.0,
                          theta_step_deg=0.5, fuel="gasoline", afr=14.6, arrays=arrays)


def synthetic_record(n_cycles: int = 4, ncyl: int = 2, first_cycle: int = 1, seed: int = 3) -> TestCellRecord:
    """A quick record of test/nodes/synth.py traces (import tests, which never judge physics)."""
    from helpers.synth import trace

    av = {"rpm": 1400.0, "map_pa": 0.9e5, "pexh_pa": 1.02e5, "t_int_k": 298.0, "t_exh_tc_k": 880.0,
          "airflow_kg_s": 0.03, "fuel_flow_kg_s": 0.002, "egr_fraction": 0.05, "intake_phase_deg": 20.0,
          "exhaust_phase_deg": 10.0, "nmep_pa": 3.5e5}
    return _record(trace(), av, n_cycles, ncyl, first_cycle, seed)


def physics_record(n_cycles: int = 20, ncyl: int = 2, first_cycle: int = 1, seed: int = 7) -> TestCellRecord:
    """A record of the core simulation at case 6 (test/helpers/physwin.py), every cylinder alike,
    with seeded cycle-to-cycle noise on the trace (0.2 kPa) and on MAP (50 Pa), so cycles differ."""
    from helpers.physwin import case6_window

    w, truth = case6_window(first_cycle, n_cycles)
    a = w.averages
    av = {"rpm": a.engine_speed_rpm, "map_pa": a.intake_manifold_pressure_pa,
          "pexh_pa": a.exhaust_manifold_pressure_pa, "t_int_k": a.intake_air_temperature_k,
          "t_exh_tc_k": a.exhaust_temperature_k, "airflow_kg_s": a.air_mass_flow_kg_s * ncyl,
          "fuel_flow_kg_s": a.fuel_mass_flow_kg_s * ncyl, "intake_phase_deg": a.intake_cam_phase_deg,
          "exhaust_phase_deg": a.exhaust_cam_phase_deg, "nmep_pa": 3.5e5}
    return _record(w.pressure_pa[1], av, n_cycles, ncyl, first_cycle, seed, truth)


def write_kibox_mdf4(rec: TestCellRecord, path: Path, *, pressure_unit: str = "bar",
                     angle_shift_deg: float = 0.0, drop: tuple[str, ...] = (), time_master: bool = False) -> Path:
    """The record as an MDF4 file (see module docstring). Knobs make the bad-input variants:
    another stated pressure unit (values still in bar), a shifted crank angle, dropped channels,
    a time master instead of the angle master."""
    from asammdf import MDF, Signal

    nc, ncyl, ns = rec.pressure_pa.shape
    step = rec.theta_step_deg
    theta = (rec.theta_start_deg + step * np.arange(nc * ns) + angle_shift_deg)   # cumulative, deg
    master = np.deg2rad(theta)
    mdf = MDF(version="4.10")
    sigs = []
    for k in range(ncyl):
        name = f"AD/PCYL_{k + 1}"
        if name in drop:
            continue
        sigs.append(Signal(rec.pressure_pa[:, k, :].reshape(-1) / 1e5, master, name=name, unit=pressure_unit,
                           comment=f"cylinder {k + 1} pressure, piezo"))
    mdf.append(sigs, comment="angle domain")
    cyc = rec.cycle.astype(np.float64)
    csig = [Signal(fn(rec.arrays[f]), cyc, name=ch, unit=u) for f, (ch, u, fn) in CYCLE_CHANNELS.items()
            if ch not in drop]
    mdf.append(csig, comment="cycle domain")
    a = mdf.groups[0].channels[mdf.masters_db[0]]
    a.name, a.unit, a.sync_type = "crank_angle", "rad", (1 if time_master else 2)
    if time_master:
        a.name, a.unit = "time", "s"
    c = mdf.groups[1].channels[mdf.masters_db[1]]
    c.name, c.unit, c.sync_type = "cycle", "", 4
    out = mdf.save(path, overwrite=True)
    mdf.close()
    return Path(out)


def write_csv_pair(rec: TestCellRecord, angle_csv: Path, cycle_csv: Path) -> None:
    """The record as two CSV files in the csv_0_720 layout (0 = gas-exchange TDC, cycles 0..720)."""
    nc, ncyl, ns = rec.pressure_pa.shape
    step = rec.theta_step_deg
    # project angle -360..360 after firing TDC = file angle 0..720 after gas-exchange TDC
    ca = step * np.arange(nc * ns)
    with open(angle_csv, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["CA [deg]"] + [f"PCYL{k + 1} [bar]" for k in range(ncyl)])
        flat = rec.pressure_pa.transpose(0, 2, 1).reshape(nc * ns, ncyl) / 1e5
        for i in range(nc * ns):
            w.writerow([repr(float(ca[i]))] + [repr(float(x)) for x in flat[i]])
    cols = [("CYCLE", "", rec.cycle), ("N", "1/min", rec.rpm), ("P_INT", "mbar", rec.map_pa / 100.0),
            ("P_EXH", "mbar", rec.pexh_pa / 100.0), ("T_INT", "degC", rec.t_int_k - 273.15),
            ("T_EXH", "degC", rec.t_exh_tc_k - 273.15), ("MAF", "kg/h", rec.airflow_kg_s * 3600.0),
            ("FUEL", "kg/h", rec.fuel_flow_kg_s * 3600.0), ("VCT_IN", "deg", rec.intake_phase_deg),
            ("VCT_EX", "deg", rec.exhaust_phase_deg)]
    with open(cycle_csv, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([f"{n} [{u}]" if u else n for n, u, _ in cols])
        for i in range(nc):
            w.writerow([repr(float(v[i])) if n != "CYCLE" else str(int(v[i])) for n, _, v in cols])


def map_for(name: str, ncyl: int, tmp: Path, **changes) -> Path:
    """A copy of a shipped channel map with only ncyl cylinders (and optional top-level edits)."""
    import yaml

    from residual_estimator_ros.paths import config_dir

    d = yaml.safe_load((config_dir() / "exchange" / f"{name}.yaml").read_text())
    cyl = d["angle_domain"]["pressure"]["cylinders"]
    d["angle_domain"]["pressure"]["cylinders"] = {k: v for k, v in cyl.items() if int(k) <= ncyl}
    for dotted, v in changes.items():
        node = d
        keys = dotted.split(".")
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = v
    tag = zlib.crc32(repr(sorted(changes.items())).encode())
    p = tmp / f"{name}_{ncyl}cyl_{tag}.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


