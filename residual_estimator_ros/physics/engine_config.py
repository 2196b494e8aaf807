"""Engine description from config/engines/<name>.yaml (see gm42_l6.yaml for keys)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..paths import config_dir
from .geometry import CylinderGeometry
from .valves import CamProfile, CdTable, ValveSet

# Resolved through paths.config_dir() (checkout, installed share/ or RGF_CONFIG_DIR); the
# functions below look it up again at call time so a later RGF_CONFIG_DIR is honoured.
ENGINES_DIR = config_dir() / "engines"


@dataclass(frozen=True)
class ThermocoupleSpec:
    """Exhaust thermocouple (SI)."""

    bead_diameter_m: float = 1.5e-3
    bead_density_kg_m3: float = 8700.0
    bead_cp_j_kgk: float = 450.0
    emissivity: float = 0.8
    wire_diameter_m: float = 0.5e-3
    wire_conductivity_w_mk: float = 25.0
    immersion_length_m: float = 0.025
    # where the bead sits, measured along the exhaust pipe from the valve; None (the shipped
    # files) = the bead sees the exhaust imaginary pipe's mixed gas. Set: it sees the gas at that
    # distance in flow order, the column moving as a plug (thermocouple.plug_flow_probe_gas;
    # measured and not adopted, docs/findings/intrinsic_error.md "Thermocouple gap")
    from_valve_m: float | None = None

    def __post_init__(self) -> None:
        if self.from_valve_m is not None and not self.from_valve_m > 0.0:
            raise ValueError(f"thermocouple.from_valve_m must be > 0 (m from the valve), got {self.from_valve_m}")


@dataclass(frozen=True)
class EngineConfig:
    """Everything the physics needs about one engine (one cylinder + layout)."""

    name: str
    n_cylinders: int
    firing_order: tuple[int, ...]
    fuel: str
    injection: str                     # 'pfi' | 'di'
    geometry: CylinderGeometry
    intake: ValveSet
    exhaust: ValveSet
    valve_event_threshold_m: float
    thermal: dict[str, float]
    intake_pipe_volume_m3: float
    exhaust_pipe_volume_m3: float
    pipe_h_min_w_m2k: float
    crankcase_pressure_pa: float
    thermocouple: ThermocoupleSpec
    polyc_start_deg: float = -90.0
    polyc_length_deg: float = 30.0
    wiebe_m: float = 2.0
    combustion_efficiency: float = 0.98
    t_fuel_k: float = 300.0
    injection_start_deg: float = -10.0   # DI only, deg after firing TDC
    injection_duration_deg: float = 10.0
    blowby_fraction: float = 0.0         # nominal blowby, fraction of trapped mass per cycle
    # the mixing plenum behind the core's intake runner (m^3; 0 = none: the adiabatic upstream
    # store), SimInputs.int_plenum_mix_volume_m3's default
    intake_plenum_mix_volume_m3: float = 0.0
    # diameter of the intake imaginary pipe (the runner, m) of the cylinder-pressure method:
    # with intake_pipe_volume_m3 it gives the runner's length V / (pi D^2 / 4), which sets the
    # column inertia and the wall area 4 V / D; None = the intake port_diameter_m
    intake_pipe_diameter_m: float | None = None
    # the core's exhaust side: 1 = the mixed exhaust imaginary pipe; N > 1 = the exhaust runner, the
    # exhaust-pipe volume as N stores in flow order (last out, first back), each parcel cooling to
    # the exhaust port wall (imaginary_pipes.exhaust_runner_cells; SimInputs.exh_runner_cells)
    exhaust_runner_cells: int = 1
    # exhaust runner (exhaust_runner_cells > 1): the fitted exhaust HT multiplier acts on the
    # near-valve cell only, the gas the thermocouple sees; the runner cells beyond it at the
    # correlation's h (imaginary_pipes.exhaust_runner_ht_near_cell_only; SimInputs.exh_runner_ht_near_only)
    exhaust_runner_ht_near_cell_only: bool = False
    # 1-sigma input uncertainties stated for this engine (parameter name -> own unit); inputs
    # not named here take estimate.uncertainty's defaults
    input_sigmas: dict[str, float] = field(default_factory=dict)
    # 1-sigma of the estimator's structural error on this engine, fraction RGF (the RMS
    # intrinsic error of the engine's own development set; section structural_uncertainty of
    # the engine file); None = not stated (the estimator then uses the GM decision set's figure)
    model_structure_sigma_rgf: float | None = None
    # port-injected fuel in the fresh charge (physics.port_fuel; section port_fuel of the engine
    # file, port injection only): "film" (liquid at t_fuel_k, the wall share evaporated off the
    # intake port wall, the rest in the air) or "manifold_vapour" (vapour at the intake
    # temperature, the default); the wall-film fraction, 0..1 (None: direct injection)
    port_fuel_model: str = "manifold_vapour"
    port_wall_film_fraction: float | None = None
    raw: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def intake_runner_diameter_m(self) -> float:
        """Diameter of the cylinder-pressure method's intake runner (imaginary pipe), m."""
        return self.intake_pipe_diameter_m or self.intake.port_diameter_m

    # ------------------------------------------------ valve events / phasers
    def intake_cam(self, cam: str | None = None) -> CamProfile:
        return self.intake.cam(cam)

    def exhaust_cam(self, cam: str | None = None) -> CamProfile:
        return self.exhaust.cam(cam)

    def intake_events(self, intake_phase_deg: float, cam: str | None = None) -> tuple[float, float]:
        """(IVO, IVC) threshold events in [0, 720) for an intake advance."""
        c = self.intake.cam(cam)
        return c.open_deg(-intake_phase_deg) % 720.0, c.close_deg(-intake_phase_deg) % 720.0

    def exhaust_events(self, exhaust_phase_deg: float, cam: str | None = None) -> tuple[float, float]:
        """(EVO, EVC) threshold events in [0, 720) for an exhaust retard."""
        c = self.exhaust.cam(cam)
        return c.open_deg(exhaust_phase_deg) % 720.0, c.close_deg(exhaust_phase_deg) % 720.0

    def phases_from_events(self, ivo_deg: float, evc_deg: float, intake_cam: str | None = None,
                           exhaust_cam: str | None = None, check_range: bool = True) -> tuple[float, float]:
        """Phaser positions (intake advance, exhaust retard; crank deg) that put
        the threshold IVO and EVC at the given angles (docs/method.md section 3 table).

        Raises ValueError when a position lies outside the phaser authority of
        the engine file (with check_range)."""
        ci = self.intake.cam(intake_cam)
        ce = self.exhaust.cam(exhaust_cam)
        ip = _wrap180(ci.open_deg() - ivo_deg)
        ep = _wrap180(evc_deg - ce.close_deg())
        if check_range:
            if not self.intake.phase_min_deg - 1e-9 <= ip <= self.intake.phase_max_deg + 1e-9:
                raise ValueError(f"IVO {ivo_deg} needs intake advance {ip:.1f} deg outside "
                                 f"[{self.intake.phase_min_deg}, {self.intake.phase_max_deg}] of cam "
                                 f"{ci.name!r}")
            if not self.exhaust.phase_min_deg - 1e-9 <= ep <= self.exhaust.phase_max_deg + 1e-9:
                raise ValueError(f"EVC {evc_deg} needs exhaust retard {ep:.1f} deg outside "
                                 f"[{self.exhaust.phase_min_deg}, {self.exhaust.phase_max_deg}] of cam "
                                 f"{ce.name!r}")
        return ip, ep


def _wrap180(x: float) -> float:
    return (x + 360.0) % 720.0 - 360.0


def _valveset(d: dict[str, Any], side: str, threshold: float, reference: str = "valve") -> ValveSet:
    cd = d["cd"]
    cams = {}
    for name, c in d["cams"].items():
        cams[name] = CamProfile(name=name, duration_deg=float(c["duration_deg"]),
                                max_lift_m=float(c["max_lift_m"]), centre_deg=float(c["centre_deg"]),
                                ramp_height_m=float(c.get("ramp_height_m", 0.3e-3)),
                                ramp_deg=float(c.get("ramp_deg", 25.0)),
                                lash_m=float(c.get("lash_m", 0.08e-3)), threshold_m=threshold,
                                event_reference=reference)
    default = d.get("default_cam", next(iter(cams)))
    if default not in cams:
        raise ValueError(f"{side}: default_cam {default!r} not among {sorted(cams)}")
    return ValveSet(n_valves=int(d["n_valves"]), diameter_m=float(d["diameter_m"]),
                    port_diameter_m=float(d["port_diameter_m"]),
                    cd=CdTable(tuple(map(float, cd["l_over_d"])), tuple(map(float, cd["forward"])),
                               tuple(map(float, cd["reverse"]))),
                    cams=cams, default_cam=default,
                    phase_min_deg=float(d.get("phase_min_deg", 0.0)),
                    phase_max_deg=float(d.get("phase_max_deg", 0.0)))


def _structural_sigma(sec: Any, path: Path) -> float | None:
    """``structural_uncertainty.rgf_sigma`` of an engine file (fraction RGF), checked; None if absent."""
    if sec is None:
        return None
    if not isinstance(sec, dict) or "rgf_sigma" not in sec:
        raise ValueError(f"engine file {path}: structural_uncertainty needs rgf_sigma (fraction RGF)")
    try:
        v = float(sec["rgf_sigma"])
    except (TypeError, ValueError):
        v = float("nan")
    if not 0.0 <= v < 1.0:   # also refuses NaN
        raise ValueError(f"engine file {path}: structural_uncertainty.rgf_sigma must be a fraction RGF "
                         f"in [0, 1), got {sec['rgf_sigma']!r}")
    return v


def _non_negative(v: Any, key: str, path: Path) -> float:
    """A finite value >= 0 of an engine file's key, checked (the key named in the error)."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        x = float("nan")
    if not (math.isfinite(x) and x >= 0.0):
        raise ValueError(f"engine file {path}: {key} must be a finite number >= 0, got {v!r}")
    return x


def _positive_or_none(v: Any, key: str, path: Path) -> float | None:
    """None (key absent) or a finite value > 0 of an engine file's key, checked."""
    if v is None:
        return None
    x = _non_negative(v, key, path)
    if x == 0.0:
        raise ValueError(f"engine file {path}: {key} must be > 0, got {v!r}")
    return x


def _exhaust_cells(v: Any, path: Path) -> int:
    """imaginary_pipes.exhaust_runner_cells of an engine file, checked: an integer 1..8 (1 = the
    mixed exhaust pipe; cylinder_kernel.NECELL_MAX)."""
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 8:
        raise ValueError(f"engine file {path}: imaginary_pipes.exhaust_runner_cells must be an integer 1..8, got {v!r}")
    return int(v)


def _flag(v: Any, key: str, path: Path) -> bool:
    """A true / false key of an engine file, checked."""
    if not isinstance(v, bool):
        raise ValueError(f"engine file {path}: {key} must be true or false, got {v!r}")
    return v


def _port_fuel(sec: Any, injection: str, path: Path) -> tuple[str, float | None]:
    """(model, wall-film fraction) of an engine file's ``port_fuel`` section, checked: port
    injection only; absent: the fuel as vapour at the intake temperature (manifold_vapour), the
    fraction port_fuel.WALL_FILM_FRACTION_NOMINAL."""
    from .port_fuel import PORT_FUEL_MODELS, WALL_FILM_FRACTION_NOMINAL

    if injection != "pfi":
        if sec is not None:
            raise ValueError(f"engine file {path}: port_fuel applies to port injection (injection: pfi), "
                             f"this engine has injection: {injection}")
        return "manifold_vapour", None
    sec = {} if sec is None else sec
    if not isinstance(sec, dict):
        raise ValueError(f"engine file {path}: port_fuel must be a mapping, got {sec!r}")
    unknown = sorted(set(sec) - {"model", "wall_film_fraction", "source"})
    if unknown:
        raise ValueError(f"engine file {path}: unknown key(s) port_fuel.{unknown[0]} "
                         "(known: model, wall_film_fraction, source)")
    model = sec.get("model", "manifold_vapour")
    if model not in PORT_FUEL_MODELS:
        raise ValueError(f"engine file {path}: port_fuel.model must be one of {PORT_FUEL_MODELS}, got {model!r}")
    v = sec.get("wall_film_fraction", WALL_FILM_FRACTION_NOMINAL)
    fw = _non_negative(v, "port_fuel.wall_film_fraction", path) if not isinstance(v, bool) else float("nan")
    if not 0.0 <= fw <= 1.0:
        raise ValueError(f"engine file {path}: port_fuel.wall_film_fraction must be a fraction in [0, 1], got {v!r}")
    return model, fw


def load_engine(name_or_path: str | Path) -> EngineConfig:
    """Load an engine by name (config/engines/<name>.yaml) or by file path."""
    p = Path(name_or_path)
    engines_dir = config_dir() / "engines"
    if not p.suffix:
        p = engines_dir / f"{name_or_path}.yaml"
    if not p.is_file():
        have = sorted(x.stem for x in engines_dir.glob("*.yaml"))
        raise FileNotFoundError(f"engine file {p} not found; known engines: {have}")
    d = yaml.safe_load(p.read_text())
    try:
        g = d["geometry"]
        geom = CylinderGeometry(float(g["bore_m"]), float(g["stroke_m"]), float(g["rod_m"]),
                                float(g["compression_ratio"]), float(g.get("pin_offset_m", 0.0)),
                                float(g.get("head_area_factor", 1.0)), float(g.get("piston_area_factor", 1.0)))
        thr = float(d.get("valve_event_threshold_m", 1e-4))
        ref = str(d.get("valve_event_reference", "valve"))
        pipes = d["imaginary_pipes"]
        tc = ThermocoupleSpec(**{k: float(v) for k, v in d.get("thermocouple", {}).items()})
        comb = d.get("combustion_defaults", {})
        inj = d.get("injection_timing", {})
        fuel = d.get("fuel", "gasoline")
        injection = d.get("injection", "pfi")
        if injection not in ("pfi", "di"):
            raise ValueError(f"injection must be 'pfi' or 'di', got {injection!r}")
        pf_model, pf_wall = _port_fuel(d.get("port_fuel"), injection, p)
        return EngineConfig(
            name=d.get("name", p.stem), n_cylinders=int(d["n_cylinders"]),
            firing_order=tuple(int(x) for x in d["firing_order"]), fuel=fuel, injection=injection,
            geometry=geom, intake=_valveset(d["intake"], "intake", thr, ref),
            exhaust=_valveset(d["exhaust"], "exhaust", thr, ref), valve_event_threshold_m=thr,
            thermal={k: float(v) for k, v in d["thermal"].items()},
            intake_pipe_volume_m3=float(pipes["intake_volume_m3"]),
            exhaust_pipe_volume_m3=float(pipes["exhaust_volume_m3"]),
            pipe_h_min_w_m2k=float(pipes.get("h_min_w_m2k", 20.0)),
            intake_plenum_mix_volume_m3=_non_negative(pipes.get("intake_plenum_mix_volume_m3", 0.0),
                                                      "imaginary_pipes.intake_plenum_mix_volume_m3", p),
            intake_pipe_diameter_m=_positive_or_none(pipes.get("intake_diameter_m"),
                                                     "imaginary_pipes.intake_diameter_m", p),
            exhaust_runner_cells=_exhaust_cells(pipes.get("exhaust_runner_cells", 1), p),
            exhaust_runner_ht_near_cell_only=_flag(pipes.get("exhaust_runner_ht_near_cell_only", False),
                                                   "imaginary_pipes.exhaust_runner_ht_near_cell_only", p),
            crankcase_pressure_pa=float(d.get("blowby", {}).get("crankcase_pressure_pa", 1e5)),
            blowby_fraction=float(d.get("blowby", {}).get("nominal_fraction", 0.0)),
            input_sigmas={str(k): float(v) for k, v in (d.get("input_uncertainty") or {}).items()},
            model_structure_sigma_rgf=_structural_sigma(d.get("structural_uncertainty"), p),
            thermocouple=tc,
            polyc_start_deg=float(d.get("polyc_window", {}).get("start_deg", -90.0)),
            polyc_length_deg=float(d.get("polyc_window", {}).get("length_deg", 30.0)),
            wiebe_m=float(comb.get("wiebe_m", 2.0)),
            combustion_efficiency=float(comb.get("combustion_efficiency", 0.98)),
            t_fuel_k=float(comb.get("t_fuel_k", 300.0)),
            injection_start_deg=float(inj.get("start_deg", -10.0)),
            injection_duration_deg=float(inj.get("duration_deg", 10.0)),
            port_fuel_model=pf_model, port_wall_film_fraction=pf_wall,
            raw=d)
    except KeyError as e:
        raise ValueError(f"engine file {p}: missing key {e}") from None
