"""rgf_rtmodel with a per-message trace of where its latency goes (not a test; issue 11 item 7).

Run as the node executable (same arguments), with the trace file in RGF_RTMODEL_TRACE:

    RGF_RTMODEL_TRACE=trace.json python test/benchmarks/trace_rtmodel.py -p calibration:=...

``bench_graph.py --rt-trace FILE`` starts the bench's rtmodel process this way. Per
CycleAverages the trace holds the middleware receipt stamp, callback entry and exit (system
clock, ns), and from /proc/thread-self/schedstat the time the executor thread spent runnable but
not running (``run_delay``) before the callback (since the previous callback's exit: the wake-up)
and during it (pre-emption), and the sum of every other thread's run_delay since the previous
callback (the middleware's receive threads; only with RGF_RTMODEL_TRACE_THREADS=1, it costs
~0.3 ms a message). Python garbage collections (gc.callbacks) are kept with their start / stop
stamps. Around the node's own callback: the thread's CPU time, its voluntary / involuntary context
switches and page faults (getrusage RUSAGE_THREAD), which tell a callback that blocked (voluntary
switch) from one that ran or lost its vCPU to the host (neither); and the wall and CPU time of
its RealTimeRgf publish().
The file is written when the node stops.
``analyse_rtmodel_trace.py`` splits the tail by cause.
Reading schedstat costs some 10-30 us per message: the traced latency is a little higher than the
untraced one.
"""

from __future__ import annotations

import atexit
import gc
import json
import os
import resource
import sys
import threading
import time


def _run_delay_ns(path: str) -> int:
    """The run_delay (ns runnable, not running) of one thread; 0 when it cannot be read."""
    try:
        with open(path, "rb") as f:
            return int(f.read().split()[1])
    except (OSError, IndexError, ValueError):
        return 0


def _threads_run_delay_ns(skip_tid: int) -> int:
    """Sum of the run_delay of every thread of this process but ``skip_tid``."""
    total = 0
    for tid in os.listdir("/proc/self/task"):
        if int(tid) != skip_tid:
            total += _run_delay_ns(f"/proc/self/task/{tid}/schedstat")
    return total


class Trace:
    """Per-message and per-collection records, written as JSON at exit."""

    def __init__(self, path: str):
        self.path = path
        self.rows: list[tuple[int, ...]] = []   # see write(): "fields"
        self.gcs: list[tuple[int, int, int, int]] = []              # start ns, stop ns, generation, collected
        self._gc_start = 0
        self._last_exit_rd = None
        self._last_others = None
        self.publish_ns = (0, 0)   # wall, thread CPU of the RealTimeRgf publish() in the current callback
        self.threads = os.environ.get("RGF_RTMODEL_TRACE_THREADS", "") == "1"   # the other threads too (slower)

    def on_gc(self, phase: str, info: dict) -> None:
        now = time.time_ns()
        if phase == "start":
            self._gc_start = now
        else:
            self.gcs.append((self._gc_start, now, int(info.get("generation", -1)), int(info.get("collected", 0))))

    def wrap(self, fn):

        def traced(msg, info):
            t_entry = time.time_ns()
            tid = threading.get_native_id()
            me = f"/proc/self/task/{tid}/schedstat"
            rd0 = _run_delay_ns(me)
            others = _threads_run_delay_ns(tid) if self.threads else 0
            cpu0, ru0 = time.thread_time_ns(), resource.getrusage(resource.RUSAGE_THREAD)
            fn(msg, info)   # the node's MessageInfoCallback
            cpu1, ru1 = time.thread_time_ns(), resource.getrusage(resource.RUSAGE_THREAD)
            t_exit = time.time_ns()
            rd1 = _run_delay_ns(me)
            recv = int(info.get("received_timestamp", 0)) if info else 0
            rd_wait = rd0 - self._last_exit_rd if self._last_exit_rd is not None else 0
            d_others = others - self._last_others if self._last_others is not None else 0
            self.rows.append((recv, t_entry, t_exit, rd_wait, rd1 - rd0, d_others, cpu1 - cpu0,
                              ru1.ru_nvcsw - ru0.ru_nvcsw, ru1.ru_nivcsw - ru0.ru_nivcsw, ru1.ru_majflt - ru0.ru_majflt,
                              ru1.ru_minflt - ru0.ru_minflt, *self.publish_ns))
            self.publish_ns = (0, 0)
            self._last_exit_rd, self._last_others = rd1, others

        from residual_estimator_ros.nodes.common import MessageInfoCallback

        return MessageInfoCallback(traced)   # (msg, info) on every executor

    def timed_publisher(self, pub):
        """``pub`` with its publish() timed (wall and thread CPU) into the current row."""
        trace = self

        class Timed:
            def __getattr__(self, name):
                return getattr(pub, name)

            def publish(self, msg):
                w0, c0 = time.perf_counter_ns(), time.thread_time_ns()
                pub.publish(msg)
                trace.publish_ns = (time.perf_counter_ns() - w0, time.thread_time_ns() - c0)

        return Timed()

    def write(self) -> None:
        with open(self.path, "w") as f:
            json.dump({"fields": ["recv_ns", "entry_ns", "exit_ns", "run_delay_wait_ns", "run_delay_callback_ns",
                                  "run_delay_other_threads_ns", "node_callback_cpu_ns",
                                  "node_callback_voluntary_switches", "node_callback_involuntary_switches",
                                  "node_callback_major_faults", "node_callback_minor_faults", "publish_wall_ns",
                                  "publish_cpu_ns"], "rows": self.rows,
                       "gc_fields": ["start_ns", "stop_ns", "generation", "collected"], "gc": self.gcs,
                       "gc_threshold": gc.get_threshold(), "gc_frozen": gc.get_freeze_count()}, f)


def main() -> int:
    from residual_estimator_ros.nodes import rtmodel_node

    trace = Trace(os.environ.get("RGF_RTMODEL_TRACE", "rtmodel_trace.json"))
    gc.callbacks.append(trace.on_gc)
    atexit.register(trace.write)
    # the subscription holds the bound callback made in __init__: wrap it at creation
    real_create = rtmodel_node.RtModelNode.create_subscription

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        if topic == rtmodel_node.AVERAGES:
            callback = trace.wrap(callback)
        return real_create(self, msg_type, topic, callback, *args, **kwargs)

    rtmodel_node.RtModelNode.create_subscription = create_subscription
    real_pub = rtmodel_node.RtModelNode.create_publisher

    def create_publisher(self, msg_type, topic, *args, **kwargs):
        pub = real_pub(self, msg_type, topic, *args, **kwargs)
        return trace.timed_publisher(pub) if topic == rtmodel_node.REALTIME else pub

    rtmodel_node.RtModelNode.create_publisher = create_publisher
    return rtmodel_node.main()


if __name__ == "__main__":
    sys.exit(main())
