"""Two hosts, as on a dyno network: the test cell in one network namespace, window + estimator +
rtmodel + recorder in another, joined by a veth pair with addresses of its own, DDS discovery
over the subnet (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, UDP only, no shared memory: like two
machines). The README's "Dyno network" section describes the same set-up.

Traffic stays inside the two namespaces: the veth pair is created directly inside them (it never
appears among the host's interfaces), the /30 has no route out and there is no default route;
the host's interfaces and routes are never touched. The namespaces are deleted afterwards, also
when the test fails. Needs root (CAP_NET_ADMIN) and iproute2's `ip`; skips with the reason
otherwise.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from residual_estimator_ros.replay import BagReader

from helpers.topics import AVERAGES, ESTIMATE, PRESSURE, REALTIME

pytestmark = [pytest.mark.ros, pytest.mark.slow]

N_CYCLES = 20            # test cell: case 8 at 1400 rpm, 20 cycles (1.71 s of engine time)
N_CYL = 6


@dataclass
class HostPair:
    cell: str            # network namespace of the "test-cell host"
    analysis: str        # ... of the "analysis host"
    cell_addr: str
    analysis_addr: str
    analysis_dev: str

    def run(self, ns: str, cmd: list[str], **kw) -> subprocess.Popen:
        """Start ``cmd`` inside namespace ``ns`` with subnet discovery and UDP-only DDS."""
        env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
        return subprocess.Popen(["ip", "netns", "exec", ns, *cmd], env=env, **kw)

    def rx_packets(self) -> int:
        """Packets received on the analysis host's end of the link."""
        out = _ip("-n", self.analysis, "-s", "-j", "link", "show", "dev", self.analysis_dev)
        return int(yaml.safe_load(out)[0]["stats64"]["rx"]["packets"])


def _ip(*args: str) -> str:
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)
    if r.returncode:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")
    return r.stdout


def _skip_reason() -> str | None:
    if shutil.which("ip") is None:
        return "iproute2's `ip` is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root (CAP_NET_ADMIN); CI runs this test as root"
    return None


@pytest.fixture
def host_pair():
    """Two network namespaces joined by a veth pair (10.213.N.1/30 and .2/30), lo up in both;
    deleted in the finalizer (deleting a namespace removes its end of the veth pair)."""
    reason = _skip_reason()
    if reason:
        pytest.skip(reason)
    tag = f"{os.getpid() % 100000}"
    cell, analysis = f"rgf_cell_{tag}", f"rgf_ana_{tag}"
    dev_c, dev_a = f"rgfc{tag}", f"rgfa{tag}"       # interface names: at most 15 characters
    net = f"10.213.{os.getpid() % 250}"
    made: list[str] = []
    try:
        for ns in (cell, analysis):
            try:
                _ip("netns", "add", ns)
            except RuntimeError as exc:
                pytest.skip(f"cannot create a network namespace here: {exc}")
            made.append(ns)
        # created inside the namespaces directly: the pair never exists among the host's interfaces
        _ip("link", "add", dev_c, "netns", cell, "type", "veth", "peer", "name", dev_a, "netns", analysis)
        for ns, dev, addr in ((cell, dev_c, f"{net}.1"), (analysis, dev_a, f"{net}.2")):
            _ip("-n", ns, "addr", "add", f"{addr}/30", "dev", dev)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", dev, "up")
            routes = _ip("-n", ns, "route", "show")
            assert "default" not in routes, routes       # no way out of the namespace
        yield HostPair(cell, analysis, f"{net}.1", f"{net}.2", dev_a)
    finally:
        for ns in made:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)
        left = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
        assert not any(ns in left for ns in made), left


def _launch_file(path: Path, nodes: list[str], blocks: dict) -> Path:
    path.write_text(yaml.safe_dump({"launch": {"nodes": nodes, "mode": "single"}, **blocks}, sort_keys=False))
    return path


def _count(bag: Path, topics: list[str]) -> dict[str, int]:
    out = dict.fromkeys(topics, 0)
    try:
        for m in BagReader(bag).messages(topics):
            out[m.topic] += 1
    except FileNotFoundError:
        pass
    return out


def test_cell_and_analysis_on_two_hosts(host_pair, tmp_path):
    analysis_cfg = _launch_file(tmp_path / "analysis.yaml", ["window", "estimator", "rtmodel", "recorder"], {
        # startup: the worker's numba warm-up, minutes on a loaded machine when nothing is cached
        "/**/rgf_estimator": {"ros__parameters": {"cylinders": [1], "skip_when_busy": False,
                                                  "startup_timeout_s": 900.0}},
        "/**/rgf_recorder": {"ros__parameters": {"output_dir": str(tmp_path), "bag_name": "dyno",
                                                 "chunk_interval_s": 0.2}},
    })
    cell_cfg = _launch_file(tmp_path / "cell.yaml", ["testcell"], {
        "/**/rgf_testcell": {"ros__parameters": {
            "schedule": {"case": ["8"], "intake_phase_deg": [float("nan")], "exhaust_phase_deg": [float("nan")],
                         "map_pa": [float("nan")], "duration_s": [N_CYCLES * 120.0 / 1400.0]},
            # simulated once, then cached under out/cache/testcell (keyed on the code)
            "n_record_cycles": N_CYCLES, "precompute_all": True,
            # window and recorder on pressure, the rtmodel too on averages: all on the other host
            "wait_for_subscribers": 2, "wait_for_averages_subscribers": 3, "wait_timeout_s": 900.0}},
    })
    rgf = [sys.executable, "-m", "residual_estimator_ros.cli", "launch"]
    log_a = open(tmp_path / "analysis.log", "w+")
    log_c = open(tmp_path / "cell.log", "w+")
    ana = host_pair.run(host_pair.analysis, [*rgf, str(analysis_cfg)], stdout=log_a, stderr=subprocess.STDOUT)
    cell = host_pair.run(host_pair.cell, [*rgf, str(cell_cfg)], stdout=log_c, stderr=subprocess.STDOUT)
    bag = tmp_path / "dyno"
    want = {PRESSURE: N_CYCLES * N_CYL, AVERAGES: N_CYCLES, REALTIME: N_CYCLES}
    try:
        assert cell.wait(timeout=1200) == 0, (tmp_path / "cell.log").read_text()  # hang guard only
        t_end = time.monotonic() + 300.0                                           # hang guard only
        while time.monotonic() < t_end:
            got = _count(bag, [*want, ESTIMATE])
            # two windows of 10 cycles, each: cylinder 1 and the engine mean
            if all(got[t] >= n for t, n in want.items()) and got[ESTIMATE] >= 4:
                break
            assert ana.poll() is None, (tmp_path / "analysis.log").read_text()
            time.sleep(0.5)   # polling the bag on disk, not waiting for DDS
        ana.send_signal(signal.SIGINT)
        # 130: stopped by SIGINT, cleanly (the bag is checked closed below)
        assert ana.wait(timeout=120) == 130, (tmp_path / "analysis.log").read_text()
    finally:
        for p in (cell, ana):
            if p.poll() is None:
                p.kill()
                p.wait()
        log_a.close()
        log_c.close()
    r = BagReader(bag)
    assert r.truncated_files == []                                   # closed: complete
    got = _count(bag, [*want, ESTIMATE])
    assert {t: got[t] for t in want} == want, got                    # every cycle crossed the link
    assert got[ESTIMATE] >= 4, got
    assert host_pair.rx_packets() > 0                                # ... over the veth pair
