"""Benchmark of the node graph at full data rate (not a test; run by `make bench`).

6 cylinders at 3000 rpm, 0.1 deg resolution (7200 samples per trace, 57.6 kB
per message), real engine timing (25 cycles/s: 150 pressure + 25 averages
messages/s, about 8.7 MB/s) for --seconds (default 60). A feeder process
publishes; window and recorder run in this process on one MultiThreadedExecutor
(the composable layout of `rgf launch`); the rtmodel, which control nodes
depend on, runs in a process of its own (``--rtmodel-inprocess`` puts it in
this one: it then shares the interpreter lock with the 8.7 MB/s of traces). The traces are
synthetic (polytropic compression/expansion with a heat-release bump and 0.5 %
cycle-to-cycle noise): the figures measure transport, checking, alignment and
recording, which do not depend on the physics of the trace.

Prints: messages published, received by window and recorder, dropped, recorder
MB/s, rtmodel latency CycleAverages receipt -> RealTimeRgf publish (p50/p99/max).
Sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID (default 81) itself.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _env(domain: int) -> None:
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(domain)


def traces(n_cyl: int, step_deg: float, n_variants: int = 16):
    """(n_variants, n_cyl, n) synthetic traces in Pa with cycle-to-cycle variation."""
    import numpy as np

    n = int(round(720.0 / step_deg))
    th = np.deg2rad(-360.0 + step_deg * np.arange(n))
    a, rod, bore, cr = 0.051, 0.16, 0.093, 10.0
    x = a * np.cos(th) + np.sqrt(rod**2 - (a * np.sin(th)) ** 2)
    vd = np.pi / 4 * bore**2 * 2 * a
    vc = vd / (cr - 1)
    v = vc + np.pi / 4 * bore**2 * (rod + a - x)
    deg = np.rad2deg(th)
    rng = np.random.default_rng(1)
    out = np.empty((n_variants, n_cyl, n))
    for k in range(n_variants):
        for c in range(n_cyl):
            p = np.full(n, 0.9e5)
            closed = np.abs(deg) <= 180
            p[closed] = 0.9e5 * ((vc + vd) / v[closed]) ** 1.32
            bump = 1.0 + (2.0 + 0.05 * rng.standard_normal()) / (1 + np.exp(-(deg - 8.0) / 6.0))
            p[closed] *= np.where(deg[closed] > -30, bump[closed], 1.0)
            out[k, c] = p - 0.3e5 + 200.0 * rng.standard_normal(n)
    return out


def feeder(seconds: float, rpm: float, n_cyl: int, step_deg: float, domain: int) -> int:
    """Child: publish at real engine timing, print a JSON line with the counts."""
    _env(domain)
    import rclpy
    import rclpy.duration
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages, CylinderPressureCycle

    from residual_estimator_ros.ingest.records import Averages, PressureCycle
    from residual_estimator_ros.nodes.common import AVERAGES, PRESSURE, data_qos
    from residual_estimator_ros.nodes.convert import to_msg

    tr = traces(n_cyl, step_deg)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = Node("bench_feeder", context=ctx)
    pp = node.create_publisher(CylinderPressureCycle, PRESSURE, data_qos(500))
    pa = node.create_publisher(CycleAverages, AVERAGES, data_qos(100))
    t_end = time.monotonic() + 30
    while (pp.get_subscription_count() < 2 or pa.get_subscription_count() < 3) and time.monotonic() < t_end:
        time.sleep(0.02)
    period = 120.0 / rpm
    n_cycles = int(seconds / period)
    av_vals = dict(engine_speed_rpm=rpm, intake_manifold_pressure_pa=0.9e5, exhaust_manifold_pressure_pa=1.03e5,
                   intake_air_temperature_k=298.0, exhaust_temperature_k=900.0, air_mass_flow_kg_s=0.06,
                   fuel_mass_flow_kg_s=0.004, egr_fraction=0.0, intake_cam_phase_deg=40.0,
                   exhaust_cam_phase_deg=20.0, nmep_pa=3.5e5)
    sent_p = sent_a = 0
    late = 0.0
    t0 = time.monotonic()
    for k in range(n_cycles):
        due = t0 + k * period
        w = due - time.monotonic()
        if w > 0:
            time.sleep(w)
        else:
            late = max(late, -w)
        now = time.time_ns()
        for c in range(n_cyl):  # through nodes/convert.py, as the test-cell node publishes
            pc = PressureCycle(cycle=k + 1, cylinder=c + 1, engine_speed_rpm=rpm, theta_start_deg=-360.0,
                               theta_step_deg=step_deg, pressure_pa=tr[k % tr.shape[0], c], stamp_ns=now)
            pp.publish(to_msg(pc, frame_id="bench"))
            sent_p += 1
        pa.publish(to_msg(Averages(cycle=k + 1, stamp_ns=time.time_ns(), **av_vals), frame_id="bench"))
        sent_a += 1
    # let every reliable reader acknowledge before the participant goes away
    pp.wait_for_all_acked(rclpy.duration.Duration(seconds=30))
    pa.wait_for_all_acked(rclpy.duration.Duration(seconds=30))
    print(json.dumps({"pressure": sent_p, "averages": sent_a, "late_max_s": late,
                      "elapsed_s": time.monotonic() - t0}), flush=True)
    node.destroy_node()
    rclpy.shutdown(context=ctx)
    return 0


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a running process so far (Linux /proc; NaN elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rpm", type=float, default=3000.0)
    ap.add_argument("--cylinders", type=int, default=6)
    ap.add_argument("--step-deg", type=float, default=0.1)
    ap.add_argument("--domain", type=int, default=int(os.environ.get("BENCH_DOMAIN_ID", "81")))
    ap.add_argument("--feeder", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--keep-bag", action="store_true")
    ap.add_argument("--rtmodel-inprocess", action="store_true", help="rtmodel in the main process")
    ap.add_argument("--rt-fifo", type=int, default=0, metavar="PRIO",
                    help="run the separate rtmodel process under SCHED_FIFO PRIO (rgf_rtmodel --sched-fifo)")
    ap.add_argument("--nice-others", type=int, default=0, metavar="N",
                    help="after starting the separate rtmodel process, raise the niceness of this process and "
                         "the feeder by N (the load generators yield to other work; the rtmodel keeps its own)")
    ap.add_argument("--rt-executor", choices=["single", "multi", "events"], default=None,
                    help="executor of the separate rtmodel process (rgf_rtmodel --executor; default: the node's)")
    ap.add_argument("--rt-arg", action="append", default=[], metavar="ARG",
                    help="one more argument of the separate rtmodel process (repeat: --rt-arg=--cpu-affinity "
                         "--rt-arg=1)")
    ap.add_argument("--rt-trace", type=Path, default=None, metavar="FILE",
                    help="run the separate rtmodel process under test/benchmarks/trace_rtmodel.py, its "
                         "per-message trace to FILE (analyse_rtmodel_trace.py reads it)")
    ap.add_argument("--others-affinity", default="", metavar="CPUS",
                    help="pin the feeder and this process (window, recorder) to these CPUs, e.g. 0, after the "
                         "separate rtmodel process has started (with --rt-arg=--cpu-affinity --rt-arg=1: the "
                         "node gets a core of its own, as far as the bench's load goes)")
    a = ap.parse_args()
    if a.feeder:
        return feeder(a.seconds, a.rpm, a.cylinders, a.step_deg, a.domain)
    _env(a.domain)
    import numpy as np
    import rclpy

    from residual_estimator_ros.nodes.common import AVERAGES, PRESSURE, qualify
    from residual_estimator_ros.nodes.graph import Graph
    from residual_estimator_ros.paths import config_dir

    AVERAGES, PRESSURE = qualify(AVERAGES), qualify(PRESSURE)  # the bag's names (root namespace)

    out = Path(tempfile.mkdtemp(prefix="bench_graph_"))
    cal = config_dir() / "calibration" / "gm42_l6_demo.json"
    kw = {}
    if cal.is_file():
        rt_params = {"calibration": str(cal)}
    else:
        # latency does not depend on the coefficient values: a real RtModel on a small grid
        from residual_estimator_ros.rtmodel.model import RtModel
        coef = np.zeros((3, 5, 5, 3))
        coef[..., 0] = 0.05
        coef[..., 1] = 0.02
        kw["rtmodel"] = {"model": RtModel(form="fox", rpm=np.array([1000.0, 2000.0, 4000.0]),
                                          intake_phase_deg=np.linspace(0, 60, 5),
                                          exhaust_phase_deg=np.linspace(0, 60, 5), coef=coef,
                                          p_int_range_pa=(2e4, 1.1e5), p_exh_range_pa=(9e4, 1.3e5), engine="bench")}
        rt_params = {}
        print(f"note: {cal} not found, using a small hand-set table model for the latency figure", file=sys.stderr)
    params = {
        "rgf_window": {"ingest.n_cylinders": a.cylinders, "ingest.theta_step_deg": a.step_deg, "window.n_cycles": 10},
        "rgf_rtmodel": rt_params,
        "rgf_recorder": {"output_dir": str(out), "bag_name": "bench", "record_diagnostics": True},
    }
    names = ["window", "recorder"] + (["rtmodel"] if a.rtmodel_inprocess else [])
    rt_proc = None
    if not a.rtmodel_inprocess:
        if not cal.is_file():
            print("bench_graph: a separate rtmodel process needs config/calibration/gm42_l6_demo.json; "
                  "use --rtmodel-inprocess", file=sys.stderr)
            return 1
        rt_env = dict(os.environ)
        if a.rt_trace:
            rt_cmd = [sys.executable, str(Path(__file__).with_name("trace_rtmodel.py"))]
            rt_env["RGF_RTMODEL_TRACE"] = str(a.rt_trace.resolve())
        else:
            rt_cmd = [sys.executable, "-m", "residual_estimator_ros.nodes.rtmodel_node"]
        rt_proc = subprocess.Popen(rt_cmd + ["-p", f"calibration:={cal}", "-p", "diagnostics_period_s:=0.5"]
                                   + (["--sched-fifo", str(a.rt_fifo)] if a.rt_fifo else [])
                                   + (["--executor", a.rt_executor] if a.rt_executor else []) + a.rt_arg,
                                   env=rt_env)
    if a.others_affinity:   # after the rtmodel's start (it keeps its own), before the feeder's (inherits it)
        from residual_estimator_ros.nodes.common import parse_cpu_list

        os.sched_setaffinity(0, parse_cpu_list(a.others_affinity, "bench_graph"))
    if a.nice_others:   # before rclpy.init: Linux nice is per thread, the DDS threads inherit it
        os.nice(a.nice_others)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    g = Graph(ctx, names, params, kw)
    from diagnostic_msgs.msg import DiagnosticArray
    from residual_estimator_msgs.msg import RealTimeRgf
    from rclpy.node import Node

    from residual_estimator_ros.nodes.common import DIAGNOSTICS, REALTIME, data_qos
    mon = Node("bench_monitor", context=ctx)
    rt_seen = {"n": 0, "diag": {}}
    mon.create_subscription(RealTimeRgf, REALTIME, lambda m: rt_seen.__setitem__("n", rt_seen["n"] + 1),
                            data_qos(1000))

    def on_diag(arr):
        for st in arr.status:
            if st.name.startswith("rgf_rtmodel"):
                rt_seen["diag"] = {kv.key: kv.value for kv in st.values}
    mon.create_subscription(DiagnosticArray, DIAGNOSTICS, on_diag, data_qos(100))
    print(f"bench_graph: {a.cylinders} cyl, {a.rpm:.0f} rpm, {a.step_deg} deg "
          f"({int(round(720 / a.step_deg))} samples/trace), {a.seconds:.0f} s, domain {a.domain}", file=sys.stderr)
    child = subprocess.Popen([sys.executable, __file__, "--feeder", "--seconds", str(a.seconds), "--rpm", str(a.rpm),
                              "--cylinders", str(a.cylinders), "--step-deg", str(a.step_deg),
                              "--domain", str(a.domain)], stdout=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    last = t0
    ex = g._executor()
    ex.add_node(mon)
    while child.poll() is None:
        ex.spin_once(timeout_sec=0.05)
        if time.monotonic() - last > 10:
            last = time.monotonic()
            w = g["window"].pipeline
            print(f"  {last - t0:5.0f} s: window got {w.received_pressure} traces, recorder "
                  f"{g['recorder'].writer.stats.messages} msgs", file=sys.stderr, flush=True)
    g.spin(timeout_s=2.0)  # drain (and one more rtmodel diagnostics period)
    sent = json.loads(child.stdout.read().strip().splitlines()[-1])
    w = g["window"].pipeline
    rec = g["recorder"].writer
    if a.rtmodel_inprocess:
        rt = g["rtmodel"]
        lat, tr = rt.latency.values(), rt.transport.values()
        rt_fig = {"p50": np.percentile(lat, 50) * 1e3, "p99": np.percentile(lat, 99) * 1e3, "max": lat.max() * 1e3,
                  "tp50": np.percentile(tr, 50) * 1e3, "tp99": np.percentile(tr, 99) * 1e3,
                  "published": rt.published, "invalid": rt.counter.as_dict(),
                  "c50": np.percentile(rt.compute.values(), 50) * 1e3,
                  "c99": np.percentile(rt.compute.values(), 99) * 1e3}
    else:
        d = rt_seen["diag"]
        rt_fig = {"p50": float(d.get("latency_p50_ms", "nan")), "p99": float(d.get("latency_p99_ms", "nan")),
                  "max": float(d.get("latency_max_ms", "nan")), "tp50": float(d.get("transport_latency_p50_ms", "nan")),
                  "tp99": float("nan"), "published": int(d.get("published", 0)),
                  "c50": float(d.get("compute_p50_ms", "nan")), "c99": float(d.get("compute_p99_ms", "nan")),
                  "w50": float(d.get("wait_p50_ms", "nan")), "w99": float(d.get("wait_p99_ms", "nan")),
                  "gc": d.get("gc_collections", "-"), "gc_max": float(d.get("gc_max_ms", "nan")),
                  "invalid": {k: v for k, v in d.items() if k.startswith("invalid.")}}
        rt_fig["cpu_s"] = _cpu_seconds(rt_proc.pid)   # user + system of the whole run (start-up included)
        rt_fig["nice"] = os.getpriority(os.PRIO_PROCESS, rt_proc.pid)
        rt_proc.send_signal(2)
        rt_proc.wait(timeout=20)
    counts = rec.topic_counts()
    wall = sent["elapsed_s"]
    mb = rec.stats.bytes_payload / 1e6
    ex.remove_node(mon)
    g.close()
    mon.destroy_node()
    rclpy.shutdown(context=ctx)
    bag_mb = sum(f.stat().st_size for f in (out / "bench").glob("*.mcap")) / 1e6
    res = {
        "published_pressure": sent["pressure"], "published_averages": sent["averages"],
        "window_received_pressure": w.received_pressure, "window_received_averages": w.received_averages,
        "recorder_pressure": counts.get(PRESSURE, 0), "recorder_averages": counts.get(AVERAGES, 0),
        "dropped_window": sent["pressure"] + sent["averages"] - w.received_pressure - w.received_averages,
        "dropped_recorder": sent["pressure"] + sent["averages"] - counts.get(PRESSURE, 0) - counts.get(AVERAGES, 0),
        "window_rejects": w.counter.as_dict(), "windows": w.builder.windows_ok,
        "window_reject_last": dict(w.counter.last_detail),
        "recorder_mb_per_s": mb / wall, "bag_mb": bag_mb,
        "rtmodel_layout": "in-process" if a.rtmodel_inprocess else
                          ("own process" + (f", SCHED_FIFO {a.rt_fifo}" if a.rt_fifo else "")
                           + f", executor {a.rt_executor or 'default'}"
                           + (f", args {' '.join(a.rt_arg)}" if a.rt_arg else "")
                           + (f", others on CPU(s) {a.others_affinity}" if a.others_affinity else "")),
        "rtmodel_process_cpu_s": rt_fig.get("cpu_s", float("nan")),
        "nice_rtmodel_others": f"{rt_fig.get('nice', '-')} / {os.getpriority(os.PRIO_PROCESS, 0)}",
        "rtmodel_published": rt_fig["published"], "realtime_received": rt_seen["n"],
        "rtmodel_invalid": rt_fig["invalid"],
        "rtmodel_latency_ms_p50": float(rt_fig["p50"]),
        "rtmodel_latency_ms_p99": float(rt_fig["p99"]),
        "rtmodel_latency_ms_max": float(rt_fig["max"]),
        "rtmodel_compute_ms_p50": float(rt_fig["c50"]),
        "rtmodel_compute_ms_p99": float(rt_fig["c99"]),
        "rtmodel_wait_ms_p50": float(rt_fig.get("w50", np.nan)),
        "rtmodel_wait_ms_p99": float(rt_fig.get("w99", np.nan)),
        "rtmodel_gc_after_publish": f"{rt_fig.get('gc', '-')} collections, longest "
                                    f"{rt_fig.get('gc_max', np.nan):.3g} ms",
        "averages_transport_ms_p50": float(rt_fig["tp50"]),
        "load_average_1min": os.getloadavg()[0],
        "feeder_late_max_ms": sent["late_max_s"] * 1e3,
    }
    for k, v in res.items():
        print(f"{k:28s} {v:.4g}" if isinstance(v, float) else f"{k:28s} {v}")
    if not a.keep_bag:
        shutil.rmtree(out, ignore_errors=True)
    else:
        print(f"bag: {out / 'bench'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
