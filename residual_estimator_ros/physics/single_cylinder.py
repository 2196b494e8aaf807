"""The estimator's single-cylinder simulation (docs/method.md section 2.1).

Constant pressures P_int upstream of the intake valves and P_exh downstream
of the exhaust valves (or crank-angle traces of them, port-pressure method).

Intake side, default (since 2026-12-17): a runner the gas lives in. The engine
file's intake-pipe volume V (diameter D) is int_runner_cells plug-flow cells
(default 6), always full, cell 0 at the valve. Backflow enters cell 0 and pushes
the column upstream; forward flow draws from cell 0, the column moves down and
fresh charge (t_int_k) enters at the far end. Each cell at the boundary pressure
keeps its volume V/N: the flow through each face follows from the cell's volume
balance (wall heat expands it, a pressure rise compresses it), each face carrying
its upwind cell's gas, so backflow and fresh charge keep their order and mix only
over a cell (numerical diffusion of the donor cells). Every cell exchanges wall
heat with the runner wall the whole cycle, h = pipe correlation at the flow
through the cell (>= h_min) x ht_mult_int_pipe over its share 4 V / (D N) of the
wall, at a wall temperature linear from t_wall_int_port_k at the valve to
t_wall_int_runner_far_k (the engine file's thermal.t_wall_int_runner_far_k, the
shipped files 320 K since 2026-12-18; absent: t_int_k) at the far end; cells get
V dp for a boundary-pressure change (dH = dQ + V dp). With int_runner_inertia
(default on) cell 0 is the port, a fixed volume V/N at its own pressure p_0,
fed by the runner column's mass flow W, a state: dW/dt = (A/L)(P_int - p_0) -
wall friction, A the port area, L = V/A (a Helmholtz resonator of the column on
the port volume); the valve sees p_0. Gas pushed out at the far end goes into an
upstream store (mass, streams, fresh tag, enthalpy, at P_int) that returns first,
before any boundary gas, by default at the manifold temperature t_int_k (since
2026-12-18: the gas mixed into the manifold, whose measured temperature holds its
heat; int_store_at_manifold_temperature False: at its own, an adiabatic store): nothing leaves the system at the intake
boundary, so the boundary draw (airflow_kg_s) is the fresh-air flux a meter reads
and every kg of it is trapped or blown through. All runner wall heat is booked
as balance["q_int_pipe_j"]. Options for the gas drawn back from that store (its
burned mass kept, returned first, either way): with int_store_at_manifold_temperature
off, int_plenum_mix_volume_m3 (the engine file's
imaginary_pipes.intake_plenum_mix_volume_m3, default 0) is a mixing plenum behind the
runner: the store's gas returns at the mixing-cup temperature of itself and that
volume of manifold gas at P_int and t_int_k (volume 0: the adiabatic store; infinite:
t_int_k); the heat it leaves with the plenum's gas, which the manifold's throughflow
carries away (and the measured t_int_k already holds), is booked as
balance["q_int_port_flow_j"]. Measured on the 26 GM cases (docs/findings/
intrinsic_error.md, section "Intake runner"): the estimator's bias +0.9 -> +0.3 %.

Intake side, int_runner_cells = 0 (the model before 2026-12-17): a well-mixed
"imaginary pipe" (control volume at the boundary pressure with the engine file's
pipe volume) stores backflow with its composition and temperature and exchanges
heat with the port wall (pipe correlation x multiplier); gas flowing back into
the cylinder comes from that store first, then from the upstream store (the
pipe's overflow, as above), then from the boundary. Gas that flows through the
pipe from the boundary or the upstream store exchanges heat with the port wall
once, in passing: T_out = T_in + eps (T_wall - T_in), eps = 1 - exp(-h A /
(mdot cp)), A = 4 V / D (balance["q_int_port_flow_j"]).

Exhaust side: an imaginary pipe as the mixed intake pipe; gas beyond the exhaust
pipe's capacity leaves to the far field, and exhaust backflow beyond the pipe's
store comes from the far field with the mean composition, fresh tag and
mixing-cup temperature of what left it in the last cycle; at convergence that is
the manifold's burned gas (plus any blown-through charge), so nothing is lost or
invented there either.

Exhaust thermocouple: the bead model (physics/thermocouple.py). By default (the shipped
engine files) it sees the mixed exhaust pipe gas; between pulses, when the pipe's store is
empty, that is runner gas at rest, which cools to
the port wall at the pipe's h_min (x ht_mult_exh_pipe) from its state when the flow stopped,
not the far field's uncooled mixing-cup state (test cell, GM case 8: the runner gas at the
thermocouple cools from ~1020 to ~900 K between pulses; without this the core read +43 K).
Option: with the engine file's thermocouple.from_valve_m it sees the gas at that distance in
flow order: the valve flow pushes cylinder gas into the pipe as a plug and draws it back,
each parcel cooling to the port wall at the pipe's h all cycle (plug_flow_probe_gas), so after
EVO the bead first sees the gas that sat in front of it (GM case 20: the mixed pipe shows it
the 1250 K blowdown at once, the test cell's bead sees 880-960 K for the first 30 deg; the
exhaust HT multiplier fitted to the reading falls 3.3 -> 1.5). Not adopted: it moves the GM
shared-truth RMS 0.49 -> 0.51 % (docs/findings/intrinsic_error.md, "Thermocouple gap").

Cylinder: slider-crank volume, compressible valve flow both ways, Woschni,
Wiebe, blowby, streams air / fuel vapour / burned gas, PFI (the fuel mixed into the
fresh charge at the intake boundary: liquid at t_fuel_k, a wall-film share evaporated off the
intake port wall, the rest cooling the air, physics.port_fuel; the charge enters at the
temperature of that adiabatic mix) or DI (fuel vapour added over the injection window). Burned-gas
source/sink and backflow-area hooks for the residual modulation modes of
docs/method.md section 2.2. Cycle from gas-exchange TDC (-360) to the next (360),
run to cyclic convergence.

Residual definition: "fresh" is gas that entered from the intake boundary in
the current cycle (tag reset at firing TDC, carried through the pipes);
residual = trapped - fresh at IVC (so unburned air/fuel retained from the
previous cycle count as residual, and EGR counts as fresh charge: m_egr).
rgf = m_resid / (m_air + m_fuel + m_egr + m_resid) with m_fuel the cycle's
fuel (docs/method.md §5, homogeneous definition); rgf_no_fuel excludes the fuel
(late-injection definition).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import cylinder_kernel as K
from .combustion import Wiebe
from .engine_config import EngineConfig, load_engine
from .heat_transfer import WOSCHNI_C1_CLOSED, WOSCHNI_C1_GAS_EXCHANGE, pipe_h, woschni_bore_factor
from .gas import AIR, BURNED, FUEL, GasModel, R_mass, T_from_h, cp_mass, h_mass, stream_h
from .port_fuel import PORT_FUEL_MODELS, FreshCharge, fresh_charge
from .polytropic import polytropic_exponent
from .thermocouple import plug_flow_probe_gas, thermocouple_reading

# defaults of SimInputs.int_runner_cells / int_runner_inertia: the runner of 6 cells with column
# inertia (chosen on the 26 GM cases, both truths: docs/findings/intrinsic_error.md, 2026-12-17 runner)
INT_RUNNER_CELLS = 6
INT_RUNNER_INERTIA = True
# default of SimInputs.woschni_c1_by_period: False = Woschni's C1 by the valves' state (2.28
# whenever both valves are shut, so also in a closed NVO recompression). True = by the cycle's
# period as Woschni defined it (gas exchange EVO -> IVC: 6.18) and as the test cell does it:
# measured 2026-12-18 (docs/findings/intrinsic_error.md, "Development sets"), it helped the
# diesel's NVO points by +0.3..+0.4 % RGF but moved the GM NVO cases 23-26 positive (GM 26 RMS
# 0.57 -> 0.67 %): not adopted then. Re-measured with the intake side of session 8, the runner
# column capped at the port's critical flux and the estimator told its truth's T_int site
# ("Diesel NVO", 2026-12-18, branch s9-diesel): GM 26 0.600 -> 0.542 (shared 0.582 -> 0.443),
# diesel DD 0.713 -> 0.615 (shared 1.269 -> 1.138), GDI G 0.604 unchanged: adopted
WOSCHNI_C1_BY_PERIOD = True
# default of SimInputs.int_store_at_manifold_temperature (runner model): False = the gas pushed
# beyond the runner into the upstream store returns at its own temperature (an adiabatic store);
# True = it returns at the measured manifold temperature t_int_k, as gas that mixed into the
# manifold whose thermocouple the estimator reads (its burned mass is kept either way), so its
# heat, already in t_int_k, is not counted twice. Alone (2026-12-18, "Independent truth split")
# diesel DD RMS 1.62 -> 0.73 % RGF but GM shared 0.49 -> 0.54, GDI 0.61 -> 0.73 %; adopted
# 2026-12-18 together with the runner's wall at its plenum end (the engine files'
# thermal.t_wall_int_runner_far_k), which closes the GM / GDI intake-side deficit it had
# uncovered: GM 0.570 / 0.485 shared -> 0.539 / 0.495, DD 1.622 -> 0.730, GDI 0.605 -> 0.604
# (docs/findings/intrinsic_error.md, "Intake side")
INT_STORE_AT_MANIFOLD_T = True
RESID_MODES = ("none", "a_intake_backflow", "a_nvo", "a_late_evc", "b", "c", "bc")


@dataclass
class SimInputs:
    """Operating point and model parameters (SI; crank angles deg, speed rpm).

    Thermal fields left None take the engine file's defaults. Residual
    modulation: resid_mode selects the active hook: 'a_*' use resid_source_kg
    (burned gas added per cycle, kg, negative = removed), 'b'/'bc' scale the
    reverse-flow effective areas, 'c' is P_exh itself (no extra hook)."""

    rpm: float = 1400.0
    p_int_pa: float = 0.9e5
    t_int_k: float = 298.15
    p_exh_pa: float = 1.0e5
    intake_phase_deg: float = 0.0      # intake cam advance from park, crank deg
    exhaust_phase_deg: float = 0.0     # exhaust cam retard from park, crank deg
    intake_cam: str | None = None      # cam name in the engine file (None = default)
    exhaust_cam: str | None = None
    afr: float = 14.5                  # air/fuel mass ratio (stoichiometric: gasoline 15.12, diesel 15.01)
    egr_fraction: float = 0.0          # burned-gas mass fraction of the intake charge
    ca50_deg: float = 9.0              # deg after firing TDC
    burn_10_90_deg: float = 30.0
    ca10_deg: float | None = None      # optional: then the Wiebe m is solved for CA10/50/90
    wiebe_m: float | None = None       # None = engine file
    combustion_efficiency: float | None = None
    ht_mult_cyl: float = 1.0
    ht_mult_exh_pipe: float = 1.0
    ht_mult_int_pipe: float = 1.0
    t_wall_cyl_k: float | None = None
    t_wall_head_k: float | None = None
    t_wall_piston_k: float | None = None
    t_wall_int_port_k: float | None = None
    t_wall_exh_port_k: float | None = None
    blowby_fraction: float = 0.0       # of trapped mass, lost over the closed period
    fuel: str | None = None            # 'gasoline'|'diesel', None = engine file
    injection: str | None = None       # 'pfi'|'di', None = engine file
    injection_start_deg: float | None = None
    injection_duration_deg: float | None = None
    # port injection's fuel in the fresh charge (physics.port_fuel): "film" (liquid at the engine
    # file's t_fuel_k, the share wall_film_fraction evaporated off the intake port wall, the rest
    # in the air) or "manifold_vapour" (vapour at t_int_k, the core before); None = engine file.
    # Ignored with direct injection.
    port_fuel_model: str | None = None
    wall_film_fraction: float | None = None
    resid_mode: str = "none"
    resid_source_kg: float = 0.0
    backflow_area_scale_int: float = 1.0
    backflow_area_scale_exh: float = 1.0
    valve_lash_m: float | None = None  # None = each cam's nominal lash
    cd_low_lift_scale_int: float = 1.0
    cd_low_lift_scale_exh: float = 1.0
    compression_ratio: float | None = None
    # port-pressure method (docs/method.md §4): crank-angle-resolved boundary pressures.
    # Traces on trace_theta_deg (deg after firing TDC, 720-periodic); the
    # simulation uses trace - mean(trace) + p_int_pa (resp. p_exh_pa), so the
    # mean stays a fitted/input quantity. None = constant boundary pressure.
    trace_theta_deg: np.ndarray | None = field(default=None, repr=False)
    p_int_trace_pa: np.ndarray | None = field(default=None, repr=False)
    p_exh_trace_pa: np.ndarray | None = field(default=None, repr=False)
    # imaginary-pipe overrides (None = engine file): volume m^3, diameter m
    int_pipe_volume_m3: float | None = None
    exh_pipe_volume_m3: float | None = None
    int_port_diameter_m: float | None = None
    exh_port_diameter_m: float | None = None
    # intake side model: the runner as this many plug-flow cells of the intake-pipe volume
    # (1..cylinder_kernel.NCELL_MAX), or 0 for the mixed imaginary pipe; None = INT_RUNNER_CELLS
    int_runner_cells: int | None = None
    # runner wall at its far (plenum) end, K; the port wall temperature at the valve end,
    # linear between; None = the engine file's thermal.t_wall_int_runner_far_k, absent: t_int_k
    # (the manifold air temperature)
    t_wall_int_runner_far_k: float | None = None
    # runner column inertia (cell 0 becomes the port volume at its own pressure, fed by the
    # column's mass flow, a state); needs int_runner_cells >= 2; None = INT_RUNNER_INERTIA
    # where there are >= 2 cells, else off
    int_runner_inertia: bool | None = None
    # Woschni C1 by the cycle's period (True: gas exchange EVO -> IVC, valves open or not) or
    # by the valves' state (False: 2.28 whenever both valves are shut, so also in an NVO
    # recompression); None = WOSCHNI_C1_BY_PERIOD
    woschni_c1_by_period: bool | None = None
    # runner model: gas drawn back from the upstream store (pushed beyond the runner) enters at
    # the manifold temperature t_int_k (True) or its own (False); None = INT_STORE_AT_MANIFOLD_T
    int_store_at_manifold_temperature: bool | None = None
    # runner model: volume (m^3, at P_int and t_int_k) of the mixing plenum behind the runner
    # that gas pushed beyond the runner mixes into before it is drawn back (it returns at the
    # mixing-cup temperature of itself and this much manifold gas); 0 = the adiabatic store,
    # ignored with int_store_at_manifold_temperature; None = the engine file's
    # imaginary_pipes.intake_plenum_mix_volume_m3 (absent: 0)
    int_plenum_mix_volume_m3: float | None = None
    # exhaust side: 1 = the mixed exhaust imaginary pipe; N = 2..cylinder_kernel.NECELL_MAX the
    # exhaust runner, the exhaust-pipe volume as N stores in flow order: the valve flow enters
    # cell 0, each cell's overflow the next, the last one's the far field; backflow returns cell 0
    # first, then cell 1, ... (last out, first back), each stored parcel cooling to the exhaust port
    # wall (t_wall_exh_port_k) as the mixed pipe's store does; None = the engine file's
    # imaginary_pipes.exhaust_runner_cells (absent: 1)
    exh_runner_cells: int | None = None
    # exhaust runner: HT multiplier of the cells beyond the thermocouple's (the gas no measurement
    # sees); None = ht_mult_exh_pipe (the whole runner at the fitted multiplier)
    ht_mult_exh_runner_far: float | None = None
    # exhaust runner: the fitted HT multiplier acts on the near-valve cell only (cell 0, the gas the
    # thermocouple sees; with thermocouple.from_valve_m the bead's plug-flow probe column as for the
    # mixed pipe); cells 1 .. N-1 (the re-breathed runner parcels) at the correlation's h (x 1).
    # N = 1: the mixed pipe of today. None = the engine file's
    # imaginary_pipes.exhaust_runner_ht_near_cell_only (absent: False)
    exh_runner_ht_near_only: bool | None = None
    # the fitted exhaust HT multiplier acts on the thermocouple's gas only (the bead's plug-flow probe
    # column with thermocouple.from_valve_m, else the near-valve gas between pulses): every exhaust
    # store the cylinder re-breathes (the mixed pipe or all runner cells) at the correlation's h.
    # A diagnostic structure: the multiplier then moves no cylinder state
    exh_ht_mult_bead_only: bool = False


@dataclass
class SimState:
    """Everything carried from one converged run to warm-start the next."""

    x: np.ndarray                 # kernel state at the cycle start (NSTATE)
    k_blowby: float
    far_exh: np.ndarray           # [y_a, y_f, y_b, fresh fraction, T] of the exhaust far field
    m_fuel_ref: float
    m_inj: float
    step_deg: float
    nsub: np.ndarray | None = None   # substep counts per crank step (int64)
    last_cycle: np.ndarray | None = None  # convergence vector of the cycle that ended here
    intake_model: tuple[int, bool] = (0, False)   # (int_runner_cells, int_runner_inertia) of x


@dataclass
class SimResult:
    """One converged cycle (see docs/ARCHITECTURE.md, Physics core API)."""

    theta_deg: np.ndarray
    p_pa: np.ndarray
    t_k: np.ndarray
    v_m3: np.ndarray
    m_kg: np.ndarray
    mdot_int_kg_s: np.ndarray      # intake valve flow, + into the cylinder
    mdot_exh_kg_s: np.ndarray      # exhaust valve flow, + into the cylinder
    t_exh_port_k: np.ndarray       # gas temperature in the exhaust imaginary pipe
    burned_fraction: np.ndarray    # burned-stream mass fraction in the cylinder
    m_air_kg: float
    m_fuel_kg: float
    m_resid_kg: float
    m_egr_kg: float
    m_trap_kg: float
    rgf: float
    rgf_no_fuel: float
    t_ivc_k: float
    p_ivc_pa: float
    theta_ivc_deg: float
    airflow_kg_s: float
    fuel_flow_kg_s: float
    t_exh_gas_k: float
    t_exh_valve_k: float
    t_exh_tc_k: float
    polyc: float
    imep_gross_pa: float
    imep_net_pa: float
    volumetric_efficiency: float
    converged: bool
    cycles: int
    cyc_residual: float
    tolerance: float
    state: SimState
    balance: dict[str, float] = field(default_factory=dict)
    wall_time_s: float = 0.0
    diagnostics: list[str] = field(default_factory=list)
    # burned-stream (species) mass and total mass in the cylinder at IVC: the residual
    # as CO2 sampling and the test cell count it (carried-over unburned mixture is air/fuel)
    m_burned_ivc_kg: float = float("nan")
    m_trap_ivc_kg: float = float("nan")


def _window_mask(theta: np.ndarray, a: float, b: float) -> np.ndarray:
    """theta (any frame) inside the crank window a -> b (deg, 720-periodic)."""
    return ((theta - a) % 720.0) <= ((b - a) % 720.0)


class SingleCylinderSim:
    """Single-cylinder simulation of one engine at a fixed crank step."""

    def __init__(self, engine: EngineConfig | str, step_deg: float = 0.5, tol: float = 1e-5,
                 max_cycles: int = 40):
        self.engine = load_engine(engine) if isinstance(engine, str) else engine
        n = 720.0 / step_deg
        if step_deg <= 0 or abs(n - round(n)) > 1e-9:
            raise ValueError(f"step_deg must divide 720, got {step_deg}")
        self.step_deg = float(step_deg)
        self.n = int(round(n))
        self.theta = -360.0 + self.step_deg * np.arange(self.n + 1)
        self.tol = tol
        self.max_cycles = max_cycles
        self._gas_cache: dict[tuple[str, float], GasModel] = {}

    def default_inputs(self, **kw: Any) -> SimInputs:
        """SimInputs with the engine file's thermal/combustion defaults filled in."""
        e = self.engine
        t = e.thermal
        base = SimInputs(t_wall_cyl_k=t["t_wall_cyl_k"], t_wall_head_k=t["t_wall_head_k"],
                         t_wall_piston_k=t["t_wall_piston_k"], t_wall_int_port_k=t["t_wall_int_port_k"],
                         t_wall_exh_port_k=t["t_wall_exh_port_k"],
                         t_wall_int_runner_far_k=t.get("t_wall_int_runner_far_k"), wiebe_m=e.wiebe_m,
                         combustion_efficiency=e.combustion_efficiency, fuel=e.fuel, injection=e.injection,
                         injection_start_deg=e.injection_start_deg,
                         injection_duration_deg=e.injection_duration_deg,
                         valve_lash_m=_common_lash(e), blowby_fraction=e.blowby_fraction,
                         port_fuel_model=e.port_fuel_model, wall_film_fraction=e.port_wall_film_fraction)
        return dataclasses.replace(base, **kw)

    def gas(self, fuel: str, afr: float) -> GasModel:
        key = (fuel, float(afr))
        g = self._gas_cache.get(key)
        if g is None:
            if len(self._gas_cache) > 64:
                self._gas_cache.clear()
            g = self._gas_cache[key] = GasModel.build(fuel, afr)
        return g

    # ------------------------------------------------------------ set-up
    def _resolve(self, inp: SimInputs) -> SimInputs:
        d = self.default_inputs()
        kw = {f.name: getattr(d, f.name) for f in dataclasses.fields(SimInputs)
              if getattr(inp, f.name) is None and getattr(d, f.name) is not None}
        if inp.int_runner_cells is None:
            kw["int_runner_cells"] = INT_RUNNER_CELLS
        if inp.exh_runner_cells is None:
            kw["exh_runner_cells"] = self.engine.exhaust_runner_cells
        if inp.exh_runner_ht_near_only is None:
            kw["exh_runner_ht_near_only"] = self.engine.exhaust_runner_ht_near_cell_only
        if inp.int_runner_inertia is None:
            # the default applies to a runner of >= 2 cells (cell 0 is the port, cell 1 on the column)
            cells = kw.get("int_runner_cells", inp.int_runner_cells)
            kw["int_runner_inertia"] = INT_RUNNER_INERTIA and cells >= 2
        r = dataclasses.replace(inp, **kw)
        _validate(r)
        if r.exh_ht_mult_bead_only and self.engine.thermocouple.from_valve_m is None:
            raise ValueError("exh_ht_mult_bead_only needs the engine's thermocouple.from_valve_m "
                             "(the bead's gas column)")
        return r

    def _setup(self, inp: SimInputs):
        e = self.engine
        geo = e.geometry if inp.compression_ratio is None else e.geometry.with_cr(inp.compression_ratio)
        th = self.theta
        h = self.step_deg
        V, dV, AL = geo.arrays(th)
        mode = inp.resid_mode
        sc_i = inp.backflow_area_scale_int if mode in ("b", "bc") else 1.0
        sc_e = inp.backflow_area_scale_exh if mode in ("b", "bc") else 1.0
        cam_i = e.intake.cam(inp.intake_cam)
        cam_e = e.exhaust.cam(inp.exhaust_cam)
        _, aif, air = e.intake.effective_areas(th, -inp.intake_phase_deg, inp.intake_cam, inp.valve_lash_m,
                                               inp.cd_low_lift_scale_int, sc_i)
        _, aef, aer = e.exhaust.effective_areas(th, inp.exhaust_phase_deg, inp.exhaust_cam, inp.valve_lash_m,
                                                inp.cd_low_lift_scale_exh, sc_e)
        prof = np.zeros((K.NPROF, self.n + 1))
        prof[K.P_V], prof[K.P_DV], prof[K.P_AL] = V, dV, AL
        prof[K.P_AIF], prof[K.P_AIR], prof[K.P_AEF], prof[K.P_AER] = aif, air, aef, aer
        for row, drow, mean, trace in ((K.P_PINT, K.P_DPINT, inp.p_int_pa, inp.p_int_trace_pa),
                                       (K.P_PEXH, K.P_DPEXH, inp.p_exh_pa, inp.p_exh_trace_pa)):
            if trace is None:
                prof[row] = mean
                prof[drow] = 0.0
            else:
                pb = _periodic_trace(inp.trace_theta_deg, trace, th)
                pb = pb - pb[:-1].mean() + mean
                if np.any(pb <= 0.0):
                    raise ValueError("boundary pressure trace becomes <= 0 after re-centring on its mean")
                prof[row] = pb
                prof[drow] = np.gradient(pb, th)
        open_any = (aif > 0) | (aef > 0)
        prof[K.P_CLOSED] = (~open_any).astype(float)
        # IVC: the intake valve's closing (lift -> 0) on the compression side
        closing = np.nonzero((aif[:-1] > 0) & (aif[1:] == 0))[0] + 1
        closing = closing[(th[closing] < 0.0)]
        if closing.size == 0:
            raise ValueError("intake valve does not close before firing TDC at these phaser settings")
        idx_ivc = int(closing[-1])
        ex_open = np.nonzero((aef[:-1] == 0) & (aef[1:] > 0) & (th[1:] > 0.0))[0] + 1
        idx_evo = int(ex_open[0]) if ex_open.size else self.n
        by_period = WOSCHNI_C1_BY_PERIOD if inp.woschni_c1_by_period is None else inp.woschni_c1_by_period
        high_pressure = (np.arange(self.n + 1) >= idx_ivc) & (np.arange(self.n + 1) < idx_evo)
        prof[K.P_C1] = np.where(high_pressure if by_period else ~open_any,
                                WOSCHNI_C1_CLOSED, WOSCHNI_C1_GAS_EXCHANGE)
        # Wiebe
        if inp.ca10_deg is not None:
            wb = Wiebe.from_ca10_50_90(inp.ca10_deg, inp.ca50_deg, inp.ca10_deg + inp.burn_10_90_deg)
        else:
            wb = Wiebe.from_ca50(inp.ca50_deg, inp.burn_10_90_deg, inp.wiebe_m)
        if wb.theta0_deg <= th[idx_ivc]:
            raise ValueError(f"burn starts at {wb.theta0_deg:.1f} deg, before IVC ({th[idx_ivc]:.1f} deg)")
        if wb.angle_at(0.9) >= th[idx_evo]:
            raise ValueError(f"CA90 {wb.angle_at(0.9):.1f} deg is after EVO ({th[idx_evo]:.1f} deg)")
        xb = wb.fraction(th)
        inc = np.zeros((K.NINC, self.n))
        inc[K.I_BURN] = np.diff(xb)
        prof[K.P_C2] = ((th >= wb.theta0_deg) & (np.arange(self.n + 1) < idx_evo)).astype(float)
        mid = th[:-1] + 0.5 * h
        di = inp.injection == "di"
        warn: list[str] = []
        if di:
            a, dur = inp.injection_start_deg, inp.injection_duration_deg
            if not dur > 0:
                raise ValueError("injection duration must be > 0 deg")
            lo = np.maximum(th[:-1], a)
            hi = np.minimum(th[1:], a + dur)
            inc[K.I_INJ] = np.clip(hi - lo, 0.0, None) / dur
            if abs(inc[K.I_INJ].sum() - 1.0) > 1e-9:
                raise ValueError("injection window must lie inside the cycle (-360..360 deg)")
        ivo, ivc = e.intake_events(inp.intake_phase_deg, inp.intake_cam)
        evo, evc = e.exhaust_events(inp.exhaust_phase_deg, inp.exhaust_cam)
        srcmode = K.SRC_NONE
        if mode.startswith("a_"):
            overlap = ((evc - ivo + 360.0) % 720.0) - 360.0  # > 0: positive overlap
            if mode == "a_intake_backflow":
                if overlap <= 0:
                    raise ValueError("mode a_intake_backflow needs positive valve overlap")
                w = _window_mask(mid, ivo, evc) * np.interp(mid, th, air)
                srcmode = K.SRC_INT_BACKFLOW
            elif mode == "a_nvo":
                if overlap >= 0:
                    raise ValueError(f"mode a_nvo needs negative valve overlap (EVC {evc:.0f}, IVO {ivo:.0f})")
                w = _window_mask(mid, evc, ivo).astype(float)
                srcmode = K.SRC_NVO
            else:
                if not (360.0 < evc < 540.0):
                    raise ValueError(f"mode a_late_evc needs EVC in the intake stroke (EVC {evc:.0f})")
                w = _window_mask(mid, 360.0, evc).astype(float)
                srcmode = K.SRC_LATE_EVC
            if w.sum() <= 0:
                raise ValueError(f"mode {mode}: empty source window")
            inc[K.I_SRC] = w / w.sum()
        if di and wb.angle_at(0.01) < inp.injection_start_deg:
            warn.append(f"burn starts ({wb.angle_at(0.01):.1f} deg at 1 %) before injection "
                        f"({inp.injection_start_deg:.1f} deg): the early burn is limited by the fuel present")
        info = dict(geo=geo, warn=warn, idx_ivc=idx_ivc, idx_evo=idx_evo, wiebe=wb, srcmode=srcmode, di=di,
                    events=dict(ivo=ivo, ivc=ivc, evo=evo, evc=evc), cam_i=cam_i, cam_e=cam_e)
        return prof, inc, info

    def _params(self, inp: SimInputs, g: GasModel, info: dict, st: SimState,
                fc: FreshCharge | None = None) -> np.ndarray:
        """The kernel's parameter vector for one cycle (``fc``: the fresh charge of ``inp``,
        computed here when not given)."""
        e = self.engine
        geo = info["geo"]
        C = g.C
        par = np.zeros(K.NPAR)
        par[K.Q_OMEGA] = 6.0 * inp.rpm
        yf = _fresh_y(inp)
        fc = self._fresh_charge(inp, C) if fc is None else fc
        # Q_TINT: the fresh charge's temperature at the boundary (below t_int_k with the port fuel film)
        par[K.Q_PINT], par[K.Q_TINT], par[K.Q_PEXH] = inp.p_int_pa, fc.t_k, inp.p_exh_pa
        par[K.Q_YF0:K.Q_YF2 + 1] = yf
        par[K.Q_HFRESH] = fc.h_j_kg
        par[K.Q_RFRESH] = fc.r_j_kgk
        cpf = fc.cp_j_kgk
        par[K.Q_GFRESH] = cpf / (cpf - par[K.Q_RFRESH])
        par[K.Q_CPFRESH] = cpf
        par[K.Q_TLINER], par[K.Q_THEAD], par[K.Q_TPISTON] = inp.t_wall_cyl_k, inp.t_wall_head_k, inp.t_wall_piston_k
        par[K.Q_TWI], par[K.Q_TWE] = inp.t_wall_int_port_k, inp.t_wall_exh_port_k
        par[K.Q_HTC], par[K.Q_HTI] = inp.ht_mult_cyl, inp.ht_mult_int_pipe
        par[K.Q_HTE] = 1.0 if inp.exh_ht_mult_bead_only else inp.ht_mult_exh_pipe
        par[K.Q_BORE] = geo.bore_m
        par[K.Q_CBORE] = woschni_bore_factor(geo.bore_m)
        par[K.Q_SP] = 2.0 * geo.stroke_m * inp.rpm / 60.0
        par[K.Q_VD] = geo.displacement_m3
        par[K.Q_AHEAD], par[K.Q_APISTON] = geo.fixed_wall_area_m2
        par[K.Q_DI_PORT] = inp.int_port_diameter_m or e.intake_runner_diameter_m
        par[K.Q_DE_PORT] = inp.exh_port_diameter_m or e.exhaust.port_diameter_m
        par[K.Q_VINT] = inp.int_pipe_volume_m3 or e.intake_pipe_volume_m3
        par[K.Q_VEXH] = inp.exh_pipe_volume_m3 or e.exhaust_pipe_volume_m3
        par[K.Q_APORT_I] = 4.0 * par[K.Q_VINT] / par[K.Q_DI_PORT]   # lateral wall of a pipe of volume V, diameter D
        par[K.Q_KPORT] = pipe_h(1.0, par[K.Q_DI_PORT], fc.t_k, par[K.Q_CPFRESH], 0.0)
        par[K.Q_HMIN] = e.pipe_h_min_w_m2k
        par[K.Q_KBB] = st.k_blowby
        par[K.Q_PCC] = e.crankcase_pressure_pa
        par[K.Q_AFR] = inp.afr
        par[K.Q_ETA] = inp.combustion_efficiency
        par[K.Q_MFUEL_REF] = st.m_fuel_ref
        par[K.Q_MINJ] = st.m_inj if info["di"] else 0.0
        par[K.Q_HFUEL] = stream_h(e.t_fuel_k, C, FUEL)
        par[K.Q_SRCMODE] = info["srcmode"]
        par[K.Q_SRCKG] = inp.resid_source_kg if info["srcmode"] else 0.0
        fe = st.far_exh
        par[K.Q_YE0:K.Q_YE2 + 1] = fe[:3]
        par[K.Q_ZE], par[K.Q_TE] = fe[3], fe[4]
        ye = np.ascontiguousarray(fe[:3])
        par[K.Q_HE] = h_mass(fe[4], ye, C)
        par[K.Q_RE] = R_mass(ye, C)
        par[K.Q_CPE] = cp_mass(fe[4], ye, C)
        par[K.Q_GE] = par[K.Q_CPE] / (par[K.Q_CPE] - par[K.Q_RE])
        par[K.Q_IDX_IVC] = info["idx_ivc"]
        par[K.Q_IDX_TDC] = self.n // 2
        par[K.Q_DI] = 1.0 if info["di"] else 0.0
        par[K.Q_STEP] = self.step_deg
        par[K.Q_NSTEP] = self.n
        par[K.Q_NCELL] = inp.int_runner_cells
        par[K.Q_NECELL] = inp.exh_runner_cells
        par[K.Q_TC_CELL], par[K.Q_HTE_FAR] = _tc_cell_and_far_mult(e, inp, par[K.Q_VEXH], par[K.Q_DE_PORT])
        par[K.Q_TW_FAR] = inp.t_int_k if inp.t_wall_int_runner_far_k is None else inp.t_wall_int_runner_far_k
        par[K.Q_HMIN_RUN] = e.pipe_h_min_w_m2k
        # column A/L = A^2 / V of a runner of the port diameter and the intake-pipe volume
        a_port = 0.25 * np.pi * par[K.Q_DI_PORT] ** 2
        par[K.Q_KCOL] = a_port ** 2 / par[K.Q_VINT] if inp.int_runner_inertia and inp.int_runner_cells else 0.0
        at_tint = (INT_STORE_AT_MANIFOLD_T if inp.int_store_at_manifold_temperature is None
                   else inp.int_store_at_manifold_temperature)
        par[K.Q_UPS_AT_TINT] = 1.0 if at_tint else 0.0
        v_mix = e.intake_plenum_mix_volume_m3 if inp.int_plenum_mix_volume_m3 is None else inp.int_plenum_mix_volume_m3
        par[K.Q_UPS_MIX_KG] = inp.p_int_pa * v_mix / (par[K.Q_RFRESH] * fc.t_k)
        return par

    def _fresh_charge(self, inp: SimInputs, C: np.ndarray) -> FreshCharge:
        """The fresh charge at the intake boundary: with port injection and the film model the
        adiabatic mix of the air at t_int_k with the liquid fuel (physics.port_fuel); else (direct
        injection, manifold_vapour) the mix at t_int_k, fuel as vapour."""
        yf = _fresh_y(inp)
        if inp.injection == "pfi" and inp.port_fuel_model == "film":
            return fresh_charge(yf, inp.t_int_k, C, fuel=inp.fuel, t_fuel_k=self.engine.t_fuel_k,
                                wall_film_fraction=inp.wall_film_fraction, t_wall_port_k=inp.t_wall_int_port_k,
                                p_pa=inp.p_int_pa)
        return FreshCharge(t_k=inp.t_int_k, h_j_kg=h_mass(inp.t_int_k, yf, C), r_j_kgk=R_mass(yf, C),
                           cp_j_kgk=cp_mass(inp.t_int_k, yf, C))

    def _cold_state(self, inp: SimInputs, g: GasModel, info: dict, fc: FreshCharge | None = None) -> SimState:
        """The start of a cold run (``fc`` as in ``_params``)."""
        geo = info["geo"]
        C = g.C
        x = np.zeros(K.NSTATE)
        yb = np.array([0.0, 0.0, 1.0])
        T0 = 1000.0
        m = inp.p_exh_pa * geo.clearance_m3 / (R_mass(yb, C) * T0)
        x[K.CYL + 2] = m
        x[K.CYL + 4] = m * (h_mass(T0, yb, C) - R_mass(yb, C) * T0)
        Te = 850.0
        me = inp.p_exh_pa * self.engine.exhaust_pipe_volume_m3 / (R_mass(yb, C) * Te)
        x[K.EXH + 2] = me
        x[K.EXH + 4] = me * h_mass(Te, yb, C)
        yf = _fresh_y(inp)
        self._fill_runner(x, inp, C, fc)
        m_air = inp.p_int_pa * geo.displacement_m3 * 0.8 / (R_mass(yf, C) * inp.t_int_k) * yf[AIR]
        return SimState(x=x, k_blowby=0.0, far_exh=np.array([0.0, 0.0, 1.0, 0.0, Te]),
                        m_fuel_ref=m_air / inp.afr, m_inj=m_air / inp.afr, step_deg=self.step_deg,
                        intake_model=_intake_model(inp))

    def _fill_runner(self, x: np.ndarray, inp: SimInputs, C: np.ndarray, fc: FreshCharge | None = None) -> None:
        """Fill the runner cells of state x (in place) with fresh charge at the boundary state
        (cold start; a warm state of the mixed-pipe model has them empty); others are zeroed
        (``fc`` as in ``_params``)."""
        nc = inp.int_runner_cells or 0
        yf = _fresh_y(inp)
        v_int = inp.int_pipe_volume_m3 or self.engine.intake_pipe_volume_m3
        x[K.RUN:K.COL + 1] = 0.0
        if nc == 0:
            return
        fc = self._fresh_charge(inp, C) if fc is None else fc
        R = fc.r_j_kgk
        mc = inp.p_int_pa * v_int / nc / (R * fc.t_k)
        for k in range(nc):
            i0 = K.RUN + K.NB * k
            x[i0:i0 + 3] = mc * yf
            x[i0 + 3] = mc
            x[i0 + 4] = mc * fc.h_j_kg
        if inp.int_runner_inertia:
            x[K.RUN + 4] -= mc * R * fc.t_k      # the port cell holds U

    # -------------------------------------------------------------- run
    def run(self, inputs: SimInputs, warm: SimState | None = None, tol: float | None = None,
            max_cycles: int | None = None) -> SimResult:
        """Run to cyclic convergence (residual <= tol, at most max_cycles)."""
        t0 = time.perf_counter()
        inp = self._resolve(inputs)
        tol = self.tol if tol is None else tol
        max_cycles = self.max_cycles if max_cycles is None else max_cycles
        g = self.gas(inp.fuel, inp.afr)
        prof, inc, info = self._setup(inp)
        fc = self._fresh_charge(inp, g.C)     # the same every cycle of the run
        st = warm if (warm is not None and abs(warm.step_deg - self.step_deg) < 1e-12) else None
        if st is None:
            st = self._cold_state(inp, g, info, fc)
        else:
            st = dataclasses.replace(st, x=st.x.copy(), far_exh=st.far_exh.copy())
            if st.x.size < K.NSTATE:
                # a state of the layout before the exhaust runner cells (saved warm states): they are empty
                st.x = np.concatenate([st.x, np.zeros(K.NSTATE - st.x.size)])
            x_e = st.x[K.EXR + K.NB * max(inp.exh_runner_cells - 1, 0):K.NSTATE]
            if x_e.any():
                # a warm state of a longer exhaust runner: cells beyond this one's are empty
                x_e[:] = 0.0
            if st.intake_model != _intake_model(inp):
                # a warm state of another intake model: start the runner full of fresh charge
                self._fill_runner(st.x, inp, g.C, fc)
                st.intake_model = _intake_model(inp)
        nsub = st.nsub.copy() if st.nsub is not None and st.nsub.size == self.n else np.zeros(self.n, np.int64)
        C = g.C
        X = np.zeros(K.NX)
        tr = np.zeros((K.NTRACE, self.n + 1))
        ivc = np.zeros(9)
        ovf_i = np.zeros(5)
        ovf_e = np.zeros(5)
        # a warm state remembers its last cycle: the first new cycle is compared
        # with it (same criterion as between any two consecutive cycles)
        prev = None if warm is None or st.last_cycle is None else st.last_cycle.copy()
        resid = np.inf
        cycles = 0
        yf = _fresh_y(inp)
        while cycles < max_cycles:
            par = self._params(inp, g, info, st, fc)
            X[:K.NSTATE] = st.x
            x_start = st.x.copy()
            K.run_cycle(X, prof, inc, C, par, tr, ivc, ovf_i, ovf_e, nsub)
            cycles += 1
            if not np.all(np.isfinite(X)) or not np.all(np.isfinite(tr[K.T_P])):
                raise FloatingPointError(f"simulation diverged in cycle {cycles} (non-finite state); "
                                         f"check inputs: {inp}")
            m_trap = ivc[0] + ivc[1] + ivc[2]
            cur = np.array([m_trap, m_trap - ivc[3], ivc[5], X[K.INT:K.INT + 3].sum() + _runner_burned(X),
                            sum(X[b:b + 3].sum() for b in _exhaust_blocks(inp)), X[K.UPS:K.UPS + 3].sum()])
            # update the cycle-to-cycle carried quantities
            new_k = st.k_blowby
            if inp.blowby_fraction > 0 and X[K.A_BBI] > 0:
                new_k = inp.blowby_fraction * m_trap / X[K.A_BBI]
            fe = st.far_exh.copy()
            mo = ovf_e[:3].sum()
            if mo > 1e-4 * m_trap:   # a trickle is dominated by round-off: keep the old far field
                ye = ovf_e[:3] / mo
                fe = np.array([ye[0], ye[1], ye[2], ovf_e[3] / mo, T_from_h(ovf_e[4] / mo, ye, C, fe[4])])
            m_inj_new = st.m_inj
            fresh_gas = ivc[3] - ivc[8]
            if info["di"]:
                m_inj_new = max(fresh_gas * yf[AIR], 0.0) / inp.afr
            m_fuel_ref = X[K.A_BURN] / inp.combustion_efficiency if info["di"] else ivc[1]
            if prev is not None:
                scale = np.array([m_trap, m_trap, ivc[5], m_trap, m_trap, m_trap])
                resid = float(np.max(np.abs(cur - prev) / scale))
                rel_k = abs(new_k - st.k_blowby) / max(new_k, 1e-300) if inp.blowby_fraction > 0 else 0.0
                resid = max(resid, 0.1 * rel_k)
            prev = cur
            st = SimState(x=X[:K.NSTATE].copy(), k_blowby=new_k, far_exh=fe, m_fuel_ref=ivc[1] if not info["di"]
                          else m_inj_new, m_inj=m_inj_new, step_deg=self.step_deg, nsub=nsub.copy(),
                          last_cycle=cur.copy(), intake_model=_intake_model(inp))
            del m_fuel_ref
            if resid <= tol:
                break
        converged = resid <= tol
        return self._result(inp, g, info, prof, tr, X, x_start, ivc, ovf_i, ovf_e, par, st, converged,
                            cycles, resid, tol, time.perf_counter() - t0, fc)

    # ---------------------------------------------------------- outputs
    def _result(self, inp, g, info, prof, tr, X, x0, ivc, ovf_i, ovf_e, par, st, converged, cycles,
                resid, tol, wall, fc: FreshCharge) -> SimResult:
        C = g.C
        e = self.engine
        geo = info["geo"]
        th = self.theta
        yf = _fresh_y(inp)
        m_trap_ivc = ivc[0] + ivc[1] + ivc[2]
        inj_before = ivc[8]
        fresh_gas = ivc[3] - inj_before
        m_air = fresh_gas * yf[AIR]
        m_egr = fresh_gas * yf[BURNED]
        m_resid = m_trap_ivc - ivc[3]
        m_fuel = fresh_gas * yf[FUEL] + (X[K.A_INJ] if info["di"] else 0.0)
        m_trap = m_air + m_egr + m_resid + m_fuel
        cyc_s = 120.0 / inp.rpm
        # nothing leaves at the intake boundary (the pipe overflows into the upstream
        # store), so the boundary draw is the fresh-air flux the meter sees
        air_in = X[K.A_IB + AIR]
        fuel_in = X[K.A_IB + FUEL] + X[K.A_INJ]
        V = prof[K.P_V]
        p = tr[K.T_P].copy()
        imep_g = _cyc_int(p, V, th, -180.0, 180.0) / geo.displacement_m3
        imep_n = float(np.trapezoid(p, V)) / geo.displacement_m3
        diag: list[str] = list(info.get("warn", []))
        if X[K.A_BURN] < 0.99 * inp.combustion_efficiency * (m_fuel if m_fuel > 0 else 1.0):
            diag.append(f"only {X[K.A_BURN] / max(m_fuel, 1e-30):.3f} of the fuel burned "
                        f"(combustion efficiency {inp.combustion_efficiency})")
        mo = ovf_e[:3].sum()
        if mo > 1e-4 * m_trap_ivc:
            ye = ovf_e[:3] / mo
            t_exh_gas = T_from_h(ovf_e[4] / mo, ye, C, 800.0)
        else:
            t_exh_gas = float("nan")
            diag.append("(almost) no gas left the exhaust imaginary pipe: exhaust gas temperature undefined")
        mv = X[K.A_EVF:K.A_EVF + 3].sum()
        t_exh_valve = T_from_h(X[K.A_EVF + 4] / mv, X[K.A_EVF:K.A_EVF + 3] / mv, C, 900.0) if mv > 0 else float("nan")
        # thermocouple over the cycle-resolved exhaust-port gas
        a_port = 0.25 * np.pi * e.exhaust.port_diameter_m ** 2
        u = np.abs(tr[K.T_MDE]) / (tr[K.T_RHOEP] * a_port)
        dt = self.step_deg / (6.0 * inp.rpm)
        if e.thermocouple.from_valve_m is not None and (inp.exh_runner_cells <= 1 or inp.exh_runner_ht_near_only
                                                      or inp.exh_ht_mult_bead_only):
            # downstream, in flow order (the bead's own column from the near-valve gas)
            t_tc_gas, u_tc, rho_tc = self._tc_probe_gas(inp, tr, par, dt, a_port)
        else:
            # between pulses (pipe store empty) the gas at the bead is runner gas at rest, not the
            # far field's mixing-cup state: it cools to the wall as the stored pipe gas would
            t_tc_gas = _tc_gas_between_pulses(tr[K.T_TEP], tr[K.T_MSE] <= 0.0, tr[K.T_RHOEP], tr[K.T_CPEP],
                                              inp.t_wall_exh_port_k, inp.ht_mult_exh_pipe * par[K.Q_HMIN],
                                              par[K.Q_DE_PORT], dt)
            u_tc, rho_tc = u, tr[K.T_RHOEP]
        t_tc = thermocouple_reading(dt, t_tc_gas, u_tc, rho_tc, tr[K.T_CPEP], inp.t_wall_exh_port_k,
                                    e.thermocouple)
        polyc = polytropic_exponent(th, p, V, e.polyc_start_deg, e.polyc_length_deg)
        rho_ref = inp.p_int_pa / (R_mass(yf, C) * inp.t_int_k)
        ve = (air_in / yf[AIR] if yf[AIR] > 0 else 0.0) / (rho_ref * geo.displacement_m3)
        # balances over the last cycle
        blocks = (K.CYL, K.INT, K.UPS, *_exhaust_blocks(inp), *_runner_blocks(inp))
        m0_sys = sum(x0[b:b + 3].sum() for b in blocks)
        m1_sys = sum(X[b:b + 3].sum() for b in blocks)
        m_in = X[K.A_IB:K.A_IB + 3].sum() + X[K.A_EB:K.A_EB + 3].sum() + X[K.A_INJ] + X[K.A_SRC]
        m_out = X[K.A_BB:K.A_BB + 3].sum() + ovf_e[:3].sum()
        # per stream: in from the boundaries (intake, exhaust far field, DI, burned-gas
        # source), out through the exhaust far field and blowby (nothing leaves at the
        # intake boundary), formed (< 0: consumed) by the conversion, change in the system
        species: dict[str, float] = {}
        formed = (-inp.afr * X[K.A_BURN], -X[K.A_BURN], (1.0 + inp.afr) * X[K.A_BURN])
        for nm, j in (("air", AIR), ("fuel", FUEL), ("burned", BURNED)):
            species[f"{nm}_in_kg"] = (X[K.A_IB + j] + X[K.A_EB + j] + (X[K.A_INJ] if j == FUEL else 0.0)
                                      + (X[K.A_SRC] if j == BURNED else 0.0))
            species[f"{nm}_out_kg"] = X[K.A_BB + j] + ovf_e[j]
            species[f"{nm}_formed_kg"] = formed[j]
            species[f"{nm}_change_kg"] = sum(X[b + j] - x0[b + j] for b in blocks)
        # intake side (pipe store + upstream store + flow through the pipe); exact with
        # constant boundary pressure (a pressure trace adds V dp)
        dh_int = sum(X[b + 4] - x0[b + 4] for b in (K.INT, K.UPS, *_runner_blocks(inp)))
        h_cyl_in = X[K.A_IVF + 1] + X[K.A_EVR + 1] + X[K.A_INJ + 1] + (
            X[K.A_SRC + 1] if info["srcmode"] != K.SRC_INT_BACKFLOW else 0.0)
        h_cyl_out = X[K.A_IVR + 1] + X[K.A_EVF + 4] + X[K.A_BB + 4]
        dU = X[K.CYL + 4] - x0[K.CYL + 4]
        fuel_energy = X[K.A_BURN] * g.lhv_j_kg
        balance = dict(
            mass_in_kg=m_in, mass_out_kg=m_out, mass_change_kg=m1_sys - m0_sys,
            mass_residual_rel=(m1_sys - m0_sys - (m_in - m_out)) / m_trap_ivc,
            mass_in_out_rel=(m_in - m_out) / m_trap_ivc,
            work_j=X[K.A_W], work_trace_j=float(np.trapezoid(p, V)), q_wall_cyl_j=X[K.A_QC],
            q_int_pipe_j=X[K.A_QI], q_int_port_flow_j=X[K.A_QP], q_exh_pipe_j=X[K.A_QE],
            h_int_boundary_in_j=X[K.A_IB + 4], h_int_valve_fwd_j=X[K.A_IVF + 1], h_int_valve_rev_j=X[K.A_IVR + 1],
            dh_int_stores_j=dh_int, m_int_valve_fwd_kg=X[K.A_IVF], m_int_valve_rev_kg=X[K.A_IVR],
            m_int_overflow_kg=ovf_i[:3].sum(), m_int_upstream_store_kg=X[K.UPS:K.UPS + 3].sum(),
            m_int_runner_burned_kg=_runner_burned(X),
            # exhaust side (pipe / runner stores): enthalpy in from the valve and the far field, out to
            # the cylinder and the far field; with a constant P_exh dH of the stores = in - out + q_exh_pipe_j
            dh_exh_stores_j=sum(X[b + 4] - x0[b + 4] for b in _exhaust_blocks(inp)),
            h_exh_valve_fwd_j=X[K.A_EVF + 4], h_exh_valve_rev_j=X[K.A_EVR + 1], h_exh_far_in_j=X[K.A_EB + 4],
            h_exh_far_out_j=ovf_e[4],
            m_exh_valve_rev_kg=X[K.A_EVR],
            # the intake port wall's heat to the port fuel's wall film (inside h_int_boundary_in_j)
            q_port_film_j=X[K.A_IB:K.A_IB + 3].sum() * fc.q_film_j_kg,
            **species, h_cyl_in_j=h_cyl_in, h_cyl_out_j=h_cyl_out,
            du_cyl_j=dU, fuel_energy_j=fuel_energy, fuel_burned_kg=X[K.A_BURN],
            energy_residual_rel=(dU - (h_cyl_in - h_cyl_out - X[K.A_W] - X[K.A_QC])) / fuel_energy
            if fuel_energy > 0 else float("nan"),
        )
        if air_in <= 0.0:
            diag.append("no net fresh air enters (flow runs from exhaust to intake): operating point not viable")
        w0 = e.polyc_start_deg
        if info["idx_ivc"] < len(th) and th[info["idx_ivc"]] > ((w0 + 360.0) % 720.0) - 360.0:
            diag.append(f"IVC ({th[info['idx_ivc']]:.1f} deg) lies inside/after the polyC window start "
                        f"({w0:.0f} deg): polyC includes valve flow")
        if not converged:
            diag.append(f"not cyclically converged: residual {resid:.2e} > tol {tol:.1e} after {cycles} cycles")
        return SimResult(
            theta_deg=th.copy(), p_pa=p, t_k=tr[K.T_T].copy(), v_m3=V.copy(), m_kg=tr[K.T_M].copy(),
            mdot_int_kg_s=tr[K.T_MDI].copy(), mdot_exh_kg_s=tr[K.T_MDE].copy(),
            t_exh_port_k=tr[K.T_TEP].copy(), burned_fraction=tr[K.T_YB].copy(),
            m_air_kg=m_air, m_fuel_kg=m_fuel, m_resid_kg=m_resid, m_egr_kg=m_egr, m_trap_kg=m_trap,
            rgf=m_resid / m_trap, rgf_no_fuel=m_resid / (m_trap - m_fuel), t_ivc_k=ivc[5], p_ivc_pa=ivc[6],
            theta_ivc_deg=float(th[info["idx_ivc"]]), airflow_kg_s=air_in / cyc_s, fuel_flow_kg_s=fuel_in / cyc_s,
            t_exh_gas_k=t_exh_gas, t_exh_valve_k=t_exh_valve, t_exh_tc_k=t_tc, polyc=polyc,
            imep_gross_pa=imep_g, imep_net_pa=imep_n, volumetric_efficiency=ve, converged=converged,
            cycles=cycles, cyc_residual=resid, tolerance=tol, state=st, balance=balance, wall_time_s=wall,
            diagnostics=diag, m_burned_ivc_kg=float(ivc[2]), m_trap_ivc_kg=float(m_trap_ivc))

    def _tc_probe_gas(self, inp, tr, par, dt: float, a_port: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gas temperature, velocity and density at the thermocouple, the engine file's distance
        downstream of the valve: cylinder gas pushed into the exhaust pipe as a plug, cooling to
        the port wall at the pipe's h (x ht_mult_exh_pipe) all cycle (the mixed imaginary pipe
        would show the bead the blowdown gas at once, before the gas that sat in front of it)."""
        d = float(par[K.Q_DE_PORT])
        md = tr[K.T_MDE]
        p_over_r = tr[K.T_RHOEP] * tr[K.T_TEP]
        cp = tr[K.T_CPEP]
        h = np.array([inp.ht_mult_exh_pipe * pipe_h(abs(m), d, t, c, par[K.Q_HMIN])
                      for m, t, c in zip(md, tr[K.T_TEP], cp)])
        t_gas = plug_flow_probe_gas(md, tr[K.T_T], p_over_r, cp, h, inp.t_wall_exh_port_k, float(par[K.Q_TE]), d,
                                    float(self.engine.thermocouple.from_valve_m), dt)
        rho = p_over_r / t_gas
        return t_gas, np.abs(md) / (rho * a_port), rho


def _intake_model(inp: SimInputs) -> tuple[int, bool]:
    """What a state's runner blocks mean: (cells, inertia) of a resolved input."""
    return int(inp.int_runner_cells or 0), bool(inp.int_runner_inertia)


def _runner_blocks(inp: SimInputs) -> tuple[int, ...]:
    """State indices of the intake runner cells in use."""
    return tuple(K.RUN + K.NB * k for k in range(inp.int_runner_cells or 0))


def _tc_cell(e: EngineConfig, inp: SimInputs, v_exh_m3: float, d_exh_m: float) -> int:
    """The exhaust runner cell the thermocouple sits in: with the engine file's
    thermocouple.from_valve_m, the cell at that distance along a runner of the exhaust-pipe
    volume and diameter (the last one beyond its end); else, and for the mixed pipe, cell 0."""
    x = e.thermocouple.from_valve_m
    n = inp.exh_runner_cells or 1
    if x is None or n <= 1:
        return 0
    length = v_exh_m3 / (0.25 * np.pi * d_exh_m ** 2)
    return int(min(n - 1, np.floor(x / (length / n))))


def _tc_cell_and_far_mult(e: EngineConfig, inp: SimInputs, v_exh_m3: float, d_exh_m: float) -> tuple[int, float]:
    """(the thermocouple's runner cell, the HT multiplier of the runner cells beyond it). With
    exh_runner_ht_near_only: cell 0 (the near-valve cell) and the correlation's own h (1.0), so
    that the fitted ht_mult_exh_pipe acts on the near-valve cell alone; else _tc_cell and
    ht_mult_exh_runner_far (None: ht_mult_exh_pipe)."""
    if inp.exh_runner_ht_near_only or inp.exh_ht_mult_bead_only:
        return 0, 1.0
    far = inp.ht_mult_exh_pipe if inp.ht_mult_exh_runner_far is None else inp.ht_mult_exh_runner_far
    return _tc_cell(e, inp, v_exh_m3, d_exh_m), far


def _exhaust_blocks(inp: SimInputs) -> tuple[int, ...]:
    """State indices of the exhaust pipe / runner cells in use (cell 0 = EXH)."""
    return (K.EXH, *(K.EXR + K.NB * (k - 1) for k in range(1, inp.exh_runner_cells or 1)))


def _runner_burned(X: np.ndarray) -> float:
    """Burned-gas mass in the intake runner cells, kg (0 for the mixed pipe)."""
    return float(sum(X[K.RUN + K.NB * k + 2] for k in range(K.NCELL_MAX)))


def _common_lash(e: EngineConfig) -> float | None:
    """The nominal lash shared by every cam of the engine (m), else None."""
    lashes = {c.lash_m for vs in (e.intake, e.exhaust) for c in vs.cams.values()}
    return lashes.pop() if len(lashes) == 1 else None


def _tc_gas_between_pulses(t_gas: np.ndarray, empty: np.ndarray, rho: np.ndarray, cp: np.ndarray,
                           t_wall: float, h: float, d: float, dt: float) -> np.ndarray:
    """Gas temperature at the exhaust thermocouple over the cycle: where the imaginary pipe's
    store is empty (``empty``) the gas there is at rest and loses heat to the wall at h
    (W/m^2/K; pipe of diameter d, so 4 h / (rho cp d) per second), starting from the state
    it had when the flow stopped; elsewhere ``t_gas``. Periodic over the cycle."""
    out = np.asarray(t_gas, dtype=float).copy()
    n = out.size
    if h <= 0.0 or not np.any(empty) or np.all(empty):
        return out
    start = int(np.argmin(empty))          # a sample with a stored (flowing) pipe gas
    t_now = out[start]
    for j in range(1, n + 1):
        i = (start + j) % n
        if empty[i]:
            k = 4.0 * h / (rho[i] * cp[i] * d)
            t_now = t_wall + (t_now - t_wall) * np.exp(-k * dt)
            out[i] = t_now
        else:
            t_now = out[i]
    return out


def _periodic_trace(theta_src: np.ndarray | None, values: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Interpolate a 720-periodic crank-angle trace onto theta."""
    v = np.asarray(values, dtype=float)
    if theta_src is None:
        raise ValueError("a boundary pressure trace needs trace_theta_deg")
    t = np.asarray(theta_src, dtype=float)
    if t.shape != v.shape or t.size < 8 or not np.all(np.isfinite(v)):
        raise ValueError("trace_theta_deg and the pressure trace must be finite arrays of equal length >= 8")
    tm = (t + 360.0) % 720.0 - 360.0
    order = np.argsort(tm)
    return np.interp(theta, tm[order], v[order], period=720.0)


def _cyc_int(p: np.ndarray, V: np.ndarray, th: np.ndarray, a: float, b: float) -> float:
    sel = (th >= a - 1e-9) & (th <= b + 1e-9)
    return float(np.trapezoid(p[sel], V[sel]))


def _fresh_y(inp: SimInputs) -> np.ndarray:
    egr = inp.egr_fraction
    if inp.injection == "di":
        return np.array([1.0 - egr, 0.0, egr])
    return np.array([(1.0 - egr) * inp.afr / (1.0 + inp.afr), (1.0 - egr) / (1.0 + inp.afr), egr])


def _validate(inp: SimInputs) -> None:
    def pos(name: str) -> None:
        v = getattr(inp, name)
        if not (v is not None and np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite positive number, got {v!r}")

    for nm in ("rpm", "p_int_pa", "t_int_k", "p_exh_pa", "afr", "burn_10_90_deg", "t_wall_cyl_k",
               "t_wall_head_k", "t_wall_piston_k", "t_wall_int_port_k", "t_wall_exh_port_k"):
        pos(nm)
    for nm in ("ht_mult_cyl", "ht_mult_exh_pipe", "ht_mult_int_pipe", "cd_low_lift_scale_int",
               "cd_low_lift_scale_exh", "backflow_area_scale_int", "backflow_area_scale_exh"):
        v = getattr(inp, nm)
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{nm} must be >= 0, got {v!r}")
    v = inp.ht_mult_exh_runner_far
    if v is not None and not (np.isfinite(v) and v >= 0):
        raise ValueError(f"ht_mult_exh_runner_far must be >= 0 when given, got {v!r}")
    if (inp.exh_runner_ht_near_only or inp.exh_ht_mult_bead_only) and v is not None:
        raise ValueError("exh_runner_ht_near_only sets the runner's far cells to the correlation's h: "
                         "ht_mult_exh_runner_far must be None with it")
    for nm in ("int_pipe_volume_m3", "exh_pipe_volume_m3", "int_port_diameter_m", "exh_port_diameter_m",
               "t_wall_int_runner_far_k"):
        v = getattr(inp, nm)
        if v is not None and not (np.isfinite(v) and v > 0):
            raise ValueError(f"{nm} must be > 0 when given, got {v!r}")
    v = inp.int_plenum_mix_volume_m3
    if v is not None and not (np.isfinite(v) and v >= 0):
        raise ValueError(f"int_plenum_mix_volume_m3 must be >= 0 (m^3) when given, got {v!r}")
    ne = inp.exh_runner_cells
    if not (isinstance(ne, (int, np.integer)) and not isinstance(ne, bool) and 1 <= ne <= K.NECELL_MAX):
        raise ValueError(f"exh_runner_cells must be an integer 1..{K.NECELL_MAX}, got {ne!r}")
    nc = inp.int_runner_cells
    if not (isinstance(nc, (int, np.integer)) and 0 <= nc <= K.NCELL_MAX):
        raise ValueError(f"int_runner_cells must be an integer 0..{K.NCELL_MAX}, got {nc!r}")
    if inp.int_runner_inertia and nc < 2:
        raise ValueError(f"int_runner_inertia needs int_runner_cells >= 2, got {nc!r}")
    if not 0.0 <= inp.egr_fraction < 1.0:
        raise ValueError(f"egr_fraction must be in [0, 1), got {inp.egr_fraction}")
    if not 0.0 <= inp.blowby_fraction < 0.2:
        raise ValueError(f"blowby_fraction must be in [0, 0.2), got {inp.blowby_fraction}")
    if not 0.0 < inp.combustion_efficiency <= 1.0:
        raise ValueError(f"combustion_efficiency must be in (0, 1], got {inp.combustion_efficiency}")
    if not 50.0 <= inp.rpm <= 12000.0:
        raise ValueError(f"rpm {inp.rpm} outside 50..12000")
    if not -60.0 <= inp.ca50_deg <= 80.0:
        raise ValueError(f"ca50_deg {inp.ca50_deg} outside -60..80 deg after firing TDC")
    if inp.resid_mode not in RESID_MODES:
        raise ValueError(f"resid_mode must be one of {RESID_MODES}, got {inp.resid_mode!r}")
    if not inp.resid_mode.startswith("a_") and inp.resid_source_kg != 0.0:
        raise ValueError(f"resid_source_kg is only used by the a_* modes, got mode {inp.resid_mode!r}")
    if inp.resid_mode not in ("b", "bc") and (inp.backflow_area_scale_int != 1.0 or inp.backflow_area_scale_exh != 1.0):
        raise ValueError(f"backflow area scales are only used by modes b/bc, got mode {inp.resid_mode!r}")
    if inp.injection not in ("pfi", "di"):
        raise ValueError(f"injection must be 'pfi' or 'di', got {inp.injection!r}")
    if inp.injection == "pfi":
        if inp.port_fuel_model not in PORT_FUEL_MODELS:
            raise ValueError(f"port_fuel_model must be one of {PORT_FUEL_MODELS}, got {inp.port_fuel_model!r}")
        fw = inp.wall_film_fraction
        if inp.port_fuel_model == "film" and not (fw is not None and 0.0 <= fw <= 1.0):
            raise ValueError(f"wall_film_fraction must be in [0, 1] with the film model, got {fw!r}")
