"""Port-injected fuel in the core's fresh charge: liquid fuel, its latent heat, a port-wall film.

The core mixes the fuel into the charge at the intake boundary (the charge the runner draws is
air + fuel vapour). With port injection the fuel arrives as liquid at the engine file's
``t_fuel_k``; a share f_w of it (the wall-film fraction, engine file
``port_fuel.wall_film_fraction``) wets the port wall / back of the valve and evaporates there with
heat from the wall (its vapour leaves at the film's temperature: the intake port wall's, capped at
the fuel's saturation temperature at the manifold pressure); the rest evaporates in the air and
takes its latent and sensible heat from it. The fresh charge is then the adiabatic mix of the air
(and EGR) at the measured intake temperature with that fuel, per kg of charge::

    h_fresh = y_a h_a(T_int) + y_b h_b(T_int) + y_f [(1 - f_w) h_l + f_w h_v(T_film)]
    h_l     = h_v(t_fuel) - h_fg        (liquid at t_fuel)

and its temperature is the one at which the vapour mix has that enthalpy (T_from_h), with R and
cp of the mix there. The wall's heat per kg of fuel is f_w (h_v(T_film) - h_l).

Model limits: the fuel evaporates completely before the charge reaches the cylinder (no liquid
into the cylinder, no droplet lag); the film is quasi-steady (deposited = evaporated each cycle,
no x-tau dynamics); the latent heat is the 298 K value at any t_fuel (the Watson correction is
< 0.3 % between 290 and 320 K); the fuel is mixed in at the boundary, so the whole runner carries
the cooled charge (in the engine the injector sits near the port).

Fuel data (NIST Chemistry WebBook; the core's vapour species of physics/gas.py):
- iso-octane (gasoline): h_fg 3.08e5 J/kg at 298 K (35.1 kJ/mol; Heywood 1988, App. D, lists
  308 kJ/kg), normal boiling point 372.4 K.
- n-dodecane (diesel): h_fg 3.61e5 J/kg at 298 K (61.5 kJ/mol), normal boiling point 489.5 K.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .gas import AIR, BURNED, FUEL, R_UNIVERSAL, FUELS, R_mass, T_from_h, cp_mass, species_weight, stream_h

P_ATM_PA = 101325.0

# fuel -> (latent heat at 298 K J/kg, normal boiling point K)
LATENT_HEAT: dict[str, tuple[float, float]] = {
    "gasoline": (3.08e5, 372.4),
    "diesel": (3.61e5, 489.5),
}

# wall-film fraction of an engine file that states none. Literature nominal, not fitted: closed-
# valve injection at the back of the valve deposits most of the spray on valve and port (Heywood
# 1988, ch. 7); x-tau wall-film models of warm port-injected engines fit deposited fractions of
# order 0.2-0.8 (Aquino 1981, SAE 810494): the middle of that range.
WALL_FILM_FRACTION_NOMINAL = 0.5
# its 1-sigma: a uniform distribution over the literature's 0.2-0.8, 0.6 / sqrt(12)
WALL_FILM_FRACTION_SIGMA = 0.17

PORT_FUEL_MODELS = ("film", "manifold_vapour")   # manifold_vapour: the core before (vapour at T_int)


@dataclass(frozen=True)
class FreshCharge:
    """The fresh charge at the intake boundary: temperature K, enthalpy J/kg, R and cp J/kg/K,
    and the port wall's heat to the film per kg of charge (J/kg)."""

    t_k: float
    h_j_kg: float
    r_j_kgk: float
    cp_j_kgk: float
    q_film_j_kg: float = 0.0


def saturation_temperature_k(fuel: str, p_pa: float) -> float:
    """Saturation temperature of the fuel at pressure p_pa (K): Clausius-Clapeyron from the normal
    boiling point with the latent heat of LATENT_HEAT (constant)."""
    h_fg, t_b = LATENT_HEAT[fuel]
    r_f = R_UNIVERSAL / species_weight(FUELS[fuel])
    return 1.0 / (1.0 / t_b - r_f / h_fg * math.log(p_pa / P_ATM_PA))


def film_temperature_k(fuel: str, t_wall_k: float, p_pa: float) -> float:
    """The wall film's temperature (K): the port wall's, capped at the fuel's saturation temperature."""
    return min(t_wall_k, saturation_temperature_k(fuel, p_pa))


def fresh_charge(y: np.ndarray, t_air_k: float, C: np.ndarray, *, fuel: str, t_fuel_k: float,
                 wall_film_fraction: float, t_wall_port_k: float, p_pa: float,
                 h_fg_j_kg: float | None = None) -> FreshCharge:
    """The adiabatic mix of air and EGR (mass fractions y[AIR], y[BURNED]) at t_air_k with the
    port fuel y[FUEL] (liquid at t_fuel_k; the share wall_film_fraction evaporated off the wall at
    film_temperature_k, the rest in the air). h_fg_j_kg overrides the latent heat (limit checks)."""
    if not 0.0 <= wall_film_fraction <= 1.0:
        raise ValueError(f"wall_film_fraction must be in [0, 1], got {wall_film_fraction}")
    h_fg = LATENT_HEAT[fuel][0] if h_fg_j_kg is None else float(h_fg_j_kg)
    t_film = film_temperature_k(fuel, t_wall_port_k, p_pa)
    h_l = stream_h(t_fuel_k, C, FUEL) - h_fg
    q_film = wall_film_fraction * (stream_h(t_film, C, FUEL) - h_l)     # per kg fuel
    h = y[AIR] * stream_h(t_air_k, C, AIR) + y[BURNED] * stream_h(t_air_k, C, BURNED) + y[FUEL] * (h_l + q_film)
    t = T_from_h(h, y, C, t_air_k)
    return FreshCharge(t_k=float(t), h_j_kg=float(h), r_j_kgk=float(R_mass(y, C)),
                       cp_j_kgk=float(cp_mass(t, y, C)), q_film_j_kg=float(y[FUEL] * q_film))
