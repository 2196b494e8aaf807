"""What a test cell records: sensor models on the simulated engine, and the record itself.

Every error source of :class:`SensorConfig` can be switched off
(:meth:`SensorConfig.perfect`), giving perfect inputs for the intrinsic-error
study. :class:`TestCellRecord` holds N cycles (per cycle and cylinder) and
round-trips through a plain numpy ``.npz`` file for replay by the node suite.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..physics.thermocouple import thermocouple_reading

R_UNIVERSAL = 8314.462618


@dataclass
class SensorConfig:
    """Sensor error model (SI; angles deg). Zero switches a source off.

    Cylinder pressure (piezo + charge amplifier), per cylinder:
      piezo_offset_sigma_pa: the unknown offset (relative transducer), drawn once per record;
      piezo_gain_sigma: relative gain error (1 sigma), drawn once per cylinder;
      piezo_drift_pa_per_s: offset drift rate (random sign per cylinder);
      piezo_noise_pa: white noise per sample;
      encoder_phase_deg: crank-encoder phase error (samples taken at theta + this), all cylinders;
      resolution_deg: sample spacing of the recorded traces (0.1 .. 1, divides 720).
    Cycle averages: *_noise are per-cycle white noise (1 sigma), *_bias fixed offsets.
    """

    piezo_offset_sigma_pa: float = 20e3
    piezo_gain_sigma: float = 0.005
    piezo_drift_pa_per_s: float = 50.0
    piezo_noise_pa: float = 300.0
    encoder_phase_deg: float = 0.1
    resolution_deg: float = 0.5
    map_noise_pa: float = 100.0
    map_bias_pa: float = 0.0
    pexh_noise_pa: float = 150.0
    pexh_bias_pa: float = 0.0
    t_int_bias_k: float = 0.5
    t_int_noise_k: float = 0.1
    t_exh_tc_bias_k: float = 0.0
    t_exh_tc_noise_k: float = 1.0
    airflow_bias_rel: float = 0.005
    airflow_noise_rel: float = 0.002
    fuel_flow_bias_rel: float = 0.003
    fuel_flow_noise_rel: float = 0.002
    rpm_noise: float = 1.0
    cam_phase_bias_deg: float = 0.2
    port_pressure_gain_sigma: float = 0.005
    port_pressure_noise_pa: float = 200.0
    co2_bias_rel: float = 0.0
    seed: int = 1

    def __post_init__(self) -> None:
        r = self.resolution_deg
        if not 0.1 - 1e-12 <= r <= 1.0 + 1e-12 or abs(720.0 / r - round(720.0 / r)) > 1e-6:
            raise ValueError(f"resolution_deg must lie in [0.1, 1] and divide 720, got {r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name not in ("seed", "encoder_phase_deg", "map_bias_pa", "pexh_bias_pa", "t_int_bias_k",
                              "t_exh_tc_bias_k", "airflow_bias_rel", "fuel_flow_bias_rel",
                              "cam_phase_bias_deg", "co2_bias_rel") and v < 0:
                raise ValueError(f"{f.name} must be >= 0, got {v}")

    @classmethod
    def perfect(cls, resolution_deg: float = 0.5) -> "SensorConfig":
        """All error sources off (absolute, exact pressure traces)."""
        kw = {f.name: 0.0 for f in fields(cls) if f.name not in ("resolution_deg", "seed")}
        return cls(resolution_deg=resolution_deg, seed=0, **kw)


# field name -> (dimension description) ; 'c' cycles, 'n' cylinders, 's' samples
RECORD_ARRAYS: dict[str, str] = {
    "cycle": "c", "pressure_pa": "cns", "p_int_port_pa": "cns", "p_exh_port_pa": "cns",
    "map_pa": "c", "pexh_pa": "c", "t_int_k": "c", "t_exh_tc_k": "c", "t_exh_tc_k_per_cyl": "cn",
    "airflow_kg_s": "c", "fuel_flow_kg_s": "c", "rpm": "c", "intake_phase_deg": "c",
    "exhaust_phase_deg": "c", "egr_fraction": "c", "nmep_pa": "c", "nmep_pa_per_cyl": "cn",
    "co2_cyl": "cn", "co2_exh": "c",
    "rgf_true": "c", "rgf_true_per_cyl": "cn", "rgf_no_fuel_true_per_cyl": "cn",
    "m_air_kg": "cn", "m_fuel_kg": "cn", "m_resid_kg": "cn", "m_trap_kg": "cn",
    "t_ivc_k": "cn", "p_ivc_pa": "cn", "airflow_true_kg_s": "c", "map_true_pa": "c", "pexh_true_pa": "c",
    "t_exh_tc_true_k": "c", "pressure_offset_pa": "cn", "pressure_gain": "n",
}


@dataclass
class TestCellRecord:
    """N cycles of test-cell data (see RECORD_ARRAYS for shapes; SI units, angles deg).

    pressure_pa[i, k, j] is cylinder k+1's (relative) piezo trace of cycle cycle[i] at
    theta = theta_start_deg + j * theta_step_deg (deg after firing TDC of that cylinder).
    Truth fields end in _true / are the trapped masses; sensor readings are the rest.
    """

    engine: str
    case: str
    n_cylinders: int
    theta_start_deg: float
    theta_step_deg: float
    fuel: str
    afr: float
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    __test__ = False  # not a pytest class

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def n_cycles(self) -> int:
        return int(self.arrays["cycle"].shape[0])

    def theta_deg(self) -> np.ndarray:
        n = self.arrays["pressure_pa"].shape[2]
        return self.theta_start_deg + self.theta_step_deg * np.arange(n)

    def save(self, path: str | Path) -> Path:
        """Write to a .npz (plain arrays; metadata as a JSON string)."""
        p = Path(path)
        head = {"engine": self.engine, "case": self.case, "n_cylinders": self.n_cylinders,
                "theta_start_deg": self.theta_start_deg, "theta_step_deg": self.theta_step_deg,
                "fuel": self.fuel, "afr": self.afr, "meta": self.meta, "format": "testcell-record-1"}
        np.savez_compressed(p, header=np.array(json.dumps(head)), **self.arrays)
        return p if p.suffix == ".npz" else p.with_suffix(p.suffix + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> "TestCellRecord":
        """Read a record written by :meth:`save`."""
        with np.load(Path(path), allow_pickle=False) as z:
            if "header" not in z:
                raise ValueError(f"{path}: not a test-cell record (no header)")
            head = json.loads(str(z["header"]))
            if head.get("format") != "testcell-record-1":
                raise ValueError(f"{path}: unknown record format {head.get('format')!r}")
            arrays = {k: z[k] for k in z.files if k != "header"}
        missing = set(RECORD_ARRAYS) - set(arrays)
        if missing:
            raise ValueError(f"{path}: record lacks {sorted(missing)}")
        return cls(engine=head["engine"], case=head["case"], n_cylinders=int(head["n_cylinders"]),
                   theta_start_deg=float(head["theta_start_deg"]), theta_step_deg=float(head["theta_step_deg"]),
                   fuel=head["fuel"], afr=float(head["afr"]), arrays=arrays, meta=head.get("meta", {}))


def co2_fractions(m_air: np.ndarray, m_fuel: np.ndarray, m_burned: np.ndarray, r_streams: np.ndarray,
                  x_co2_burned: float) -> np.ndarray:
    """Wet CO2 mole fraction of a mixture of the three streams (masses kg, stream R J/kg/K)."""
    w = R_UNIVERSAL / np.asarray(r_streams)
    n_a, n_f, n_b = m_air / w[0], m_fuel / w[1], m_burned / w[2]
    return x_co2_burned * n_b / (n_a + n_f + n_b)


def _resample(trace: np.ndarray, theta_src: np.ndarray, theta_dst: np.ndarray) -> np.ndarray:
    """Periodic linear interpolation of (..., n) traces onto theta_dst (deg)."""
    per = 720.0
    x = np.concatenate([theta_src, theta_src[:1] + per])
    out = np.empty(trace.shape[:-1] + theta_dst.shape)
    td = (theta_dst - theta_src[0]) % per + theta_src[0]
    for idx in np.ndindex(trace.shape[:-1]):
        y = np.concatenate([trace[idx], trace[idx][:1]])
        out[idx] = np.interp(td, x, y)
    return out


def build_record(cell, op, cycles: list, sensors: SensorConfig, run=None) -> TestCellRecord:
    """Apply the sensor models to simulated cycles (list of (CycleResult, traces) pairs)."""
    from ..physics.gas import GasModel

    rng = np.random.default_rng(sensors.seed)
    ncyl = cell.ncyl
    theta_src = np.arange(cell.nrec) * cell.rec_step - 360.0
    res = sensors.resolution_deg
    if res < cell.rec_step - 1e-12:
        raise ValueError(f"sensor resolution {res} deg finer than the simulation record step {cell.rec_step}")
    theta_dst = -360.0 + res * np.arange(int(round(720.0 / res)))
    t_cycle = 120.0 / op.rpm
    gm = GasModel.build(cell.eng.fuel, cell.afr_tables)
    x_co2 = gm.burned_x.get("CO2", 0.0)
    r_streams = cell.gpack[1]
    offset0 = (rng.normal(0.0, sensors.piezo_offset_sigma_pa, ncyl) if sensors.piezo_offset_sigma_pa > 0
               else np.zeros(ncyl))
    gain = 1.0 + (rng.normal(0.0, sensors.piezo_gain_sigma, ncyl) if sensors.piezo_gain_sigma > 0 else 0.0)
    gain = np.broadcast_to(gain, (ncyl,)).astype(float)
    drift = sensors.piezo_drift_pa_per_s * rng.choice([-1.0, 1.0], ncyl)
    port_gain = 1.0 + (rng.normal(0.0, sensors.port_pressure_gain_sigma, (2, ncyl))
                       if sensors.port_pressure_gain_sigma > 0 else np.zeros((2, ncyl)))
    A: dict[str, list] = {k: [] for k in RECORD_ARRAYS}
    tc_spec = cell.eng.thermocouple
    from . import layout as L

    tc_cells = cell.cpar[:, L.C_TC_CELL].astype(int)
    dt_s = cell.rec_step / (6.0 * op.rpm)

    def noise(s: float, *shape: int) -> np.ndarray | float:
        return rng.normal(0.0, s, shape) if s > 0 else (np.zeros(shape) if shape else 0.0)

    for i, (cr, tr) in enumerate(cycles):
        # cylinder pressure: absolute truth sampled with the encoder phase error
        p_true = _resample(tr["p_pa"], theta_src, theta_dst + sensors.encoder_phase_deg)
        t_rel = (i + (theta_dst + 360.0) / 720.0) * t_cycle
        off = offset0[:, None] + drift[:, None] * t_rel[None, :]
        p_meas = gain[:, None] * p_true - off + noise(sensors.piezo_noise_pa, ncyl, theta_dst.size)
        A["pressure_pa"].append(p_meas)
        A["pressure_offset_pa"].append(off.mean(axis=1))
        for key, j in (("p_int_port_pa", 0), ("p_exh_port_pa", 1)):
            pt = _resample(tr[key], theta_src, theta_dst + sensors.encoder_phase_deg)
            A[key].append(port_gain[j][:, None] * pt + noise(sensors.port_pressure_noise_pa, ncyl, theta_dst.size))
        # thermocouples, one per exhaust runner
        tcs = np.array([thermocouple_reading(dt_s, tr["t_exh_tc_gas_k"][k], tr["u_exh_tc_m_s"][k],
                                             tr["rho_exh_tc_kg_m3"][k], tr["cp_exh_tc_j_kgk"][k],
                                             float(cell.net.twc[tc_cells[k]]), tc_spec) for k in range(ncyl)])
        A["t_exh_tc_k_per_cyl"].append(tcs)
        A["t_exh_tc_true_k"].append(float(tcs.mean()))
        A["t_exh_tc_k"].append(float(tcs.mean()) + sensors.t_exh_tc_bias_k + noise(sensors.t_exh_tc_noise_k))
        A["map_true_pa"].append(cr.map_pa)
        A["map_pa"].append(cr.map_pa + sensors.map_bias_pa + noise(sensors.map_noise_pa))
        A["pexh_true_pa"].append(cr.pexh_pa)
        A["pexh_pa"].append(cr.pexh_pa + sensors.pexh_bias_pa + noise(sensors.pexh_noise_pa))
        A["t_int_k"].append(cr.t_int_k + sensors.t_int_bias_k + noise(sensors.t_int_noise_k))
        A["airflow_true_kg_s"].append(cr.airflow_kg_s)
        A["airflow_kg_s"].append(cr.airflow_kg_s * (1 + sensors.airflow_bias_rel + noise(sensors.airflow_noise_rel)))
        A["fuel_flow_kg_s"].append(cr.fuel_flow_kg_s * (1 + sensors.fuel_flow_bias_rel
                                                         + noise(sensors.fuel_flow_noise_rel)))
        A["rpm"].append(op.rpm + noise(sensors.rpm_noise))
        A["intake_phase_deg"].append(cell.controls_ip + sensors.cam_phase_bias_deg)
        A["exhaust_phase_deg"].append(cell.controls_ep + sensors.cam_phase_bias_deg)
        A["egr_fraction"].append(0.0)
        A["nmep_pa_per_cyl"].append(cr.nmep_pa)
        A["nmep_pa"].append(float(np.mean(cr.nmep_pa)))
        A["co2_cyl"].append(co2_fractions(cr.m_air_kg, cr.m_fuel_kg, cr.m_resid_kg, r_streams, x_co2)
                            * (1 + sensors.co2_bias_rel))
        ey = cr.exhaust_y
        A["co2_exh"].append(float(co2_fractions(ey[0], ey[1], ey[2], r_streams, x_co2)) * (1 + sensors.co2_bias_rel))
        A["rgf_true_per_cyl"].append(cr.rgf)
        A["rgf_true"].append(float(cr.m_resid_kg.sum() / cr.m_trap_kg.sum()))
        A["rgf_no_fuel_true_per_cyl"].append(cr.rgf_no_fuel)
        for k in ("m_air_kg", "m_fuel_kg", "m_resid_kg", "m_trap_kg", "t_ivc_k", "p_ivc_pa"):
            A[k].append(getattr(cr, k))
        A["cycle"].append(cr.cycle)
    arrays = {k: np.asarray(v, dtype=np.int64 if k == "cycle" else np.float64) for k, v in A.items()
              if k != "pressure_gain"}
    arrays["pressure_gain"] = gain.copy()
    meta = {"op": op.to_dict(), "sensors": asdict(sensors),
            "controls": run.controls if run is not None else {}, "converged": bool(run.converged) if run else None,
            "dx_m": cell.dx_m, "ambient_p_pa": cell.p_amb}
    return TestCellRecord(engine=cell.eng.name, case=op.name, n_cylinders=ncyl, theta_start_deg=-360.0,
                          theta_step_deg=res, fuel=cell.eng.fuel, afr=cell.afr_tables, arrays=arrays,
                          meta=json.loads(json.dumps(meta, default=float)))
