"""Disk faults in the recorder: ENOSPC on a small tmpfs, an injected EIO, a vanished directory.

The writer closes what it can and says why; the recorder node reports ERROR with the reason and
the messages lost, keeps running, retries a new bag; under one-process `rgf launch` the real-time
model keeps publishing /rgf/realtime while the disk is full. The tmpfs tests need root (as in CI);
without it they are skipped and the injected-fault tests still run.
"""

import contextlib
import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from residual_estimator_ros.record import BagWriteError, BagWriter
from residual_estimator_ros.replay import BagReader

from helpers import msgs


@contextlib.contextmanager
def small_tmpfs(path: Path, size: str):
    path.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True,
                       text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def fill(w: BagWriter, n: int = 100000) -> int:
    """Write pressure messages until the writer fails; returns how many write() calls succeeded."""
    t = 1_000_000_000
    cdr = msgs.pressure_cdr(1, 1, n=7200)
    for i in range(n):
        try:
            w.write("/rgf/pressure", cdr, t + i, t + i)
        except BagWriteError:
            return i
    return n


def test_writer_enospc_on_a_full_tmpfs(tmp_path):
    with small_tmpfs(tmp_path / "mnt", "1m") as mnt:
        w = BagWriter(mnt / "b", chunk_bytes=100_000)
        w.add_topic("/rgf/pressure", msgs.PRESSURE_T)
        ok = fill(w)
        assert 0 < ok < 100000
        assert w.failed.startswith("ENOSPC")
        with pytest.raises(BagWriteError, match="ENOSPC"):
            w.write("/rgf/pressure", b"x", 1, 1)
        w.close()  # never raises after a fault
        assert w.closed
        # every message is either readable on disk or counted lost (ok + the failing call + 1 after)
        on_disk = sum(1 for _ in BagReader(mnt / "b").messages())
        assert on_disk + w.stats.messages_lost == ok + 2
        assert on_disk > 0 and w.stats.messages_lost >= 1


def test_writer_injected_eio_and_vanished_directory(tmp_path, monkeypatch):
    import residual_estimator_ros.record.bag_writer as bw

    w = BagWriter(tmp_path / "eio", chunk_bytes=50_000)
    w.add_topic("/rgf/pressure", msgs.PRESSURE_T)

    def eio(*a, **k):
        raise OSError(errno.EIO, "Input/output error", "metadata.yaml")

    monkeypatch.setattr(bw.os, "replace", eio)
    ok = fill(w)
    assert ok < 10 and w.failed.startswith("EIO")
    monkeypatch.undo()
    w.close()
    on_disk = sum(1 for _ in BagReader(tmp_path / "eio").messages())
    assert on_disk + w.stats.messages_lost == ok + 1   # the chunk was written, its metadata.yaml was not

    w = BagWriter(tmp_path / "gone", chunk_bytes=1 << 30, chunk_interval_s=0.0)
    w.add_topic("/rgf/pressure", msgs.PRESSURE_T)
    w.write("/rgf/pressure", msgs.pressure_cdr(1, 1), 1, 1)
    shutil.rmtree(tmp_path / "gone")
    with pytest.raises(BagWriteError, match="ENOENT"):
        w.tick()
    assert w.stats.messages_lost == 1
    w.close()


LAUNCH = """
launch:
  nodes: [rtmodel, recorder]
  mode: single
  params_files: [rtmodel.yaml, recorder.yaml]
rgf_recorder:
  ros__parameters:
    output_dir: {out}
    bag_name: full
    topics: [/rgf/pressure, /rgf/averages, /rgf/realtime]
    chunk_bytes: 200000
    retry_period_s: 1.0
"""


@pytest.mark.ros
def test_full_disk_under_rgf_launch_realtime_continues(tmp_path, ros_context):
    """One process (rtmodel + recorder) with the bag on a 3 MB tmpfs; a feeder sends 57.6 kB traces
    and averages; after ENOSPC the recorder is ERROR with reason and losses and /rgf/realtime goes on;
    once space is freed (the bag removed) it records again into a new bag."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from residual_estimator_msgs.msg import CycleAverages, CylinderPressureCycle, RealTimeRgf

    from residual_estimator_ros.nodes.common import AVERAGES, DIAGNOSTICS, PRESSURE, REALTIME, data_qos

    with small_tmpfs(tmp_path / "mnt", "3m") as mnt:
        lf = tmp_path / "launch.yaml"
        lf.write_text(LAUNCH.format(out=mnt))
        log = open(tmp_path / "launch.log", "w+")
        proc = subprocess.Popen([sys.executable, "-m", "residual_estimator_ros.cli", "launch", str(lf)],
                                stderr=log, text=True)
        node = Node("rgf_testcell", context=ros_context)   # the expected publisher of the inputs
        rt, diags = [], []
        node.create_subscription(RealTimeRgf, REALTIME, rt.append, data_qos(100))
        node.create_subscription(DiagnosticArray, DIAGNOSTICS, diags.append, 100)
        pp = node.create_publisher(CylinderPressureCycle, PRESSURE, data_qos(500))
        pa = node.create_publisher(CycleAverages, AVERAGES, data_qos(100))
        ex = SingleThreadedExecutor(context=ros_context)
        ex.add_node(node)

        def recorder_status():
            for arr in reversed(diags):
                for st in arr.status:
                    if st.name.startswith("rgf_recorder"):
                        return st.level[0], st.message, {kv.key: kv.value for kv in st.values}
            return None, "", {}

        cycle = 0
        big = [float(i) for i in range(7200)]

        def feed(seconds, until=None, traces=True):
            nonlocal cycle
            t_end = time.monotonic() + seconds
            while time.monotonic() < t_end and not (until and until()):
                if traces:
                    m = CylinderPressureCycle()
                    m.cycle, m.cylinder, m.pressure_pa = cycle, 1, big
                    pp.publish(m)
                a = CycleAverages()
                a.cycle, a.engine_speed_rpm = cycle, 1400.0
                a.intake_manifold_pressure_pa, a.exhaust_manifold_pressure_pa = 0.9e5, 1.0e5
                pa.publish(a)
                cycle += 1
                ex.spin_once(timeout_sec=0.01)
                time.sleep(0.005)
                if proc.poll() is not None:
                    pytest.fail(f"rgf launch died: rc {proc.returncode}\n"
                                f"{(tmp_path / 'launch.log').read_text()[-3000:]}")

        try:
            t_end = time.monotonic() + 60
            while pp.get_subscription_count() < 1 or pa.get_subscription_count() < 2:
                ex.spin_once(timeout_sec=0.1)
                assert time.monotonic() < t_end, "graph did not come up"
            feed(90, until=lambda: "disk fault" in recorder_status()[1])
            level, message, vals = recorder_status()
            assert level == 2, f"no disk fault reported: {message}"
            assert "ENOSPC" in message and "messages lost" in message and int(vals["messages_lost"]) > 0
            n_rt = len(rt)
            feed(3.0)        # disk still full: the recorder retries and fails, the rtmodel goes on
            assert len(rt) >= n_rt + 20
            assert recorder_status()[0] == 2 and "disk fault" in recorder_status()[1]
            shutil.rmtree(mnt / "full")   # free the disk (and the recorder's directory vanishes)
            # averages only: the disk stays free
            feed(30, until=lambda: "recording again" in recorder_status()[1], traces=False)
            level, message, vals = recorder_status()
            assert level >= 1 and "recording again" in message, \
                message + "\n" + (tmp_path / "launch.log").read_text()[-3000:]
            assert (mnt / "full_r1" / "metadata.yaml").is_file()
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                rc = proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                rc = proc.wait()
            ex.shutdown()
            node.destroy_node()
        assert rc == 130   # stopped by the SIGINT it was sent (128 + 2), cleanly
