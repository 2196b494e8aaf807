"""Alternated A/B runs of bench_graph.py (not a test, not in make bench): old / new variant, same load, in turn.

Each variant is a set of extra bench_graph.py arguments ('--rt-executor single'). Runs go
A, B, A, B, ... for --pairs pairs; every finished run is appended as one JSON line to --out
(with the 1-minute load average before and after), so a killed series resumes where it
stopped. At the end a table per run and the median p50 / p99 / max per variant are printed.

    python test/benchmarks/ab_bench_graph.py --out ab.jsonl --pairs 3 \\
        --a "--rt-executor single" --b "--rt-executor events" -- --seconds 60 --nice-others 10
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).with_name("bench_graph.py")
KEYS = ("rtmodel_latency_ms_p50", "rtmodel_latency_ms_p99", "rtmodel_latency_ms_max", "rtmodel_compute_ms_p50",
        "rtmodel_compute_ms_p99", "rtmodel_process_cpu_s", "rtmodel_published", "published_averages")


def parse_bench(text: str) -> dict[str, str]:
    """bench_graph.py's 'key   value' lines -> {key: value}."""
    out = {}
    for line in text.splitlines():
        key, _, val = line.strip().partition(" ")
        if key and val:
            out[key] = val.strip()
    return out


def done_runs(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def run_one(label: str, extra: list[str], common: list[str]) -> dict:
    load0 = os.getloadavg()[0]
    proc = subprocess.run([sys.executable, str(BENCH)] + common + extra, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"bench_graph.py failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    res = parse_bench(proc.stdout)
    return {"variant": label, "args": extra, "load_start": load0, "load_end": os.getloadavg()[0],
            **{k: res.get(k, "nan") for k in KEYS}}


def summary(runs: list[dict]) -> None:
    print(f"{'run':10s} {'load':>11s} {'p50':>6s} {'p99':>6s} {'max':>6s} {'c50':>6s} {'c99':>6s} {'cpu s':>6s}")
    seen: dict[str, int] = {}
    for r in runs:
        seen[r["variant"]] = seen.get(r["variant"], 0) + 1
        print(f"{r['variant'] + ' ' + str(seen[r['variant']]):10s} {r['load_start']:4.1f} -> {r['load_end']:4.1f} "
              + " ".join(f"{float(r[k]):6.2f}" for k in KEYS[:6]))
    for v in dict.fromkeys(r["variant"] for r in runs):
        sel = [r for r in runs if r["variant"] == v]
        med = {k: statistics.median(float(r[k]) for r in sel) for k in KEYS[:6]}
        print(f"median {v} ({len(sel)} runs): p50 {med[KEYS[0]]:.2f}  p99 {med[KEYS[1]]:.2f}  "
              f"max {med[KEYS[2]]:.1f} ms, compute p50/p99 {med[KEYS[3]]:.2f}/{med[KEYS[4]]:.2f} ms, "
              f"process CPU {med[KEYS[5]]:.1f} s")


def main() -> int:
    argv = sys.argv[1:]
    common = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="JSON lines, one per finished run (resumable)")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--a", default="", help="extra bench_graph.py arguments of variant A")
    ap.add_argument("--b", default="", help="extra bench_graph.py arguments of variant B")
    ap.add_argument("--label-a", default="A")
    ap.add_argument("--label-b", default="B")
    a = ap.parse_args(argv)
    plan = [(a.label_a, shlex.split(a.a)), (a.label_b, shlex.split(a.b))] * a.pairs
    runs = done_runs(a.out)
    for i, (label, extra) in enumerate(plan):
        if i < len(runs):
            continue
        print(f"run {i + 1}/{len(plan)}: {label} {' '.join(extra)}", file=sys.stderr, flush=True)
        r = run_one(label, extra, common)
        with a.out.open("a") as f:
            f.write(json.dumps(r) + "\n")
        runs.append(r)
        print(f"  p50 {r[KEYS[0]]} p99 {r[KEYS[1]]} max {r[KEYS[2]]} ms, load {r['load_start']:.1f} -> "
              f"{r['load_end']:.1f}", file=sys.stderr, flush=True)
    summary(runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
