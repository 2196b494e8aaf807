"""rgf_rtmodel's latency options: --cpu-affinity (every node executable) pins the process and the
middleware threads it starts; the executable's garbage collection runs after the publish
(SlackCollector) with CPython's own thresholds; the diagnostics split the latency into wait
(receipt -> callback entry) and compute. Behaviour only, no timing."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import time
import weakref
from pathlib import Path

import pytest

from residual_estimator_ros.nodes.common import parse_cpu_list, set_cpu_affinity
from residual_estimator_ros.nodes.slack_gc import SlackCollector

from helpers.rosutil import tiny_rtmodel, wait_for
from helpers.synth import averages


def test_cpu_list_forms_and_refusals():
    assert parse_cpu_list("1", "rgf_rtmodel") == {1}
    assert parse_cpu_list("0,2-3", "rgf_rtmodel") == {0, 2, 3}
    assert parse_cpu_list(" 4 - 4 ,1", "rgf_rtmodel") == {1, 4}
    for bad in ("", "a", "3-1", "-1", "1,,2"):
        with pytest.raises(SystemExit, match="rgf_rtmodel: --cpu-affinity takes a CPU list"):
            parse_cpu_list(bad, "rgf_rtmodel")


def _in_child(fn) -> int:
    """Run fn() in a forked child (the test process keeps its affinity); its exit code."""
    pid = os.fork()
    if pid == 0:
        try:
            os._exit(fn())
        except SystemExit as exc:
            os._exit(3 if "not available" in str(exc) else 4)
        except BaseException:
            os._exit(5)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="Linux CPU affinity")
def test_set_cpu_affinity_pins_or_names_the_missing_cpu():
    one = min(os.sched_getaffinity(0))
    assert _in_child(lambda: 0 if set_cpu_affinity({one}, "t") == {one} == os.sched_getaffinity(0) else 1) == 0
    missing = max(os.sched_getaffinity(0)) + 1000
    assert _in_child(lambda: set_cpu_affinity({missing}, "t") and 1) == 3


@pytest.mark.ros
@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="Linux CPU affinity")
def test_rtmodel_executable_threads_inherit_the_affinity():
    cpu = max(os.sched_getaffinity(0))
    proc = subprocess.Popen([sys.executable, "-m", "residual_estimator_ros.nodes.rtmodel_node", "--cpu-affinity",
                             str(cpu), "-p", "diagnostics_period_s:=0.5"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    tasks = Path(f"/proc/{proc.pid}/task")
    try:
        # the middleware's threads exist once the node is up (a hang guard only)
        wait_for(lambda: proc.poll() is None and len(list(tasks.iterdir())) > 3, lambda: time.sleep(0.1),
                 timeout_s=120, what="the rgf_rtmodel process's threads")
        time.sleep(1.0)
        allowed = {t.name: os.sched_getaffinity(int(t.name)) for t in tasks.iterdir()}
    finally:
        proc.terminate()
        out = proc.communicate(timeout=60)[0]
    assert allowed and all(a == {cpu} for a in allowed.values()), (allowed, out)
    assert f"rgf_rtmodel: pinned to CPU(s) {cpu}" in out


class _Cycle:
    """Cyclic garbage: only the cyclic collector frees it."""

    def __init__(self):
        self.me = self


@pytest.fixture
def gc_restored():
    """The test process's collector as it was (enabled, thresholds, nothing frozen by the test)."""
    was, thresholds = gc.isenabled(), gc.get_threshold()
    yield
    gc.unfreeze()
    gc.set_threshold(*thresholds)
    (gc.enable if was else gc.disable)()


def test_slack_collector_collects_only_when_stepped(gc_restored):
    slack = SlackCollector((50, 10, 10))
    slack.install()
    assert not gc.isenabled() and gc.get_freeze_count() > 0
    refs = [weakref.ref(_Cycle()) for _ in range(200)]     # 4x the threshold, no automatic pass
    assert all(r() is not None for r in refs)
    assert slack.step() == 0
    assert all(r() is None for r in refs) and slack.collections == [1, 0, 0]
    assert slack.due() == -1 and slack.step() == -1        # nothing due right after a collection
    slack.uninstall()
    assert gc.isenabled()


def _generations(make_one, n: int, step=None) -> list[int]:
    """Generations collected while n cyclic objects are made one by one (step() after each)."""
    seen: list[int] = []

    def on_gc(phase, info):
        if phase == "start":
            seen.append(info["generation"])
    gc.callbacks.append(on_gc)
    try:
        keep = []
        for _ in range(n):
            keep.append(make_one())
            if step is not None:
                step()
    finally:
        gc.callbacks.remove(on_gc)
    return seen


def test_slack_collector_runs_the_generations_cpython_would(gc_restored):
    thresholds = (20, 3, 10**6)            # no full pass: CPython's extra condition for one is left out
    gc.collect()
    gc.set_threshold(*thresholds)          # the reference: CPython's automatic trigger
    auto = _generations(_Cycle, 600)
    gc.collect()
    slack = SlackCollector(thresholds)
    gc.disable()
    stepped = _generations(_Cycle, 600, slack.step)
    # the same pattern (a generation-1 pass every t1 + 1 collections) at the same rate: CPython
    # counts its callbacks' info dicts a little differently, one collection in ~30
    assert 1 in auto and len(auto) >= 20 and abs(len(stepped) - len(auto)) <= 1
    assert stepped[:len(auto) - 1] == auto[:len(auto) - 1]
    assert slack.collections == [stepped.count(0), stepped.count(1), 0]


def test_slack_collector_runs_a_full_pass_when_generation_2_is_due(gc_restored):
    gc.collect()
    slack = SlackCollector((20, 3, 2))
    gc.disable()
    stepped = _generations(_Cycle, 600, slack.step)
    # (3 + 1) collections of generation 0 per generation-1 pass, 2 + 1 of those per full pass
    assert stepped[:16] == [0, 0, 0, 0, 1] * 3 + [2]


@pytest.mark.ros
def test_executable_node_collects_after_publish_and_reports_the_split(ros_context, gc_restored):
    from residual_estimator_ros.nodes.convert import to_msg
    from residual_estimator_ros.nodes.rtmodel_node import _FrozenHeapRtModelNode

    node = _FrozenHeapRtModelNode(context=ros_context, params={"diagnostics_period_s": 0.0}, model=tiny_rtmodel())
    try:
        assert node.slack_gc is not None and not gc.isenabled()
        refs = [weakref.ref(_Cycle()) for _ in range(2 * gc.get_threshold()[0])]
        assert all(r() is not None for r in refs)        # not collected by an allocation
        now = time.time_ns()
        node._on_averages(to_msg(averages(1), frame_id="cell", stamp_ns=now), {"received_timestamp": now})
        assert node.published == 1 and all(r() is None for r in refs)   # collected after the publish
        level, _, vals = node._collect()
        assert vals["gc_collections"] >= 1 and vals["wait_p99_ms"] >= 0.0
        assert vals["latency_p50_ms"] >= vals["compute_p50_ms"]
    finally:
        node.close()
        node.destroy_node()
    assert gc.isenabled()


@pytest.mark.ros
def test_gc_after_publish_off_keeps_automatic_collection(ros_context, gc_restored):
    from residual_estimator_ros.nodes.rtmodel_node import _FrozenHeapRtModelNode

    node = _FrozenHeapRtModelNode(context=ros_context, params={"diagnostics_period_s": 0.0,
                                                               "gc_after_publish": False}, model=tiny_rtmodel())
    try:
        assert node.slack_gc is None and gc.isenabled() and gc.get_freeze_count() > 0
        assert "gc_collections" not in node._collect()[2]
    finally:
        node.close()
        node.destroy_node()
