"""Test helpers (not part of the product), imported as ``helpers.<module>`` everywhere.

``test/`` is on sys.path through test/conftest.py; a child process started by a test runs
as ``python -m helpers.<module>`` with ``child_env()``, which puts it there too.
"""

from __future__ import annotations

import os
from pathlib import Path

TEST_DIR = Path(__file__).resolve().parents[1]


def child_env() -> dict[str, str]:
    """This process's environment with test/ first on PYTHONPATH (for ``-m helpers.<child>``)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(TEST_DIR)] + [p for p in [env.get("PYTHONPATH", "")] if p])
    return env
