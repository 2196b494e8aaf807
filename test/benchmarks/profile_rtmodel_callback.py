"""CPU cost of rgf_rtmodel's per-message path, in-process (issue 11 item 7).

Run: ROS_DOMAIN_ID=<yours> ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
     .venv/bin/python test/benchmarks/profile_rtmodel_callback.py [--n 5000] [--profile]

Builds the node of the rgf_rtmodel executable with the shipped calibration, feeds it N
CycleAverages messages the way the bench's feeder makes them (nodes/convert.to_msg), calls its
subscription callback directly with a message-info dict, and prints the CPU time per call
(process time, so the figure does not depend on the machine's load the way wall time does)
and the callback's own compute percentiles. With --profile, cProfile's top entries by own time.
No executor and no middleware receive: this is the Python work of one cycle, not the latency.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np


def _messages(n: int):
    from residual_estimator_ros.ingest.records import Averages
    from residual_estimator_ros.nodes.convert import to_msg

    vals = dict(engine_speed_rpm=3000.0, intake_manifold_pressure_pa=0.9e5, exhaust_manifold_pressure_pa=1.03e5,
                intake_air_temperature_k=298.0, exhaust_temperature_k=900.0, air_mass_flow_kg_s=0.06,
                fuel_mass_flow_kg_s=0.004, egr_fraction=0.0, intake_cam_phase_deg=40.0,
                exhaust_cam_phase_deg=20.0, nmep_pa=3.5e5)
    return [to_msg(Averages(cycle=k + 1, stamp_ns=time.time_ns(), **vals), frame_id="bench") for k in range(n)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=5000, help="messages per pass (default 5000)")
    ap.add_argument("--passes", type=int, default=3, help="passes, the best is printed (default 3)")
    ap.add_argument("--profile", action="store_true", help="cProfile one more pass")
    a = ap.parse_args()
    import rclpy

    from residual_estimator_ros.nodes.rtmodel_node import _FrozenHeapRtModelNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = _FrozenHeapRtModelNode(context=ctx)
    try:
        best = float("inf")
        for p in range(a.passes):
            msgs = _messages(a.n)
            base = p * a.n
            for k, m in enumerate(msgs):
                m.cycle = base + k + 1
            info = {"received_timestamp": time.time_ns()}
            c0 = time.process_time()
            for m in msgs:
                node._on_averages(m, info)
            best = min(best, (time.process_time() - c0) / a.n)
        c50, c99 = node.compute.percentiles_ms((50, 99))
        print(f"rgf_rtmodel callback: {best * 1e6:.1f} us CPU per message (best of {a.passes} x {a.n}); "
              f"compute p50 {c50 * 1e3:.1f} us, p99 {c99 * 1e3:.1f} us (wall, callback entry -> publish); "
              f"published {node.published}")
        if a.profile:
            msgs = _messages(a.n)
            for k, m in enumerate(msgs):
                m.cycle = a.passes * a.n + k + 1
            info = {"received_timestamp": time.time_ns()}
            pr = cProfile.Profile()
            pr.enable()
            for m in msgs:
                node._on_averages(m, info)
            pr.disable()
            pstats.Stats(pr).sort_stats("tottime").print_stats(18)
        np.testing.assert_equal(node.counter.total(), 0)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
