"""Mapping sweep: resumable JSONL, failures recorded, parallel = serial, backends."""

import sys

import numpy as np
import pytest

from residual_estimator_ros.rtmodel.grid import MapGrid, MapPoint, paper_grid
from residual_estimator_ros.rtmodel.sources import SourceResult, SyntheticSource, RgfSource
from residual_estimator_ros.rtmodel.sweep import BackendUnavailable, read_records, run_sweep

GRID = MapGrid(rpm=[1000, 2000], intake_phase_deg=[0, 20], exhaust_phase_deg=[0, 20],
               p_int_pa=[4e4, 8e4], p_exh_pa=[1e5])


class FlakySource:
    """Fails at one intake phase (picklable, module level)."""

    name = "flaky"

    def __call__(self, p: MapPoint) -> SourceResult:
        if p.intake_phase_deg == 20 and p.p_int_pa == 4e4:
            raise RuntimeError("did not converge in 60 cycles")
        return SourceResult(0.1, p.p_int_pa, p.p_exh_pa)

    def describe(self):
        return {"kind": "flaky"}


def test_source_protocol():
    assert isinstance(SyntheticSource(), RgfSource) and isinstance(FlakySource(), RgfSource)


def test_sweep_writes_and_resumes(tmp_path):
    out = tmp_path / "s.jsonl"
    pts = GRID.points()
    s1 = run_sweep(pts[:5], SyntheticSource(), out, backend="serial", progress=False)
    assert (s1.done, s1.skipped) == (5, 0)
    s2 = run_sweep(pts, SyntheticSource(), out, backend="serial", progress=False)
    assert (s2.done, s2.skipped, s2.requested) == (len(pts) - 5, 5, len(pts))
    header, recs = read_records(out)
    assert header["source"]["name"] == "synthetic_fox"
    assert sorted(r["key"] for r in recs) == sorted(p.key() for p in pts)
    # A torn last line (killed run) is ignored and the point is redone.
    text = out.read_text().splitlines()
    out.write_text("\n".join(text[:-1]) + "\n" + text[-1][:20])
    s3 = run_sweep(pts, SyntheticSource(), out, backend="serial", progress=False)
    assert s3.done == 1
    _h, recs = read_records(out)  # the torn fragment was cut, not glued to the new record
    assert sorted(r["key"] for r in recs) == sorted(p.key() for p in pts)


def test_resume_with_another_source_is_refused(tmp_path):
    out = tmp_path / "s.jsonl"
    run_sweep(GRID.points()[:2], SyntheticSource(), out, backend="serial", progress=False)
    with pytest.raises(ValueError, match="different data source"):
        run_sweep(GRID.points(), SyntheticSource(base_overlap_deg=20.0), out, backend="serial", progress=False)


def test_failures_are_recorded_with_the_reason_and_retried_on_request(tmp_path):
    out = tmp_path / "f.jsonl"
    s = run_sweep(GRID.points(), FlakySource(), out, backend="serial", progress=False)
    assert s.failed == 4 and s.done == len(GRID) - 4
    _h, recs = read_records(out)
    bad = [r for r in recs if not r["ok"]]
    assert all("did not converge" in r["error"] for r in bad)
    assert run_sweep(GRID.points(), FlakySource(), out, backend="serial", progress=False).skipped == len(GRID)
    assert run_sweep(GRID.points(), FlakySource(), out, backend="serial", progress=False,
                     retry_failed=True).failed == 4


def test_process_pool_gives_the_serial_result(tmp_path, capsys):
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    run_sweep(GRID.points(), SyntheticSource(), a, backend="serial", progress=False)
    run_sweep(GRID.points(), SyntheticSource(), b, backend="process", workers=2, progress=True)
    ra = {r["key"]: r["rgf"] for r in read_records(a)[1]}
    rb = {r["key"]: r["rgf"] for r in read_records(b)[1]}
    assert ra == rb
    assert f"{len(GRID)}/{len(GRID)} points" in capsys.readouterr().err


@pytest.mark.parametrize("backend,module", [("ray", "ray"), ("dask", "dask.distributed")])
def test_missing_distributed_backend_is_a_clear_error(tmp_path, monkeypatch, backend, module):
    monkeypatch.setitem(sys.modules, module, None)  # import now raises ImportError
    if module == "dask.distributed":
        monkeypatch.setitem(sys.modules, "dask", None)
    with pytest.raises(BackendUnavailable, match=f"backend '{backend}' needs the optional package"):
        run_sweep(GRID.points(), SyntheticSource(), tmp_path / "x.jsonl", backend=backend)
    assert not (tmp_path / "x.jsonl").exists()  # refused before any work


def test_unknown_backend():
    with pytest.raises(ValueError, match="unknown sweep backend"):
        run_sweep([], SyntheticSource(), "unused.jsonl", backend="mpi")


def test_grid_files_heldout_and_paper_grid(tmp_path):
    p = tmp_path / "g.yaml"
    p.write_text("rpm: [1000, 2000]\nintake_phase_deg: [0, 40]\nexhaust_phase_deg: [0, 40]\n"
                 "p_int_bar: [0.4, 0.9]\np_exh_bar: [1.0]\nengine: gm42_l6\n")
    g = MapGrid.load(p)
    assert g.p_int_pa == [4e4, 9e4] and len(g) == 16
    ho = g.heldout_points(20, seed=3)
    assert len(ho) == 20 and all(1000 <= q.rpm <= 2000 and 4e4 <= q.p_int_pa <= 9e4 for q in ho)
    assert not {q.key() for q in ho} & {q.key() for q in g.points()}
    assert g.heldout_points(20, seed=3) == ho
    pg = paper_grid()
    assert pg.intake_phase_deg[-1] == 80 and pg.exhaust_phase_deg[-1] == 75 and len(pg.rpm) == 11
    with pytest.raises(ValueError, match="strictly increasing"):
        MapGrid(rpm=[2000, 1000], intake_phase_deg=[0], exhaust_phase_deg=[0], p_int_pa=[5e4], p_exh_pa=[1e5])
    with pytest.raises(ValueError, match="unknown keys"):
        MapGrid.from_dict({**g.to_dict(), "lambda": 1})


def test_grid_overlap_range_keeps_only_draws_inside_it_and_the_rest_of_the_draw_unchanged():
    """`overlap_deg: [lo, hi]` (a dense design at large or small valve overlap): every kept random point
    has its threshold overlap (independently computed by rtmodel.report) inside the range, the points are
    the box's own draws with those outside discarded, and a bad range is refused."""
    from residual_estimator_ros.rtmodel.report import valve_overlap_deg

    box = {"rpm": [1000, 3000], "intake_phase_deg": [0, 90], "exhaust_phase_deg": [0, 100],
           "p_int_bar": [0.45, 0.99], "p_exh_bar": [1.0, 1.1], "engine": "gm42_l6"}
    full = MapGrid.from_dict(box).heldout_points(300, seed=5)
    ov_full = valve_overlap_deg("gm42_l6", np.array([q.intake_phase_deg for q in full]),
                                np.array([q.exhaust_phase_deg for q in full]))
    g = MapGrid.from_dict({**box, "overlap_deg": [115, 220]})
    ho = g.heldout_points(40, seed=5)
    ov = valve_overlap_deg("gm42_l6", np.array([q.intake_phase_deg for q in ho]),
                           np.array([q.exhaust_phase_deg for q in ho]))
    assert len(ho) == 40 and np.all((ov >= 115) & (ov <= 220))
    assert ho == [q for q, o in zip(full, ov_full) if 115 <= o <= 220][:40]
    assert 0.3 < np.mean(ov_full >= 115) < 0.8  # the filter really discards part of the box
    assert g.to_dict()["overlap_deg"] == [115.0, 220.0] and "overlap_deg" not in MapGrid.from_dict(box).to_dict()
    for bad in ([120, 110], [100], [0, float("nan")]):
        with pytest.raises(ValueError, match="overlap_deg"):
            MapGrid.from_dict({**box, "overlap_deg": bad})
    with pytest.raises(ValueError, match="no draws inside overlap_deg"):
        MapGrid.from_dict({**box, "overlap_deg": [500, 600]}).heldout_points(2, seed=1)


def test_converged_without_positive_work_is_not_counted():
    """One predicate (sweep.converged_without_work) decides which records count, for the fit, the
    report and the tools: converged with NMEP <= 0 is left out; failed records and records without
    NMEP stay (FitData drops the failed ones)."""
    from residual_estimator_ros.rtmodel.sweep import converged_without_work, counted_records

    recs = [{"ok": True, "meta": {"nmep_pa": 3.0e5}}, {"ok": True, "meta": {"nmep_pa": 0.0}},
            {"ok": True, "meta": {"nmep_pa": -2.0e4}}, {"ok": False, "meta": {"nmep_pa": -1.0}},
            {"ok": True, "meta": {}}, {"ok": True}]
    assert [converged_without_work(r) for r in recs] == [False, True, True, False, False, False]
    assert counted_records(recs) == [recs[0], recs[3], recs[4], recs[5]]
