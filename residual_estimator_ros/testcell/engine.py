"""Multi-cylinder engine with 1-D wave action: the simulated test cell's plant.

Layout (all pipes 1-D, all junctions 0-D volumes):
  source reservoir (ambient or boost) -> inlet duct -> throttle -> plenum
  -> one runner per cylinder -> intake valves -> cylinder -> exhaust valves
  -> one runner per cylinder (its own length if the test-cell file gives one per
  cylinder) -> collector (one per exhaust group; with several groups a downpipe
  each into a merge volume) -> tailpipe -> back-pressure restriction -> ambient sink.
Gas, valve flow, valve lift / Cd, geometry, Woschni and Wiebe are the physics
core's; the boundary pressures come from the pipes (nothing is held constant
at the valves). Controllers adjust throttle (or boost pressure), fuel and,
when asked, the exhaust restriction between cycles until the operating point
is met and the engine is cyclically converged.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..paths import config_dir
from ..physics.combustion import Wiebe
from ..physics.engine_config import EngineConfig, load_engine
from . import kernel as K
from . import layout as L
from .cases import OperatingPoint
from .config import BurnDilutionModel, NmepControl, TestCellConfig, TruthSubModel
from .controllers import (Actuators, BackPressureController, BoostController, CycleObservation,
                          FuelController, LoadByMapController, MapRamp, MapSetpoint, ThrottleController,
                          A_THROTTLE_MIN_M2, air_orifice_flux)
from .gasmix import LIQUID_FUEL, GasTables, mix_e_cv, tables_from_physics
from .pipe1d import NPF, NW_BUF, PipeNetwork, PipeSpec, conserved_from, sweep_scratch

TESTCELL_DIR = config_dir() / "testcell"   # see paths.config_dir(); looked up again at call time
TABLE_STEP_DEG = 0.1   # crank resolution of valve-area and volume tables
N_STUCK_STOP = 12      # cycles at a throttle stop short of the MAP target (or without work) that end a run
TRACE_NAMES = ("p_pa", "t_k", "m_kg", "mdot_int_kg_s", "mdot_exh_kg_s", "p_int_port_pa", "p_exh_port_pa",
               "t_exh_tc_gas_k", "u_exh_tc_m_s", "xb", "rho_exh_tc_kg_m3", "cp_exh_tc_j_kgk")


XB_FLAME_LIMIT = (1.0 / 2.06) ** (1.0 / 0.77)   # burned-gas fraction where 1 - 2.06 x^0.77 = 0 (0.391)


def burn_dilution_factor(x_b: float) -> float:
    """Metghalchi-Keck dilution factor of the laminar flame speed, S_L(x_b) / S_L(0) =
    1 - 2.06 x_b^0.77 (Rhodes and Keck 1985; Heywood 1988, ch. 9), x_b the burned-gas mass
    fraction of the unburned charge; negative beyond XB_FLAME_LIMIT (no flame)."""
    return 1.0 - 2.06 * max(float(x_b), 0.0) ** 0.77


@dataclass
class CycleResult:
    """Per engine cycle results (SI; per-cylinder arrays are ordered by cylinder number 1..N)."""

    cycle: int
    m_air_kg: np.ndarray
    m_fuel_kg: np.ndarray
    m_resid_kg: np.ndarray
    m_trap_kg: np.ndarray
    rgf: np.ndarray
    rgf_no_fuel: np.ndarray
    p_ivc_pa: np.ndarray
    t_ivc_k: np.ndarray
    nmep_pa: np.ndarray
    gimep_pa: np.ndarray
    fuel_kg: np.ndarray
    blowby_kg: np.ndarray
    int_backflow_kg: np.ndarray
    exh_backflow_kg: np.ndarray
    airflow_kg_s: float
    fuel_flow_kg_s: float
    map_pa: float
    pexh_pa: float
    t_int_k: float
    mass_in_kg: float
    mass_out_kg: float
    storage_change_kg: float
    exhaust_y: np.ndarray           # mass fractions [air, fuel, burned] of the tailpipe outflow
    cycle_time_s: float
    steps: int
    # energy balance of the whole engine over the cycle (J): what the reservoirs and injectors
    # put in, what the tailpipe and the blowby take out, the piston work, the net wall heat
    # into the gas (pipes, plenum, collector minus cylinders and crevices), the change held
    energy_in_j: float = math.nan
    energy_out_j: float = math.nan
    work_j: float = math.nan
    heat_to_gas_j: float = math.nan
    storage_energy_change_j: float = math.nan
    # of heat_to_gas_j: what the port wall gives its fuel film (evaporation and heating, J; 0
    # without port injection or with port_fuel_model cell_temperature); of energy_in_j: the
    # enthalpy the injected fuel brings (J, liquid at t_fuel_k with the film model)
    film_heat_j: float = math.nan
    fuel_energy_in_j: float = math.nan
    # Wiebe mass fraction burned when the cylinder opened (EVO), per cylinder: 1 for a complete
    # burn, < 1 for a partial burn, 0 at a misfire (the dilution-limited burn; ~0.999 otherwise)
    burn_fraction: np.ndarray | None = None

    @property
    def energy_balance_error_j(self) -> float:
        """in - out - work + heat - storage change: zero for a conservative engine (J)."""
        return (self.energy_in_j - self.energy_out_j - self.work_j + self.heat_to_gas_j
                - self.storage_energy_change_j)


@dataclass
class RunResult:
    """Outcome of run_to_convergence: last cycle's truth and traces plus convergence history."""

    op: OperatingPoint
    converged: bool
    cycles: int
    convergence: dict[str, float]
    history: list[dict[str, float]]
    last: CycleResult
    traces: dict[str, np.ndarray]       # per-cylinder traces (ncyl, nrec) on theta_deg
    engine_traces: dict[str, np.ndarray]
    theta_deg: np.ndarray
    controls: dict[str, float]
    wall_time_s: float
    message: str = ""

    @property
    def rgf_true(self) -> float:
        """Engine-mean RGF: total residual over total trapped mass (fraction)."""
        return float(self.last.m_resid_kg.sum() / self.last.m_trap_kg.sum())


@dataclass
class _Run:
    """One run_to_convergence call: its targets, set-point, controllers and history."""

    op: OperatingPoint
    max_cycles: int
    nmep_fuel: bool                 # fuel (not throttle or AFR) meets the load target
    afr: float                      # requested AFR
    sig50: float                    # CCV sigmas (deg) drawn per cycle when ccv
    sigd: float
    ccv: bool
    progress: bool
    sp: MapSetpoint
    map_final: float | None         # MAP the run must end at (None: not controlled or set by the load)
    load_t: float | None            # load target (gross IMEP if given, else NMEP)
    load_by_throttle: bool
    ramp: MapRamp | None
    throttle: ThrottleController
    boost: BoostController
    load: LoadByMapController | None
    fuel: FuelController
    back_pressure: BackPressureController | None
    history: list[dict[str, float]] = field(default_factory=list)
    prev: CycleResult | None = None     # last valid cycle (for the cycle-to-cycle changes)
    last: CycleResult | None = None
    converged: bool = False
    stopped_early: bool = False
    n_stuck: int = 0                # cycles in a row at a throttle stop short of the target, or without work

    def controllers(self) -> list[Any]:
        """The active controllers in update order: MAP (throttle / boost), load cascade, fuel, P_exh."""
        return [c for c in (self.throttle, self.boost, self.load, self.fuel, self.back_pressure) if c is not None]


class MultiCylinderEngine:
    """The simulated engine on the test bed. Build with :meth:`from_config`."""

    def __init__(self, eng: EngineConfig, cell: TestCellConfig | dict[str, Any], dx_m: float | None = None,
                 rec_step_deg: float = 0.1, verbose: bool = False, truth: str | None = None,
                 shared_sub_models: tuple[str, ...] | None = None) -> None:
        """cell: the test-cell configuration (a parsed YAML mapping is checked and converted);
        truth: "independent" or "shared" (None: the test-cell file's ``truth``);
        shared_sub_models: independent truth only, the sub-models (TruthSubModel values) that
        run the shared version (None: the file's ``independent_truth.shared_sub_models``)."""
        self.eng = eng
        self.cell = cell if isinstance(cell, TestCellConfig) else TestCellConfig.from_dict(cell)
        cell = self.cell
        # which cylinder sub-models the truth runs: "independent" (the test cell's own, see
        # IndependentTruth) or "shared" (the estimator's: Woschni, fixed-fraction blowby,
        # the engine file's Cd and wall temperatures, intake temperature at the air box)
        self.truth = IndependentTruth.resolve(truth or cell.truth.value)
        if shared_sub_models is not None and self.truth != "independent":
            raise ValueError("shared_sub_models applies to the independent truth only")
        self.indep = IndependentTruth.from_cell(cell, shared_sub_models) if self.truth == "independent" else None
        self.ncyl = eng.n_cylinders
        self.dx_m = float(dx_m if dx_m is not None else cell.grid.dx_m)
        self.cfl = cell.grid.cfl
        self.dphi_max = cell.grid.dphi_max_deg
        if not 0.01 <= rec_step_deg <= 1.0 or abs(720.0 / rec_step_deg - round(720.0 / rec_step_deg)) > 1e-9:
            raise ValueError(f"rec_step_deg must divide 720 and lie in [0.01, 1], got {rec_step_deg}")
        self.rec_step = float(rec_step_deg)
        self.nrec = int(round(720.0 / rec_step_deg))
        self.verbose = verbose
        # throttle step with the secant exponent of the engine's flow against MAP (False: speed-density);
        # runs with a MAP target only: under the load cascade the set-point moves every cycle and the
        # secant measured slower there (GDI development set, docs/results/testcell_kernel_speed.md)
        self.throttle_secant = True
        self.ramp_ends_on_firing = True   # the MAP ramp ends at the first valid cycle that does work
        # throttle step with a steady flow exponent: a callable (engine config, op, MAP, P_exh, AFR,
        # intake T) -> object with n_eng and airflow_kg_s (one cylinder) or None, e.g.
        # physics.flow_sensitivity.core_flow_exponent (handed in: the test cell does not import the core)
        self.throttle_flow_model: Callable[..., Any] | None = None
        self.throttle_core_area = False   # with throttle_flow_model: first area from its airflow
        self.last_core_n: float | None = None   # the exponent the last run's throttle loop used
        self.p_amb = cell.ambient.p_pa
        self.t_amb = cell.ambient.t_k
        if sorted(eng.firing_order) != list(range(1, self.ncyl + 1)):
            raise ValueError(f"firing order {eng.firing_order} is not a permutation of 1..{self.ncyl}")
        self._build_network()

    # ------------------------------------------------------------------ set-up
    @classmethod
    def from_config(cls, engine: str, testcell: str | Path | None = None, single_cylinder: bool = False,
                    **kw: Any) -> "MultiCylinderEngine":
        """Engine file config/engines/<engine>.yaml plus test-cell file config/testcell/<engine>.yaml.

        single_cylinder: one cylinder of the engine with its own runners, the plenum, collector
        and tailpipe restriction scaled to one cylinder's flow (a cheap sub-configuration
        for tests and studies; wave action in its runners is kept). Caveat: its plenum (1/N
        of the volume) pumps with the single cylinder, so the port pressure at overlap sits
        well above the mean MAP; high-overlap points re-breathe far less exhaust than in the
        full engine (case 8: RGF 0.15 vs 0.79). Use the full engine for truth values. With the
        runners cut to the core's imaginary pipes and very large plenum / collector it agrees
        with physics.SingleCylinderSim (test/testcell/test_vs_core.py)."""
        import dataclasses

        eng = load_engine(engine)
        p = Path(testcell) if testcell else config_dir() / "testcell" / f"{eng.name}.yaml"
        if not p.is_file():
            raise FileNotFoundError(f"test-cell file {p} not found")
        cell = TestCellConfig.load(p)
        if single_cylinder and eng.n_cylinders > 1:
            cell = cell.scaled_to_one_cylinder(eng.n_cylinders)
            eng = dataclasses.replace(eng, n_cylinders=1, firing_order=(1,))
        return cls(eng, cell, **kw)

    def _build_network(self) -> None:
        c, n = self.cell, self.ncyl
        groups = c.exhaust_groups(n)
        if sorted(x for g in groups for x in g) != list(range(1, n + 1)):
            raise ValueError(f"exhaust.groups {groups} must hold every cylinder 1..{n} once")
        self.groups = groups
        ng = len(groups)
        colls = [f"collector{j + 1}" for j in range(ng)]
        vols = [f"cyl{k + 1}" for k in range(n)] + ["plenum"] + colls + (["merge"] if ng > 1 else []) \
            + ["source", "sink"]
        self.vol_index = {v: i for i, v in enumerate(vols)}
        self.i_plen, self.i_coll = n, n + 1
        ir, er = c.intake.runner, c.exhaust.runner
        du, tp = c.intake.inlet_duct, c.exhaust.tailpipe
        pipes = [PipeSpec("inlet", du.length_m, du.d_in_m, du.d_out_m, du.t_wall_k, "source", "plenum")]
        for k in range(n):
            pipes.append(PipeSpec(f"int{k + 1}", ir.length_m, ir.d_in_m, ir.d_out_m, ir.t_wall_in_k,
                                  "plenum", f"cyl{k + 1}", ir.friction_mult, ir.ht_mult))
        grp_of = {cyl: j for j, g in enumerate(groups) for cyl in g}
        by = c.exhaust.runner_length_by_cylinder_m
        if by is not None and len(by) != n:
            raise ValueError(f"test-cell config {c.source}: exhaust.runner_length_by_cylinder_m has {len(by)} "
                             f"values, the engine has {n} cylinders")
        for k in range(n):
            pipes.append(PipeSpec(f"exh{k + 1}", c.exhaust.runner_length_m(k + 1), er.d_in_m, er.d_out_m,
                                  er.t_wall_in_k, f"cyl{k + 1}", colls[grp_of[k + 1]], er.friction_mult, er.ht_mult))
        if ng > 1:
            dp, mg = c.exhaust.downpipe, c.exhaust.merge
            if dp is None or mg is None:
                raise ValueError(f"test-cell config {c.source}: exhaust.downpipe and exhaust.merge are required "
                                 f"with {ng} exhaust groups")
            for j in range(ng):
                pipes.append(PipeSpec(f"down{j + 1}", dp.length_m, dp.d_in_m, dp.d_out_m, dp.t_wall_k,
                                      colls[j], "merge"))
        pipes.append(PipeSpec("tail", tp.length_m, tp.d_in_m, tp.d_out_m, tp.t_wall_k,
                              "merge" if ng > 1 else colls[0], "sink"))
        self.net = net = PipeNetwork(pipes, self.dx_m, self.vol_index)
        # wall temperature varies linearly along runners (plenum/port, port/collector)
        for k in range(n):
            for name, t0, t1 in ((f"int{k + 1}", ir.t_wall_in_k, ir.t_wall_out_k),
                                 (f"exh{k + 1}", er.t_wall_in_k, er.t_wall_out_k)):
                j = net.pipe_index(name)
                c0, nn = net.pipe_c0[j], net.pipe_n[j]
                net.twc[c0:c0 + nn] = np.linspace(t0, t1, nn + 2)[1:-1]
        nc = net.n_cells
        self.q = np.zeros((nc, 5))
        self.Tc = np.full(nc, 300.0)
        self.W = np.zeros((NW_BUF, nc))   # primitive record, a row per quantity (pipe1d.NW)
        self.scr = sweep_scratch(nc)   # pipes_step's face states and fluxes
        self.endF = np.zeros((2 * len(pipes), 5))
        self.src = np.zeros((nc, 5))
        self.end_aout = np.zeros(2 * len(pipes))
        self.end_ain = np.zeros(2 * len(pipes))
        self.end_pf = np.zeros((2 * len(pipes), NPF))   # end solver's warm start (pipe1d.end_flux)
        nv = len(vols)
        self.vm = np.zeros((nv, 3))
        self.vU = np.zeros(nv)
        self.vV = np.ones(nv)
        self.vT = np.full(nv, 300.0)
        self.vfixed = np.zeros(nv, dtype=np.int64)
        self.vfixed[self.vol_index["source"]] = 1
        self.vfixed[self.vol_index["sink"]] = 1
        self.vhA = np.zeros(nv)
        self.vtw = np.full(nv, 300.0)
        pl = c.intake.plenum
        self.vV[self.i_plen] = pl.volume_m3
        self.vhA[self.i_plen] = pl.h_a_w_k
        self.vtw[self.i_plen] = pl.t_wall_k
        self.exh_vols = [self.vol_index[v] for v in colls] + ([self.vol_index["merge"]] if ng > 1 else [])
        for v, vol in [(v, c.exhaust.collector) for v in colls] + ([("merge", mg)] if ng > 1 else []):
            i = self.vol_index[v]
            self.vV[i] = vol.volume_m3
            self.vhA[i] = vol.h_a_w_k
            self.vtw[i] = vol.t_wall_k
        self.vol_st = np.zeros((nv, L.NVS))
        # open ends (junctions) have the full pipe area as orifice
        for e in range(len(net.end_vol)):
            pk = e // 2
            a = net.aLc[net.pipe_c0[pk]] if e % 2 == 0 else net.aRc[net.pipe_c0[pk] + net.pipe_n[pk] - 1]
            self.end_aout[e] = self.end_ain[e] = a
        vcell = net.areac * net.dxc
        self.v_intake = float(self.vV[self.i_plen] + sum(
            vcell[net.pipe_c0[j]:net.pipe_c0[j] + net.pipe_n[j]].sum()
            for j in range(len(pipes)) if pipes[j].name.startswith("int")))
        self.e_throttle = 2 * net.pipe_index("inlet") + 1
        self.e_restr = 2 * net.pipe_index("tail") + 1
        thr = c.intake.throttle
        self.a_throttle_max = thr.cd * 0.25 * math.pi * thr.bore_m ** 2
        self.a_restr = c.exhaust.restriction_area_m2
        # the back-pressure controller can open the restriction no further than the tailpipe's
        # own exit: below the back pressure of the open exhaust a P_exh target is unreachable
        self.a_restr_max = 0.25 * math.pi * c.exhaust.tailpipe.d_out_m ** 2
        # geometry tables (cylinder-local crank angle)
        g = self.eng.geometry
        self.theta_tab = np.arange(0.0, 720.0 + 0.5 * TABLE_STEP_DEG, TABLE_STEP_DEG)
        v, _dv, al = g.arrays(self.theta_tab)
        self.vtab, self.altab = v, al
        # cylinder parameters
        self.cs = np.zeros((n, L.NCS))
        self.cpar = np.zeros((n, L.NCPAR))
        fo = list(self.eng.firing_order)
        for k in range(n):
            self.cpar[k, L.C_OFF] = fo.index(k + 1) * 720.0 / n
            self.cpar[k, L.C_INT_END] = 2 * net.pipe_index(f"int{k + 1}") + 1
            self.cpar[k, L.C_EXH_END] = 2 * net.pipe_index(f"exh{k + 1}")
            li = ir.length_m
            self.cpar[k, L.C_PORT_CELL] = net.cell_at(f"int{k + 1}", li - c.intake.injector_from_valve_m)
            self.cpar[k, L.C_PINT_CELL] = net.cell_at(f"int{k + 1}", li - c.intake.transducer_from_valve_m)
            self.cpar[k, L.C_PEXH_CELL] = net.cell_at(f"exh{k + 1}", c.exhaust.transducer_from_valve_m)
            self.cpar[k, L.C_TC_CELL] = net.cell_at(f"exh{k + 1}", c.exhaust.thermocouple_from_valve_m)
            self.cpar[k, L.C_BORE] = g.bore_m
            self.cpar[k, L.C_VD] = g.displacement_m3
            ah, ap = g.fixed_wall_area_m2
            self.cpar[k, L.C_AHEAD] = ah
            self.cpar[k, L.C_APIST] = ap
            th = self.eng.thermal
            self.cpar[k, L.C_TLINER] = th["t_wall_cyl_k"]
            self.cpar[k, L.C_THEAD] = th["t_wall_head_k"]
            self.cpar[k, L.C_TPIST] = th["t_wall_piston_k"]
            self.cpar[k, L.C_HTM] = 1.0
            # cylinder sub-model choices (layout.CylHeatTransfer / CylBlowby)
            self.cpar[k, L.C_HT_MODEL] = L.CylHeatTransfer.WOSCHNI
            self.cpar[k, L.C_BB_MODEL] = L.CylBlowby.PRESSURE_PROPORTIONAL
            self.cpar[k, L.C_PCRANK] = self.eng.crankcase_pressure_pa
            if self.indep is not None:
                self.indep.set_cylinder(self.cpar[k], g)
        self.ctr = np.zeros((n, L.NCH, self.nrec))
        self.ctr_done = np.zeros((n, L.NCH, self.nrec))
        self.done = np.zeros((n, L.NCS))
        self.etr = np.zeros((L.NECH, self.nrec))
        self.chv_old = np.zeros((n, L.NCH))
        self.ech_old = np.zeros(L.NECH)
        self.rec_next = np.zeros(n, dtype=np.int64)
        self.meta = np.zeros(4)
        self.eacc = np.zeros(L.NEACC)
        self.phi = 360.0
        self.cycle = 0
        self.gas: GasTables | None = None
        self.act: Actuators | None = None     # set by the first (fresh) run, kept for warm starts
        self._op_key: tuple | None = None
        self.rng = np.random.default_rng(0)

    # ------------------------------------------------------------------ state
    def _set_gas(self, afr: float) -> None:
        self.gas = tables_from_physics(afr, self.eng.fuel)
        self.gpack = self.gas.pack()
        self.afr_tables = afr
        self.cpar[:, L.C_AFR_TAB] = afr

    def _retable(self, afr: float) -> None:
        """Switch the burned-gas composition to a new AFR keeping every temperature (controller
        phase only: the energy of the burned gas present changes with its composition)."""
        self._set_gas(afr)
        par, R, cvt, et = self.gpack
        for i in range(self.net.n_cells):
            rho = self.q[i, 0]
            u = self.q[i, 1] / rho
            e, _ = mix_e_cv(self.Tc[i], self.q[i, 3] / rho, self.q[i, 4] / rho, par, cvt, et)
            self.q[i, 2] = rho * (e + 0.5 * u * u)
        for v in range(self.vm.shape[0]):
            m = self.vm[v].sum()
            if self.vfixed[v] == 0 and m > 0:
                e, _ = mix_e_cv(self.vT[v], self.vm[v, 0] / m, self.vm[v, 1] / m, par, cvt, et)
                self.vU[v] = m * e
        ef, _ = mix_e_cv(self.eng.t_fuel_k, 0.0, 1.0, par, cvt, et)
        self.cpar[:, L.C_HFUEL] = ef + R[1] * self.eng.t_fuel_k
        self._set_reservoirs()

    def _initialise(self, op: OperatingPoint, p_int: float, p_exh: float) -> None:
        """Fresh start: pipes and volumes at rest at estimated pressures."""
        par, R, cvt, et = self.gpack
        net = self.net
        for j, p in enumerate(net.pipes):
            c0, nn = net.pipe_c0[j], net.pipe_n[j]
            if p.name.startswith(("exh", "down")) or p.name == "tail":
                pr, T, ya = p_exh, 800.0, 0.0
            else:
                pr, T, ya = (p_int if p.name != "inlet" else self.act.p_source_pa), self.t_amb, 1.0
            r = ya * R[0] + (1 - ya) * R[2]
            for i in range(c0, c0 + nn):
                self.q[i] = conserved_from(pr / (r * T), 0.0, T, ya, 0.0, par, R, cvt, et)
                self.Tc[i] = T
        self._fill_volume(self.i_plen, p_int, self.t_amb, 1.0, 0.0)
        for v in self.exh_vols:
            self._fill_volume(v, p_exh, 800.0, 0.0, 0.0)
        for k in range(self.ncyl):
            self.vV[k] = float(np.interp((360.0 - self.cpar[k, L.C_OFF]) % 720.0, self.theta_tab, self.vtab))
            self._fill_volume(k, p_int, 450.0, 0.85, 0.05)
            self.cs[k, L.MIN_P] = 1e12
        self._set_reservoirs()
        self.meta[:] = 0.0
        self.end_pf[:] = 0.0
        self.cs[:, L.IVC_DONE] = 0.0
        self.cs[:, L.PDT_PREV] = 0.0
        self.phi = 360.0
        self.cycle = 0

    def _fill_volume(self, v: int, p: float, T: float, ya: float, yf: float) -> None:
        par, R, cvt, et = self.gpack
        r = ya * R[0] + yf * R[1] + (1 - ya - yf) * R[2]
        m = p * self.vV[v] / (r * T)
        self.vm[v] = [m * ya, m * yf, m * (1 - ya - yf)]
        e, _ = mix_e_cv(T, ya, yf, par, cvt, et)
        self.vU[v] = m * e
        self.vT[v] = T

    def _set_reservoirs(self) -> None:
        par, R, cvt, et = self.gpack
        for name, p, T in (("source", self.act.p_source_pa, self.t_int), ("sink", self.p_amb, self.t_amb)):
            v = self.vol_index[name]
            e, cv = mix_e_cv(T, 1.0, 0.0, par, cvt, et)
            self.vol_st[v, :8] = [p, T, R[0], (cv + R[0]) / cv, cv + R[0], 1.0, 0.0, e + R[0] * T]
            self.vT[v] = T

    def _valve_tables(self, op: OperatingPoint) -> tuple[float, float]:
        ip, ep = op.phases(self.eng)
        th = self.theta_tab
        li, self.aif, self.air_ = self.eng.intake.effective_areas(th, -ip, op.intake_cam)
        le, self.aef, self.aer = self.eng.exhaust.effective_areas(th, ep, op.exhaust_cam)
        if self.indep is not None:
            # the test cell's own flow-bench Cd: the engine file's table times its correction
            fi = self.indep.cd_factor("intake", li / self.eng.intake.diameter_m)   # 1 if shared
            fe = self.indep.cd_factor("exhaust", le / self.eng.exhaust.diameter_m)
            self.aif, self.air_, self.aef, self.aer = self.aif * fi, self.air_ * fi, self.aef * fe, self.aer * fe
        ivo, ivc = self.eng.intake_events(ip, op.intake_cam)
        evo, evc = self.eng.exhaust_events(ep, op.exhaust_cam)
        self.events = {"ivo_deg": ivo, "ivc_deg": ivc, "evo_deg": evo, "evc_deg": evc}
        self.cpar[:, L.C_PSI_IVC] = (ivc + 360.0) % 720.0
        self.cpar[:, L.C_PSI_EVO] = (evo + 360.0) % 720.0
        return ip, ep

    def _set_burn(self, op: OperatingPoint, sig_ca50: float, sig_dur: float) -> None:
        comb = self.cell.combustion
        ca50 = op.ca50_deg if op.ca50_deg is not None else comb.ca50_deg
        dur = op.burn_10_90_deg if op.burn_10_90_deg is not None else comb.burn_10_90_deg
        for k in range(self.ncyl):
            c50 = ca50 + (self.rng.normal(0.0, sig_ca50) if sig_ca50 > 0 else 0.0)
            d = max(5.0, dur + (self.rng.normal(0.0, sig_dur) if sig_dur > 0 else 0.0))
            w = Wiebe.from_ca50(c50, d, self.eng.wiebe_m)
            self.cpar[k, L.C_TH0] = w.theta0_deg
            self.cpar[k, L.C_DTH] = w.dtheta_deg
            self.cpar[k, L.C_WM] = w.m
            self.cpar[k, L.C_WA] = w.a
        self._set_burn_dilution(comb)

    def _set_burn_dilution(self, comb: Any) -> None:
        """The burn's dilution model into cpar: off (the configured duration at every dilution) or
        Metghalchi-Keck, the duration holding at comb.dilution_reference_xb (kernel._burn)."""
        if comb.burn_dilution is BurnDilutionModel.NONE:
            self.cpar[:, L.C_DIL_MODEL] = L.BurnDilution.NONE
            return
        if self.eng.fuel != "gasoline":
            raise ValueError(f"combustion.burn_dilution {comb.burn_dilution.value}: a premixed-flame (SI) model, "
                             f"not for fuel {self.eng.fuel!r}")
        f_ref = burn_dilution_factor(comb.dilution_reference_xb)
        if not f_ref > 0.0:
            raise ValueError(f"combustion.dilution_reference_xb {comb.dilution_reference_xb} must be below "
                             f"{XB_FLAME_LIMIT:.3f}, where the laminar flame speed reaches zero")
        self.cpar[:, L.C_DIL_MODEL] = (L.BurnDilution.METGHALCHI_KECK_CA50
                                       if comb.burn_dilution is BurnDilutionModel.METGHALCHI_KECK_CA50
                                       else L.BurnDilution.METGHALCHI_KECK)
        self.cpar[:, L.C_SL_REF] = f_ref

    def storage_energy(self) -> float:
        """Energy held in all pipes and non-reservoir volumes, crevices included (J; absolute
        internal energies with the heats of formation, plus the pipes' kinetic energy)."""
        vol = self.net.areac * self.net.dxc
        return float(np.sum(self.q[:, 2] * vol) + self.vU[self.vfixed == 0].sum() + self.cs[:, L.CREV_H].sum())

    def storage_mass(self) -> float:
        """Mass held in all pipes and non-reservoir volumes (kg)."""
        vol = self.net.areac * self.net.dxc
        crev = self.cs[:, L.CREV_MA:L.CREV_MB + 1].sum()   # crevice gas (independent truth)
        return float(np.sum(self.q[:, 0] * vol) + self.vm[self.vfixed == 0].sum() + crev)

    # ------------------------------------------------------------------ one cycle
    def _check_submodels(self) -> None:
        """Every cylinder's sub-model choice must be one the kernel implements."""
        for col, enum in ((L.C_HT_MODEL, L.CylHeatTransfer), (L.C_BB_MODEL, L.CylBlowby)):
            known = {int(e) for e in enum}
            bad = [int(k + 1) for k, x in enumerate(self.cpar[:, col]) if x not in known]
            if bad:
                raise ValueError(f"cylinders {bad}: {enum.__name__} {self.cpar[bad[0] - 1, col]:g} "
                                 f"is not one of {[e.name for e in enum]}")

    def _run_cycle(self) -> CycleResult:
        par, R, cvt, et = self.gpack
        self._check_submodels()
        m0, e0 = self.storage_mass(), self.storage_energy()
        self.eacc[:] = 0.0
        net = self.net
        steps = K.engine_cycle(
            K.RunSettings(float(self.phi), float(self.rpm), float(self.cfl), float(self.dphi_max),
                          float(self.rec_step), TABLE_STEP_DEG, int(self.i_plen), int(self.i_coll)),
            K.PipeGeometry(net.dxc, net.areac, net.aLc, net.aRc, net.dhc, net.twc, net.fmc, net.htc,
                           net.pipe_c0, net.pipe_n, net.end_vol),
            K.PipeState(self.q, self.Tc, self.W, self.scr, self.endF, self.src, self.end_aout,
                        self.end_ain, self.end_pf),
            K.GasArrays(par, R, cvt, et),
            K.Volumes(self.vm, self.vU, self.vV, self.vT, self.vfixed, self.vhA, self.vtw, self.vol_st),
            K.Cylinders(self.cs, self.cpar, self.vtab, self.altab, self.aif, self.air_, self.aef, self.aer),
            K.Outputs(self.eacc, self.ctr, self.ctr_done, self.done, self.etr, self.chv_old, self.ech_old,
                      self.rec_next, self.meta))
        if steps < 0 or not np.all(np.isfinite(self.q)) or not np.all(np.isfinite(self.vm)):
            th = self.meta[L.META_PHI_FAIL] - self.cpar[:, L.C_OFF]
            raise FloatingPointError(
                f"test cell diverged in cycle {self.cycle + 1} at engine angle {self.meta[L.META_PHI_FAIL]:.2f} deg "
                f"(cylinder-local angles {np.round(((th + 360) % 720) - 360, 1).tolist()}); state is invalid")
        self.phi += 720.0
        self.cycle += 1
        d = self.done
        ma, mf, mb = d[:, L.MA_IVC], d[:, L.MF_IVC], d[:, L.MB_IVC]
        mt = ma + mf + mb
        with np.errstate(invalid="ignore", divide="ignore"):
            rgf = np.where(mt > 0, mb / mt, np.nan)
            rgf_nf = np.where(ma + mb > 0, mb / (ma + mb), np.nan)
        vd = self.eng.geometry.displacement_m3
        t = self.eacc[L.E_TIME]
        snk = self.eacc[[L.E_SNK_MA, L.E_SNK_MF, L.E_SNK_MB]]
        return CycleResult(
            cycle=self.cycle, m_air_kg=ma.copy(), m_fuel_kg=mf.copy(), m_resid_kg=mb.copy(), m_trap_kg=mt,
            rgf=rgf, rgf_no_fuel=rgf_nf, p_ivc_pa=d[:, L.P_IVC].copy(), t_ivc_k=d[:, L.T_IVC].copy(),
            nmep_pa=d[:, L.WORK] / vd, gimep_pa=d[:, L.WORK_GROSS] / vd, fuel_kg=d[:, L.FUEL_IN].copy(),
            blowby_kg=d[:, L.BB_M].copy(), int_backflow_kg=d[:, L.INT_OUT].copy(),
            exh_backflow_kg=d[:, L.EXH_IN].copy(),
            airflow_kg_s=self.eacc[L.E_SRC_MA] / t, fuel_flow_kg_s=self.eacc[L.E_FUEL] / t,
            map_pa=self.eacc[L.E_PPLEN] / t, pexh_pa=self.eacc[L.E_PCOLL] / t,
            # intake air temperature where the cell measures it: the manifold (independent
            # truth) or the air-box inlet (shared truth, the estimator's own assumption)
            t_int_k=self.eacc[L.E_TPLEN] / t if self.indep is not None and self.indep.own(
                TruthSubModel.MANIFOLD_TEMPERATURE) else self.t_int,
            mass_in_kg=self.eacc[L.E_SRC_M] + self.eacc[L.E_FUEL],
            mass_out_kg=self.eacc[L.E_SNK_M] + self.eacc[L.E_BB],
            storage_change_kg=self.storage_mass() - m0,
            energy_in_j=self.eacc[L.E_SRC_E] + self.eacc[L.E_FUEL_E],
            energy_out_j=self.eacc[L.E_SNK_E] + self.eacc[L.E_BB_E],
            work_j=self.eacc[L.E_WORK], heat_to_gas_j=self.eacc[L.E_QW],
            film_heat_j=self.eacc[L.E_QFILM], fuel_energy_in_j=self.eacc[L.E_FUEL_E],
            storage_energy_change_j=self.storage_energy() - e0,
            exhaust_y=snk / max(snk.sum(), 1e-30), cycle_time_s=t, steps=int(steps),
            burn_fraction=d[:, L.XB].copy())

    # ------------------------------------------------------------------ controllers
    def _psi(self, p0: float, pd: float) -> float:
        """Orifice mass flux per unit area (kg/s/m^2) for air from p0 (stagnation) to pd."""
        return air_orifice_flux(p0, self.t_int, pd)

    def run_to_convergence(self, op: OperatingPoint, max_cycles: int | None = None,
                           warm: bool = False, progress: bool = False,
                           ccv: bool = False, nmep_control: str | NmepControl | None = None) -> RunResult:
        """Run cycles with the controllers active until the operating point is met and the
        engine is cyclically converged (or max_cycles). warm: continue from the present state.

        nmep_control: "fuel" (fuel per cycle adjusted to reach op.nmep_pa, the AFR moving at most
        by the factor controllers.afr_band from op.afr) or "afr" (fuel follows the trapped air
        at op.afr; NMEP is a result); default controllers.nmep_control of the test-cell file.

        Per cycle: the MAP set-point (ramp), the actuators into the kernel and one cycle; the
        observation (cycle means, changes, target errors); the stop tests (converged, or stuck
        at a throttle stop / without work); then each controller's update."""
        t_start = time.perf_counter()
        run = self._start_run(op, max_cycles, warm, progress, ccv, nmep_control)
        for it in range(run.max_cycles):
            res = self._step_cycle(run, it)
            obs, measure = self._observe(run, res)
            if self._converged(run, it, measure):
                run.converged = True
                break
            if self._stuck(run, obs, measure):
                run.stopped_early = True
                break
            if run.ramp is not None and run.ramp.note_cycle(obs.valid, measure["nmep_pa"]):
                run.sp.map_pa = run.ramp.final_pa
            for c in run.controllers():
                c.update(obs)
            self._follow_burned_afr(run, obs, it)
            run.prev = res if obs.valid else None
        return self._result(run, t_start)

    def _start_run(self, op: OperatingPoint, max_cycles: int | None, warm: bool, progress: bool, ccv: bool,
                   nmep_control: str | NmepControl | None) -> "_Run":
        """Operating point into the kernel's parameters, set-point, (fresh) state and controllers."""
        cfg, ctl = self.cell, self.cell.controllers
        max_cycles = int(max_cycles or cfg.convergence.max_cycles)
        mode = self._nmep_mode(nmep_control)
        afr = float(op.afr if op.afr is not None else cfg.combustion.afr)
        if not 5.0 < afr < 100.0:
            raise ValueError(f"AFR {afr} out of range")
        sig50, sigd = self._set_operating_point(op, ccv)
        nmep_fuel = mode is NmepControl.FUEL
        load_t = op.gimep_pa if op.gimep_pa is not None else op.nmep_pa
        sp = MapSetpoint(op.map_pa, op.map_pa is not None and op.map_pa > 0.995 * self.p_amb)
        # SI load control: without a MAP target the throttle sets the load (AFR fixed)
        load_by_throttle = sp.map_pa is None and load_t is not None and not nmep_fuel
        if load_by_throttle:
            # cascade: the load loop moves a MAP set-point (load ~ MAP at fixed AFR and cams),
            # the MAP loop follows it with throttle or boost
            sp.map_pa = LoadByMapController.initial_map_pa(load_t, self.p_amb)
            sp.boosted = sp.map_pa > 0.995 * self.p_amb
        fresh = not warm or self.gas is None or abs(self.afr_tables - afr) > 1e-9
        if fresh:
            self._fresh_start(op, sp, afr, load_by_throttle)
        par, R, cvt, et = self.gpack
        ef, _ = mix_e_cv(self.eng.t_fuel_k, 0.0, 1.0, par, cvt, et)
        self.cpar[:, L.C_HFUEL] = ef + R[1] * self.eng.t_fuel_k
        map_final = sp.map_pa
        ramp = None
        if map_final is not None and fresh and not sp.boosted and not load_by_throttle:
            ramp = MapRamp(max(map_final, 0.95 * self.p_amb), map_final, ctl.map_ramp_cycles, ctl.map_tol_pa,
                           self.ramp_ends_on_firing)
        act = self.act
        return _Run(
            op=op, max_cycles=max_cycles, nmep_fuel=nmep_fuel, afr=afr, sig50=sig50, sigd=sigd, ccv=ccv,
            progress=progress, sp=sp, map_final=map_final, load_t=load_t, load_by_throttle=load_by_throttle,
            ramp=ramp, throttle=ThrottleController(act, sp, self.a_throttle_max, self.v_intake, self.t_int,
                                                   self.eng.injection == "pfi", ctl.map_tol_pa,
                                                   self.throttle_secant and not load_by_throttle,
                                                   self._core_n(op, sp, afr, fresh)),
            boost=BoostController(act, sp, ctl.relax),
            load=LoadByMapController(act, sp, load_t, self.p_amb, self.a_throttle_max) if load_by_throttle else None,
            fuel=FuelController(act, afr, load_t if nmep_fuel else None, ctl.relax, ctl.afr_band),
            back_pressure=None if op.pexh_pa is None else BackPressureController(
                act, op.pexh_pa, self.p_amb, self.a_restr_max, ctl.relax))

    def _core_n(self, op: OperatingPoint, sp: MapSetpoint, afr: float, fresh: bool) -> float | None:
        """The steady flow exponent at the throttled MAP target from throttle_flow_model (fresh
        starts only; with throttle_core_area also the first throttle area from its airflow),
        None otherwise or when the model gives none."""
        self.last_core_n = None
        throttled = sp.map_pa is not None and not sp.boosted and op.map_pa is not None
        if not (self.throttle_flow_model is not None and fresh and throttled):
            return None
        cf = self.throttle_flow_model(self.eng, op, op.map_pa, op.pexh_pa or 1.02 * self.p_amb, afr, self.t_amb)
        if cf is None:
            return None
        if self.throttle_core_area:
            a0 = self.ncyl * cf.airflow_kg_s / max(self._psi(self.act.p_source_pa, op.map_pa), 1e-9)
            self.act.a_throttle_m2 = float(np.clip(a0, A_THROTTLE_MIN_M2, self.a_throttle_max))
        self.last_core_n = cf.n_eng
        return cf.n_eng

    def _nmep_mode(self, nmep_control: str | NmepControl | None) -> NmepControl:
        """The run's load-control mode: argument, else the test-cell file, else by injection type."""
        mode = nmep_control or self.cell.controllers.nmep_control
        if mode is None:
            return NmepControl.FUEL if self.eng.injection == "di" else NmepControl.AFR
        try:
            return NmepControl(mode)
        except ValueError:
            raise ValueError(f"nmep_control must be 'fuel' or 'afr', got {mode!r}") from None

    def _set_operating_point(self, op: OperatingPoint, ccv: bool) -> tuple[float, float]:
        """Speed, blowby, valve events, burn and injection into the cylinder parameters;
        returns the CCV sigmas (CA50, duration) used per cycle (0 without ccv)."""
        comb, fi = self.cell.combustion, self.cell.fuel_injection
        self.rpm = float(op.rpm)
        self.t_int = self.t_amb
        g = self.eng.geometry
        self.cpar[:, L.C_SP] = 2.0 * g.stroke_m * self.rpm / 60.0
        self.cpar[:, L.C_BB] = comb.blowby_fraction
        if self.indep is not None and self.indep.own(TruthSubModel.BLOWBY):
            self.cpar[:, L.C_BB] = 0.0     # blowby through the ring-pack orifice instead
        self.cpar[:, L.C_ETA] = self._combustion_efficiency()
        self.controls_ip, self.controls_ep = self._valve_tables(op)
        sig50 = comb.ccv_sigma_ca50_deg if ccv else 0.0
        sigd = comb.ccv_sigma_duration_deg if ccv else 0.0
        self._set_burn(op, sig50, sigd)
        if self.eng.injection == "pfi":
            self.cpar[:, L.C_INJ_MODE] = L.InjectionMode.PORT
            self.cpar[:, L.C_INJ_START] = fi.pfi_start_deg
            self.cpar[:, L.C_INJ_DUR] = fi.pfi_duration_deg
            self._set_port_fuel(fi)
        else:
            self.cpar[:, L.C_INJ_MODE] = L.InjectionMode.DIRECT
        return sig50, sigd

    def _combustion_efficiency(self) -> float:
        """The burn's combustion efficiency: the independent truth's own when its section states
        one (independent_truth.combustion_efficiency), else the engine file's."""
        if self.indep is not None and self.indep.combustion_efficiency is not None:
            return float(self.indep.combustion_efficiency)
        return float(self.eng.combustion_efficiency)

    def _set_port_fuel(self, fi: Any) -> None:
        """The port-fuel energy model's columns of cpar (config.FuelInjection, gasmix.LIQUID_FUEL)."""
        film = fi.port_fuel_model == "film"
        h_fg, t_boil = LIQUID_FUEL[self.eng.fuel]
        self.cpar[:, L.C_PF_MODEL] = L.PortFuelModel.FILM if film else L.PortFuelModel.CELL_TEMPERATURE
        self.cpar[:, L.C_PF_WALL] = self._wall_film_fraction(fi)
        self.cpar[:, L.C_HFG] = h_fg
        self.cpar[:, L.C_TBOIL] = t_boil

    def _wall_film_fraction(self, fi: Any) -> float:
        """The port fuel's wall-film fraction: the shared truth runs the estimator's own (the engine
        file's port_fuel.wall_film_fraction, when it states one), the independent truth the cell's
        fuel_injection.wall_film_fraction."""
        fw = getattr(self.eng, "port_wall_film_fraction", None)
        if self.truth == "shared" and fw is not None:
            return float(fw)
        return float(fi.wall_film_fraction)

    def _fresh_start(self, op: OperatingPoint, sp: MapSetpoint, afr: float, load_by_throttle: bool) -> None:
        """Gas tables, pipes and volumes at rest, and first guesses of every actuator."""
        map_t = sp.map_pa
        self._set_gas(afr)
        p_src = max(self.p_amb, map_t * 1.02) if sp.boosted else self.p_amb
        self.act = Actuators(a_throttle_m2=self.a_throttle_max, p_source_pa=p_src, a_restriction_m2=self.a_restr,
                             m_fuel_kg=0.0)
        p0 = (max(map_t, 0.95 * self.p_amb) if not load_by_throttle else map_t) if map_t is not None \
            else 0.97 * self.p_amb
        self._initialise(op, p0, op.pexh_pa or 1.02 * self.p_amb)
        vd = self.eng.geometry.displacement_m3
        # fuel guess: trapped air at 85 % of plenum density
        rho = p0 / (287.0 * self.t_amb)
        self.act.m_fuel_kg = 0.85 * rho * vd / afr
        mdot_guess = 0.8 * rho * vd * self.ncyl * self.rpm / 120.0
        if map_t is not None and not sp.boosted:
            self.act.a_throttle_m2 = min(self.a_throttle_max, mdot_guess / max(self._psi(p_src, map_t), 1e-9))

    def _step_cycle(self, run: "_Run", it: int) -> CycleResult:
        """MAP ramp, actuators into the kernel's boundaries and parameters, one engine cycle."""
        if run.ramp is not None:
            run.sp.map_pa = run.ramp.setpoint(it)
        act = self.act
        self.end_aout[self.e_throttle] = self.end_ain[self.e_throttle] = act.a_throttle_m2
        self.end_aout[self.e_restr] = self.end_ain[self.e_restr] = act.a_restriction_m2
        self.cpar[:, L.C_MFUEL] = act.m_fuel_kg
        self._set_reservoirs()
        if run.ccv:
            self._set_burn(run.op, run.sig50, run.sigd)
        res = self._run_cycle()
        run.last = res
        return res

    def _observe(self, run: "_Run", res: CycleResult) -> tuple[CycleObservation, dict[str, float]]:
        """The controllers' view of the cycle and its history entry (changes, target errors)."""
        op, act = run.op, self.act
        valid = bool(np.all(self.done[:, L.IVC_DONE] == 2.0)) and self.cycle >= 2
        nmep = float(np.mean(res.nmep_pa))
        load = float(np.mean(res.gimep_pa)) if op.gimep_pa is not None else nmep
        measure = {"cycle": float(self.cycle), "map_pa": res.map_pa, "nmep_pa": nmep,
                   "pexh_pa": res.pexh_pa, "rgf": float(np.nanmean(res.rgf)) if valid else float("nan"),
                   "airflow_kg_s": res.airflow_kg_s, "a_throttle_m2": act.a_throttle_m2,
                   "p_src_pa": act.p_source_pa, "m_fuel_kg": act.m_fuel_kg}
        prev = run.prev
        if prev is not None and valid:
            d_rgf = float(np.nanmax(np.abs(res.rgf - prev.rgf)))
            d_m = float(np.nanmax(np.abs(res.m_trap_kg / prev.m_trap_kg - 1.0)))
            d_air = abs(res.airflow_kg_s / prev.airflow_kg_s - 1.0)
            d_bal = abs(res.mass_in_kg - res.mass_out_kg) / max(res.mass_in_kg, 1e-30)
            measure.update(d_rgf=d_rgf, d_mtrap_rel=d_m, d_airflow_rel=d_air, d_balance_rel=d_bal)
        map_final, load_t = run.map_final, run.load_t
        e_map = (res.map_pa - map_final) if (map_final is not None and not run.load_by_throttle) else 0.0
        e_nmep = (load / load_t - 1.0) if (load_t is not None and (run.nmep_fuel or run.load_by_throttle)) else 0.0
        e_pexh = (res.pexh_pa - op.pexh_pa) if op.pexh_pa is not None else 0.0
        measure.update(e_map_pa=e_map, e_nmep_rel=e_nmep, e_pexh_pa=e_pexh)
        run.history.append(measure)
        if run.progress:
            print(f"[testcell] {op.name} cycle {self.cycle}: MAP {res.map_pa / 1e3:.2f} kPa "
                  f"NMEP {nmep / 1e5:.3f} bar Pexh {res.pexh_pa / 1e3:.2f} kPa RGF {measure['rgf']:.4f} "
                  f"air {res.airflow_kg_s * 1e3:.2f} g/s", file=sys.stderr, flush=True)
        e = self.eacc
        obs = CycleObservation(
            valid=valid, cycle_time_s=res.cycle_time_s, map_pa=res.map_pa, pexh_pa=res.pexh_pa, load_pa=load,
            m_air_kg=float(np.mean(res.m_air_kg)), fuel_kg=float(np.mean(res.fuel_kg)),
            source_sum_kg=e[L.E_SRC_M], fuel_sum_kg=e[L.E_FUEL], blowby_sum_kg=e[L.E_BB], sink_sum_kg=e[L.E_SNK_M],
            intake_valves_net_sum_kg=float(np.sum(self.done[:, L.INT_IN] - self.done[:, L.INT_OUT])),
            t_plenum_integral_k_s=e[L.E_TPLEN])
        return obs, measure

    def _converged(self, run: "_Run", it: int, measure: dict[str, float]) -> bool:
        """Targets met (a P_exh target below the open exhaust's back pressure is met by the open
        exhaust), cycle-to-cycle changes and mass balance within tolerance, min_cycles run."""
        ctl, conv = self.cell.controllers, self.cell.convergence
        e_pexh = measure["e_pexh_pa"]
        floor = run.back_pressure is not None and run.back_pressure.floor
        ok_pexh = abs(e_pexh) <= ctl.pexh_tol_pa or (floor and e_pexh > 0.0)
        ok_targets = abs(measure["e_map_pa"]) <= ctl.map_tol_pa and abs(measure["e_nmep_rel"]) <= ctl.nmep_tol_rel \
            and ok_pexh
        mtol = conv.mass_tol_rel
        ok_conv = ("d_rgf" in measure and measure["d_rgf"] <= conv.rgf_tol and measure["d_mtrap_rel"] <= mtol
                   and measure["d_airflow_rel"] <= 5 * mtol and measure["d_balance_rel"] <= conv.balance_tol_rel)
        return ok_targets and ok_conv and it + 1 >= conv.min_cycles

    def _stuck(self, run: "_Run", obs: CycleObservation, measure: dict[str, float]) -> bool:
        """N_STUCK_STOP cycles in a row, after the ramp, at a throttle stop short of the MAP target
        (the stop does not move) or without work (re-breathing so strong that the burn cannot pay
        for the pumping: nothing a controller does revives it)."""
        map_t, map_final = run.sp.map_pa, run.map_final
        ramp_done = map_t is not None and map_final is not None and abs(map_t - map_final) < 1.0
        thr_stuck = (ramp_done and not run.sp.boosted and not run.load_by_throttle
                     and run.throttle.at_stop(measure["e_map_pa"]))
        dead = (obs.valid and measure["nmep_pa"] <= 0.0 and (map_t is None or map_final is None or ramp_done))
        run.n_stuck = run.n_stuck + 1 if (thr_stuck or dead) else 0
        return run.n_stuck >= N_STUCK_STOP

    def _follow_burned_afr(self, run: "_Run", obs: CycleObservation, it: int) -> None:
        """With fuel on the load, keep the burned-gas composition that of the AFR actually burned
        (not in the last cycles: the re-tabled state needs a few cycles to settle)."""
        if not run.fuel.on_load:
            return
        afr_now = obs.m_air_kg / max(obs.fuel_kg, 1e-12)
        if abs(afr_now / self.afr_tables - 1.0) > 0.005 and it + 3 < run.max_cycles:
            self._retable(afr_now)

    def _result(self, run: "_Run", t_start: float) -> RunResult:
        """RunResult of the finished run: traces, controls and diagnostics."""
        last = run.last
        assert last is not None
        theta = np.arange(self.nrec) * self.rec_step - 360.0
        traces = {n: self.ctr_done[:, i, :].copy() for i, n in enumerate(TRACE_NAMES)}
        etr = {"p_plenum_pa": self.etr[L.EC_PPLEN].copy(), "p_collector_pa": self.etr[L.EC_PCOLL].copy(),
               "t_plenum_k": self.etr[L.EC_TPLEN].copy()}
        act = self.act
        controls = {"a_throttle_m2": act.a_throttle_m2, "throttle_open_frac": act.a_throttle_m2 / self.a_throttle_max,
                    "p_source_pa": act.p_source_pa, "a_restriction_m2": act.a_restriction_m2,
                    "m_fuel_per_cyl_kg": act.m_fuel_kg, "intake_phase_deg": self.controls_ip,
                    "exhaust_phase_deg": self.controls_ep, "afr_tables": run.afr, **self.events}
        return RunResult(op=run.op, converged=run.converged, cycles=self.cycle, convergence=run.history[-1],
                         message="; ".join(self._diagnostics(run)), history=run.history, last=last, traces=traces,
                         engine_traces=etr, theta_deg=theta, controls=controls,
                         wall_time_s=time.perf_counter() - t_start)

    def _diagnostics(self, run: "_Run") -> list[str]:
        """Reasons: a result outside what a real engine would do, or a missed target, is flagged."""
        last, ctl = run.last, self.cell.controllers
        diag = []
        if not run.converged:
            diag.append(f"not converged: stopped after {self.cycle} cycles, {N_STUCK_STOP} of them at a throttle "
                        "stop or without work" if run.stopped_early else
                        f"not converged in {run.max_cycles} cycles (see convergence)")
        if run.map_final is not None and abs(last.map_pa - run.map_final) > ctl.map_tol_pa:
            reason = run.throttle.stop_reason()
            if reason:
                diag.append(reason)
        if run.back_pressure is not None:
            reason = run.back_pressure.reason(last.pexh_pa, ctl.pexh_tol_pa)
            if reason:
                diag.append(reason)
        nm = float(np.mean(last.nmep_pa))
        if nm <= 0.0:
            diag.append(f"NMEP {nm / 1e5:.2f} bar <= 0: the engine does not produce work")
        rg = float(last.m_resid_kg.sum() / last.m_trap_kg.sum())
        dil = self.cell.combustion.burn_dilution is not BurnDilutionModel.NONE
        if self.eng.fuel == "gasoline" and rg > 0.4 and not dil:
            diag.append(f"RGF {rg:.2f} beyond the stable-combustion limit of an SI engine (~0.3-0.4); "
                        "the Wiebe burn does not misfire, so this state has no real-engine counterpart")
        if dil and last.burn_fraction is not None:
            xb = float(np.min(last.burn_fraction))
            if xb < 0.9:
                diag.append(f"dilution-limited burn: {'misfire' if xb <= 0.0 else 'partial burn'} "
                            f"(mass fraction burned at EVO {xb:.2f} in the worst cylinder)")
        return diag

    def continue_cycles(self, n: int, ccv: bool = False,
                        op: OperatingPoint | None = None) -> list[tuple[CycleResult, dict[str, np.ndarray]]]:
        """Run n more cycles with the controls frozen; returns per-cycle results and traces."""
        out = []
        comb = self.cell.combustion
        for _ in range(n):
            if ccv and op is not None:
                self._set_burn(op, comb.ccv_sigma_ca50_deg, comb.ccv_sigma_duration_deg)
            res = self._run_cycle()
            tr = {nm: self.ctr_done[:, i, :].copy() for i, nm in enumerate(TRACE_NAMES)}
            tr["p_plenum_pa"] = self.etr[L.EC_PPLEN].copy()
            tr["p_collector_pa"] = self.etr[L.EC_PCOLL].copy()
            out.append((res, tr))
        return out

    def record(self, op: OperatingPoint, n_cycles: int = 20, sensors=None, ccv: bool = False,
               progress: bool = False, run: RunResult | None = None):
        """Converge at op (unless `run` is the converged result of this engine at op), then
        record n_cycles with frozen controls through the sensor models -> TestCellRecord."""
        from .sensors import SensorConfig, build_record

        if n_cycles < 1:
            raise ValueError("n_cycles must be >= 1")
        sensors = sensors or SensorConfig()
        if run is None:
            run = self.run_to_convergence(op, progress=progress)
        cycles = []
        for i in range(n_cycles):
            cycles += self.continue_cycles(1, ccv=ccv, op=op)
            if progress:
                print(f"[testcell] record {op.name}: cycle {i + 1}/{n_cycles}", file=sys.stderr, flush=True)
        return build_record(self, op, cycles, sensors, run)


@dataclass(frozen=True)
class IndependentTruth:
    """The test cell's own cylinder sub-models (test-cell file, section ``independent_truth``).

    A real engine differs from the analyst's engine file: its heat transfer follows another
    law (Hohenberg here, Woschni in the estimator), its walls run at temperatures of their
    own, it has a crevice volume, its blowby is a ring-pack leak driven by cylinder pressure,
    its valves flow what its own flow bench measured, and its intake temperature is read in
    the manifold. Every value is an engineering choice of the test-cell file."""

    t_wall_liner_k: float
    t_wall_head_k: float
    t_wall_piston_k: float
    ht_multiplier: float
    crevice_fraction_of_clearance: float
    blowby_area_m2: float
    cd_l_over_d: tuple[float, ...]
    cd_factor_intake: tuple[float, ...]
    cd_factor_exhaust: tuple[float, ...]
    shared: frozenset[TruthSubModel] = frozenset()   # sub-models running the shared version
    combustion_efficiency: float | None = None       # None: the engine file's

    CHOICES = ("shared", "independent")

    @classmethod
    def resolve(cls, name: str) -> str:
        """Validated truth name."""
        if name not in cls.CHOICES:
            raise ValueError(f"truth must be one of {cls.CHOICES}, got {name!r}")
        return name

    @classmethod
    def from_cell(cls, cell: TestCellConfig, shared_sub_models: tuple[str, ...] | None = None) -> "IndependentTruth":
        """The test-cell file's section, checked; shared_sub_models (TruthSubModel values)
        overrides its ``shared_sub_models``."""
        d = cell.independent_truth
        if d is None:
            raise ValueError("truth 'independent' needs an independent_truth section in the test-cell file")
        if d.heat_transfer != "hohenberg":
            raise ValueError(f"independent_truth.heat_transfer: only 'hohenberg', got {d.heat_transfer!r}")
        cd = d.flow_bench_cd
        shared = d.shared_sub_models if shared_sub_models is None else tuple(shared_sub_models)
        try:
            shared_set = frozenset(TruthSubModel(s) for s in shared)
        except ValueError:
            raise ValueError(f"independent_truth.shared_sub_models: {list(shared)} not all of "
                             f"{[m.value for m in TruthSubModel]}") from None
        out = cls(d.t_wall_liner_k, d.t_wall_head_k, d.t_wall_piston_k, d.ht_multiplier,
                  d.crevice_fraction_of_clearance, d.blowby_area_m2, cd.l_over_d, cd.intake_factor,
                  cd.exhaust_factor, shared_set, d.combustion_efficiency)
        n = len(out.cd_l_over_d)
        if n < 1 or len(out.cd_factor_intake) != n or len(out.cd_factor_exhaust) != n:
            raise ValueError("independent_truth.flow_bench_cd: l_over_d and the factors need equal lengths")
        if not all(0.8 <= f <= 1.2 for f in out.cd_factor_intake + out.cd_factor_exhaust):
            raise ValueError("independent_truth.flow_bench_cd: factors outside 0.8-1.2 are not a flow-bench difference")
        if not (0.0 <= out.crevice_fraction_of_clearance < 0.2 and out.blowby_area_m2 >= 0.0):
            raise ValueError("independent_truth: crevice fraction must be in [0, 0.2), blowby area >= 0")
        eta = out.combustion_efficiency
        if eta is not None and not 0.9 <= eta <= 1.0:
            raise ValueError(f"independent_truth.combustion_efficiency must be in [0.9, 1] (a warm engine), got {eta}")
        return out

    def own(self, m: TruthSubModel) -> bool:
        """True if sub-model m runs the test cell's own version (not switched to the shared)."""
        return m not in self.shared

    def set_cylinder(self, row: np.ndarray, g) -> None:
        """Fill one cylinder's parameter row (over the shared defaults already in it)."""
        if self.own(TruthSubModel.WALL_TEMPERATURES):
            row[L.C_TLINER] = self.t_wall_liner_k
            row[L.C_THEAD] = self.t_wall_head_k
            row[L.C_TPIST] = self.t_wall_piston_k
        if self.own(TruthSubModel.HEAT_TRANSFER):
            row[L.C_HTM] = self.ht_multiplier
            row[L.C_HT_MODEL] = L.CylHeatTransfer.HOHENBERG
        if self.own(TruthSubModel.BLOWBY):
            row[L.C_BB_MODEL] = L.CylBlowby.ORIFICE
            row[L.C_BB_AREA] = self.blowby_area_m2
        if self.own(TruthSubModel.CREVICE):
            row[L.C_V_CREV] = self.crevice_fraction_of_clearance * g.clearance_m3

    def cd_factor(self, side: str, l_over_d: np.ndarray) -> np.ndarray:
        """Flow-bench Cd correction at each L/D (held constant outside the table; 1 where the
        flow-bench Cd is switched to the shared one)."""
        if not self.own(TruthSubModel.FLOW_BENCH_CD):
            return np.ones_like(np.asarray(l_over_d, float))
        f = self.cd_factor_intake if side == "intake" else self.cd_factor_exhaust
        return np.interp(np.asarray(l_over_d, float), self.cd_l_over_d, f)
