"""Gas properties of the three lumped streams: air, fuel vapour, burned gas.

Species data are NASA 7-coefficient polynomials (two ranges). Because NASA7 is
linear in its coefficients, a fixed-composition stream is again a NASA7
polynomial, here in mass units (J/kg/K). A mixture of the three streams with
mass fractions ``y = [air, fuel, burned]`` then has cp, h, u, s0 and R linear
in ``y``.

Sources of the coefficients (all as distributed with Cantera 3.x):
- N2, O2, Ar, CO2, H2O, CO, H2: GRI-Mech 3.0 (``gri30.yaml``).
- iso-octane C8H18: NASA thermo data "C8H18,isooctane" (note X 4/85, as in
  Cantera's ``nasa_gas.yaml``), 200-1000-6000 K.
- n-dodecane C12H26 (diesel surrogate): Reitz n-dodecane mechanism
  (``nDodecane_Reitz.yaml``), 300-1391-5000 K.

Enthalpies include the heats of formation, so the conversion of air+fuel to
burned gas at constant internal energy releases the lower heating value
(water as vapour) without a separate heat-release term.

Coefficient array layout used by every njit function here: ``C`` is a float64
array of shape (3, 16), one row per stream (AIR, FUEL, BURNED):
``[Tmid, R, a_low[0:7], a_high[0:7]]`` with a scaled by R (mass units), i.e.
cp = sum a_k T^k  [J/kg/K], h = sum a_k T^(k+1)/(k+1) + a_5  [J/kg],
s0 = a_0 ln T + sum_{k>=1} a_k T^k / k + a_6  [J/kg/K] at P_REF.
The stream-internal ideal mixing entropy is folded into a_6, so s0 of a stream
is its true entropy at P_REF; mixing entropy *between* streams is not
included (entropy is not used by the simulation; ``s_mass`` documents this).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

R_UNIVERSAL = 8314.462618  # J/kmol/K
P_REF = 101325.0  # Pa, Cantera's NASA7 reference pressure (one atmosphere)
T_STD = 298.15  # K

AIR, FUEL, BURNED = 0, 1, 2

# atomic weights, kg/kmol (Cantera's element table)
_AW = {"C": 12.011, "H": 1.008, "O": 15.999, "N": 14.007, "Ar": 39.95}

# species: (composition, Tmid, low7, high7)
_SPECIES: dict[str, tuple[dict[str, int], float, list[float], list[float]]] = {
    "N2": ({"N": 2}, 1000.0,
           [3.298677, 1.4082404e-03, -3.963222e-06, 5.641515e-09, -2.444854e-12, -1020.8999, 3.950372],
           [2.92664, 1.4879768e-03, -5.68476e-07, 1.0097038e-10, -6.753351e-15, -922.7977, 5.980528]),
    "O2": ({"O": 2}, 1000.0,
           [3.78245636, -2.99673416e-03, 9.84730201e-06, -9.68129509e-09, 3.24372837e-12, -1063.94356, 3.65767573],
           [3.28253784, 1.48308754e-03, -7.57966669e-07, 2.09470555e-10, -2.16717794e-14, -1088.45772, 5.45323129]),
    "AR": ({"Ar": 1}, 1000.0,
           [2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366],
           [2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366]),
    "CO2": ({"C": 1, "O": 2}, 1000.0,
            [2.35677352, 8.98459677e-03, -7.12356269e-06, 2.45919022e-09, -1.43699548e-13, -4.83719697e+04, 9.90105222],
            [3.85746029, 4.41437026e-03, -2.21481404e-06, 5.23490188e-10, -4.72084164e-14, -4.8759166e+04, 2.27163806]),
    "H2O": ({"H": 2, "O": 1}, 1000.0,
            [4.19864056, -2.0364341e-03, 6.52040211e-06, -5.48797062e-09, 1.77197817e-12, -3.02937267e+04, -0.849032208],  # noqa: E501 NASA-7 row
            [3.03399249, 2.17691804e-03, -1.64072518e-07, -9.7041987e-11, 1.68200992e-14, -3.00042971e+04, 4.9667701]),
    "CO": ({"C": 1, "O": 1}, 1000.0,
           [3.57953347, -6.1035368e-04, 1.01681433e-06, 9.07005884e-10, -9.04424499e-13, -1.4344086e+04, 3.50840928],
           [2.71518561, 2.06252743e-03, -9.98825771e-07, 2.30053008e-10, -2.03647716e-14, -1.41518724e+04, 7.81868772]),
    "H2": ({"H": 2}, 1000.0,
           [2.34433112, 7.98052075e-03, -1.9478151e-05, 2.01572094e-08, -7.37611761e-12, -917.935173, 0.683010238],
           [3.3372792, -4.94024731e-05, 4.99456778e-07, -1.79566394e-10, 2.00255376e-14, -950.158922, -3.20502331]),
    "IC8H18": ({"C": 8, "H": 18}, 1000.0,
               [0.815737338, 0.0732643959, 1.78300688e-05, -6.9358962e-08, 3.21629382e-11, -3.04772862e+04, 24.1509994],
               [15.9899273, 0.055318479, -1.95267072e-05, 3.11779172e-09, -1.85312577e-13, -3.58757973e+04, -60.1161414]),  # noqa: E501 NASA-7 row
    "NC12H26": ({"C": 12, "H": 26}, 1391.0,
                [-2.62181594, 0.147237711, -9.43970271e-05, 3.07441268e-08, -4.0360223e-12, -4.00654253e+04, 50.0994626],  # noqa: E501 NASA-7 row
                [38.5095037, 0.0563550048, -1.914932e-05, 2.96024862e-09, -1.7124415e-13, -5.48843465e+04, -172.670922]),  # noqa: E501 NASA-7 row
}

# Dry air, mole fractions (CO2 and trace gases folded into N2/Ar proportions).
AIR_X = {"N2": 0.78084, "O2": 0.20946, "AR": 0.00934}

FUELS = {"gasoline": "IC8H18", "diesel": "NC12H26"}

# Water-gas-shift constant K = X_CO X_H2O / (X_CO2 X_H2) for rich products;
# 3.5 is the customary frozen value (Heywood 1988, sec. 4.9.1, ~1740 K).
K_WGS = 3.5


def species_weight(name: str) -> float:
    """Molecular weight of a species, kg/kmol."""
    comp = _SPECIES[name][0]
    return sum(_AW[e] * n for e, n in comp.items())


def _stream_row(x: dict[str, float]) -> np.ndarray:
    """NASA7 row [Tmid, R, low7, high7] in mass units for a fixed mole mix."""
    tot = sum(x.values())
    x = {k: v / tot for k, v in x.items() if v > 0.0}
    tmids = {_SPECIES[k][1] for k in x}
    if len(tmids) != 1:
        raise ValueError(f"species of one stream must share Tmid, got {tmids}")
    w = sum(v * species_weight(k) for k, v in x.items())
    r = R_UNIVERSAL / w
    low = np.zeros(7)
    high = np.zeros(7)
    for k, v in x.items():
        low += v * np.asarray(_SPECIES[k][2])
        high += v * np.asarray(_SPECIES[k][3])
    smix = -sum(v * np.log(v) for v in x.values())  # ideal mixing entropy / R
    low[6] += smix
    high[6] += smix
    row = np.empty(16)
    row[0] = tmids.pop()
    row[1] = r
    row[2:9] = low * r
    row[9:16] = high * r
    return row


def fuel_formula(fuel: str) -> tuple[int, int]:
    """(n_C, n_H) of the fuel-vapour species of 'gasoline' or 'diesel'."""
    comp = _SPECIES[FUELS[fuel]][0]
    return comp["C"], comp["H"]


def stoich_afr(fuel: str) -> float:
    """Stoichiometric air/fuel mass ratio of the fuel species with AIR_X air."""
    nc, nh = fuel_formula(fuel)
    w_air = sum(v * species_weight(k) for k, v in AIR_X.items()) / sum(AIR_X.values())
    o2_per_air = AIR_X["O2"] / sum(AIR_X.values())
    n_air = (nc + nh / 4.0) / o2_per_air
    return n_air * w_air / species_weight(FUELS[fuel])


def burned_composition(fuel: str, afr: float) -> dict[str, float]:
    """Mole fractions of the products of burning `fuel` in air at mass ratio `afr`.

    Lean or stoichiometric: complete combustion (CO2, H2O, excess O2, N2, Ar).
    Rich: CO/H2 shared with CO2/H2O by the water-gas-shift constant K_WGS.
    """
    if not np.isfinite(afr) or afr <= 0.0:
        raise ValueError(f"afr must be a positive number, got {afr}")
    nc, nh = fuel_formula(fuel)
    xsum = sum(AIR_X.values())
    w_air = sum(v * species_weight(k) for k, v in AIR_X.items()) / xsum
    n_air = afr * species_weight(FUELS[fuel]) / w_air  # kmol air per kmol fuel
    o2 = n_air * AIR_X["O2"] / xsum
    n2 = n_air * AIR_X["N2"] / xsum
    ar = n_air * AIR_X["AR"] / xsum
    need = nc + nh / 4.0
    if o2 >= need:
        prod = {"CO2": nc, "H2O": nh / 2.0, "O2": o2 - need, "N2": n2, "AR": ar}
    else:
        # a CO2 + (nc-a) CO + c H2O + (nh/2-c) H2; O balance: 2a + (nc-a) + c = 2 o2
        # K = (nc-a) c / (a (nh/2-c)); eliminate c = 2 o2 - nc - a.
        o_avail = 2.0 * o2 - nc  # = a + c
        if o_avail <= 0.0:
            raise ValueError(f"afr {afr} too rich: not enough oxygen to form CO")
        hh = nh / 2.0
        # (nc-a)(o_avail-a) = K a (hh - o_avail + a)  -> quadratic in a
        qa = 1.0 - K_WGS
        qb = -(nc + o_avail) - K_WGS * (hh - o_avail)
        qc = nc * o_avail
        if abs(qa) < 1e-12:
            a = -qc / qb
        else:
            disc = qb * qb - 4.0 * qa * qc
            roots = [(-qb + s * np.sqrt(disc)) / (2.0 * qa) for s in (1.0, -1.0)]
            ok = [r for r in roots if 0.0 <= r <= min(nc, o_avail) and o_avail - r <= hh]
            if not ok:
                raise ValueError(f"no water-gas-shift solution at afr {afr}")
            a = ok[0]
        c = o_avail - a
        prod = {"CO2": a, "CO": nc - a, "H2O": c, "H2": hh - c, "N2": n2, "AR": ar}
    tot = sum(prod.values())
    return {k: v / tot for k, v in prod.items() if v > 0.0}


def build_stream_coeffs(fuel: str = "gasoline", afr: float = 14.6) -> np.ndarray:
    """Coefficient array C (3, 16) for streams [air, fuel vapour, burned gas].

    The burned-gas stream is the product of burning `fuel` at `afr` (which
    includes any excess air when lean), so EGR and residual are this stream.
    """
    if fuel not in FUELS:
        raise ValueError(f"fuel must be one of {sorted(FUELS)}, got {fuel!r}")
    C = np.empty((3, 16))
    C[AIR] = _stream_row(dict(AIR_X))
    C[FUEL] = _stream_row({FUELS[fuel]: 1.0})
    C[BURNED] = _stream_row(burned_composition(fuel, afr))
    return C


# ---------------------------------------------------------------- njit core
# The property functions of the crank-angle hot loop are inline="always": a call
# with array arguments (y, C) costs more than their arithmetic.
@njit(cache=True, inline="always")
def _row_cp(T, C, j):
    o = 2 if T < C[j, 0] else 9
    return C[j, o] + T * (C[j, o + 1] + T * (C[j, o + 2] + T * (C[j, o + 3] + T * C[j, o + 4])))


@njit(cache=True, inline="always")
def _row_h(T, C, j):
    o = 2 if T < C[j, 0] else 9
    return T * (C[j, o] + T * (C[j, o + 1] / 2.0 + T * (C[j, o + 2] / 3.0 + T * (C[j, o + 3] / 4.0
                + T * C[j, o + 4] / 5.0)))) + C[j, o + 5]


@njit(cache=True, inline="always")
def _row_s0(T, C, j):
    o = 2 if T < C[j, 0] else 9
    return (C[j, o] * np.log(T) + T * (C[j, o + 1] + T * (C[j, o + 2] / 2.0 + T * (C[j, o + 3] / 3.0
            + T * C[j, o + 4] / 4.0)))) + C[j, o + 6]


@njit(cache=True, inline="always")
def R_mass(y, C):
    """Gas constant of the mixture, J/kg/K (y: mass fractions [air, fuel, burned])."""
    return y[0] * C[0, 1] + y[1] * C[1, 1] + y[2] * C[2, 1]


@njit(cache=True)
def cp_mass(T, y, C):
    """Specific heat at constant pressure, J/kg/K."""
    return y[0] * _row_cp(T, C, 0) + y[1] * _row_cp(T, C, 1) + y[2] * _row_cp(T, C, 2)


@njit(cache=True)
def cv_mass(T, y, C):
    """Specific heat at constant volume, J/kg/K."""
    return cp_mass(T, y, C) - R_mass(y, C)


@njit(cache=True)
def gamma_mass(T, y, C):
    """Ratio of specific heats cp/cv."""
    cp = cp_mass(T, y, C)
    return cp / (cp - R_mass(y, C))


@njit(cache=True)
def h_mass(T, y, C):
    """Specific enthalpy incl. heat of formation, J/kg."""
    return y[0] * _row_h(T, C, 0) + y[1] * _row_h(T, C, 1) + y[2] * _row_h(T, C, 2)


@njit(cache=True)
def u_mass(T, y, C):
    """Specific internal energy incl. heat of formation, J/kg."""
    return h_mass(T, y, C) - R_mass(y, C) * T


@njit(cache=True)
def s_mass(T, p, y, C):
    """Specific entropy, J/kg/K: sum_j y_j s0_j(T) - R ln(p/P_REF).

    Includes the mixing entropy inside each stream but not between the
    three streams (exact for a single stream)."""
    s0 = y[0] * _row_s0(T, C, 0) + y[1] * _row_s0(T, C, 1) + y[2] * _row_s0(T, C, 2)
    return s0 - R_mass(y, C) * np.log(p / P_REF)


@njit(cache=True, inline="always")
def stream_h(T, C, j):
    """Specific enthalpy of stream j alone, J/kg."""
    return _row_h(T, C, j)


@njit(cache=True, inline="always")
def _row_h_cp(T, C, j):
    o = 2 if T < C[j, 0] else 9
    a0, a1, a2, a3, a4 = C[j, o], C[j, o + 1], C[j, o + 2], C[j, o + 3], C[j, o + 4]
    cp = a0 + T * (a1 + T * (a2 + T * (a3 + T * a4)))
    h = T * (a0 + T * (a1 / 2.0 + T * (a2 / 3.0 + T * (a3 / 4.0 + T * a4 / 5.0)))) + C[j, o + 5]
    return h, cp


@njit(cache=True, inline="always")
def h_cp_mass(T, y, C):
    """(h J/kg, cp J/kg/K) of the mixture in one pass."""
    h0, c0 = _row_h_cp(T, C, 0)
    h1, c1 = _row_h_cp(T, C, 1)
    h2, c2 = _row_h_cp(T, C, 2)
    return y[0] * h0 + y[1] * h1 + y[2] * h2, y[0] * c0 + y[1] * c1 + y[2] * c2


@njit(cache=True, inline="always")
def T_cp_from_u(u, y, C, T_guess):
    """(T K, cp J/kg/K) with u_mass(T) = u; cp is that of the last Newton
    evaluation (within the 0.02 K stop of T), saving a polynomial pass."""
    T = T_guess
    if not (T > 100.0 and T < 6000.0):
        T = 1000.0
    R = R_mass(y, C)
    cp = 1000.0
    for _ in range(30):
        h, cp = h_cp_mass(T, y, C)
        dT = (h - R * T - u) / (cp - R)
        T -= dT
        if T < 50.0:
            T = 50.0
        # quadratic convergence: after a step of dT the error left is about
        # dT^2 (dcp/dT)/(2 cp) < 1e-7 K for dT < 0.02 K
        if abs(dT) < 0.02:
            break
    return T, cp


@njit(cache=True, inline="always")
def T_cp_from_h(h, y, C, T_guess):
    """(T K, cp J/kg/K) with h_mass(T) = h (cp as in T_cp_from_u)."""
    T = T_guess
    if not (T > 100.0 and T < 6000.0):
        T = 1000.0
    cp = 1000.0
    for _ in range(30):
        hh, cp = h_cp_mass(T, y, C)
        dT = (hh - h) / cp
        T -= dT
        if T < 50.0:
            T = 50.0
        if abs(dT) < 0.02:
            break
    return T, cp


@njit(cache=True)
def T_from_u(u, y, C, T_guess):
    """Temperature (K) with u_mass(T, y, C) = u, by Newton from T_guess (``T_cp_from_u``)."""
    return T_cp_from_u(u, y, C, T_guess)[0]


@njit(cache=True)
def T_from_h(h, y, C, T_guess):
    """Temperature (K) with h_mass(T, y, C) = h, by Newton from T_guess (``T_cp_from_h``)."""
    return T_cp_from_h(h, y, C, T_guess)[0]


# ------------------------------------------------------------ Python layer
@dataclass
class GasModel:
    """Stream coefficients plus the derived fuel data for one fuel and AFR.

    Attributes: C (3, 16) coefficient array; fuel; afr (mass air/fuel);
    afr_stoich; lhv_j_kg (lower heating value implied by the polynomials at
    298.15 K, J/kg fuel); burned_x (burned-gas mole fractions).
    """

    fuel: str
    afr: float
    C: np.ndarray = field(repr=False)
    afr_stoich: float
    lhv_j_kg: float
    burned_x: dict[str, float]

    @classmethod
    def build(cls, fuel: str = "gasoline", afr: float = 14.6) -> "GasModel":
        """Coefficients for `fuel` ('gasoline'|'diesel') burned at `afr`."""
        C = build_stream_coeffs(fuel, afr)
        return cls(fuel=fuel, afr=afr, C=C, afr_stoich=stoich_afr(fuel),
                   lhv_j_kg=heating_value(C, afr), burned_x=burned_composition(fuel, afr))

    def y(self, air: float, fuel: float, burned: float) -> np.ndarray:
        """Normalised mass-fraction vector from stream masses."""
        v = np.array([air, fuel, burned], dtype=np.float64)
        return v / v.sum()


def heating_value(C: np.ndarray, afr: float) -> float:
    """Energy released per kg of fuel when air+fuel at `afr` become burned gas
    at 298.15 K (lower heating value for lean/stoichiometric mixtures), J/kg."""
    ha = stream_h(T_STD, C, AIR)
    hf = stream_h(T_STD, C, FUEL)
    hb = stream_h(T_STD, C, BURNED)
    return (hf + afr * ha) - (1.0 + afr) * hb
