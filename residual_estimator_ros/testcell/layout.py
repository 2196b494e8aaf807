"""Array layouts of the test cell's numba kernel: column names and sizes (no code).

Every flat array the kernel shares with engine.MultiCylinderEngine is indexed by the
names below; each size is derived from the last index of its layout (``N... = LAST + 1``),
so adding a column means adding a name at the end and nothing else. Sub-model choices of
the cylinder (which wall-heat correlation, which blowby model) are integer columns of the
cylinder parameters with their values as IntEnums here; a new sub-model adds an enum value
and a branch in kernel.py's dispatch helper, and the Python side writes the choice into
``cpar``.
"""

from __future__ import annotations

from enum import IntEnum


class CylHeatTransfer(IntEnum):
    """In-cylinder wall heat-transfer correlation (cpar[:, C_HT_MODEL])."""

    WOSCHNI = 0   # Woschni (1967), motored reference at IVC: physics.heat_transfer
    HOHENBERG = 1  # Hohenberg (1979): testcell.cylinder_models (the independent truth)


class CylBlowby(IntEnum):
    """Blowby model (cpar[:, C_BB_MODEL])."""

    PRESSURE_PROPORTIONAL = 0   # C_BB of the trapped mass per cycle, rate ~ (p - p_crank)
    ORIFICE = 1                 # compressible flow through the ring-pack leak area C_BB_AREA


class BurnDilution(IntEnum):
    """How the burn duration depends on the trapped charge's dilution (cpar[:, C_DIL_MODEL])."""

    NONE = 0             # the configured Wiebe duration at every dilution (never misfires)
    METGHALCHI_KECK = 1  # duration x S_L(x_ref) / S_L(x_b), S_L ~ 1 - 2.06 x_b^0.77 (Heywood 1988, ch. 9),
                         # start of combustion held (spark timing of the reference burn)
    METGHALCHI_KECK_CA50 = 2  # the same duration, CA50 held (spark advanced with dilution, MBT-like)


class InjectionMode(IntEnum):
    """Fuel path (cpar[:, C_INJ_MODE])."""

    NONE = 0
    PORT = 1     # vapour source in the runner cell next to the valve, over a crank window
    DIRECT = 2   # into the cylinder as it burns


class PortFuelModel(IntEnum):
    """Energy of the port-injected fuel (cpar[:, C_PF_MODEL]), config fuel_injection.port_fuel_model."""

    CELL_TEMPERATURE = 0   # vapour at the injector cell's gas temperature (sessions <= 9: no heat booked)
    FILM = 1               # liquid at t_fuel_k: a wall-film share evaporates off the port wall
                           # (wall heat), the rest in the gas (latent heat from the gas)


# ---- cylinder state columns (cs, and done: the state at the end of the last completed cycle)
MA, MF, MB = 0, 1, 2                 # in-cylinder masses air / fuel / burned (kg)
P_IVC, V_IVC, T_IVC, G_IVC, MA_IVC, MF_IVC, MB_IVC = 3, 4, 5, 6, 7, 8, 9   # trapped state at IVC
WORK, XB, MA_C0, MF_C0, FUEL_IN, BB_M, PDT, PDT_PREV, MTRAP_PREV = 10, 11, 12, 13, 14, 15, 16, 17, 18
INT_IN, INT_OUT, EXH_OUT, EXH_IN, QWALL = 19, 20, 21, 22, 23
INT_IN_B, EXH_IN_B, INT_OUT_B, IVC_DONE, PSI_PREV = 24, 25, 26, 27, 28
WORK_GROSS, M_EVO, QCOMB_FUEL, MIN_P = 29, 30, 31, 32
CREV_MA, CREV_MF, CREV_MB, CREV_H = 33, 34, 35, 36   # crevice species masses (kg), enthalpy (J)
# dilution-limited burn (BurnDilution.METGHALCHI_KECK): laminar flame speed of this cycle's trapped
# charge over that of the reference dilution (set at IVC; <= 0: the flame does not propagate)
SL_RATIO = 37
NCS = SL_RATIO + 1
# per-cycle accumulators, zeroed when a cylinder's cycle completes
CYCLE_ACCUMULATORS = (WORK, WORK_GROSS, FUEL_IN, BB_M, PDT, INT_IN, INT_OUT, EXH_OUT, EXH_IN,
                      QWALL, INT_IN_B, EXH_IN_B, INT_OUT_B, IVC_DONE, XB, M_EVO, QCOMB_FUEL)

# ---- cylinder parameter columns (cpar)
C_OFF, C_TH0, C_DTH, C_WM, C_WA, C_ETA, C_MFUEL, C_INJ_MODE, C_INJ_START, C_INJ_DUR = range(10)
C_BB, C_BORE, C_SP, C_VD, C_TLINER, C_THEAD, C_TPIST, C_HTM, C_AHEAD, C_APIST = range(10, 20)
C_PSI_IVC, C_PSI_EVO, C_HFUEL, C_INT_END, C_EXH_END, C_PORT_CELL, C_PINT_CELL, C_PEXH_CELL = range(20, 28)
C_TC_CELL, C_PCRANK, C_AFR_TAB = 28, 29, 30
C_HT_MODEL, C_BB_MODEL = 31, 32      # sub-model choices: CylHeatTransfer, CylBlowby
C_BB_AREA, C_V_CREV = 33, 34         # ring-pack leak area (m^2, CylBlowby.ORIFICE), crevice volume (m^3)
# port fuel (PortFuelModel): model, wall-film fraction of the injected mass, latent heat of the
# liquid at t_fuel_k (J/kg), the fuel's normal boiling point (K, the film's Clausius-Clapeyron anchor)
C_PF_MODEL, C_PF_WALL, C_HFG, C_TBOIL = 35, 36, 37, 38
# burn duration's dilution model (BurnDilution) and the Metghalchi-Keck dilution factor
# 1 - 2.06 x_ref^0.77 of the reference burned-gas fraction at which the configured duration holds
C_DIL_MODEL, C_SL_REF = 39, 40
NCPAR = C_SL_REF + 1

# ---- engine accumulators over one call (eacc)
E_SRC_M, E_SRC_MA, E_SRC_MB, E_SNK_M, E_SNK_MA, E_SNK_MF, E_SNK_MB = range(7)
E_FUEL, E_BB, E_PPLEN, E_PCOLL, E_TIME, E_STEPS, E_TPLEN, E_SNK_E, E_SRC_E = range(7, 16)
# energy balance of the whole engine (J): wall heat into the gas (pipes and volumes, minus the
# cylinders' and crevices' losses), piston work, enthalpy of the injected fuel, of the blowby
E_QW, E_WORK, E_FUEL_E, E_BB_E = range(16, 20)
# the share of E_QW that the port wall gives to its fuel film (evaporation and heating, J)
E_QFILM = 20
NEACC = E_QFILM + 1

# ---- per-cylinder trace channels (ctr, ctr_done: (ncyl, NCH, nrec))
CH_P, CH_T, CH_M, CH_MDI, CH_MDE, CH_PIP, CH_PEP, CH_TEXH, CH_UEXH, CH_XB, CH_REXH, CH_CPEXH = range(12)
NCH = CH_CPEXH + 1
# ---- engine trace channels (etr: (NECH, nrec))
EC_PPLEN, EC_PCOLL, EC_TPLEN = range(3)
NECH = EC_TPLEN + 1

# ---- 0-D volume state rows (vol_st: (nv, NVS)), filled by kernel._vol_state_row
VS_P, VS_T, VS_R, VS_GAMMA, VS_CP, VS_YA, VS_YF, VS_H = range(8)
NVS = VS_H + 1

# ---- recorder meta (meta)
META_INIT, META_PHI_PREV, META_PHI_ENG, META_PHI_FAIL = range(4)
NMETA = META_PHI_FAIL + 1
