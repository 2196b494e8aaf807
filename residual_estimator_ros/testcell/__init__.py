"""Simulated multi-cylinder test cell with 1-D wave action and a sensor layer (no rclpy)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from ..numba_cache import drop_if_stale

# njit sources whose edits the hot loop's on-disk cache does not notice (cross-file calls)
_DEPS_HERE = ("kernel.py", "layout.py", "pipe1d.py", "gasmix.py", "cylinder_models.py")
_DEPS_PHYSICS = ("heat_transfer.py", "valves.py", "gas.py", "borrow.py")


def _invalidate_stale_numba_cache(here: Path | None = None) -> bool:
    """numba's on-disk cache of a function does not notice edits to the njit functions it
    calls from other files or the constants it imports (the hot loop calls pipe1d, gasmix
    and the physics core, and indexes its arrays by layout's names).
    Drop this package's cache when any of those sources changed since it was written.

    here: the testcell source directory (default: this package; tests pass a copy).
    Returns True if cache files were dropped (the stamp did not match)."""
    here = Path(os.path.abspath(here if here is not None else Path(__file__).parent))
    deps = [here / f for f in _DEPS_HERE] + [here.parent / "physics" / f for f in _DEPS_PHYSICS]
    h = hashlib.sha256()
    for p in deps:
        try:
            h.update(p.read_bytes())
        except OSError:
            return False
    return drop_if_stale(here, h.hexdigest(), "numba_deps.sha256")


_invalidate_stale_numba_cache()
