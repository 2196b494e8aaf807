"""A bag whose writer was killed with SIGKILL mid-recording (helpers.kill_child: 3 flushed chunks, one open)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from helpers import child_env


def kill_writer_mid_recording(bag: Path, zstd: bool = False) -> int:
    """Run helpers.kill_child into ``bag`` (zstd chunks if asked) and SIGKILL it once ready; returns the
    messages flushed."""
    args = [str(bag)] + (["zstd"] if zstd else [])
    proc = subprocess.Popen([sys.executable, "-m", "helpers.kill_child", *args], stdout=subprocess.PIPE,
                            text=True, env=child_env())
    flushed = 0
    try:
        for line in proc.stdout:
            if line.startswith("flushed"):
                flushed = int(line.split()[1])
            if line.startswith("ready"):
                break
        else:
            raise AssertionError(f"kill_child ended early, rc={proc.wait()}")
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    return flushed
