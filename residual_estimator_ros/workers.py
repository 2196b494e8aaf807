"""Worker-process helpers shared by the nodes' process pools (pure: no rclpy)."""

from __future__ import annotations

import signal
import threading


def ignore_sigint() -> None:
    """Pool initializer: a terminal Ctrl-C reaches the whole process group; the workers ignore it
    and the parent shuts its pools down in order (no KeyboardInterrupt tracebacks from workers).
    A no-op in a thread (thread pools share the parent's handlers)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
