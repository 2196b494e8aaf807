"""Typed test-cell configuration: config/testcell/<engine>.yaml as nested dataclasses.

The file is read once into a :class:`TestCellConfig`; every default lives here, in the field
definitions, and nowhere else. Keys keep the names (and units) of the YAML file. A key the
dataclasses do not know is rejected with its dotted path and the file, so a misspelt
tolerance cannot silently fall back to its default. Adding a section: write a frozen
dataclass for it (defaults on the fields) and add it as a field of TestCellConfig (with a
default_factory if the section is optional); the loader walks the dataclasses, nothing else
changes.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


class NmepControl(enum.Enum):
    """How the load (NMEP or gross IMEP) target is met."""

    FUEL = "fuel"   # fuel per cycle moves (AFR within controllers.afr_band of the requested one)
    AFR = "afr"     # fuel follows the trapped air at the requested AFR; the load is a result


class BurnDilutionModel(enum.Enum):
    """Whether the test cell's burn feels the trapped charge's dilution (combustion.burn_dilution)."""

    NONE = "none"                        # the configured Wiebe duration at any dilution: never misfires
    METGHALCHI_KECK = "metghalchi_keck"  # duration / (S_L(x_b) / S_L(x_ref)), S_L ~ 1 - 2.06 x_b^0.77;
    # start of combustion held; the burn ends at EVO, complete or not (partial burn, misfire)
    METGHALCHI_KECK_CA50 = "metghalchi_keck_ca50"  # the same, CA50 held instead of the start


@dataclass(frozen=True)
class Ambient:
    p_pa: float
    t_k: float


@dataclass(frozen=True)
class Grid:
    dx_m: float                 # pipe cell size
    cfl: float                  # CFL number of the explicit pipe scheme
    dphi_max_deg: float         # largest crank step regardless of CFL


@dataclass(frozen=True)
class Pipe:
    """A pipe with one wall temperature (inlet duct, downpipe, tailpipe)."""

    length_m: float
    d_in_m: float
    d_out_m: float
    t_wall_k: float


@dataclass(frozen=True)
class Runner:
    """A per-cylinder runner; the wall temperature varies linearly from its inlet to its outlet."""

    length_m: float
    d_in_m: float
    d_out_m: float
    t_wall_in_k: float
    t_wall_out_k: float
    ht_mult: float = 1.0
    friction_mult: float = 1.0


@dataclass(frozen=True)
class Throttle:
    bore_m: float
    cd: float                   # effective area = cd * open fraction * bore area


@dataclass(frozen=True)
class Plenum:
    volume_m3: float
    t_wall_k: float = 300.0
    h_a_w_k: float = 0.0        # wall conductance


@dataclass(frozen=True)
class ExhaustVolume:
    """Collector (one per exhaust group) or merge junction."""

    volume_m3: float
    t_wall_k: float = 600.0
    h_a_w_k: float = 0.0


@dataclass(frozen=True)
class Intake:
    inlet_duct: Pipe
    throttle: Throttle
    plenum: Plenum
    runner: Runner
    transducer_from_valve_m: float
    injector_from_valve_m: float


@dataclass(frozen=True)
class Exhaust:
    runner: Runner
    transducer_from_valve_m: float
    thermocouple_from_valve_m: float
    collector: ExhaustVolume
    tailpipe: Pipe
    restriction_area_m2: float
    groups: tuple[tuple[int, ...], ...] | None = None   # None: one group of all cylinders
    downpipe: Pipe | None = None          # required with more than one group
    merge: ExhaustVolume | None = None    # required with more than one group
    # primary length per cylinder (m, cylinder 1 first): a manifold whose ports are at different
    # distances from their collector (a log or a cast manifold); None: runner.length_m for all
    runner_length_by_cylinder_m: tuple[float, ...] | None = None

    def runner_length_m(self, cylinder: int) -> float:
        """Primary length of cylinder `cylinder` (1-based)."""
        by = self.runner_length_by_cylinder_m
        return by[cylinder - 1] if by else self.runner.length_m


@dataclass(frozen=True)
class FuelInjection:
    """Port injection (engines with injection: pfi): timing, and the energy of the fuel.

    port_fuel_model "film" (default): the fuel arrives as liquid at the engine file's t_fuel_k;
    wall_film_fraction of it wets the port wall / valve and evaporates with heat from the wall
    (booked as wall heat), the rest evaporates in the gas with its latent heat from the gas.
    "cell_temperature": the sessions <= 9 cell, vapour at the injector cell's gas temperature
    with no heat booked (for comparison)."""

    pfi_start_deg: float = 60.0         # deg after firing TDC
    pfi_duration_deg: float = 120.0
    port_fuel_model: str = "film"
    wall_film_fraction: float = 0.5     # of the injected mass, 0..1

    def __post_init__(self) -> None:
        if self.port_fuel_model not in PORT_FUEL_MODELS:
            raise ValueError(f"fuel_injection.port_fuel_model must be one of {PORT_FUEL_MODELS}, "
                             f"got {self.port_fuel_model!r}")
        if not 0.0 <= self.wall_film_fraction <= 1.0:
            raise ValueError(f"fuel_injection.wall_film_fraction must be in [0, 1], got {self.wall_film_fraction}")


PORT_FUEL_MODELS = ("film", "cell_temperature")


@dataclass(frozen=True)
class Combustion:
    """Burn defaults of the test cell (an operating point may override CA50, duration, AFR)."""

    ca50_deg: float = 9.0
    burn_10_90_deg: float = 30.0
    ccv_sigma_ca50_deg: float = 0.0     # cycle-to-cycle variation (1 sigma), used with ccv=True
    ccv_sigma_duration_deg: float = 0.0
    blowby_fraction: float = 0.02       # of the trapped mass per cycle
    afr: float = 14.5
    # dilution-limited burn (off by default): the configured duration holds at the burned-gas
    # fraction dilution_reference_xb; docs/findings/testcell_combustion_dilution.md
    burn_dilution: BurnDilutionModel = BurnDilutionModel.NONE
    dilution_reference_xb: float = 0.2


@dataclass(frozen=True)
class Controllers:
    map_tol_pa: float = 500.0
    nmep_tol_rel: float = 0.01
    pexh_tol_pa: float = 500.0
    relax: float = 0.7                  # under-relaxation of the cycle-to-cycle updates
    nmep_control: NmepControl | None = None   # None: FUEL for DI engines, AFR otherwise
    afr_band: float = 1.25              # fuel control: AFR within [afr / band, afr * band]
    map_ramp_cycles: float = 4.0        # time constant of the throttled-MAP ramp


@dataclass(frozen=True)
class Convergence:
    max_cycles: int = 60
    min_cycles: int = 6
    rgf_tol: float = 2e-4               # change of RGF (fraction) between successive cycles
    mass_tol_rel: float = 1e-3          # relative change of trapped mass (airflow: 5x) between cycles
    balance_tol_rel: float = 5e-4       # |mass in - mass out| / mass in over the cycle


class TruthModel(enum.Enum):
    """Which cylinder sub-models the test cell's truth runs."""

    SHARED = "shared"              # the estimator's own (Woschni, fixed-fraction blowby, file Cd)
    INDEPENDENT = "independent"    # the test cell's own: section independent_truth


class TruthSubModel(enum.Enum):
    """One sub-model of the independent truth; listed in ``shared_sub_models`` it runs the
    shared (estimator's) version instead, to split the independent truth's error."""

    HEAT_TRANSFER = "heat_transfer"                # Hohenberg and its multiplier -> Woschni, 1
    WALL_TEMPERATURES = "wall_temperatures"        # own liner / head / piston -> engine file's
    CREVICE = "crevice"                            # crevice volume -> none
    BLOWBY = "blowby"                              # ring-pack orifice -> fixed fraction of the charge
    FLOW_BENCH_CD = "flow_bench_cd"                # own flow-bench Cd -> engine file's table
    MANIFOLD_TEMPERATURE = "manifold_temperature"  # T_int in the manifold -> at the air box


@dataclass(frozen=True)
class FlowBenchCd:
    """The engine's own flow-bench Cd over the engine file's table, as factors at L/D points."""

    l_over_d: tuple[float, ...]
    intake_factor: tuple[float, ...]
    exhaust_factor: tuple[float, ...]


@dataclass(frozen=True)
class IndependentTruthConfig:
    """What the real engine does differently from the analyst's engine file (every value an
    engineering choice of the test-cell file)."""

    t_wall_liner_k: float
    t_wall_head_k: float
    t_wall_piston_k: float
    crevice_fraction_of_clearance: float    # crevice volume / clearance volume
    blowby_area_m2: float                   # effective ring-pack leak area
    flow_bench_cd: FlowBenchCd
    heat_transfer: str = "hohenberg"        # in-cylinder correlation (only Hohenberg so far)
    ht_multiplier: float = 1.0
    # the engine's own combustion efficiency (fraction of the charge the Wiebe burn converts);
    # None = the engine file's combustion_defaults.combustion_efficiency (the analyst's value)
    combustion_efficiency: float | None = None
    # sub-models switched back to the shared ones (a study of which one moves the error);
    # () = every sub-model the test cell's own, the published independent truth
    shared_sub_models: tuple[TruthSubModel, ...] = ()


@dataclass(frozen=True)
class TestCellConfig:
    """The test cell around an engine: ambient, pipes and volumes, controllers, convergence."""

    __test__ = False  # not a pytest test class despite the name

    ambient: Ambient
    grid: Grid
    intake: Intake
    exhaust: Exhaust
    engine: str | None = None           # the engine file this cell was made for (informative)
    fuel_injection: FuelInjection = field(default_factory=FuelInjection)
    combustion: Combustion = field(default_factory=Combustion)
    controllers: Controllers = field(default_factory=Controllers)
    convergence: Convergence = field(default_factory=Convergence)
    truth: TruthModel = TruthModel.SHARED
    independent_truth: IndependentTruthConfig | None = None
    source: str = field(default="<dict>", compare=False)   # file it was read from (for errors)

    @classmethod
    def load(cls, path: str | Path) -> "TestCellConfig":
        """Read and check a test-cell YAML file."""
        p = Path(path)
        return cls.from_dict(yaml.safe_load(p.read_text()), source=str(p))

    @classmethod
    def from_dict(cls, d: Any, source: str = "<dict>") -> "TestCellConfig":
        """Build from the parsed YAML mapping; unknown or missing keys raise ValueError naming
        the key and the source."""
        cfg = _build(cls, d, "", source, skip=("source",))
        return dataclasses.replace(cfg, source=source)

    def exhaust_groups(self, n_cylinders: int) -> list[list[int]]:
        """Exhaust groups as lists of cylinder numbers (default: one group of all cylinders)."""
        groups = self.exhaust.groups
        return [list(g) for g in groups] if groups else [list(range(1, n_cylinders + 1))]

    def scaled_to_one_cylinder(self, n: int) -> "TestCellConfig":
        """The single-cylinder sub-configuration of an n-cylinder cell: plenum volume and
        restriction area / n, throttle bore, inlet duct and tailpipe diameters / sqrt(n)."""
        rn = math.sqrt(n)
        i, e = self.intake, self.exhaust
        duct = dataclasses.replace(i.inlet_duct, d_in_m=i.inlet_duct.d_in_m / rn, d_out_m=i.inlet_duct.d_out_m / rn)
        intake = dataclasses.replace(
            i, inlet_duct=duct, throttle=dataclasses.replace(i.throttle, bore_m=i.throttle.bore_m / rn),
            plenum=dataclasses.replace(i.plenum, volume_m3=i.plenum.volume_m3 / n))
        tail = dataclasses.replace(e.tailpipe, d_in_m=e.tailpipe.d_in_m / rn, d_out_m=e.tailpipe.d_out_m / rn)
        by = e.runner_length_by_cylinder_m
        exhaust = dataclasses.replace(e, groups=((1,),), restriction_area_m2=e.restriction_area_m2 / n,
                                      tailpipe=tail, runner_length_by_cylinder_m=by[:1] if by else None)
        return dataclasses.replace(self, intake=intake, exhaust=exhaust)


def _build(cls: type, d: Any, where: str, source: str, skip: tuple[str, ...] = ()) -> Any:
    """Dataclass cls from mapping d (at dotted path `where` of the file `source`)."""
    if not isinstance(d, dict):
        raise ValueError(f"test-cell config {source}: {where or 'top level'} must be a mapping, got {d!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name not in skip}
    unknown = [k for k in d if k not in fields]
    if unknown:
        raise ValueError(f"test-cell config {source}: unknown key {_join(where, str(unknown[0]))} "
                         f"(known here: {', '.join(fields)})")
    kw = {}
    for name, f in fields.items():
        key = _join(where, name)
        if name not in d:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ValueError(f"test-cell config {source}: missing key {key}")
            continue
        kw[name] = _value(hints[name], d[name], key, source)
    return cls(**kw)


def _value(tp: Any, v: Any, key: str, source: str) -> Any:
    """v converted to the annotated type tp (dataclass, Enum, float, int, str, tuples, Optional)."""
    args = typing.get_args(tp)
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        if v is None and type(None) in args:
            return None
        (tp,) = [a for a in args if a is not type(None)]
        return _value(tp, v, key, source)
    if dataclasses.is_dataclass(tp):
        return _build(tp, v, key, source)
    try:
        if isinstance(tp, type) and issubclass(tp, enum.Enum):
            return tp(v)
        if typing.get_origin(tp) is tuple:
            if not isinstance(v, (list, tuple)):
                raise TypeError("not a list")
            return tuple(_value(args[0], x, f"{key}[{j}]", source) for j, x in enumerate(v))
        if tp is float:
            if isinstance(v, bool):
                raise TypeError("not a number")
            return float(v)
        if tp is int:
            if isinstance(v, bool) or not float(v).is_integer():
                raise TypeError("not an integer")
            return int(v)
        if tp is str:
            if not isinstance(v, str):
                raise TypeError("not a string")
            return v
    except (TypeError, ValueError) as exc:
        raise ValueError(f"test-cell config {source}: {key} = {v!r} is not a valid "
                         f"{getattr(tp, '__name__', tp)} ({exc})") from None
    raise TypeError(f"test-cell config: no reader for type {tp} of {key}")


def _join(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name
