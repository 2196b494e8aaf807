"""JSON channels of the live view: schemas and payloads (SI, RGF as a fraction).

The ROS topics themselves (pressure traces, real-time RGF, estimates, windows,
/diagnostics) are forwarded unchanged as ROS 2 CDR with their message definitions, which
Foxglove decodes natively. These JSON channels add what a plot needs and the messages do
not carry: the estimate's +/- 1 sigma band and one status line for the cell.
JSON has no NaN: a missing number is null.
"""

from __future__ import annotations

import math
from typing import Any

RGF_REALTIME = "/liveview/rgf_realtime"     # per cycle
RGF_ESTIMATE = "/liveview/rgf_estimate"     # per window and cylinder (0 = engine mean)
STATUS = "/liveview/status"                 # one line: what the graph is doing

_NUM = {"type": ["number", "null"]}

SCHEMAS: dict[str, dict[str, Any]] = {
    RGF_REALTIME: {
        "title": "rgf.liveview.RgfRealtime", "type": "object",
        "properties": {"cycle": {"type": "integer"}, "rgf": _NUM, "in_range": {"type": "boolean"},
                       "valid": {"type": "boolean"}},
    },
    RGF_ESTIMATE: {
        "title": "rgf.liveview.RgfEstimate", "type": "object",
        "properties": {"first_cycle": {"type": "integer"}, "last_cycle": {"type": "integer"},
                       "cylinder": {"type": "integer"}, "rgf": _NUM, "rgf_sigma": _NUM, "rgf_lo": _NUM,
                       "rgf_hi": _NUM, "converged": {"type": "boolean"}, "status": {"type": "string"}},
    },
    STATUS: {
        "title": "rgf.liveview.Status", "type": "object",
        "properties": {"level": {"type": "string"}, "node": {"type": "string"}, "message": {"type": "string"},
                       "last_cycle": {"type": "integer"}},
    },
}


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def realtime_payload(cycle: int, rgf: float, in_range: bool, valid: bool) -> dict[str, Any]:
    """One cycle of the real-time model."""
    return {"cycle": int(cycle), "rgf": _num(rgf), "in_range": bool(in_range), "valid": bool(valid)}


def estimate_payload(first_cycle: int, last_cycle: int, cylinder: int, rgf: float, rgf_sigma: float,
                     converged: bool, status: str) -> dict[str, Any]:
    """One estimate with its 1-sigma band (null unless converged: a failed window has no number)."""
    ok = bool(converged) and math.isfinite(rgf)
    lo = rgf - rgf_sigma if ok and math.isfinite(rgf_sigma) else math.nan
    hi = rgf + rgf_sigma if ok and math.isfinite(rgf_sigma) else math.nan
    return {"first_cycle": int(first_cycle), "last_cycle": int(last_cycle), "cylinder": int(cylinder),
            "rgf": _num(rgf) if ok else None, "rgf_sigma": _num(rgf_sigma) if ok else None, "rgf_lo": _num(lo),
            "rgf_hi": _num(hi), "converged": bool(converged), "status": str(status)}


LEVELS = {0: "ok", 1: "warn", 2: "error", 3: "stale"}


def status_payload(level: int, node: str, message: str, last_cycle: int) -> dict[str, Any]:
    """One diagnostic status as a line for the engineer."""
    return {"level": LEVELS.get(int(level), str(level)), "node": node, "message": message,
            "last_cycle": int(last_cycle)}
