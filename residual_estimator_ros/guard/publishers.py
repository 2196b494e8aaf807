"""Which publishers on a topic are foreign to the graph (pure part of the topic guard).

Each node checks the publishers on its own output topics (default: only itself may
publish there) and on its input topics (default: the node names the graph expects,
``EXPECTED_PUBLISHERS`` in ``nodes/common.py``, or the parameter
``guard.allowed_input_publishers``). ``*`` in an allowed list admits anyone.

Names are compared fully qualified: an allowed name without a leading ``/`` is a
node in the guarded node's own namespace (``rgf_testcell`` for a window in /cell7
is /cell7/rgf_testcell, not the one in /cell1), an absolute one is taken as it is.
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


def qualify_node(name: str, namespace: str = "/") -> str:
    """Fully qualified node name: absolute unchanged, relative in ``namespace``."""
    if name.startswith("/"):
        return name
    return f"{namespace.rstrip('/')}/{name}"


def foreign_publishers(publishers: Iterable[PublisherRef], allowed: Iterable[str],
                       namespace: str = "/") -> list[str]:
    """Fully qualified names of publishers not in ``allowed`` (relative names resolved in
    ``namespace``, the guarded node's), sorted."""
    names = set(allowed)
    if "*" in names:
        return []
    ok = {qualify_node(a, namespace) for a in names if a}
    return sorted({p.fqn for p in publishers if p.fqn not in ok})
