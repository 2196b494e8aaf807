"""Multi-cylinder engine with 1-D wave action: the simulated test cell's plant.

Layout (all pipes 1-D, all junctions 0-D volumes):
  source reservoir (ambient or boost) -> inlet duct -> throttle -> plenum
  -> one runner per cylinder -> intake valves -> cylinder -> exhaust valves
  -> one runner per cylinder -> collector -> tailpipe -> back-pressure
  restriction -> ambient sink.
Gas, valve flow, valve lift / Cd, geometry, Woschni and Wiebe are the physics
core's; the boundary pressures come from the pipes (nothing is held constant
at the valves). Controllers adjust throttle (or boost pressure), fuel and,
when asked, the exhaust restriction between cycles until the operating point
is met and the engine is cyclically converged.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..physics.combustion import Wiebe
from ..physics.engine_config import EngineConfig, load_engine
from ..physics.valves import orifice_mdot
from . import kernel as K
from . import layout as L
from .cases import OperatingPoint
from .gasmix import GasTables, mix_e_cv, tables_from_physics
from .pipe1d import NW, PipeNetwork, PipeSpec, conserved_from

TESTCELL_DIR = Path(__file__).resolve().parents[2] / "config" / "testcell"
TABLE_STEP_DEG = 0.1   # crank resolution of valve-area and volume tables
OVERDRIVE = 0.5       # throttle loop: fraction of the intake's excess gas removed per cycle
RAMP_CUT = 0.25        # throttled-MAP ramp: jump to the target once this fraction of the span is left


def _req(d: dict, *keys: str) -> Any:
    cur: Any = d
    for k in keys:
        if not isinstance(cur, dict) or k not in cur:
            raise ValueError(f"test-cell config: missing key {'.'.join(keys)}")
        cur = cur[k]
    return cur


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


class MultiCylinderEngine:
    """The simulated engine on the test bed. Build with :meth:`from_config`."""

    def __init__(self, eng: EngineConfig, cell: dict[str, Any], dx_m: float | None = None,
                 rec_step_deg: float = 0.1, verbose: bool = False, truth: str | None = None) -> None:
        self.eng = eng
        self.cell = cell
        # which cylinder sub-models the truth runs: "independent" (the test cell's own, see
        # IndependentTruth) or "shared" (the estimator's: Woschni, fixed-fraction blowby,
        # the engine file's Cd and wall temperatures, intake temperature at the air box)
        self.truth = IndependentTruth.resolve(truth or cell.get("truth", "shared"))
        self.indep = IndependentTruth.from_cell(cell) if self.truth == "independent" else None
        self.ncyl = eng.n_cylinders
        self.dx_m = float(dx_m if dx_m is not None else _req(cell, "grid", "dx_m"))
        self.cfl = float(_req(cell, "grid", "cfl"))
        self.dphi_max = float(_req(cell, "grid", "dphi_max_deg"))
        if not 0.01 <= rec_step_deg <= 1.0 or abs(720.0 / rec_step_deg - round(720.0 / rec_step_deg)) > 1e-9:
            raise ValueError(f"rec_step_deg must divide 720 and lie in [0.01, 1], got {rec_step_deg}")
        self.rec_step = float(rec_step_deg)
        self.nrec = int(round(720.0 / rec_step_deg))
        self.verbose = verbose
        self.p_amb = float(_req(cell, "ambient", "p_pa"))
        self.t_amb = float(_req(cell, "ambient", "t_k"))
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
        p = Path(testcell) if testcell else TESTCELL_DIR / f"{eng.name}.yaml"
        if not p.is_file():
            raise FileNotFoundError(f"test-cell file {p} not found")
        cell = yaml.safe_load(p.read_text())
        if single_cylinder and eng.n_cylinders > 1:
            n = eng.n_cylinders
            eng = dataclasses.replace(eng, n_cylinders=1, firing_order=(1,))
            cell["exhaust"]["groups"] = [[1]]
            cell["intake"]["plenum"]["volume_m3"] /= n
            cell["exhaust"]["restriction_area_m2"] /= n
            thr = cell["intake"]["throttle"]
            thr["bore_m"] /= math.sqrt(n)
            for key in ("inlet_duct",):
                d = cell["intake"][key]
                d["d_in_m"] /= math.sqrt(n)
                d["d_out_m"] /= math.sqrt(n)
            tp = cell["exhaust"]["tailpipe"]
            tp["d_in_m"] /= math.sqrt(n)
            tp["d_out_m"] /= math.sqrt(n)
        return cls(eng, cell, **kw)

    def _build_network(self) -> None:
        c, n = self.cell, self.ncyl
        ex = _req(c, "exhaust")
        groups = ex.get("groups") or [list(range(1, n + 1))]
        if sorted(x for g in groups for x in g) != list(range(1, n + 1)):
            raise ValueError(f"exhaust.groups {groups} must hold every cylinder 1..{n} once")
        self.groups = groups
        ng = len(groups)
        colls = [f"collector{j + 1}" for j in range(ng)]
        vols = [f"cyl{k + 1}" for k in range(n)] + ["plenum"] + colls + (["merge"] if ng > 1 else []) \
            + ["source", "sink"]
        self.vol_index = {v: i for i, v in enumerate(vols)}
        self.i_plen, self.i_coll = n, n + 1
        ir, er = _req(c, "intake", "runner"), _req(c, "exhaust", "runner")
        du, tp = _req(c, "intake", "inlet_duct"), _req(c, "exhaust", "tailpipe")
        pipes = [PipeSpec("inlet", du["length_m"], du["d_in_m"], du["d_out_m"], du["t_wall_k"], "source", "plenum")]
        for k in range(n):
            pipes.append(PipeSpec(f"int{k + 1}", ir["length_m"], ir["d_in_m"], ir["d_out_m"], ir["t_wall_in_k"],
                                  "plenum", f"cyl{k + 1}", ir.get("friction_mult", 1.0), ir.get("ht_mult", 1.0)))
        grp_of = {cyl: j for j, g in enumerate(groups) for cyl in g}
        for k in range(n):
            pipes.append(PipeSpec(f"exh{k + 1}", er["length_m"], er["d_in_m"], er["d_out_m"], er["t_wall_in_k"],
                                  f"cyl{k + 1}", colls[grp_of[k + 1]], er.get("friction_mult", 1.0),
                                  er.get("ht_mult", 1.0)))
        if ng > 1:
            dp = _req(c, "exhaust", "downpipe")
            for j in range(ng):
                pipes.append(PipeSpec(f"down{j + 1}", dp["length_m"], dp["d_in_m"], dp["d_out_m"], dp["t_wall_k"],
                                      colls[j], "merge"))
        pipes.append(PipeSpec("tail", tp["length_m"], tp["d_in_m"], tp["d_out_m"], tp["t_wall_k"],
                              "merge" if ng > 1 else colls[0], "sink"))
        self.net = net = PipeNetwork(pipes, self.dx_m, self.vol_index)
        # wall temperature varies linearly along runners (plenum/port, port/collector)
        for k in range(n):
            for name, t0, t1 in ((f"int{k + 1}", ir["t_wall_in_k"], ir["t_wall_out_k"]),
                                 (f"exh{k + 1}", er["t_wall_in_k"], er["t_wall_out_k"])):
                j = net.pipe_index(name)
                c0, nn = net.pipe_c0[j], net.pipe_n[j]
                net.twc[c0:c0 + nn] = np.linspace(t0, t1, nn + 2)[1:-1]
        nc = net.n_cells
        self.q = np.zeros((nc, 5))
        self.Tc = np.full(nc, 300.0)
        self.W = np.zeros((nc, NW))
        self.WL = np.zeros((nc, 5))
        self.WR = np.zeros((nc, 5))
        self.endF = np.zeros((2 * len(pipes), 5))
        self.src = np.zeros((nc, 5))
        self.end_aout = np.zeros(2 * len(pipes))
        self.end_ain = np.zeros(2 * len(pipes))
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
        pl, co = _req(c, "intake", "plenum"), _req(c, "exhaust", "collector")
        self.vV[self.i_plen] = pl["volume_m3"]
        self.vhA[self.i_plen] = pl.get("h_a_w_k", 0.0)
        self.vtw[self.i_plen] = pl.get("t_wall_k", 300.0)
        self.exh_vols = [self.vol_index[v] for v in colls] + ([self.vol_index["merge"]] if ng > 1 else [])
        for v in colls:
            i = self.vol_index[v]
            self.vV[i] = co["volume_m3"]
            self.vhA[i] = co.get("h_a_w_k", 0.0)
            self.vtw[i] = co.get("t_wall_k", 600.0)
        if ng > 1:
            mg = _req(c, "exhaust", "merge")
            i = self.vol_index["merge"]
            self.vV[i] = mg["volume_m3"]
            self.vhA[i] = mg.get("h_a_w_k", 0.0)
            self.vtw[i] = mg.get("t_wall_k", 600.0)
        self.vol_st = np.zeros((nv, L.NVS))
        # open ends (junctions) have the full pipe area as orifice
        for e, v in enumerate(net.end_vol):
            pk = e // 2
            a = net.aLc[net.pipe_c0[pk]] if e % 2 == 0 else net.aRc[net.pipe_c0[pk] + net.pipe_n[pk] - 1]
            self.end_aout[e] = self.end_ain[e] = a
        vcell = net.areac * net.dxc
        self.v_intake = float(self.vV[self.i_plen] + sum(
            vcell[net.pipe_c0[j]:net.pipe_c0[j] + net.pipe_n[j]].sum()
            for j in range(len(pipes)) if pipes[j].name.startswith("int")))
        self.e_throttle = 2 * net.pipe_index("inlet") + 1
        self.e_restr = 2 * net.pipe_index("tail") + 1
        thr = _req(c, "intake", "throttle")
        self.a_throttle_max = thr["cd"] * 0.25 * math.pi * thr["bore_m"] ** 2
        self.a_restr = float(_req(c, "exhaust", "restriction_area_m2"))
        # the back-pressure controller can open the restriction no further than the tailpipe's
        # own exit: below the back pressure of the open exhaust a P_exh target is unreachable
        self.a_restr_max = 0.25 * math.pi * float(_req(c, "exhaust", "tailpipe", "d_out_m")) ** 2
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
            li = ir["length_m"]
            self.cpar[k, L.C_PORT_CELL] = net.cell_at(f"int{k + 1}", li - float(_req(c, "intake", "injector_from_valve_m")))
            self.cpar[k, L.C_PINT_CELL] = net.cell_at(f"int{k + 1}", li - float(_req(c, "intake", "transducer_from_valve_m")))
            self.cpar[k, L.C_PEXH_CELL] = net.cell_at(f"exh{k + 1}", float(_req(c, "exhaust", "transducer_from_valve_m")))
            self.cpar[k, L.C_TC_CELL] = net.cell_at(f"exh{k + 1}", float(_req(c, "exhaust", "thermocouple_from_valve_m")))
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
                pr, T, ya = (p_int if p.name != "inlet" else self.p_src), self.t_amb, 1.0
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
        for name, p, T in (("source", self.p_src, self.t_int), ("sink", self.p_amb, self.t_amb)):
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
            fi = self.indep.cd_factor("intake", li / self.eng.intake.diameter_m)
            fe = self.indep.cd_factor("exhaust", le / self.eng.exhaust.diameter_m)
            self.aif, self.air_, self.aef, self.aer = self.aif * fi, self.air_ * fi, self.aef * fe, self.aer * fe
        ivo, ivc = self.eng.intake_events(ip, op.intake_cam)
        evo, evc = self.eng.exhaust_events(ep, op.exhaust_cam)
        self.events = {"ivo_deg": ivo, "ivc_deg": ivc, "evo_deg": evo, "evc_deg": evc}
        self.cpar[:, L.C_PSI_IVC] = (ivc + 360.0) % 720.0
        self.cpar[:, L.C_PSI_EVO] = (evo + 360.0) % 720.0
        return ip, ep

    def _set_burn(self, op: OperatingPoint, sig_ca50: float, sig_dur: float) -> None:
        comb = self.cell.get("combustion", {})
        ca50 = op.ca50_deg if op.ca50_deg is not None else float(comb.get("ca50_deg", 9.0))
        dur = op.burn_10_90_deg if op.burn_10_90_deg is not None else float(comb.get("burn_10_90_deg", 30.0))
        for k in range(self.ncyl):
            c50 = ca50 + (self.rng.normal(0.0, sig_ca50) if sig_ca50 > 0 else 0.0)
            d = max(5.0, dur + (self.rng.normal(0.0, sig_dur) if sig_dur > 0 else 0.0))
            w = Wiebe.from_ca50(c50, d, self.eng.wiebe_m)
            self.cpar[k, L.C_TH0] = w.theta0_deg
            self.cpar[k, L.C_DTH] = w.dtheta_deg
            self.cpar[k, L.C_WM] = w.m
            self.cpar[k, L.C_WA] = w.a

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
        m0 = self.storage_mass()
        self.eacc[:] = 0.0
        net = self.net
        steps = K.engine_cycle(
            K.RunSettings(float(self.phi), float(self.rpm), float(self.cfl), float(self.dphi_max),
                          float(self.rec_step), TABLE_STEP_DEG, int(self.i_plen), int(self.i_coll)),
            K.PipeGeometry(net.dxc, net.areac, net.aLc, net.aRc, net.dhc, net.twc, net.fmc, net.htc,
                           net.pipe_c0, net.pipe_n, net.end_vol),
            K.PipeState(self.q, self.Tc, self.W, self.WL, self.WR, self.endF, self.src, self.end_aout,
                        self.end_ain),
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
            t_int_k=self.eacc[L.E_TPLEN] / t if self.indep is not None else self.t_int,
            mass_in_kg=self.eacc[L.E_SRC_M] + self.eacc[L.E_FUEL],
            mass_out_kg=self.eacc[L.E_SNK_M] + self.eacc[L.E_BB],
            storage_change_kg=self.storage_mass() - m0,
            exhaust_y=snk / max(snk.sum(), 1e-30), cycle_time_s=t, steps=int(steps))

    # ------------------------------------------------------------------ controllers
    def _psi(self, p0: float, pd: float) -> float:
        """Orifice mass flux per unit area (kg/s/m^2) for air from p0 (stagnation) to pd."""
        return orifice_mdot(p0, self.t_int, 287.0, 1.4, pd, 1.0)

    def run_to_convergence(self, op: OperatingPoint, max_cycles: int | None = None,
                           warm: bool = False, progress: bool = False,
                           ccv: bool = False, nmep_control: str | None = None) -> RunResult:
        """Run cycles with the controllers active until the operating point is met and the
        engine is cyclically converged (or max_cycles). warm: continue from the present state.

        nmep_control: "fuel" (fuel per cycle adjusted to reach op.nmep_pa, the AFR moving at most
        by the factor controllers.afr_band from op.afr) or "afr" (fuel follows the trapped air
        at op.afr; NMEP is a result); default controllers.nmep_control of the test-cell file."""
        import time

        t_start = time.perf_counter()
        conv = self.cell.get("convergence", {})
        ctl = self.cell.get("controllers", {})
        comb = self.cell.get("combustion", {})
        max_cycles = int(max_cycles or conv.get("max_cycles", 60))
        min_cycles = int(conv.get("min_cycles", 6))
        rgf_tol = float(conv.get("rgf_tol", 2e-4))
        mtol = float(conv.get("mass_tol_rel", 1e-3))
        bal_tol = float(conv.get("balance_tol_rel", 5e-4))
        map_tol = float(ctl.get("map_tol_pa", 500.0))
        nmep_tol = float(ctl.get("nmep_tol_rel", 0.01))
        pexh_tol = float(ctl.get("pexh_tol_pa", 500.0))
        relax = float(ctl.get("relax", 0.7))
        mode = nmep_control or str(ctl.get("nmep_control", "fuel" if self.eng.injection == "di" else "afr"))
        if mode not in ("fuel", "afr"):
            raise ValueError(f"nmep_control must be 'fuel' or 'afr', got {mode!r}")
        nmep_fuel = mode == "fuel"
        afr_band = float(ctl.get("afr_band", 1.25))
        afr = float(op.afr if op.afr is not None else comb.get("afr", 14.5))
        if not 5.0 < afr < 100.0:
            raise ValueError(f"AFR {afr} out of range")
        self.rpm = float(op.rpm)
        self.t_int = self.t_amb
        g = self.eng.geometry
        self.cpar[:, L.C_SP] = 2.0 * g.stroke_m * self.rpm / 60.0
        self.cpar[:, L.C_BB] = float(comb.get("blowby_fraction", 0.02))
        if self.indep is not None:
            self.cpar[:, L.C_BB] = 0.0     # blowby through the ring-pack orifice instead
        self.cpar[:, L.C_ETA] = self.eng.combustion_efficiency
        ip, ep = self._valve_tables(op)
        self.controls_ip, self.controls_ep = ip, ep
        sig50 = float(comb.get("ccv_sigma_ca50_deg", 0.0)) if ccv else 0.0
        sigd = float(comb.get("ccv_sigma_duration_deg", 0.0)) if ccv else 0.0
        self._set_burn(op, sig50, sigd)
        # injection
        fi = self.cell.get("fuel_injection", {})
        if self.eng.injection == "pfi":
            self.cpar[:, L.C_INJ_MODE] = L.InjectionMode.PORT
            self.cpar[:, L.C_INJ_START] = float(fi.get("pfi_start_deg", 60.0))
            self.cpar[:, L.C_INJ_DUR] = float(fi.get("pfi_duration_deg", 120.0))
        else:
            self.cpar[:, L.C_INJ_MODE] = L.InjectionMode.DIRECT
        map_t = op.map_pa
        boosted = map_t is not None and map_t > 0.995 * self.p_amb
        load_t = op.gimep_pa if op.gimep_pa is not None else op.nmep_pa
        # SI load control: without a MAP target the throttle sets the load (AFR fixed)
        load_by_throttle = map_t is None and load_t is not None and not nmep_fuel
        if load_by_throttle:
            # cascade: the load loop moves a MAP set-point (load ~ MAP at fixed AFR and cams),
            # the MAP loop below follows it with throttle or boost
            map_t = min(0.6 * self.p_amb * load_t / 4e5, 2.5 * self.p_amb)
            boosted = map_t > 0.995 * self.p_amb
        fresh = not warm or self.gas is None or abs(self.afr_tables - afr) > 1e-9
        if fresh:
            self.map_int = 0.0
            self._set_gas(afr)
            self.p_src = max(self.p_amb, map_t * 1.02) if boosted else self.p_amb
            p0 = (max(map_t, 0.95 * self.p_amb) if not load_by_throttle else map_t) if map_t is not None \
                else 0.97 * self.p_amb
            self._initialise(op, p0, op.pexh_pa or 1.02 * self.p_amb)
            vd = g.displacement_m3
            # fuel guess: trapped air at 85 % of plenum density
            rho = p0 / (287.0 * self.t_amb)
            self.m_fuel = 0.85 * rho * vd / afr
            mdot_guess = 0.8 * rho * vd * self.ncyl * self.rpm / 120.0
            if map_t is not None and not boosted:
                self.a_thr = min(self.a_throttle_max, mdot_guess / max(self._psi(self.p_src, map_t), 1e-9))
            else:
                self.a_thr = self.a_throttle_max
            self.a_restr_now = self.a_restr
        pexh_floor = False      # P_exh target below what the fully open exhaust gives
        n_stuck = 0             # cycles with the throttle at a stop short of the MAP target, or no work
        stopped_early = False
        par, R, cvt, et = self.gpack
        ef, _ = mix_e_cv(self.eng.t_fuel_k, 0.0, 1.0, par, cvt, et)
        self.cpar[:, L.C_HFUEL] = ef + R[1] * self.eng.t_fuel_k
        history: list[dict[str, float]] = []
        prev: CycleResult | None = None
        converged = False
        last = None
        measure: dict[str, float] = {}
        map_final = map_t
        ramp = float(ctl.get("map_ramp_cycles", 4.0))
        ramp_from = max(map_t, 0.95 * self.p_amb) if (map_t is not None and fresh and not boosted
                                                     and not load_by_throttle) else None
        e_prev: float | None = None   # throttle loop: last relative MAP error, step exponent
        thr_step = 1.0
        for it in range(max_cycles):
            if ramp_from is not None:
                # approach a throttled MAP from the unthrottled, firmly firing state: a cold start
                # straight at low MAP can settle on the misfire-like branch (exhaust re-breathing)
                # the ramp is cut once RAMP_CUT of the span is left: by then the engine fires at
                # a MAP near the target and the flow-balance throttle step below closes the rest
                # in a few cycles, instead of the exponential's ~ramp*ln(span/map_tol) cycles
                f_ramp = math.exp(-it / ramp)
                map_t = map_final + (ramp_from - map_final) * f_ramp
                if abs(map_t - map_final) < 0.2 * map_tol or f_ramp < RAMP_CUT:
                    map_t = map_final
            self.end_aout[self.e_throttle] = self.end_ain[self.e_throttle] = self.a_thr
            self.end_aout[self.e_restr] = self.end_ain[self.e_restr] = self.a_restr_now
            self.cpar[:, L.C_MFUEL] = self.m_fuel
            self._set_reservoirs()
            if ccv:
                self._set_burn(op, sig50, sigd)
            res = self._run_cycle()
            last = res
            valid = bool(np.all(self.done[:, L.IVC_DONE] == 2.0)) and self.cycle >= 2
            nmep = float(np.mean(res.nmep_pa))
            load = float(np.mean(res.gimep_pa)) if op.gimep_pa is not None else nmep
            measure = {"cycle": float(self.cycle), "map_pa": res.map_pa, "nmep_pa": nmep,
                       "pexh_pa": res.pexh_pa, "rgf": float(np.nanmean(res.rgf)) if valid else float("nan"),
                       "airflow_kg_s": res.airflow_kg_s, "a_throttle_m2": self.a_thr, "p_src_pa": self.p_src,
                       "m_fuel_kg": self.m_fuel}
            if prev is not None and valid:
                d_rgf = float(np.nanmax(np.abs(res.rgf - prev.rgf)))
                d_m = float(np.nanmax(np.abs(res.m_trap_kg / prev.m_trap_kg - 1.0)))
                d_air = abs(res.airflow_kg_s / prev.airflow_kg_s - 1.0)
                d_bal = abs(res.mass_in_kg - res.mass_out_kg) / max(res.mass_in_kg, 1e-30)
                measure.update(d_rgf=d_rgf, d_mtrap_rel=d_m, d_airflow_rel=d_air, d_balance_rel=d_bal)
            # targets
            e_map = (res.map_pa - map_final) if (map_final is not None and not load_by_throttle) else 0.0
            e_nmep = (load / load_t - 1.0) if (load_t is not None and (nmep_fuel or load_by_throttle)) else 0.0
            e_pexh = (res.pexh_pa - op.pexh_pa) if op.pexh_pa is not None else 0.0
            measure.update(e_map_pa=e_map, e_nmep_rel=e_nmep, e_pexh_pa=e_pexh)
            history.append(measure)
            if progress:
                print(f"[testcell] {op.name} cycle {self.cycle}: MAP {res.map_pa / 1e3:.2f} kPa "
                      f"NMEP {nmep / 1e5:.3f} bar Pexh {res.pexh_pa / 1e3:.2f} kPa RGF {measure['rgf']:.4f} "
                      f"air {res.airflow_kg_s * 1e3:.2f} g/s", file=sys.stderr, flush=True)
            # a P_exh target below the open exhaust's back pressure is met by the open exhaust
            ok_pexh = abs(e_pexh) <= pexh_tol or (pexh_floor and e_pexh > 0.0)
            ok_targets = abs(e_map) <= map_tol and abs(e_nmep) <= nmep_tol and ok_pexh
            ok_conv = ("d_rgf" in measure and measure["d_rgf"] <= rgf_tol and measure["d_mtrap_rel"] <= mtol
                       and measure["d_airflow_rel"] <= 5 * mtol and measure["d_balance_rel"] <= bal_tol)
            if ok_targets and ok_conv and it + 1 >= min_cycles:
                converged = True
                break
            # a MAP target the throttle cannot reach (shut with MAP still high from exhaust
            # re-breathing, or wide open with MAP low) after the ramp has ended: the stop does
            # not move, so 12 cycles there decide it; end (not converged, reason reported)
            thr_stuck = (map_t is not None and map_final is not None and not boosted and not load_by_throttle
                         and abs(map_t - map_final) < 1.0 and (
                             (self.a_thr <= 1.01e-7 and e_map > map_tol) or
                             (self.a_thr >= self.a_throttle_max and e_map < -map_tol)))
            # likewise a cycle that makes no work (re-breathing so strong that the burn cannot
            # pay for the pumping) after the ramp: nothing a controller does here revives it
            dead = (valid and nmep <= 0.0 and (map_t is None or map_final is None or abs(map_t - map_final) < 1.0))
            n_stuck = n_stuck + 1 if (thr_stuck or dead) else 0
            if n_stuck >= 12:
                stopped_early = True
                break
            # controller updates for the next cycle
            if map_t is not None and valid:
                if not boosted:
                    # Newton step on the steady flow balance throttle flow = engine flow, both
                    # taken as functions of the cycle-mean MAP (so the plenum's filling during
                    # the cycle does not enter): throttle m = c*A*psi(p_src, MAP) with c
                    # calibrated on this cycle (duct loss and pulsation), engine m ~ MAP
                    # (speed-density). A = target throttle area for MAP = map_t.
                    m_thr = self.eacc[L.E_SRC_M] / res.cycle_time_s
                    # net flow through the intake valves, less the port-injected fuel it carries:
                    # equals m_thr at steady state, so the step's fixed point is MAP = map_t
                    m_eng = float(np.sum(self.done[:, L.INT_IN] - self.done[:, L.INT_OUT])) / res.cycle_time_s
                    if self.eng.injection == "pfi":
                        m_eng -= self.eacc[L.E_FUEL] / res.cycle_time_s
                    p_hi = 0.999 * self.p_src
                    r_meas, r_tgt = min(res.map_pa, p_hi), min(map_t, p_hi)
                    if m_thr > 0.0 and m_eng > 0.0:
                        ratio = (m_eng / m_thr) * (map_t / res.map_pa) * self._psi(self.p_src, r_meas) \
                            / max(self._psi(self.p_src, r_tgt), 1e-9)
                        e_now = (map_t - res.map_pa) / map_t
                        if e_prev is not None and e_now * e_prev < 0.0 and abs(e_now) > 0.5 * abs(e_prev):
                            thr_step = max(0.25, 0.5 * thr_step)   # overshooting: damp the step
                        e_prev = e_now
                        ratio = float(np.clip(ratio, 0.5, 2.0)) ** thr_step
                        # plus the intake's filling: the gas held downstream of the throttle
                        # (plenum + runners) relaxes with ~3-5 cycles at a choked throttle; half
                        # of its excess over the target is moved in the next cycle (overdrive)
                        m_tgt = m_eng * map_t / res.map_pa
                        t_plen = max(self.eacc[L.E_TPLEN] / res.cycle_time_s, 200.0)
                        dm = self.v_intake * (res.map_pa - map_t) / (287.0 * t_plen)
                        od = float(np.clip(1.0 - OVERDRIVE * thr_step * dm / (m_tgt * res.cycle_time_s), 0.2, 3.0))
                        self.a_thr = float(np.clip(self.a_thr * ratio * od, 1e-7, self.a_throttle_max))
                    if self.a_thr >= self.a_throttle_max and res.map_pa < map_t - map_tol:
                        self.message = "throttle wide open below target MAP"
                else:
                    self.p_src += relax * (map_t - res.map_pa) * 1.2
            if load_by_throttle and valid and load > 0:
                # NMEP rises roughly in proportion to MAP above the friction-free intercept
                ratio = float(np.clip(load_t / load, 0.7, 1.4))
                map_t = float(np.clip(res.map_pa * ratio ** 0.5, 0.15 * self.p_amb, 2.5 * self.p_amb))
                if map_t > 0.995 * self.p_amb and not boosted:
                    boosted = True
                    self.a_thr = self.a_throttle_max
                    self.p_src = max(self.p_src, map_t)
                elif map_t < 0.98 * self.p_amb and boosted:
                    boosted = False
                    self.p_src = self.p_amb
            if nmep_fuel and load_t is not None and load > 0 and valid:
                # fuel to hit the load, AFR bounded to a plausible band around the requested one
                m_air = float(np.mean(res.m_air_kg))
                mf = self.m_fuel * (load_t / load) ** (0.7 * relax)
                self.m_fuel = float(np.clip(mf, m_air / (afr * afr_band), m_air / (afr / afr_band)))
                # keep the burned-gas composition that of the AFR actually burned
                afr_now = m_air / max(float(np.mean(res.fuel_kg)), 1e-12)
                if abs(afr_now / self.afr_tables - 1.0) > 0.005 and it + 3 < max_cycles:
                    self._retable(afr_now)
            elif valid:
                # fuel follows the trapped air at the requested AFR
                self.m_fuel = float(np.mean(res.m_air_kg) / afr)
            if op.pexh_pa is not None:
                pd = self.p_amb
                f_now = orifice_mdot(res.pexh_pa, 700.0, 290.0, 1.33, pd, 1.0)
                f_tgt = orifice_mdot(op.pexh_pa, 700.0, 290.0, 1.33, pd, 1.0)
                m_snk = self.eacc[L.E_SNK_M] / res.cycle_time_s
                # what the restriction must pass at steady state: air + fuel - blowby
                m_eng = (self.eacc[L.E_SRC_M] + self.eacc[L.E_FUEL] - self.eacc[L.E_BB]) / res.cycle_time_s
                if f_tgt <= 0.0:
                    # a target at or below ambient passes no flow: only the open exhaust comes close
                    self.a_restr_now, pexh_floor = self.a_restr_max, True
                elif m_snk > 0 and m_eng > 0:   # (a misfiring, re-breathing cycle can have m_eng < 0)
                    # steady state: the restriction passes what the engine delivers (the exhaust
                    # tank's filling is taken out with the measured sink flow)
                    self.a_restr_now = float(self.a_restr_now * (m_eng / m_snk) ** relax * (f_now / f_tgt) ** 2.0)
                    pexh_floor = self.a_restr_now >= self.a_restr_max
                    self.a_restr_now = min(self.a_restr_now, self.a_restr_max)
            prev = res if valid else None
        assert last is not None
        theta = np.arange(self.nrec) * self.rec_step - 360.0
        names = ["p_pa", "t_k", "m_kg", "mdot_int_kg_s", "mdot_exh_kg_s", "p_int_port_pa", "p_exh_port_pa",
                 "t_exh_tc_gas_k", "u_exh_tc_m_s", "xb", "rho_exh_tc_kg_m3", "cp_exh_tc_j_kgk"]
        traces = {n: self.ctr_done[:, i, :].copy() for i, n in enumerate(names)}
        etr = {"p_plenum_pa": self.etr[L.EC_PPLEN].copy(), "p_collector_pa": self.etr[L.EC_PCOLL].copy(),
               "t_plenum_k": self.etr[L.EC_TPLEN].copy()}
        controls = {"a_throttle_m2": self.a_thr, "throttle_open_frac": self.a_thr / self.a_throttle_max,
                    "p_source_pa": self.p_src, "a_restriction_m2": self.a_restr_now,
                    "m_fuel_per_cyl_kg": self.m_fuel, "intake_phase_deg": ip, "exhaust_phase_deg": ep,
                    "afr_tables": afr, **self.events}
        # diagnostics with reasons: a result outside what a real engine would do is flagged
        diag = []
        if not converged:
            diag.append(f"not converged: stopped after {self.cycle} cycles, 12 of them at a throttle stop or "
                        "without work" if stopped_early else
                        f"not converged in {max_cycles} cycles (see convergence)")
        if map_final is not None and abs(last.map_pa - map_final) > map_tol:
            if self.a_thr <= 1.01e-7:
                diag.append("MAP target not reached with the throttle closed: exhaust re-breathing alone "
                            "holds the intake above the target")
            elif self.a_thr >= self.a_throttle_max:
                diag.append("MAP target not reached with the throttle wide open")
        if op.pexh_pa is not None and pexh_floor and last.pexh_pa > op.pexh_pa + pexh_tol:
            diag.append(f"exhaust pressure target {op.pexh_pa / 1e3:.2f} kPa is below the back pressure of "
                        f"the fully open exhaust: P_exh {last.pexh_pa / 1e3:.2f} kPa")
        nm = float(np.mean(last.nmep_pa))
        if nm <= 0.0:
            diag.append(f"NMEP {nm / 1e5:.2f} bar <= 0: the engine does not produce work")
        rg = float(last.m_resid_kg.sum() / last.m_trap_kg.sum())
        if self.eng.fuel == "gasoline" and rg > 0.4:
            diag.append(f"RGF {rg:.2f} beyond the stable-combustion limit of an SI engine (~0.3-0.4); "
                        "the Wiebe burn does not misfire, so this state has no real-engine counterpart")
        msg = "; ".join(diag)
        return RunResult(op=op, converged=converged, cycles=self.cycle, convergence=history[-1], message=msg,
                         history=history, last=last, traces=traces, engine_traces=etr, theta_deg=theta,
                         controls=controls, wall_time_s=time.perf_counter() - t_start)

    def continue_cycles(self, n: int, ccv: bool = False, op: OperatingPoint | None = None) -> list[tuple[CycleResult, dict[str, np.ndarray]]]:
        """Run n more cycles with the controls frozen; returns per-cycle results and traces."""
        out = []
        names = ["p_pa", "t_k", "m_kg", "mdot_int_kg_s", "mdot_exh_kg_s", "p_int_port_pa", "p_exh_port_pa",
                 "t_exh_tc_gas_k", "u_exh_tc_m_s", "xb", "rho_exh_tc_kg_m3", "cp_exh_tc_j_kgk"]
        comb = self.cell.get("combustion", {})
        for _ in range(n):
            if ccv and op is not None:
                self._set_burn(op, float(comb.get("ccv_sigma_ca50_deg", 0.0)),
                               float(comb.get("ccv_sigma_duration_deg", 0.0)))
            res = self._run_cycle()
            tr = {nm: self.ctr_done[:, i, :].copy() for i, nm in enumerate(names)}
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

    CHOICES = ("shared", "independent")

    @classmethod
    def resolve(cls, name: str) -> str:
        """Validated truth name."""
        if name not in cls.CHOICES:
            raise ValueError(f"truth must be one of {cls.CHOICES}, got {name!r}")
        return name

    @classmethod
    def from_cell(cls, cell: dict[str, Any]) -> "IndependentTruth":
        d = cell.get("independent_truth")
        if not d:
            raise ValueError("truth 'independent' needs an independent_truth section in the test-cell file")
        if d.get("heat_transfer", "hohenberg") != "hohenberg":
            raise ValueError(f"independent_truth.heat_transfer: only 'hohenberg', got {d['heat_transfer']!r}")
        cd = d["flow_bench_cd"]
        out = cls(float(d["t_wall_liner_k"]), float(d["t_wall_head_k"]), float(d["t_wall_piston_k"]),
                  float(d.get("ht_multiplier", 1.0)), float(d["crevice_fraction_of_clearance"]),
                  float(d["blowby_area_m2"]), tuple(map(float, cd["l_over_d"])),
                  tuple(map(float, cd["intake_factor"])), tuple(map(float, cd["exhaust_factor"])))
        n = len(out.cd_l_over_d)
        if n < 1 or len(out.cd_factor_intake) != n or len(out.cd_factor_exhaust) != n:
            raise ValueError("independent_truth.flow_bench_cd: l_over_d and the factors need equal lengths")
        if not all(0.8 <= f <= 1.2 for f in out.cd_factor_intake + out.cd_factor_exhaust):
            raise ValueError("independent_truth.flow_bench_cd: factors outside 0.8-1.2 are not a flow-bench difference")
        if not (0.0 <= out.crevice_fraction_of_clearance < 0.2 and out.blowby_area_m2 >= 0.0):
            raise ValueError("independent_truth: crevice fraction must be in [0, 0.2), blowby area >= 0")
        return out

    def set_cylinder(self, row: np.ndarray, g) -> None:
        """Fill one cylinder's parameter row."""
        row[L.C_TLINER] = self.t_wall_liner_k
        row[L.C_THEAD] = self.t_wall_head_k
        row[L.C_TPIST] = self.t_wall_piston_k
        row[L.C_HTM] = self.ht_multiplier
        row[L.C_HT_MODEL] = L.CylHeatTransfer.HOHENBERG
        row[L.C_BB_MODEL] = L.CylBlowby.ORIFICE
        row[L.C_BB_AREA] = self.blowby_area_m2
        row[L.C_V_CREV] = self.crevice_fraction_of_clearance * g.clearance_m3

    def cd_factor(self, side: str, l_over_d: np.ndarray) -> np.ndarray:
        """Flow-bench Cd correction at each L/D (held constant outside the table)."""
        f = self.cd_factor_intake if side == "intake" else self.cd_factor_exhaust
        return np.interp(np.asarray(l_over_d, float), self.cd_l_over_d, f)
