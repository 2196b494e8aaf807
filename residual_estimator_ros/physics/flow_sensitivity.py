"""Steady MAP sensitivity of the engine's fresh-air flow, from the physics core.

The test cell's throttle loop steps the area on the flow balance throttle flow = engine flow
at the target MAP; it needs how the engine's flow moves with MAP. Speed-density (flow ~ MAP)
is right at low overlap; at high overlap more MAP also means less exhaust re-breathing, so the
fresh-air flow moves several times as fast as MAP. The single-cylinder core (physics.
single_cylinder, constant boundary pressures, no waves) gives that exponent from steady
runs at MAP x (1 -/+ DLN_MAP) with the case's cams, speed, back pressure and AFR, before the
test cell's first cycle. The core is used as it is (read-only).

Not imported by the test cell (its model fingerprint, testcell.fingerprint, must not hold the
core): a caller hands `core_flow_exponent` to `MultiCylinderEngine.throttle_flow_model`."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from typing import TYPE_CHECKING

from .engine_config import EngineConfig
from .single_cylinder import SingleCylinderSim

if TYPE_CHECKING:      # the operating point's type only (no import of the test cell at run time)
    from ..testcell.cases import OperatingPoint

DLN_MAP = 0.02          # relative MAP step either side of the target
CORE_MAX_CYCLES = 80


@dataclass(frozen=True)
class CoreFlow:
    """The core's steady fresh-air flow at the target MAP and its MAP exponent."""

    n_eng: float                # d ln(fresh-air flow) / d ln(MAP), back pressure held
    airflow_kg_s: float         # one cylinder's fresh-air flow at the target (geometric mean of the two runs)


def core_flow_exponent(eng: EngineConfig, op: "OperatingPoint", map_pa: float, pexh_pa: float,
                       afr: float, t_int_k: float) -> CoreFlow | None:
    """The physics core's flow exponent at `map_pa` (central difference over MAP x (1 -/+
    DLN_MAP), back pressure held) and its airflow there; None if a run does not converge or
    makes no fresh-air flow."""
    sim = SingleCylinderSim(eng, step_deg=0.5)
    ip, ep = op.phases(eng)
    base = dataclasses.replace(sim.default_inputs(), rpm=op.rpm, p_exh_pa=pexh_pa, t_int_k=t_int_k,
                               intake_phase_deg=ip, exhaust_phase_deg=ep, intake_cam=op.intake_cam,
                               exhaust_cam=op.exhaust_cam, afr=afr)
    flows, state = [], None
    for k in (1.0 - DLN_MAP, 1.0 + DLN_MAP):
        r = sim.run(dataclasses.replace(base, p_int_pa=map_pa * k), warm=state, max_cycles=CORE_MAX_CYCLES)
        if not r.converged or not r.airflow_kg_s > 0.0:
            return None
        state = r.state
        flows.append(r.airflow_kg_s)
    n = math.log(flows[1] / flows[0]) / math.log((1.0 + DLN_MAP) / (1.0 - DLN_MAP))
    return CoreFlow(n_eng=n, airflow_kg_s=math.sqrt(flows[0] * flows[1]))
