"""The one error of the exchange layer: it names the file and, where there is one, the channel."""

from __future__ import annotations

from pathlib import Path


class ExchangeError(ValueError):
    """Bad input or output of an exchange file: malformed file, missing channel, unit or basis slip."""

    def __init__(self, path: str | Path, message: str, channel: str = ""):
        self.path = str(path)
        self.channel = channel
        self.reason = message
        where = f"{self.path}, channel {channel!r}" if channel else self.path
        super().__init__(f"{where}: {message}")
