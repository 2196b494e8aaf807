"""Composing nodes: build any set of them in one process and shut them down in order.

Shutdown order: sources first (test cell, player), then the processing nodes,
the recorder last, so the bag gets everything that was published and is closed.
"""

from __future__ import annotations

import importlib
import threading
from typing import Any, Callable, Iterable

# short name -> (module, class); the order is the start order
NODES: dict[str, tuple[str, str]] = {
    "recorder": ("residual_estimator_ros.nodes.recorder_node", "RecorderNode"),
    "liveview": ("residual_estimator_ros.nodes.liveview_node", "LiveViewNode"),
    "rtmodel": ("residual_estimator_ros.nodes.rtmodel_node", "RtModelNode"),
    "estimator": ("residual_estimator_ros.nodes.estimator_node", "EstimatorNode"),
    "window": ("residual_estimator_ros.nodes.window_node", "WindowNode"),
    "player": ("residual_estimator_ros.nodes.player_node", "PlayerNode"),
    "testcell": ("residual_estimator_ros.nodes.testcell_node", "TestCellNode"),
}
STOP_ORDER = ["testcell", "player", "window", "estimator", "rtmodel", "liveview", "recorder"]


def node_class(short: str):
    if short not in NODES:
        raise ValueError(f"unknown node {short!r}; known: {', '.join(NODES)}")
    mod, cls = NODES[short]
    return getattr(importlib.import_module(mod), cls)


class Graph:
    """A set of nodes in one process on one MultiThreadedExecutor."""

    def __init__(self, context, names: Iterable[str], params: dict[str, dict[str, Any]],
                 extra_kwargs: dict[str, dict[str, Any]] | None = None):
        self.context = context
        self.nodes: dict[str, Any] = {}
        names = list(names)
        try:
            for short in [n for n in NODES if n in names]:
                cls = node_class(short)
                kw = (extra_kwargs or {}).get(short, {})
                self.nodes[short] = cls(context=context, params=params.get(cls.NODE_NAME, {}), **kw)
        except BaseException:
            self.close()
            raise
        unknown = set(names) - set(NODES)
        if unknown:
            self.close()
            raise ValueError(f"unknown node(s) {sorted(unknown)}; known: {', '.join(NODES)}")

    def __getitem__(self, short: str):
        return self.nodes[short]

    def spin(self, stop: threading.Event | None = None, until: Callable[[], bool] | None = None,
             timeout_s: float | None = None) -> None:
        """Spin until SIGINT/SIGTERM (``stop``), ``until()`` or ``timeout_s``."""
        import time

        from rclpy.executors import ExternalShutdownException

        ex = self._executor()
        stop = stop or threading.Event()
        t_end = None if timeout_s is None else time.monotonic() + timeout_s
        try:
            while self.context.ok() and not stop.is_set() and not (until and until()):
                if t_end is not None and time.monotonic() > t_end:
                    break
                ex.spin_once(timeout_sec=0.05)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass

    def drain(self, stop: threading.Event | None = None, min_s: float = 1.5, max_s: float = 60.0,
              quiet_s: float = 5.0) -> None:
        """Keep spinning after the sources finished, so that the messages still in flight
        (the last window, its estimate, the real-time outputs of a lagging node) are processed
        and recorded: at least ``min_s``, then until every node is idle and every message
        published inside the graph has been received by each of its subscribers here
        (``backlog`` empty); at most ``max_s``. Messages that cannot come any more (lost, or
        published before a subscriber matched) end the wait once no count has moved for
        ``quiet_s``."""
        import time

        from rclpy.executors import ExternalShutdownException

        ex = self._executor()
        t0 = time.monotonic()
        last, t_moved = self._received(), t0
        try:
            while self.context.ok() and not (stop is not None and stop.is_set()):
                now = time.monotonic()
                seen = self._received()
                if seen != last:
                    last, t_moved = seen, now
                settled = not self.backlog() or now - t_moved > quiet_s
                if now - t0 > max_s or (now - t0 > min_s and self.idle() and settled):
                    break
                ex.spin_once(timeout_sec=0.05)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass

    def _received(self) -> dict[tuple[str, str], int]:
        return {(short, t): c for short, n in self.nodes.items()
                for t, c in getattr(n, "received_counts", dict)().items()}

    def backlog(self) -> dict[tuple[str, str], int]:
        """(node, topic) -> messages published by this graph's nodes on a topic that node
        subscribes to, not yet received by it (empty: nothing of the graph's own is in flight)."""
        sent: dict[str, int] = {}
        for n in self.nodes.values():
            for t, c in getattr(n, "published_counts", dict)().items():
                sent[t] = sent.get(t, 0) + c
        out = {}
        for (short, t), c in self._received().items():
            if sent.get(t, 0) > c:
                out[(short, t)] = sent[t] - c
        return out

    def _executor(self):
        if getattr(self, "_ex", None) is None:
            from rclpy.executors import MultiThreadedExecutor

            self._ex = MultiThreadedExecutor(num_threads=6, context=self.context)
            for n in self.nodes.values():
                self._ex.add_node(n)
        return self._ex

    def idle(self) -> bool:
        """True when no node has work in progress (e.g. the estimator's worker)."""
        return all(getattr(n, "idle", lambda: True)() for n in self.nodes.values())

    def close(self, drain_s: float = 0.5, work_timeout_s: float = 90.0) -> None:
        """Stop the sources, let in-flight messages arrive for ``drain_s`` and work in progress
        finish (at most ``work_timeout_s``), then close the rest in STOP_ORDER (the recorder
        last, so its bag holds everything and is closed). Before a node is closed, the
        callbacks the executor's worker threads are still running are joined."""
        import time

        from .common import join_callbacks

        ex = getattr(self, "_ex", None)
        if ex is not None:
            join_callbacks(ex)     # the last spin's callbacks, still in worker threads
        sources = [s for s in ("testcell", "player") if s in self.nodes]
        for short in sources:
            self.nodes[short].close()
        if sources and drain_s > 0 and self.nodes and self.context.ok():
            try:
                self.spin(timeout_s=drain_s)
                t_end = time.monotonic() + work_timeout_s
                while not self.idle() and time.monotonic() < t_end:
                    self.spin(timeout_s=0.2)
                self.spin(timeout_s=min(drain_s, 0.3))  # the last results reach the recorder
            except Exception:
                pass
        ex = getattr(self, "_ex", None)
        if ex is not None:
            join_callbacks(ex)     # the drain's: no callback may run on a node being destroyed
        for short in STOP_ORDER:
            node = self.nodes.pop(short, None)
            if node is None:
                continue
            try:
                node.close()
            finally:
                if ex is not None:
                    ex.remove_node(node)
                node.destroy_node()
        if ex is not None:
            ex.shutdown(timeout_sec=2.0)
            self._ex = None
