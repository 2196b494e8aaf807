"""Units of test-cell exports and their conversion to the project's SI (deg and rpm kept).

Every quantity has a kind; a channel map states a unit, and the unit must be one of its
kind's (a pressure channel in deg C is a slip, refused). Conversion is affine:
``si = value * scale + offset``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Kind(Enum):
    """What a channel measures; fixes the SI unit it is converted to."""

    PRESSURE = "Pa"
    TEMPERATURE = "K"
    MASS_FLOW = "kg/s"
    SPEED = "rpm"
    ANGLE = "deg"
    FRACTION = "1"


@dataclass(frozen=True)
class Unit:
    """One accepted unit: its kind and the affine conversion to SI."""

    kind: Kind
    scale: float
    offset: float = 0.0


# Spellings are compared after normalise(): case-folded, blanks and '°' removed.
UNITS: dict[str, Unit] = {
    "pa": Unit(Kind.PRESSURE, 1.0), "kpa": Unit(Kind.PRESSURE, 1e3), "hpa": Unit(Kind.PRESSURE, 1e2),
    "mbar": Unit(Kind.PRESSURE, 1e2), "bar": Unit(Kind.PRESSURE, 1e5), "mpa": Unit(Kind.PRESSURE, 1e6),
    "psi": Unit(Kind.PRESSURE, 6894.757293168361),
    "k": Unit(Kind.TEMPERATURE, 1.0), "degc": Unit(Kind.TEMPERATURE, 1.0, 273.15),
    "c": Unit(Kind.TEMPERATURE, 1.0, 273.15),
    "kg/s": Unit(Kind.MASS_FLOW, 1.0), "g/s": Unit(Kind.MASS_FLOW, 1e-3), "kg/h": Unit(Kind.MASS_FLOW, 1 / 3600.0),
    "g/h": Unit(Kind.MASS_FLOW, 1e-3 / 3600.0),
    "rpm": Unit(Kind.SPEED, 1.0), "1/min": Unit(Kind.SPEED, 1.0), "min-1": Unit(Kind.SPEED, 1.0),
    "rev/min": Unit(Kind.SPEED, 1.0),
    "deg": Unit(Kind.ANGLE, 1.0), "degca": Unit(Kind.ANGLE, 1.0), "degcrank": Unit(Kind.ANGLE, 1.0),
    "rad": Unit(Kind.ANGLE, 57.29577951308232),
    "1": Unit(Kind.FRACTION, 1.0), "-": Unit(Kind.FRACTION, 1.0), "": Unit(Kind.FRACTION, 1.0),
    "%": Unit(Kind.FRACTION, 0.01),
}


def normalise(unit: str) -> str:
    """Canonical spelling: 'deg C' -> 'degc', '°C' -> 'c', 'KG/H' -> 'kg/h', '°KW' / '°CA' -> 'degca'."""
    u = unit.strip().lower().replace(" ", "").replace("\u00b0", "deg").replace("\u00ba", "deg")
    if u in ("degkw", "kw", "degcrankangle", "ca"):
        return "degca"
    if u == "degc" or u == "celsius":
        return "degc"
    return u


def lookup(unit: str, kind: Kind) -> Unit | None:
    """The Unit for a spelling if it measures ``kind``, else None."""
    u = UNITS.get(normalise(unit))
    return u if u is not None and u.kind is kind else None


def same_unit(a: str, b: str) -> bool:
    """True when two spellings mean the same unit ('bar' and 'BAR', 'degC' and '°C')."""
    ua, ub = UNITS.get(normalise(a)), UNITS.get(normalise(b))
    if ua is None or ub is None:
        return normalise(a) == normalise(b)
    return ua == ub


def accepted(kind: Kind) -> list[str]:
    """Spellings accepted for a kind (for error messages)."""
    return sorted(k for k, u in UNITS.items() if u.kind is kind and k)
