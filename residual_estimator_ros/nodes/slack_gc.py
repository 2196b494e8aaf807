"""Python's cyclic garbage collection at a chosen moment of a real-time node's cycle.

CPython starts a collection whenever the net count of new container objects crosses the
generation-0 threshold (700), i.e. at whatever allocation happens to be the 700th: in a
real-time node that can be between the middleware's receipt of an input and the publish of the
result. ``SlackCollector`` moves every collection to a point the node chooses (after its
publish, in the slack before the next input, and on an idle timer): ``install()`` freezes the
start-up objects (``gc.freeze``: rclpy, numpy, the calibration, never walked again) and turns the
automatic trigger off; ``step()`` runs the collection the automatic scheme would be due for by
now, with the same thresholds, so memory is kept as before.
"""

from __future__ import annotations

import gc
import time


class SlackCollector:
    """Collections only when ``step()`` is called (see the module docstring)."""

    def __init__(self, thresholds: tuple[int, int, int] | None = None):
        t = tuple(thresholds) if thresholds is not None else gc.get_threshold()
        self.thresholds: tuple[int, int, int] = (max(int(t[0]), 1), max(int(t[1]), 1), max(int(t[2]), 1))
        self.collections = [0, 0, 0]   # collections run by step(), per generation
        self.max_s = 0.0               # the longest of them, s
        self.installed = False

    def install(self) -> None:
        """Collect and freeze what start-up made, then disable the automatic collections."""
        freeze_startup_objects()
        gc.disable()
        self.installed = True

    def uninstall(self) -> None:
        """Back to automatic collection (the frozen objects stay frozen)."""
        gc.enable()
        self.installed = False

    def due(self) -> int:
        """The generation a collection is due for now (0, 1, 2), or -1 when none is (``due_generation``)."""
        return due_generation(self.thresholds)

    def step(self) -> int:
        """Run the collection that is due (none when none is); returns its generation or -1."""
        gen = due_generation(self.thresholds)   # not self.due(): a bound method is one more allocation
        if gen < 0:
            return -1
        t0 = time.perf_counter()
        gc.collect(gen)
        self.max_s = max(self.max_s, time.perf_counter() - t0)
        self.collections[gen] += 1
        return gen


def freeze_startup_objects() -> None:
    """Collect what start-up left, then move every object still alive to the permanent
    generation (``gc.freeze``): no later collection walks them."""
    gc.collect()
    gc.freeze()


def due_generation(thresholds: tuple[int, int, int]) -> int:
    """The generation CPython's automatic trigger would collect now with these thresholds, or -1.

    Nothing until generation 0's count exceeds its threshold, then the oldest generation whose
    count (for 1 and 2: collections of the next younger one since its own last collection)
    exceeds its threshold. CPython's extra condition for a full collection (a quarter of the
    long-lived objects new since the last one) is left out: with the start-up objects frozen there
    are few long-lived ones, and a full pass is short."""
    c0, c1, c2 = gc.get_count()
    if c0 <= thresholds[0]:
        return -1
    if c2 > thresholds[2]:
        return 2
    return 1 if c1 > thresholds[1] else 0
