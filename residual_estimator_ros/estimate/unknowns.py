"""The estimator's unknowns: one record each, and their order in the Newton system.

In the manner of a constants module for array layouts: the unknown vector u, the scale,
bound and tolerance arrays and the residual vector r are all in the order of one layout
tuple below, and ``layout.index(name)`` finds a slot. Each unknown is matched to one
target mismatch (``Unknown.residual``, a key of the estimator's mismatch dict, named like
the ``Estimate`` field that reports it); the system is square.
"""

from __future__ import annotations

from dataclasses import dataclass

# unknown names (also the names used in statuses and warm-start states)
P_INT = "p_int"          # intake boundary pressure, Pa
RESID = "resid"          # residual-modulation control (unit by ResidMode, see estimator)
LN_HT_EXH = "ln_ht_exh"  # ln of the exhaust-pipe HT multiplier, -
PEG = "peg"              # pegging offset added to the relative trace, Pa

# target mismatches the unknowns are matched to (simulated - measured)
AIRFLOW_MISMATCH = "airflow_mismatch"                            # relative
PRESSURE_MISMATCH_PA = "pressure_mismatch_pa"                    # early-compression window mean
EXHAUST_TEMPERATURE_MISMATCH_K = "exhaust_temperature_mismatch_k"  # thermocouple
POLYC_MISMATCH = "polyc_mismatch"                                # polyC(measured + peg) - polyC(sim)

# layouts, in solve order. The cylinder-pressure method drops LN_HT_EXH when the multiplier
# is not fitted (or held at a bound) and PEG with a classic (fixed) pegging.
LAYOUT_CYLINDER_PRESSURE = (P_INT, RESID, LN_HT_EXH, PEG)
LAYOUT_PORT_PRESSURE = (P_INT,)   # port traces are the boundaries: airflow only


def cylinder_pressure_layout(fit_ht: bool, auto_peg: bool) -> tuple[str, ...]:
    """LAYOUT_CYLINDER_PRESSURE without the unknowns that are fixed in this solve."""
    return tuple(n for n in LAYOUT_CYLINDER_PRESSURE
                 if (n != LN_HT_EXH or fit_ht) and (n != PEG or auto_peg))


@dataclass(frozen=True)
class Unknown:
    """One unknown of the solve, for one window.

    ``scale`` is one Newton unit in the unknown's own unit (steps and the trust region are
    in scaled unknowns); ``tolerance`` is in the unit of the matched ``residual``."""

    name: str
    scale: float
    bounds: tuple[float, float]
    tolerance: float
    initial: float
    residual: str
