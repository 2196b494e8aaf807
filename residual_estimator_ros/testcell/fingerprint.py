"""Fingerprint of the simulated test cell's model: its sources and its configuration files.

A cached test-cell result (a node's record, a study's truth record) is reused only if it was
simulated by exactly this model; an edited engine, test-cell or case file, or edited physics,
gives another fingerprint, so a stale result is never served as current.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from ..paths import config_dir


def model_fingerprint() -> str:
    """16 hex digits of sha256 over the testcell and physics sources and the engine, test-cell
    and case files (sorted by name)."""
    pkg = Path(__file__).resolve().parents[1]
    cfg = config_dir()
    files = sorted([*(pkg / "testcell").glob("*.py"), *(pkg / "physics").glob("*.py"),
                    *(cfg / "engines").glob("*.yaml"), *(cfg / "testcell").glob("*.yaml"),
                    *(cfg / "cases").glob("*.yaml")])
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]
