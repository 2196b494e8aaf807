"""Split rgf_rtmodel's latency tail by cause, from trace_rtmodel.py's trace (not a test).

    python test/benchmarks/analyse_rtmodel_trace.py trace.json [--over-ms 2] [--json]

Per message: latency = callback exit - middleware receipt, split into wait (receipt -> callback
entry: the middleware's hand-over, the executor's wake-up, the take and deserialisation) and
callback (entry -> exit). For the messages over --over-ms and for the slowest 1 % it prints how
much of their latency was the executor thread waiting runnable (run_delay, i.e. pre-empted by
other work) before and during the callback, how much the other threads of the process (the
middleware's) waited runnable, how many of them overlap a Python garbage collection, and (newer
traces) the node callback's CPU time, whether it blocked (a voluntary context switch) or
page-faulted, and the callback wall time none of these account for (lost vCPU, or blocking).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def load(path: Path) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """(per-message columns in ns, gc records (start, stop, generation, collected))."""
    d = json.loads(path.read_text())
    rows = np.asarray(d["rows"], dtype=np.int64).reshape(-1, len(d["fields"]))
    cols = {f: rows[:, i] for i, f in enumerate(d["fields"])}
    gcs = np.asarray(d["gc"], dtype=np.int64).reshape(-1, 4)
    return cols, gcs


def gc_overlap_ns(t0: np.ndarray, t1: np.ndarray, gcs: np.ndarray) -> np.ndarray:
    """Per interval [t0, t1], the ns of garbage collection inside it."""
    out = np.zeros(t0.size, dtype=np.int64)
    for s, e, _, _ in gcs:
        out += np.clip(np.minimum(t1, e) - np.maximum(t0, s), 0, None)
    return out


def split(cols: dict[str, np.ndarray], gcs: np.ndarray, over_ms: float) -> dict:
    """The figures printed by main(), as a dict (ms unless named otherwise)."""
    ok = cols["recv_ns"] > 0
    c = {k: v[ok] for k, v in cols.items()}
    lat = (c["exit_ns"] - c["recv_ns"]) * 1e-6
    wait = (c["entry_ns"] - c["recv_ns"]) * 1e-6
    cb = (c["exit_ns"] - c["entry_ns"]) * 1e-6
    rdw, rdc, rdo = (c[k] * 1e-6 for k in ("run_delay_wait_ns", "run_delay_callback_ns",
                                           "run_delay_other_threads_ns"))
    gco = gc_overlap_ns(c["recv_ns"], c["exit_ns"], gcs) * 1e-6
    zero = np.zeros(lat.size)
    ncpu = c["node_callback_cpu_ns"] * 1e-6 if "node_callback_cpu_ns" in c else zero * np.nan
    nvol = c.get("node_callback_voluntary_switches", zero)
    nflt = c.get("node_callback_major_faults", zero)
    res = {"messages": int(lat.size),
           "latency_p50_p99_max": [float(np.percentile(lat, 50)), float(np.percentile(lat, 99)), float(lat.max())],
           "wait_p50_p99": [float(np.percentile(wait, 50)), float(np.percentile(wait, 99))],
           "callback_p50_p99": [float(np.percentile(cb, 50)), float(np.percentile(cb, 99))],
           "gc_collections_by_generation": {int(g): int((gcs[:, 2] == g).sum()) for g in np.unique(gcs[:, 2])},
           "gc_ms_max": float((gcs[:, 1] - gcs[:, 0]).max() * 1e-6) if gcs.size else 0.0,
           "messages_overlapping_gc": int((gco > 0).sum())}
    thr = np.percentile(lat, 99)
    for name, sel in ((f"over_{over_ms:g}_ms", lat > over_ms), ("slowest_1pct", lat >= thr)):
        n = int(sel.sum())
        if not n:
            res[name] = {"n": 0}
            continue
        res[name] = {
            "n": n, "latency_mean": float(lat[sel].mean()),
            "wait_mean": float(wait[sel].mean()), "callback_mean": float(cb[sel].mean()),
            "exec_thread_runnable_before_mean": float(rdw[sel].mean()),
            "exec_thread_runnable_during_mean": float(rdc[sel].mean()),
            "other_threads_runnable_mean": float(rdo[sel].mean()),
            "gc_in_it_mean": float(gco[sel].mean()), "with_gc": int((gco[sel] > 0).sum()),
            "with_exec_preempted_gt_0p5ms": int(((rdw + rdc)[sel] > 0.5).sum()),
            "with_other_threads_runnable_gt_0p5ms": int((rdo[sel] > 0.5).sum()),
            "node_callback_cpu_mean": float(ncpu[sel].mean()),
            "with_node_callback_blocked": int((nvol[sel] > 0).sum()),
            "with_major_fault": int((nflt[sel] > 0).sum()),
            # wall time of the callback that is neither its CPU time nor run-queue wait nor blocking
            "callback_unaccounted_mean": float((cb - rdc - ncpu)[sel].mean()),
        }
    res["all_mean"] = {"wait": float(wait.mean()), "callback": float(cb.mean()),
                       "exec_thread_runnable_before": float(rdw.mean()),
                       "exec_thread_runnable_during": float(rdc.mean()),
                       "other_threads_runnable": float(rdo.mean())}
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trace", type=Path)
    ap.add_argument("--over-ms", type=float, default=2.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    cols, gcs = load(a.trace)
    res = split(cols, gcs, a.over_ms)
    if a.json:
        print(json.dumps(res))
        return 0
    for k, v in res.items():
        if isinstance(v, dict):
            print(f"{k}:")
            for kk, vv in v.items():
                print(f"    {str(kk):40s} {vv:.3f}" if isinstance(vv, float) else f"    {str(kk):40s} {vv}")
        else:
            print(f"{k:44s} {[round(x, 3) for x in v] if isinstance(v, list) else v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
