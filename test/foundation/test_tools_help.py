"""Every study script in tools/ answers --help with its usage and exit code 0 (a user's first step with a
script; session 9 shipped one whose --help crashed on an unescaped % in a help string)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOOLS = sorted(p.name for p in (ROOT / "tools").glob("*.py"))


@pytest.mark.parametrize("script", TOOLS)
def test_tool_answers_help(script):
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / script), "--help"], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)   # hang guard only
    assert proc.returncode == 0, f"{script} --help: rc {proc.returncode}\n{proc.stderr[-2000:]}"
    assert proc.stdout.strip(), f"{script} --help printed nothing"
