"""The estimator's options as Enums, and their conversion from strings.

Config files, the CLI and ROS parameters give these options as strings; ``EstimatorConfig``
converts them once, at construction (``parse_option``), so the estimator only ever compares
Enum members. The members are ``StrEnum``: each equals, prints and serialises as its string.
"""

from __future__ import annotations

from enum import StrEnum
from typing import TypeVar


class Method(StrEnum):
    """What the simulation's boundaries are (SAE 2008-01-0093 §2 and §4)."""

    CYLINDER_PRESSURE = "cylinder-pressure"   # constant boundary pressures, four targets
    PORT_PRESSURE = "port-pressure"           # measured port traces as boundaries, airflow only


class ResidMode(StrEnum):
    """How the residual-modulation unknown acts on the simulation (module doc of estimator)."""

    A = "a"      # burned-gas source/sink, kg/cycle
    B = "b"      # backflow effective-area scale, exp(u)
    C = "c"      # exhaust boundary pressure, Pa
    BC = "bc"    # one control moving both P_exh and the backflow area


class IntakeTemperatureSite(StrEnum):
    """Where the intake air temperature (Window.t_int_k) is measured, which sets how the core
    returns the gas its runner pushed beyond its far end (docs/findings/intrinsic_error.md,
    "Diesel shared truth")."""

    # in the manifold / plenum: the reading already holds the heat of the overflow mixed into
    # it, so the overflow returns at the reading (the upstream store at the manifold temperature)
    MANIFOLD = "manifold"
    # at the air box, before the plenum: the reading is the supply air's, the overflow's heat is
    # not in it, so the overflow returns with its own (the adiabatic upstream store)
    AIR_BOX = "air-box"


class FallbackChoice(StrEnum):
    """Which fallback set-up's solution is taken when the configured set-up fails on a window."""

    # the first of EstimatorConfig.fallbacks that converges, in their order
    FIRST = "first"
    # every fallback is tried; of those that converge, the one whose simulated cylinder pressure
    # before IVC (EstimatorConfig.pre_ivc_window_deg, a part of the trace no target uses) is
    # closest to the measured trace: the set-ups are alternative accounts of how the residual
    # is modulated, and the intake stroke's measured pressure tells them apart
    PRE_IVC_PRESSURE = "pre-ivc-pressure"


class Pegging(StrEnum):
    """How the relative piezo trace gets its absolute offset."""

    POLYC = "polyc"                     # auto-pegging: the offset is an unknown of the solve
    BDC_MAP = "bdc_map"                 # trace at intake BDC := MAP, before the solve
    EXHAUST_WINDOW = "exhaust_window"   # exhaust-stroke mean := P_exh, before the solve
    KNOWN = "known"                     # EstimatorConfig.known_offset_pa


E = TypeVar("E", bound=StrEnum)


def option_values(kind: type[StrEnum]) -> tuple[str, ...]:
    """The accepted strings of an option Enum, in declaration order."""
    return tuple(m.value for m in kind)


def parse_option(kind: type[E], value: object, name: str) -> E:
    """``value`` (a member or its string) as a member of ``kind``.

    Raises ValueError naming the option and the allowed values."""
    try:
        return kind(value)
    except ValueError:
        raise ValueError(f"{name} must be one of {option_values(kind)}, got {value!r}") from None
