"""Rules for parameters that may change at run time: type and range, with the reason of a refusal.

Every other parameter of a node is declared read-only (fixed at start); a remote
``set_parameters`` on it is refused by ROS with "read-only". No rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ParamRule:
    """A run-time changeable parameter: its Python type, a closed range or a set of choices."""

    kind: type
    lo: float | None = None
    hi: float | None = None
    choices: tuple = ()

    def problem(self, name: str, value: Any) -> str | None:
        """Why ``value`` is refused for ``name`` (None when it is fine)."""
        if self.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, self.kind) or (self.kind is int and isinstance(value, bool)):
            return f"{name} must be {self.kind.__name__}, got {type(value).__name__} {value!r}"
        if self.choices and value not in self.choices:
            return f"{name} must be one of {list(self.choices)}, got {value!r}"
        if self.kind in (int, float):
            if isinstance(value, float) and not math.isfinite(value):
                return f"{name} must be finite, got {value!r}"
            if self.lo is not None and value < self.lo or self.hi is not None and value > self.hi:
                return f"{name} must be in [{self.lo}, {self.hi}], got {value!r}"
        return None
