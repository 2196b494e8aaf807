"""Residual gas fraction from in-cylinder and exhaust CO2 samples (docs/method.md §5).

The in-cylinder sample (taken during compression) is a mixture of unburned
fresh charge (air, plus fuel vapour for a homogeneous charge) and burned gas
(internal residual plus external EGR). Burned gas is assumed to have the
exhaust composition, and fresh air carries no CO2 (ambient CO2, ~0.04 %, is
neglected; subtract it from both samples beforehand if it matters).

Formula (all CO2 values wet molar fractions, W molecular weights in kg/mol):

    r   = x_CO2,cyl / x_CO2,exh          molar fraction of burned gas in the sample
    b   = r W_exh / (r W_exh + (1 - r) W_u)
        = (x_CO2,cyl / x_CO2,exh) (W_exh / W_cyl)   burned-gas mass fraction of the sample

with W_cyl = r W_exh + (1 - r) W_u the sample's molecular weight and W_u the
molecular weight of the unburned part (air + fuel vapour for a homogeneous
charge, air alone for late-injection / stratified charge). Without EGR, b is
the RGF of the paper's formula ([CO2]_cyl/[CO2]_exh)(W_exh/W_cyl).

EGR: with e = M_egr / (M_air + M_egr) (EGR mass fraction of the intake gas, the
quantity an intake-CO2 EGR measurement gives), per unit air mass
M_air = 1, M_egr = e / (1 - e), M_fuel = 1/AFR (0 in a stratified sample) and
S = M_air + M_fuel + M_egr, so b = (M_resid + M_egr) / (M_resid + S) gives

    M_resid = (b S - M_egr) / (1 - b),   RGF = M_resid / (M_resid + S).

Both definitions are returned: ``rgf_with_fuel`` = M_resid / (M_air + M_fuel +
M_egr + M_resid) (homogeneous charge) and ``rgf_no_fuel`` = M_resid / (M_air +
M_egr + M_resid) (late injection: the trapped charge at IVC holds no fuel).
The fuel mass per unit air is 1/AFR in both.

Exhaust composition: complete combustion of CH_y fuel with dry air; rich
mixtures split C between CO2/CO and H between H2O/H2 with the water-gas shift
constant K = n_CO n_H2O / (n_CO2 n_H2) = 3.5 (Heywood, Internal Combustion
Engine Fundamentals, §4.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Atomic / molecular weights, kg/mol.
W_C = 0.012011
W_H = 0.001008
W_O2 = 0.031998
W_N2 = 0.028014
W_AR = 0.039948
W_CO2 = 0.044009
W_CO = 0.028010
W_H2O = 0.018015
W_H2 = 0.002016

# Dry air, molar fractions (CO2 neglected, its 0.04 % folded into N2).
AIR_X = {"O2": 0.2095, "N2": 0.7812, "Ar": 0.0093}
W_AIR = AIR_X["O2"] * W_O2 + AIR_X["N2"] * W_N2 + AIR_X["Ar"] * W_AR  # 0.028960 kg/mol

K_WATER_GAS = 3.5  # Heywood: n_CO n_H2O / (n_CO2 n_H2) for rich exhaust


@dataclass(frozen=True)
class FuelSpec:
    """Fuel as CH_y with the molecular weight of its vapour (for the sample's W)."""

    h_to_c: float          # molar H/C ratio y
    w_molecule: float      # kg/mol of the fuel vapour molecule

    @property
    def w_per_carbon(self) -> float:
        """kg per mol of C atoms (the CH_y unit)."""
        return W_C + self.h_to_c * W_H


# Engineering choices (Heywood Table D.4 orders of magnitude): typical gasoline
# C~7.9H~14.8, diesel C~12.3H~22.2.
FUELS: dict[str, FuelSpec] = {
    "gasoline": FuelSpec(h_to_c=1.87, w_molecule=0.110),
    "diesel": FuelSpec(h_to_c=1.80, w_molecule=0.170),
}


def stoich_afr(fuel: FuelSpec) -> float:
    """Stoichiometric air-fuel mass ratio of CH_y with the dry air above."""
    n_air = (1.0 + fuel.h_to_c / 4.0) / AIR_X["O2"]
    return n_air * W_AIR / fuel.w_per_carbon


def exhaust_composition(afr: float, fuel: FuelSpec) -> dict[str, float]:
    """Moles of product species per mol of fuel carbon at air-fuel mass ratio ``afr``."""
    if not (afr > 0.0 and math.isfinite(afr)):
        raise ValueError(f"air-fuel ratio must be positive and finite, got {afr!r}")
    y = fuel.h_to_c
    n_air = afr * fuel.w_per_carbon / W_AIR
    o2 = AIR_X["O2"] * n_air
    prod = {"N2": AIR_X["N2"] * n_air, "Ar": AIR_X["Ar"] * n_air}
    o2_stoich = 1.0 + y / 4.0
    if o2 >= o2_stoich:
        prod.update(CO2=1.0, H2O=y / 2.0, O2=o2 - o2_stoich, CO=0.0, H2=0.0)
        return prod
    # Rich: a = n_CO2, CO = 1 - a, O balance gives n_H2O = 2 o2 - 2a - (1-a) = 2 o2 - 1 - a,
    # H2 = y/2 - n_H2O; water-gas shift fixes a.
    if 2.0 * o2 < 1.0:
        raise ValueError(f"air-fuel ratio {afr} too rich: not enough O2 to form CO")

    def shift(a: float) -> float:
        co, h2o = 1.0 - a, 2.0 * o2 - 1.0 - a
        h2 = y / 2.0 - h2o
        return co * h2o - K_WATER_GAS * a * h2

    lo, hi = max(0.0, 2.0 * o2 - 1.0 - y / 2.0), min(1.0, 2.0 * o2 - 1.0)
    flo = shift(lo)
    for _ in range(200):  # bisection: shift() is monotone decreasing in a on [lo, hi]
        mid = 0.5 * (lo + hi)
        fm = shift(mid)
        if (fm > 0.0) == (flo > 0.0):
            lo, flo = mid, fm
        else:
            hi = mid
    a = 0.5 * (lo + hi)
    h2o = 2.0 * o2 - 1.0 - a
    prod.update(CO2=a, CO=1.0 - a, H2O=h2o, H2=y / 2.0 - h2o, O2=0.0)
    return prod


_W = {"CO2": W_CO2, "CO": W_CO, "H2O": W_H2O, "H2": W_H2, "O2": W_O2, "N2": W_N2, "Ar": W_AR}


def exhaust_molar_mass(afr: float, fuel: FuelSpec) -> float:
    """Molecular weight of the wet exhaust, kg/mol."""
    prod = exhaust_composition(afr, fuel)
    n = sum(prod.values())
    m = sum(v * _W[k] for k, v in prod.items())
    return m / n


def exhaust_co2_fraction(afr: float, fuel: FuelSpec) -> float:
    """Wet molar CO2 fraction of the exhaust (for checks and synthetic samples)."""
    prod = exhaust_composition(afr, fuel)
    return prod["CO2"] / sum(prod.values())


def unburned_molar_mass(afr: float, fuel: FuelSpec, with_fuel: bool) -> float:
    """Molecular weight of the unburned part of the cylinder sample, kg/mol."""
    if not with_fuel:
        return W_AIR
    n = 1.0 / W_AIR + 1.0 / (afr * fuel.w_molecule)   # mol per kg air
    return (1.0 + 1.0 / afr) / n


@dataclass(frozen=True)
class Co2Rgf:
    """Result of :func:`rgf_from_co2` (fractions 0..1, molecular weights kg/mol)."""

    rgf: float                  # definition matching the charge type
    rgf_with_fuel: float        # M_resid / (M_air + M_fuel + M_egr + M_resid)
    rgf_no_fuel: float          # M_resid / (M_air + M_egr + M_resid)
    burned_gas_fraction: float  # (M_resid + M_egr) / M_trap, same denominator as ``rgf``
    sample_burned_mass_fraction: float  # b of the sample
    w_cyl: float
    w_exh: float
    w_unburned: float
    charge: str


def rgf_from_co2(
    x_co2_cyl: float,
    x_co2_exh: float,
    afr: float,
    fuel: str | FuelSpec = "gasoline",
    egr_fraction: float = 0.0,
    charge: str = "homogeneous",
) -> Co2Rgf:
    """RGF from wet molar CO2 fractions of an in-cylinder and an exhaust sample.

    ``egr_fraction`` is M_egr/(M_air+M_egr) of the intake gas (0..1); ``charge``
    is "homogeneous" (sample = air + fuel vapour + burned gas) or "stratified"
    (late injection: sample holds no fuel). See the module docstring for the formula.
    """
    spec = FUELS[fuel] if isinstance(fuel, str) else fuel
    if charge not in ("homogeneous", "stratified"):
        raise ValueError(f"charge must be 'homogeneous' or 'stratified', got {charge!r}")
    if not (0.0 < x_co2_exh < 1.0):
        raise ValueError(f"exhaust CO2 molar fraction must be in (0, 1), got {x_co2_exh!r}")
    if not (0.0 <= x_co2_cyl <= x_co2_exh):
        raise ValueError(
            f"cylinder CO2 fraction {x_co2_cyl!r} must lie in [0, exhaust CO2 {x_co2_exh!r}]")
    if not (0.0 <= egr_fraction < 1.0):
        raise ValueError(f"EGR fraction must be in [0, 1), got {egr_fraction!r}")
    with_fuel = charge == "homogeneous"
    w_exh = exhaust_molar_mass(afr, spec)
    w_u = unburned_molar_mass(afr, spec, with_fuel)
    r = x_co2_cyl / x_co2_exh
    w_cyl = r * w_exh + (1.0 - r) * w_u
    b = r * w_exh / w_cyl
    m_egr = egr_fraction / (1.0 - egr_fraction)
    m_fuel = 1.0 / afr
    s_sample = 1.0 + m_egr + (m_fuel if with_fuel else 0.0)
    if b >= 1.0:
        raise ValueError("cylinder sample is pure burned gas: RGF undefined (check the sample)")
    m_resid = (b * s_sample - m_egr) / (1.0 - b)
    if m_resid < 0.0:
        raise ValueError(
            f"sample holds less burned gas ({b:.4f}) than the EGR alone implies: check EGR or samples")
    rgf_wf = m_resid / (m_resid + 1.0 + m_egr + m_fuel)
    rgf_nf = m_resid / (m_resid + 1.0 + m_egr)
    denom = m_resid + 1.0 + m_egr + (m_fuel if with_fuel else 0.0)
    return Co2Rgf(
        rgf=rgf_wf if with_fuel else rgf_nf,
        rgf_with_fuel=rgf_wf,
        rgf_no_fuel=rgf_nf,
        burned_gas_fraction=(m_resid + m_egr) / denom,
        sample_burned_mass_fraction=b,
        w_cyl=w_cyl,
        w_exh=w_exh,
        w_unburned=w_u,
        charge=charge,
    )
