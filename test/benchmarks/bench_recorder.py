"""Benchmark of rgf_recorder alone at the graph benchmark's rate (not a test; run by `make bench`).

6 cylinders at 3000 rpm, 0.1 deg (150 traces of 57.6 kB + 25 averages per second,
8.7 MB/s) from a feeder process for --seconds (default 30) into ``rgf_recorder`` in
a process of its own (default parameters: 256 kB / 0.5 s chunks, metadata.yaml at
every chunk). Prints the recorder's CPU share of one core (utime + stime of its
process over the feeding time), its lag (now minus the receipt time of the newest
message counted in metadata.yaml: the seconds of data a SIGKILL at that moment
would lose; sampled every 0.2 s; p50 / p99 / max), the time from the feeder's last
message until the bag has everything, and messages lost.
Sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID (default 81) itself.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_graph import _env, traces


def feeder(seconds: float, rpm: float, n_cyl: int, step_deg: float, domain: int) -> int:
    """Child: wait for the recorder, print 'start <time>', publish at engine timing, print counts."""
    _env(domain)
    import rclpy
    import rclpy.duration
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages, CylinderPressureCycle

    from residual_estimator_ros.nodes.common import AVERAGES, PRESSURE, data_qos, set_stamp

    tr = traces(n_cyl, step_deg)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = Node("rgf_testcell", context=ctx)
    pp = node.create_publisher(CylinderPressureCycle, PRESSURE, data_qos(500))
    pa = node.create_publisher(CycleAverages, AVERAGES, data_qos(100))
    t_end = time.monotonic() + 60
    while (pp.get_subscription_count() < 1 or pa.get_subscription_count() < 1) and time.monotonic() < t_end:
        time.sleep(0.02)
    time.sleep(1.0)  # the recorder registers the topics with the publishers' QoS
    period = 120.0 / rpm
    msgs = []
    for c in range(n_cyl):
        m = CylinderPressureCycle()
        m.cylinder, m.engine_speed_rpm, m.theta_start_deg, m.theta_step_deg = c + 1, rpm, -360.0, step_deg
        msgs.append(m)
    av = CycleAverages()
    av.engine_speed_rpm = rpm
    t0 = time.monotonic()
    print(f"start {time.time()}", flush=True)
    sent = 0
    for k in range(int(seconds / period)):
        w = t0 + k * period - time.monotonic()
        if w > 0:
            time.sleep(w)
        for c, m in enumerate(msgs):
            m.cycle = k + 1
            set_stamp(m.header, time.time_ns())
            m.pressure_pa = tr[k % tr.shape[0], c]
            pp.publish(m)
        av.cycle = k + 1
        pa.publish(av)
        sent += n_cyl + 1
    print(f"end {time.time()} {sent}", flush=True)
    pp.wait_for_all_acked(rclpy.duration.Duration(seconds=60))
    pa.wait_for_all_acked(rclpy.duration.Duration(seconds=60))
    node.destroy_node()
    rclpy.shutdown(context=ctx)
    return 0


def cpu_s(pid: int) -> float:
    """utime + stime of a process, s."""
    f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def flushed(bag: Path) -> tuple[int, float]:
    """(messages, receipt time of the newest one, s since the epoch) per metadata.yaml; (-1, nan) if unreadable."""
    import yaml

    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        end_ns = info["starting_time"]["nanoseconds_since_epoch"] + info["duration"]["nanoseconds"]
        return int(info["message_count"]), end_ns * 1e-9
    except Exception:
        return -1, float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rpm", type=float, default=3000.0)
    ap.add_argument("--cylinders", type=int, default=6)
    ap.add_argument("--step-deg", type=float, default=0.1)
    ap.add_argument("--domain", type=int, default=int(os.environ.get("BENCH_DOMAIN_ID", "81")))
    ap.add_argument("--feeder", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--drain-timeout", type=float, default=120.0, metavar="S",
                    help="wait at most this long after the last message for the bag to have everything")
    a = ap.parse_args()
    if a.feeder:
        return feeder(a.seconds, a.rpm, a.cylinders, a.step_deg, a.domain)
    _env(a.domain)
    out = Path(tempfile.mkdtemp(prefix="bench_recorder_"))
    bag = out / "bench"
    # BENCH_RECORDER_SRC=<dir>: the recorder from another source tree (before/after comparisons)
    src = os.environ.get("BENCH_RECORDER_SRC")
    cmd = ([sys.executable, "-c", "import sys; sys.path.insert(0, sys.argv.pop(1)); "
            "sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in repr(f).lower()]; "
            "from residual_estimator_ros.nodes.recorder_node import main, __file__ as f; "
            "print('recorder from', f, file=sys.stderr); sys.exit(main())", src]
           if src else [sys.executable, "-m", "residual_estimator_ros.nodes.recorder_node"])
    rec = subprocess.Popen(cmd + [
                            "-p", f"output_dir:={out}", "-p", "bag_name:=bench",
                            "-p", "topics:=[/rgf/pressure, /rgf/averages]"],
                           stderr=None if src else subprocess.DEVNULL)
    child = subprocess.Popen([sys.executable, __file__, "--feeder", "--seconds", str(a.seconds), "--rpm", str(a.rpm),
                              "--cylinders", str(a.cylinders), "--step-deg", str(a.step_deg),
                              "--domain", str(a.domain)], stdout=subprocess.PIPE, text=True)
    rate = (a.cylinders + 1) * a.rpm / 120.0   # messages per second
    child.stdout.readline()  # "start ..."
    c0, w0 = cpu_s(rec.pid), time.monotonic()
    lags = []
    last_print = w0
    os.set_blocking(child.stdout.fileno(), False)
    end_line = ""
    while not end_line:
        time.sleep(0.2)
        end_line = child.stdout.readline() or ""
        n, t_newest = flushed(bag)
        if n > 0 and not end_line:
            lags.append(max(0.0, time.time() - t_newest))
        if time.monotonic() - last_print > 10:
            last_print = time.monotonic()
            print(f"  {last_print - w0:5.0f} s: {n} messages in metadata.yaml, lag {lags[-1] if lags else 0:.2f} s",
                  file=sys.stderr, flush=True)
    c1, w1 = cpu_s(rec.pid), time.monotonic()
    sent = int(end_line.split()[2])
    t_feed_end = time.monotonic()
    while flushed(bag)[0] < sent and time.monotonic() - t_feed_end < a.drain_timeout:
        time.sleep(0.05)
    drain_s = time.monotonic() - t_feed_end
    child.wait(timeout=120)
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=60)
    got = flushed(bag)[0]
    lags.sort()
    res = {"rate_msgs_per_s": rate, "mb_per_s": rate * a.cylinders / (a.cylinders + 1) * 7200 * 8 / 1e6,
           "recorder_cpu_share_of_one_core": (c1 - c0) / (w1 - w0),
           "lag_s_p50": lags[len(lags) // 2] if lags else float("nan"),
           "lag_s_p99": lags[int(len(lags) * 0.99)] if lags else float("nan"),
           "lag_s_max": lags[-1] if lags else float("nan"),
           "drain_after_last_message_s": drain_s, "published": sent, "recorded": got, "lost": sent - got,
           "load_average_1min": os.getloadavg()[0]}
    for k, v in res.items():
        print(f"{k:32s} {v:.4g}" if isinstance(v, float) else f"{k:32s} {v}")
    print(json.dumps(res))
    shutil.rmtree(out, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
