"""Child for the kill-mid-sweep test: ``python -m helpers.sweep_child OUT BACKEND`` runs a slow sweep."""

import sys

from residual_estimator_ros.rtmodel.sweep import run_sweep

from helpers.slow_source import SlowSynthetic
from helpers.sweep_grid import GRID

if __name__ == "__main__":
    s = run_sweep(GRID.points(), SlowSynthetic(0.4), sys.argv[1], backend=sys.argv[2], workers=2, progress=True)
    print(f"done {s.done} skipped {s.skipped}", flush=True)
