"""Where the package finds its data (config files) and where it writes (bags, caches).

Config (engines/, cases/, testcell/, calibration/, nodes/), first match wins:

1. ``RGF_CONFIG_DIR`` (a directory laid out like the checkout's ``config/``);
2. the checkout's ``config/`` when the package runs from a source tree (editable install);
3. ``<sys.prefix>/share/residual_estimator_ros/config``, installed by ``pip install .`` or a
   wheel (setup.py data_files).

Outputs (``bags/tmp``, ``out/cache``): ``RGF_WORK_DIR``, else the checkout root from a
source tree, else the current directory. An installed package never writes into
site-packages.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "residual_estimator_ros"
_REPO_ROOT = Path(__file__).resolve().parents[1]


def in_checkout() -> bool:
    """True when this package is imported from a source tree (editable install or checkout)."""
    return (_REPO_ROOT / "package.xml").is_file() and (_REPO_ROOT / "config" / "engines").is_dir()


def repo_root() -> Path:
    """The checkout root (meaningful only when in_checkout())."""
    return _REPO_ROOT


def installed_config_dir() -> Path:
    """Where a regular install puts the config files."""
    return Path(sys.prefix) / "share" / PACKAGE / "config"


def config_dir() -> Path:
    """The directory holding engines/, cases/, testcell/, calibration/, nodes/."""
    env = os.environ.get("RGF_CONFIG_DIR")
    if env:
        return Path(env)
    if in_checkout():
        return _REPO_ROOT / "config"
    return installed_config_dir()


def config_file(*parts: str) -> Path:
    """A file below config_dir(); raises FileNotFoundError naming the path looked at."""
    path = config_dir().joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"config file not found: {path}")
    return path


def work_dir() -> Path:
    """Root for outputs (bags/tmp, out/cache): RGF_WORK_DIR, the checkout, or the current directory."""
    env = os.environ.get("RGF_WORK_DIR")
    if env:
        return Path(env)
    return _REPO_ROOT if in_checkout() else Path.cwd()
