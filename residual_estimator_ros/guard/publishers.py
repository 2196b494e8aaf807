"""Which publishers on a topic are foreign to the graph (pure part of the topic guard).

Each node checks the publishers on its own output topics (default: only itself may
publish there) and on its input topics (default: the node names the graph expects,
``EXPECTED_PUBLISHERS`` in ``nodes/common.py``, or the parameter
``guard.allowed_input_publishers``). ``*`` in an allowed list admits anyone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable


@dataclass(frozen=True)
class PublisherRef:
    """One publisher as the ROS graph reports it."""

    node_name: str
    node_namespace: str = "/"

    @property
    def fqn(self) -> str:
        ns = self.node_namespace.rstrip("/")
        return f"{ns}/{self.node_name}"


def foreign_publishers(publishers: Iterable[PublisherRef], allowed: Iterable[str]) -> list[str]:
    """Fully qualified names of publishers whose node name (or fqn) is not allowed, sorted."""
    ok = set(allowed)
    if "*" in ok:
        return []
    return sorted({p.fqn for p in publishers if p.node_name not in ok and p.fqn not in ok})
