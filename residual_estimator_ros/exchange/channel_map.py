"""The channel map: which channels of a test-cell file hold what, in which unit and crank basis.

YAML layout (``config/exchange/*.yaml``; every key with its unit or allowed values)::

    format: rgf-channel-map
    version: 1
    angle_domain:
      master: ""                 # "" = the group's master channel (MDF4); CSV: the angle column
      master_unit: rad           # rad (an MDF4 angle master) or deg
      zero: firing_tdc           # firing_tdc | gas_exchange_tdc: what angle 0 of the file is
      cycle_start_deg: -360.0    # where the file's cycles begin, file basis (-360: -360..360, 0: 0..720)
      step_deg: 0.5              # crank-angle step of the traces, deg
      pressure:
        unit: bar
        absolute: false          # true: pegged absolute pressure; false: piezo (relative)
        cylinders: {1: AD/PCYL_1, 2: AD/PCYL_2}   # cylinder number 1..N -> channel
        tdc_offset_deg: {}       # cylinder -> file angle of its firing TDC, deg (missing = 0)
    cycle_domain:
      cycle: ""                  # "" = the group's master holds the cycle number; else a channel
      channels:                  # Averages field -> {name, unit}
        engine_speed_rpm: {name: CD/SPEED, unit: rpm}
        ...

The angle domain holds one cumulative crank angle per sample (cycle j of the file spans
``cycle_start_deg + 720 j`` to ``+ 720 (j + 1)``); the cycle domain one row per file cycle,
in the same order, starting with the same cycle.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

import yaml

from ..ingest.records import Averages
from .errors import ExchangeError
from .units import Kind, accepted, lookup

FORMAT = "rgf-channel-map"


class AngleZero(Enum):
    """What crank angle 0 of the file is."""

    FIRING_TDC = "firing_tdc"
    GAS_EXCHANGE_TDC = "gas_exchange_tdc"


# The kind of every Averages field (fixes the accepted units).
AVERAGE_KINDS: dict[str, Kind] = {
    "engine_speed_rpm": Kind.SPEED,
    "intake_manifold_pressure_pa": Kind.PRESSURE,
    "exhaust_manifold_pressure_pa": Kind.PRESSURE,
    "intake_air_temperature_k": Kind.TEMPERATURE,
    "exhaust_temperature_k": Kind.TEMPERATURE,
    "air_mass_flow_kg_s": Kind.MASS_FLOW,
    "fuel_mass_flow_kg_s": Kind.MASS_FLOW,
    "egr_fraction": Kind.FRACTION,
    "intake_cam_phase_deg": Kind.ANGLE,
    "exhaust_cam_phase_deg": Kind.ANGLE,
    "nmep_pa": Kind.PRESSURE,
}
# Without these the estimator cannot run (egr and nmep may be absent: 0 and not measured).
REQUIRED_AVERAGES = ("engine_speed_rpm", "intake_manifold_pressure_pa", "exhaust_manifold_pressure_pa",
                     "intake_air_temperature_k", "exhaust_temperature_k", "air_mass_flow_kg_s",
                     "fuel_mass_flow_kg_s", "intake_cam_phase_deg", "exhaust_cam_phase_deg")


@dataclass(frozen=True)
class ChannelSpec:
    """One mapped channel: its name in the file, the unit the map states, its kind."""

    name: str
    unit: str
    kind: Kind


@dataclass
class ChannelMap:
    """A parsed channel map (see the module docstring for the YAML)."""

    source: str
    pressure: dict[int, ChannelSpec]
    averages: dict[str, ChannelSpec]
    angle_master: str = ""
    angle_master_unit: str = "rad"
    zero: AngleZero = AngleZero.FIRING_TDC
    cycle_start_deg: float = -360.0
    step_deg: float = 0.5
    absolute: bool = False
    tdc_offset_deg: dict[int, float] = field(default_factory=dict)
    cycle_channel: str = ""

    @property
    def n_cylinders(self) -> int:
        return max(self.pressure)

    def field_of_channel(self) -> dict[str, str]:
        """Channel name -> what it is (for error messages)."""
        out = {s.name: f"cylinder {c} pressure" for c, s in self.pressure.items()}
        out.update({s.name: f for f, s in self.averages.items()})
        return out


def _spec(path: str, where: str, d: Any, kind: Kind) -> ChannelSpec:
    if not isinstance(d, dict) or not d.get("name"):
        raise ExchangeError(path, f"{where}: needs {{name: CHANNEL, unit: UNIT}}")
    unit = str(d.get("unit", ""))
    if lookup(unit, kind) is None:
        raise ExchangeError(path, f"{where}: unit {unit!r} is not a {kind.name.lower()} unit "
                                  f"(accepted: {', '.join(accepted(kind))})", str(d["name"]))
    return ChannelSpec(str(d["name"]), unit, kind)


def parse_channel_map(data: dict[str, Any], source: str = "<channel map>") -> ChannelMap:
    """A ChannelMap from the loaded YAML; ExchangeError naming the key on any mistake."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ExchangeError(source, f"not a channel map (needs 'format: {FORMAT}')")
    ad, cd = data.get("angle_domain"), data.get("cycle_domain")
    if not isinstance(ad, dict) or not isinstance(cd, dict):
        raise ExchangeError(source, "needs the sections 'angle_domain:' and 'cycle_domain:'")
    pr = ad.get("pressure") or {}
    cyls = pr.get("cylinders") or {}
    if not isinstance(cyls, dict) or not cyls:
        raise ExchangeError(source, "angle_domain.pressure.cylinders: needs {cylinder number: channel}")
    punit = str(pr.get("unit", ""))
    if lookup(punit, Kind.PRESSURE) is None:
        raise ExchangeError(source, f"angle_domain.pressure.unit {punit!r} is not a pressure unit "
                                    f"(accepted: {', '.join(accepted(Kind.PRESSURE))})")
    pressure: dict[int, ChannelSpec] = {}
    for c, name in cyls.items():
        try:
            ci = int(c)
        except (TypeError, ValueError):
            raise ExchangeError(source, f"angle_domain.pressure.cylinders: {c!r} is not a cylinder number")
        if ci < 1:
            raise ExchangeError(source, f"angle_domain.pressure.cylinders: cylinder {ci} (numbers start at 1)")
        pressure[ci] = ChannelSpec(str(name), punit, Kind.PRESSURE)
    averages: dict[str, ChannelSpec] = {}
    chans = cd.get("channels") or {}
    unknown = sorted(set(chans) - set(AVERAGE_KINDS))
    if unknown:
        raise ExchangeError(source, f"cycle_domain.channels: unknown field(s) {unknown}; "
                                    f"known: {', '.join(AVERAGE_KINDS)}")
    missing = [f for f in REQUIRED_AVERAGES if f not in chans]
    if missing:
        raise ExchangeError(source, f"cycle_domain.channels: the estimator needs {missing}")
    for f, d in chans.items():
        averages[f] = _spec(source, f"cycle_domain.channels.{f}", d, AVERAGE_KINDS[f])
    try:
        zero = AngleZero(str(ad.get("zero", "firing_tdc")))
    except ValueError:
        raise ExchangeError(source, f"angle_domain.zero {ad.get('zero')!r}: use "
                                    f"{' or '.join(z.value for z in AngleZero)}")
    mu = str(ad.get("master_unit", "rad"))
    if lookup(mu, Kind.ANGLE) is None:
        raise ExchangeError(source, f"angle_domain.master_unit {mu!r}: use rad or deg")
    step = float(ad.get("step_deg", 0.5))
    if not (step > 0 and abs(720.0 / step - round(720.0 / step)) < 1e-9):
        raise ExchangeError(source, f"angle_domain.step_deg {step}: must divide 720 deg")
    offs = {int(k): float(v) for k, v in (pr.get("tdc_offset_deg") or {}).items()}
    return ChannelMap(source=source, pressure=pressure, averages=averages,
                      angle_master=str(ad.get("master", "") or ""), angle_master_unit=mu, zero=zero,
                      cycle_start_deg=float(ad.get("cycle_start_deg", -360.0)), step_deg=step,
                      absolute=bool(pr.get("absolute", False)), tdc_offset_deg=offs,
                      cycle_channel=str(cd.get("cycle", "") or ""))


def load_channel_map(path: str | Path) -> ChannelMap:
    """Read and parse a channel-map YAML file (a name without suffix: config/exchange/<name>.yaml)."""
    p = Path(path)
    if not p.suffix and not p.exists():
        from ..paths import config_dir

        p = config_dir() / "exchange" / f"{path}.yaml"
    if not p.is_file():
        raise ExchangeError(p, "channel map not found")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise ExchangeError(p, f"channel map is not valid YAML: {exc}")
    return parse_channel_map(data, str(p))


assert set(AVERAGE_KINDS) == set(Averages.value_fields())  # one entry per measured field
