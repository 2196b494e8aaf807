"""The tree passes ruff with the committed ruff.toml (rules E, F, W, B, RUF100; 120 characters)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_ruff_check_passes():
    ruff = Path(sys.executable).parent / "ruff"
    assert ruff.is_file(), (f"ruff not found at {ruff}: it is pinned in requirements/dev.txt; "
                            "run `make setup` to install it into the venv")
    proc = subprocess.run([str(ruff), "check", str(ROOT)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"ruff check failed (rc {proc.returncode}):\n{proc.stdout}{proc.stderr}"
