"""Mapping sweep: evaluate a data source over mapping points, resumable, in parallel.

Results are appended to a JSON-lines file, one record per point, flushed as
they arrive; a rerun skips every point already in the file. The first line is
a header with the source description: resuming with a different source is an
error, so one file never mixes data from two models.

Backends: ``serial``, ``process`` (local cores, concurrent.futures; default),
``dask`` (dask.distributed: a LocalCluster of worker processes on loopback, or an
existing cluster at ``DASK_SCHEDULER_ADDRESS``; pinned in requirements/python.txt and
tested) and ``ray`` (optional package, imported only when chosen; ``RAY_ADDRESS``
selects an existing cluster; not installed or tested here).
"""

from __future__ import annotations

import json
import os
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from .grid import MapPoint
from .sources import RgfSource

BACKENDS = ("serial", "process", "ray", "dask")


class BackendUnavailable(RuntimeError):
    """The chosen distributed backend's package is not installed."""


@dataclass
class SweepSummary:
    """What a sweep run did."""

    path: str
    requested: int
    skipped: int  # already in the file
    done: int  # evaluated now, ok
    failed: int  # evaluated now, not ok or raised
    wall_s: float


def evaluate_point(source: RgfSource, point: MapPoint) -> dict[str, Any]:
    """One sweep record; exceptions become a failed record with the reason (the sweep goes on)."""
    t0 = time.perf_counter()
    rec: dict[str, Any] = {"type": "point", "key": point.key(), "point": point.to_dict(), "source": source.name}
    try:
        r = source(point)
        rec.update(ok=bool(r.ok), rgf=float(r.rgf), p_int_pa=float(r.p_int_pa), p_exh_pa=float(r.p_exh_pa),
                   meta=r.meta)
        if not r.ok:
            rec["error"] = "source reported not ok (not converged or RGF outside [0, 1))"
    except Exception as exc:
        rec.update(ok=False, error=f"{type(exc).__name__}: {exc}",
                   traceback=traceback.format_exc(limit=4))
    rec["elapsed_s"] = time.perf_counter() - t0
    return rec


def read_records(path: str | Path) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
    """Header and point records of a sweep file (a torn last line from a killed run is ignored)."""
    path = Path(path)
    if not path.exists():
        return None, []
    header, recs = None, []
    lines = path.read_text().splitlines()
    for n, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines) - 1:
                continue
            raise ValueError(f"{path}:{n + 1}: corrupt sweep record") from None
        if rec.get("type") == "header":
            header = rec
        else:
            recs.append(rec)
    return header, recs


def converged_without_work(rec: dict[str, Any]) -> bool:
    """A record whose source converged but made no positive NMEP: not a running operating point,
    so it does not count in a fit, validation or test set (a record without NMEP counts)."""
    return bool(rec.get("ok")) and rec.get("meta", {}).get("nmep_pa", 1.0) <= 0


def counted_records(recs: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records that count: all but those that converged without positive work
    (failed records stay: ``FitData.from_records`` drops them)."""
    return [r for r in recs if not converged_without_work(r)]


class _Progress:
    """A single stderr progress line (rewritten in place on a terminal, throttled otherwise)."""

    def __init__(self, total: int, label: str, enabled: bool) -> None:
        self.total, self.label, self.enabled = total, label, enabled
        self.n = self.failed = 0
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.tty = sys.stderr.isatty()

    def update(self, ok: bool) -> None:
        self.n += 1
        self.failed += 0 if ok else 1
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.tty or now - self.last > 10.0 or self.n == self.total:
            el = now - self.t0
            eta = el / self.n * (self.total - self.n)
            msg = (f"[{self.label}] {self.n}/{self.total} points, {self.failed} failed, "
                   f"{el / self.n:.2f} s/point, eta {eta / 60:.1f} min")
            print(("\r" + msg) if self.tty else msg, end="" if self.tty and self.n < self.total else "\n",
                  file=sys.stderr, flush=True)
            self.last = now


def _iter_serial(source, points):
    for p in points:
        yield evaluate_point(source, p)


def _iter_process(source, points, workers):
    with ProcessPoolExecutor(max_workers=workers) as ex:
        futs = [ex.submit(evaluate_point, source, p) for p in points]
        for f in as_completed(futs):
            yield f.result()


def _iter_ray(source, points, workers):
    try:
        import ray  # optional dependency
    except ImportError:
        raise BackendUnavailable("sweep backend 'ray' needs the optional package 'ray' "
                                 "(pip install 'ray[default]'); it is not installed") from None
    if not ray.is_initialized():
        ray.init(address=os.environ.get("RAY_ADDRESS") or None, ignore_reinit_error=True,
                 **({"num_cpus": workers} if workers and not os.environ.get("RAY_ADDRESS") else {}))
    remote = ray.remote(evaluate_point)
    src = ray.put(source)
    pending = [remote.remote(src, p) for p in points]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        yield ray.get(ready[0])


def _iter_dask(source, points, workers):
    try:
        from dask.distributed import Client, as_completed as dask_completed  # optional dependency
    except ImportError:
        raise BackendUnavailable("sweep backend 'dask' needs the optional package 'dask[distributed]' "
                                 "(pip install 'dask[distributed]'); it is not installed") from None
    addr = os.environ.get("DASK_SCHEDULER_ADDRESS")
    cluster = None
    if addr:
        client = Client(addr)
    else:
        from dask.distributed import LocalCluster

        # worker processes (the sources hold the GIL), loopback only, no dashboard web server
        cluster = LocalCluster(n_workers=workers or os.cpu_count(), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    try:
        src = client.scatter(source, broadcast=True)  # sent once per worker, not once per point
        futs = [client.submit(evaluate_point, src, p, pure=False) for p in points]
        for f in dask_completed(futs):
            yield f.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def code_version() -> dict[str, Any]:
    """Git commit of the checkout and whether the simulation code has uncommitted changes (provenance)."""
    import subprocess

    from ..paths import repo_root

    root = repo_root()
    if not (root / ".git").exists() and os.environ.get("RGF_SOURCE_COMMIT"):
        # a `git archive` snapshot of a commit: clean by construction
        return {"commit": os.environ["RGF_SOURCE_COMMIT"], "sim_code_dirty": False, "snapshot": True}
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True,
                                text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "residual_estimator_ros/physics",
                                "residual_estimator_ros/testcell", "config/engines", "config/testcell"],
                               cwd=root, capture_output=True, text=True, timeout=5).stdout.strip()
        return {"commit": commit, "sim_code_dirty": bool(dirty)}
    except Exception:
        return {"commit": "", "sim_code_dirty": None}


def check_backend(backend: str) -> None:
    """Raise BackendUnavailable / ValueError now, before any work, if the backend cannot run."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown sweep backend {backend!r}; choose one of {BACKENDS}")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise BackendUnavailable("sweep backend 'ray' needs the optional package 'ray' "
                                     "(pip install 'ray[default]'); it is not installed") from None
    if backend == "dask":
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise BackendUnavailable("sweep backend 'dask' needs the optional package 'dask[distributed]' "
                                     "(pip install 'dask[distributed]'); it is not installed") from None


def _drop_torn_tail(path: Path) -> None:
    """Cut a last line without its newline (a run killed mid-write), so appended records start clean."""
    if not path.exists():
        return
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with path.open("r+b") as fh:
            fh.truncate(data.rfind(b"\n") + 1)


def run_sweep(points: Iterable[MapPoint], source: RgfSource, out_path: str | Path, *,
              backend: str = "process", workers: int | None = None, progress: bool = True,
              retry_failed: bool = False, label: str = "sweep",
              on_record: Callable[[dict[str, Any]], None] | None = None) -> SweepSummary:
    """Evaluate ``source`` at every point not yet in ``out_path`` and append the records."""
    check_backend(backend)
    out_path = Path(out_path)
    header, recs = read_records(out_path)
    desc = source.describe()
    if header is not None and header.get("source") != json.loads(json.dumps(desc)):
        raise ValueError(f"{out_path} was written by a different data source:\n  file: {header.get('source')}"
                         f"\n  now:  {desc}\nuse another output file")
    version = code_version()
    if header is not None and header.get("code") and header["code"] != version:
        print(f"[{label}] warning: {out_path} was started with code {header['code']}, now {version}; "
              "results of different simulation versions must not be mixed", file=sys.stderr)
    done_keys = {r["key"] for r in recs if r.get("ok") or not retry_failed}
    points = list(points)
    todo, seen = [], set(done_keys)
    for p in points:
        k = p.key()
        if k not in seen:
            seen.add(k)
            todo.append(p)
    t0 = time.perf_counter()
    out_path.parent.mkdir(parents=True, exist_ok=True)
    _drop_torn_tail(out_path)
    n_ok = n_fail = 0
    with out_path.open("a") as fh:
        if header is None:
            fh.write(json.dumps({"type": "header", "source": desc, "code": version,
                                 "created_unix": time.time()}) + "\n")
            fh.flush()
        if todo:
            prog = _Progress(len(todo), label, progress)
            if backend == "serial" or (backend == "process" and workers == 1):
                it: Iterator = _iter_serial(source, todo)
            elif backend == "process":
                it = _iter_process(source, todo, workers)
            elif backend == "ray":
                it = _iter_ray(source, todo, workers)
            else:
                it = _iter_dask(source, todo, workers)
            for rec in it:
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
                ok = bool(rec.get("ok"))
                n_ok += ok
                n_fail += not ok
                prog.update(ok)
                if on_record is not None:
                    on_record(rec)
    return SweepSummary(str(out_path), len(points), len(points) - len(todo), n_ok, n_fail,
                        time.perf_counter() - t0)
