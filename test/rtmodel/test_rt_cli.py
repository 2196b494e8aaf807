"""End to end through `rgf rtmodel`: map -> fit (form comparison) -> report -> export -> eval."""

import json

from residual_estimator_ros.cli import main

GRID = """\
engine: gm42_l6
rpm: [1000, 2000, 3000]
intake_phase_deg: [0, 20, 40]
exhaust_phase_deg: [0, 20, 40]
p_int_bar: [0.3, 0.5, 0.7, 0.9]
p_exh_bar: [1.0]
"""


def test_cli_end_to_end_synthetic(tmp_path, capsys):
    g = tmp_path / "grid.yaml"
    g.write_text(GRID)
    d, ho, cal = tmp_path / "map.jsonl", tmp_path / "ho.jsonl", tmp_path / "cal.json"
    assert main(["rtmodel", "map", "--grid", str(g), "--source", "synthetic", "--out", str(d),
                 "--backend", "serial"]) == 0
    assert main(["rtmodel", "map", "--grid", str(g), "--source", "synthetic", "--out", str(ho),
                 "--heldout", "60", "--backend", "serial"]) == 0
    capsys.readouterr()
    assert main(["rtmodel", "fit", "--data", str(d), "--grid", str(g), "--heldout", str(ho),
                 "--out", str(cal), "--json"]) == 0
    cap = capsys.readouterr()
    summary = json.loads(cap.out)
    assert "chosen form" in cap.err and summary["n_points"] == 108
    calj = json.loads(cal.read_text())
    prov = calj["provenance"]
    assert prov["data_source"]["name"] == "synthetic_fox" and prov["grid"]["rpm"] == [1000, 2000, 3000]
    assert set(prov["form_comparison"]["results"]) == {"fox", "fox_ratio", "flow_ratio", "flow", "flow_log"}
    png = tmp_path / "err.png"
    assert main(["rtmodel", "report", "--calibration", str(cal), "--heldout", str(ho), "--json",
                 "--plot", str(png)]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert main(["rtmodel", "report", "--calibration", str(cal), "--heldout", str(ho), "--store"]) == 0
    assert json.loads(cal.read_text())["provenance"]["accuracy"]["std"] == rep["std"]
    assert rep["n_heldout"] == 60 and 0 <= rep["frac_within_2pct"] <= 1 and rep["std"] > 0
    assert png.stat().st_size > 10_000
    # report without --heldout maps fresh points with the calibration's own source
    assert main(["rtmodel", "report", "--calibration", str(cal), "--n-heldout", "10", "--workers", "1",
                 "--heldout-out", str(tmp_path / "ho2.jsonl")]) == 0
    assert "10 held-out points" in capsys.readouterr().out
    assert main(["rtmodel", "export", "--calibration", str(cal), "--out-dir", str(tmp_path / "c")]) == 0
    assert (tmp_path / "c" / "rgf_rtmodel.c").exists()
    capsys.readouterr()
    assert main(["rtmodel", "eval", "--calibration", str(cal), "--rpm", "1500", "--intake", "10",
                 "--exhaust", "30", "--p-int", "60000", "--p-exh", "100000", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["in_range"] and 0.05 < ev["rgf"] < 0.5
    assert main(["rtmodel", "eval", "--calibration", str(cal), "--rpm", "5000", "--intake", "10",
                 "--exhaust", "30", "--p-int", "60000", "--p-exh", "100000"]) == 0
    assert "clamped" in capsys.readouterr().out
    # the fit's own map is refused as held-out data
    assert main(["rtmodel", "report", "--calibration", str(cal), "--heldout", str(d)]) == 2
    assert "no held-out points left" in capsys.readouterr().err


def test_cli_errors_are_clear(tmp_path, capsys):
    g = tmp_path / "grid.yaml"
    g.write_text(GRID)
    rc = main(["rtmodel", "map", "--grid", str(g), "--source", "synthetic", "--out", str(tmp_path / "x.jsonl"),
               "--backend", "ray"])
    err = capsys.readouterr().err
    try:
        import ray  # noqa: F401
    except ImportError:
        assert rc == 2 and "needs the optional package 'ray'" in err
    assert main(["rtmodel", "eval", "--calibration", str(tmp_path / "none.json"), "--rpm", "1", "--intake", "0",
                 "--exhaust", "0", "--p-int", "1", "--p-exh", "1"]) == 2
    assert "not found" in capsys.readouterr().err


BOX = """\
engine: gm42_l6
rpm: [1000, 3000]
intake_phase_deg: [0, 40]
exhaust_phase_deg: [0, 40]
p_int_bar: [0.3, 0.95]
p_exh_bar: [1.0, 1.1]
"""


def test_cli_smooth_fit_chooses_bandwidth_correction_and_domain_on_validation(tmp_path, capsys):
    """`fit --smooth` with a local-in-speed fit and the correction table: every candidate is scored on
    validation with its own best domain rule, the comparison and the three sets are recorded, and the
    test set is only reported."""
    g = tmp_path / "box.yaml"
    g.write_text(BOX)
    files = {}
    for name, n, seed in (("fit", 160, 31), ("val", 40, 32), ("test", 20, 33)):
        files[name] = tmp_path / f"{name}.jsonl"
        assert main(["rtmodel", "map", "--grid", str(g), "--source", "synthetic", "--out", str(files[name]),
                     "--heldout", str(n), "--seed", str(seed), "--backend", "serial"]) == 0
    cal = tmp_path / "cal.json"
    capsys.readouterr()
    assert main(["rtmodel", "fit", "--data", str(files["fit"]), "--grid", str(g), "--smooth", "split",
                 "--form", "flow_log", "--validation", str(files["val"]), "--test", str(files["test"]),
                 "--speed-bandwidth", "auto", "--correction", "auto", "--tab-phase-step", "10",
                 "--out", str(cal), "--json"]) == 0
    capsys.readouterr()
    prov = json.loads(cal.read_text())["provenance"]
    comp = prov["smooth_comparison"]
    assert comp["basis"].startswith("validation: loss with the candidate's best domain rule")
    assert sum("bandwidth 250 rpm" in k for k in comp["results"]) == 9  # 3 ridges x 3 cutoffs
    scores = {k: v["with_domain"]["loss"] for k, v in comp["results"].items()}
    assert comp["chosen"] == min(scores, key=scores.get)
    assert prov["speed_bandwidth_rpm"] in (None, 600.0, 250.0, 150.0)
    cc = prov["correction_comparison"]
    assert "none" in cc["results"] and cc["chosen"] in cc["results"]
    assert sum(k.endswith("/on A0+A1") for k in cc["results"]) == 9  # the finer grids with offsets on A1 too
    losses = {k: v["with_domain"]["loss"] for k, v in cc["results"].items()}
    assert losses[cc["chosen"]] == min(losses.values())
    assert prov["test_stats"]["all"]["n"] == 20 and "domain_comparison" in prov


def test_cli_smooth_fit_refuses_a_bad_speed_bandwidth(tmp_path, capsys):
    import pytest

    g = tmp_path / "box.yaml"
    g.write_text(BOX)
    d = tmp_path / "fit.jsonl"
    assert main(["rtmodel", "map", "--grid", str(g), "--source", "synthetic", "--out", str(d),
                 "--heldout", "40", "--seed", "3", "--backend", "serial"]) == 0
    for bad, msg in (("-5", "must be > 0"), ("wide", "auto, none or a width"), ("auto", "needs --validation")):
        with pytest.raises(SystemExit, match=msg):
            main(["rtmodel", "fit", "--data", str(d), "--grid", str(g), "--smooth", "split", "--form", "flow_log",
                  "--speed-bandwidth", bad, "--out", str(tmp_path / "c.json")])


def test_cli_correction_cutoff_above_the_smooth_one(tmp_path, capsys):
    """`--correction-max-rgf` (session 10): the smooth stage keeps its cutoff, the correction table and the
    domain limit see the points up to the higher one, the output limits ranked are none / cutoff / it; equal
    to the cutoff it changes nothing (same id), and below it is refused."""
    import numpy as np
    import pytest

    from residual_estimator_ros.rtmodel.fit import FitData
    from residual_estimator_ros.rtmodel.sweep import counted_records, read_records

    g = tmp_path / "box.yaml"
    g.write_text(BOX)
    files = {}
    for name, n, seed in (("fit", 160, 41), ("val", 40, 42)):
        files[name] = tmp_path / f"{name}.jsonl"
        assert main(["rtmodel", "map", "--grid", str(g), "--source", "synthetic", "--out", str(files[name]),
                     "--heldout", str(n), "--seed", str(seed), "--backend", "serial"]) == 0
    rgf = FitData.from_records(counted_records(read_records(files["fit"])[1])).rgf
    cut, ccut = (float(np.round(np.quantile(rgf, q), 3)) for q in (0.6, 0.85))

    def fit(out, *extra):
        return main(["rtmodel", "fit", "--data", str(files["fit"]), "--grid", str(g), "--smooth", "split",
                     "--form", "flow", "--validation", str(files["val"]), "--max-rgf", str(cut),
                     "--correction", "auto", "--tab-phase-step", "10", "--out", str(out), "--json", *extra])

    assert fit(tmp_path / "a.json") == 0 and fit(tmp_path / "b.json", "--correction-max-rgf", str(cut)) == 0
    assert fit(tmp_path / "c.json", "--correction-max-rgf", str(ccut)) == 0
    capsys.readouterr()
    a, b, c = (json.loads((tmp_path / f"{x}.json").read_text()) for x in "abc")
    assert a["calibration_id"] == b["calibration_id"] and "correction_max_rgf" not in b["provenance"]
    pc = c["provenance"]
    assert pc["correction_max_rgf"] == ccut and pc["max_rgf"] == cut
    assert pc["split"]["fit"]["n_correction_and_domain"] == int(np.sum(rgf <= ccut)) > pc["n_points_fit"]
    assert pc["n_points_fit"] == int(np.sum(rgf <= cut))
    limits = {v["rgf_max"] for v in pc["domain_comparison"]["results"].values()}
    assert limits == {None, cut, ccut}
    # the smooth stage is the same fit: its comparison does not see the correction cutoff
    assert pc["smooth_comparison"] == a["provenance"]["smooth_comparison"]
    with pytest.raises(SystemExit, match="below the smooth cutoff"):
        fit(tmp_path / "d.json", "--correction-max-rgf", str(cut / 2))
