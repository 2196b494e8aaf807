"""The shipped demo calibration: loadable, made by a real simulation sweep, with its provenance."""

import json

import numpy as np
import pytest

from residual_estimator_ros.paths import config_dir, repo_root
from residual_estimator_ros.rtmodel.forms import FORMS
from residual_estimator_ros.rtmodel.grid import MapGrid
from residual_estimator_ros.rtmodel.model import RtModel

CAL = config_dir() / "calibration" / "gm42_l6_demo.json"


@pytest.fixture(scope="module")
def demo() -> RtModel:
    return RtModel.load("gm42_l6_demo")  # checks the id against the tables


def test_made_from_test_cell_sweeps_with_disjoint_recorded_splits(demo):
    """Fit, validation and test are three disjoint sets of current-test-cell points, recorded in the
    provenance; the choices were made on validation (docs/rtmodel.md)."""
    from residual_estimator_ros.rtmodel.sweep import read_records

    prov = demo.provenance
    assert demo.engine == "gm42_l6" and demo.form in FORMS
    assert prov["data_source"]["kind"].startswith("testcell")
    split = prov["split"]
    keys = {"test": set()}
    # a file fitted without the test files (`NO_TEST=1 tools/rtmodel_calibrate_demo.sh`, chosen on validation
    # alone) records fit and validation; the test split and its report come with the report step after it
    for name in ("fit", "validation", "test")[:3 if "test" in split else 2]:
        assert split[name]["n"] > 0, name
        keys[name] = set()
        for f in split[name]["files"]:
            assert f["code"]["commit"] and f["code"]["sim_code_dirty"] is False
            _h, recs = read_records(repo_root() / f["path"])
            keys[name] |= {r["key"] for r in recs}
    assert not keys["fit"] & keys["validation"] and not keys["fit"] & keys["test"]
    assert not keys["validation"] & keys["test"]
    comp = prov["smooth_comparison"]
    assert comp["basis"].startswith("validation") and len(comp["results"]) >= 2
    assert comp["chosen"] in comp["results"]
    # the tables span the running-domain box the points were drawn from
    box = MapGrid.load(config_dir() / "calibration" / "grids" / "gm42_l6_domain.yaml")
    assert demo.rpm[0] == box.rpm[0] and demo.rpm[-1] == box.rpm[-1]
    assert demo.intake_phase_deg[0] == box.intake_phase_deg[0] and demo.intake_phase_deg[-1] == box.intake_phase_deg[-1]
    assert (demo.exhaust_phase_deg[0] == box.exhaust_phase_deg[0]
            and demo.exhaust_phase_deg[-1] == box.exhaust_phase_deg[-1])
    if "test" in split:
        assert prov["accuracy"]["heldout_files"] == [f["path"] for f in split["test"]["files"]]
    else:
        assert "accuracy" not in prov and "test_stats" not in prov and "validation_stats" in prov


def _needs_test_report(prov) -> None:
    """Skip a check of the stored test report when the shipped file has none yet (see above)."""
    if "accuracy" not in prov:
        pytest.skip("the shipped calibration was fitted without the test files; its test report "
                    "(`rgf rtmodel report --heldout ... --store`, tools/rtmodel_calibrate_demo.sh) is pending")


def test_accuracy_on_heldout_points_is_recorded(demo):
    """The stored figures add up and are the ones the README quotes (a re-calibration that does
    not update the docs fails here; the numbers themselves are re-computed in test_shipped_heldout)."""
    _needs_test_report(demo.provenance)
    acc = demo.provenance["accuracy"]
    ir = acc["in_range"]
    assert acc["calibration_id"] == demo.calibration_id
    assert acc["n_heldout"] == acc["all"]["n"] == ir["n"] + acc["n_out_of_range"]
    assert (acc["std"], acc["max_abs"], acc["frac_within_2pct"]) == (ir["std"], ir["max_abs"], ir["frac_within_2pct"])
    within = ir["frac_within_2pct"] * ir["n"]
    assert abs(within - round(within)) < 1e-9  # a count of points over n, not a free number
    readme = (repo_root() / "README.md").read_text()
    assert f"std is {100 * ir['std']:.2f} % RGF" in readme
    assert f"{round(100 * ir['frac_within_2pct'])} % within +/-2 %" in readme


def test_demo_values_are_plausible_and_monotone_in_map(demo):
    # Near docs/method.md §3 case 8 timing (IVO 308 -> 52 deg advance, EVC 443 -> 61 deg retard) but in range.
    rgf = [demo.evaluate(1400.0, 50.0, 40.0, p, 1.02e5) for p in (0.8e5, 0.9e5, 0.98e5)]
    assert all(ok for _r, ok in rgf)
    vals = [r for r, _ok in rgf]
    assert all(0.02 < v < 0.6 for v in vals)
    assert vals[0] > vals[1] > vals[2]  # lower MAP, more residual (docs/method.md section 3 trend)
    # More overlap, more residual at fixed MAP.
    assert demo.evaluate(2000.0, 40.0, 40.0, 0.9e5, 1.02e5)[0] > demo.evaluate(2000.0, 0.0, 0.0, 0.9e5, 1.02e5)[0]
    r, ok = demo.evaluate(6000.0, 30.0, 30.0, 0.9e5, 1.02e5)
    assert not ok and np.isfinite(r)


def test_file_is_plain_json_with_units():
    d = json.loads(CAL.read_text())
    assert d["units"]["pressure"] == "Pa" and d["format"] == "rgf-rtmodel-calibration"


def test_readme_eval_example_is_an_in_range_point(capsys):
    """The README's `rgf rtmodel eval` example runs in range (no input clamped)."""
    import re
    import shlex

    from residual_estimator_ros.cli import main

    line = next(ln for ln in (repo_root() / "README.md").read_text().splitlines() if "rtmodel eval --" in ln)
    argv = shlex.split(re.sub(r"^\$R\s+", "", line.split("#")[0].strip()))
    capsys.readouterr()
    assert main(argv + ["--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["in_range"] and ev["clamped"] == [] and 0 < ev["rgf"] < 1


def test_shipped_domain_limit_is_its_rule_applied_to_its_fit_points(demo):
    """The shipped per-node P_int limit is what its recorded rule gives on the recorded fit files
    (points that count, RGF up to the fitted cutoff, or the correction's own cutoff when recorded), with
    the low-RGF relaxation of the MAP floor where the rule has one; unsupported nodes stay at the upper
    bound, and the relaxation only lowers."""
    from dataclasses import replace

    from residual_estimator_ros.rtmodel.cli import _load_data
    from residual_estimator_ros.rtmodel.domain import DomainRule, DomainSpace, domain_limit, relax_floor
    from residual_estimator_ros.rtmodel.overlap import ValveGear

    prov = demo.provenance
    r = prov["domain"]["rule"]
    rule = DomainRule(DomainSpace(r["space"]), r["support_quantile"], r["floor_neighbours"], r.get("floor_rgf"))
    _h, data, _f = _load_data([str(repo_root() / f["path"]) for f in prov["split"]["fit"]["files"]],
                              positive_work=True)
    # the domain limit's fit points: those up to the correction's cutoff when it has its own (session 10)
    cut = prov.get("correction_max_rgf", prov["max_rgf"])
    if cut is not None:
        data = data.subset(data.rgf <= cut)
    assert len(data) == prov["split"]["fit"].get("n_correction_and_domain", prov["n_points_fit"])
    axes = (demo.rpm.tolist(), demo.intake_phase_deg.tolist(), demo.exhaust_phase_deg.tolist())
    plain = domain_limit(replace(rule, floor_rgf=None), ValveGear(demo.engine), data, axes, demo.p_int_range_pa)
    lim = relax_floor(plain, demo, rule.floor_rgf)
    assert lim.rule == rule and np.allclose(lim.p_int_min_pa, demo.p_int_min_pa, rtol=0, atol=1e-6)
    assert np.all(demo.p_int_min_pa <= plain.p_int_min_pa)
    top = plain.p_int_min_pa >= demo.p_int_range_pa[1] * (1 - 1e-9)
    assert np.array_equal(demo.p_int_min_pa[top], plain.p_int_min_pa[top])
