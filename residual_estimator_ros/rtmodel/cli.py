"""``rgf rtmodel {map,fit,report,export,eval}``: the real-time model's command line.

map     run the mapping sweep (or N random held-out points) of a data source into a JSONL file
fit     regress the coefficient tables from a sweep file (or recorded session bags) into a calibration JSON
report  accuracy on held-out points (JSON stats, Figure-13 style plot)
export  write the calibration as C header + source
eval    evaluate the model at one point
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import itertools
import math
import json
import sys
from pathlib import Path
from typing import Any

from .forms import FORMS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Subcommands and their options."""
    sub = parser.add_subparsers(dest="rt_command", metavar="{map,fit,report,export,eval}", required=True)

    p = sub.add_parser("map", help="mapping sweep of a data source into a JSONL file (resumable)")
    p.add_argument("--grid", required=True, help="mapping grid YAML (rpm, phases, pressures)")
    p.add_argument("--source", default="testcell", choices=["testcell", "single_cylinder", "synthetic"],
                   help="data source (default: the simulated multi-cylinder test cell)")
    p.add_argument("--engine", default=None, help="engine name (default: the grid's engine)")
    p.add_argument("--template-case", default="8", help="testcell: case whose other settings are kept")
    p.add_argument("--out", required=True, help="JSONL results file (appended; done points skipped)")
    p.add_argument("--heldout", type=int, default=0, metavar="N",
                   help="map N random off-grid points inside the grid box instead of the grid")
    p.add_argument("--seed", type=int, default=1, help="random seed of the held-out points")
    p.add_argument("--on-speeds", action="store_true",
                   help="held-out points at the grid's speeds only (form + phase interpolation error)")
    p.add_argument("--backend", default="process", choices=["serial", "process", "ray", "dask"])
    p.add_argument("--workers", type=int, default=None, help="parallel workers (default: all local cores)")
    p.add_argument("--retry-failed", action="store_true", help="re-run points recorded as failed")

    p = sub.add_parser("fit", help="fit the coefficient tables; write a calibration JSON")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--data", nargs="+", help="sweep JSONL file(s) of one source")
    src.add_argument("--from-bags", nargs="+", metavar="BAG",
                     help="recorded sessions (rosbag2 MCAP, e.g. from `rgf doe`): fit the steady, converged "
                          "engine-mean ResidualEstimate windows and their CycleAverages")
    p.add_argument("--target", default="rgf_burned", choices=["rgf_burned", "rgf"],
                   help="--from-bags: estimate fitted (rgf_burned: burned gas at IVC, the test cell's definition)")
    p.add_argument("--validation-fraction", type=float, default=0.2,
                   help="--from-bags: fraction of operating points for validation (form choice)")
    p.add_argument("--test-fraction", type=float, default=0.2,
                   help="--from-bags: fraction of operating points for test (reported only)")
    p.add_argument("--speed-tol", type=float, default=20.0, help="--from-bags: rev/min to a calibrated speed")
    p.add_argument("--phase-tol", type=float, default=1.0, help="--from-bags: crank deg to a table node")
    p.add_argument("--grid", required=True, help="grid YAML: its rpm and phase lists are the table axes")
    p.add_argument("--form", default="auto", choices=["auto", *FORMS],
                   help="regression form; auto = best held-out (else in-sample) RMS of all forms")
    p.add_argument("--heldout", default=None, help="held-out JSONL for the form comparison")
    p.add_argument("--lam", type=float, default=1e-4, help="neighbour smoothing weight (dimensionless)")
    p.add_argument("--max-rgf", type=float, default=None,
                   help="drop points with true RGF above this fraction (engine no longer runs there)")
    p.add_argument("--smooth", default=None, metavar="TERMS",
                   help="coefficients as a smooth function of physical phaser inputs (rtmodel.smooth): a term set "
                        "name (overlap, overlap_rich, cam_poly) or auto (best on --validation), tabulated on "
                        "--tab-rpm-step x --tab-phase-step; the grid YAML gives the axis ranges")
    p.add_argument("--validation", nargs="+", default=None,
                   help="--smooth: validation JSONL file(s): every choice (form, term set) is made on them")
    p.add_argument("--test", nargs="+", default=None,
                   help="--smooth: test JSONL file(s): only reported (provenance test_stats), never chosen on")
    p.add_argument("--tab-rpm-step", type=float, default=250.0, help="--smooth: tabulated speed step, rpm")
    p.add_argument("--tab-phase-step", type=float, default=5.0, help="--smooth: tabulated phaser step, crank deg")
    p.add_argument("--speed-bandwidth", default="none", metavar="RPM|auto|none",
                   help="--smooth: local-in-speed fit, one fit per tabulated speed with Gaussian kernel weights in "
                        "speed of this width (rpm); auto: chosen on --validation among none and "
                        + ", ".join(f"{b:g}" for b in (600.0, 250.0, 150.0)) + " rpm; none: one global fit")
    p.add_argument("--correction", default="none", choices=["auto", "none"],
                   help="--smooth: coarse regularised correction table on top of the smooth model "
                        "(rtmodel.correction); auto: grid and smoothing chosen on --validation (none among them)")
    p.add_argument("--correction-max-rgf", type=float, default=None, metavar="FRACTION",
                   help="--smooth: fit the correction table and build the domain limit from the points with true RGF "
                        "up to this (>= the smooth stage's cutoff; default: that cutoff); the output limits ranked are "
                        "then none, the smooth cutoff and this")
    p.add_argument("--floor-rgf-point", default="none", metavar="FRACTION|auto|none",
                   help="--smooth with --validation: the pointwise P_int floor (a P_int below a supported node "
                        "limit is not flagged where the model's RGF there is at most this); auto: ranked at the "
                        "final domain step among none, 0.2, 0.25 and 0.3; none (default): the floor always flags")
    p.add_argument("--domain", default="auto", choices=["auto", "none"],
                   help="--smooth: domain limit from the fit points (rtmodel.domain; auto: rule chosen on "
                        "--validation, else the default rule); none: only the fitted ranges")
    p.add_argument("--out", required=True, help="calibration JSON to write")
    p.add_argument("--json", action="store_true", help="print the fit summary as JSON")

    p = sub.add_parser("report", help="accuracy on held-out points: JSON and plot")
    p.add_argument("--calibration", required=True)
    p.add_argument("--heldout", default=None, nargs="+",
                   help="held-out JSONL file(s) (default: map new points from the calibration's own data "
                        "source into --heldout-out)")
    p.add_argument("--n-heldout", type=int, default=40, help="points to map when --heldout is not given")
    p.add_argument("--heldout-out", default=None, help="where new held-out points go (resumable)")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--plot", default=None, help="PNG of error vs true RGF")
    p.add_argument("--store", action="store_true",
                   help="also write the summary into the calibration's provenance ('accuracy'; tables unchanged)")

    p = sub.add_parser("export", help="write the calibration as C header + source")
    p.add_argument("--calibration", required=True)
    p.add_argument("--out-dir", required=True)
    p.add_argument("--prefix", default="rgf_rtmodel", help="C identifier prefix and file stem")

    p = sub.add_parser("eval", help="evaluate the model at one operating point")
    p.add_argument("--calibration", required=True)
    p.add_argument("--rpm", type=float, required=True, help="engine speed, rev/min")
    p.add_argument("--intake", type=float, required=True, help="intake cam advance, crank deg")
    p.add_argument("--exhaust", type=float, required=True, help="exhaust cam retard, crank deg")
    p.add_argument("--p-int", type=float, required=True, help="intake pressure, Pa")
    p.add_argument("--p-exh", type=float, required=True, help="exhaust pressure, Pa")
    p.add_argument("--json", action="store_true")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _cmd_map(args) -> int:
    from .grid import MapGrid
    from .sources import make_source
    from .sweep import run_sweep

    grid = MapGrid.load(args.grid)
    engine = args.engine or grid.engine
    opts: dict[str, Any] = {}
    if args.source == "testcell":
        opts["template_case"] = args.template_case
        if grid.extra:
            opts["overrides"] = grid.extra
    elif args.source == "single_cylinder" and grid.extra:
        opts["inputs"] = grid.extra
    src = make_source(args.source, engine=engine, **opts)
    pts = (grid.heldout_points(args.heldout, seed=args.seed, on_speeds=args.on_speeds) if args.heldout
           else grid.points())
    s = run_sweep(pts, src, args.out, backend=args.backend, workers=args.workers, retry_failed=args.retry_failed,
                  label="heldout" if args.heldout else "map")
    print(json.dumps(s.__dict__))
    return 0 if s.failed == 0 else 1


def _load_data(paths: list[str], positive_work: bool = False):
    """Header, FitData and file digests of sweep files (``positive_work``: drop points whose source
    reports NMEP <= 0, which are not running operating points)."""
    from .fit import FitData
    from .sweep import counted_records, read_records

    header, recs, files = None, [], []
    for p in paths:
        h, r = read_records(p)
        if h is None:
            raise SystemExit(f"rgf rtmodel fit: {p} has no header (not a sweep file?)")
        if header is not None and h["source"] != header["source"]:
            raise SystemExit(f"rgf rtmodel fit: {p} comes from a different data source than {paths[0]}")
        header = h
        if positive_work:
            r = counted_records(r)
        recs += r
        files.append({"path": str(p), "sha256": _sha256(Path(p)), "records": len(r),
                      "failed": sum(not x.get("ok") for x in r), "code": h.get("code")})
    return header, FitData.from_records(recs), files


def _cmd_fit(args) -> int:
    from .fit import best_form, compare_forms, fit_model
    from .grid import MapGrid

    grid = MapGrid.load(args.grid)
    if args.from_bags:
        return _cmd_fit_bags(args, grid)
    if args.smooth:
        return _cmd_fit_smooth(args, grid)
    header, data, files = _load_data(args.data)
    test = None
    if args.heldout:
        _h, test, _f = _load_data([args.heldout])
        if _h["source"] != header["source"]:
            raise SystemExit("rgf rtmodel fit: held-out file comes from a different data source")
    comparison = None
    form = args.form
    if form == "auto":
        comparison = compare_forms(data, test, grid.rpm, grid.intake_phase_deg, grid.exhaust_phase_deg,
                                   list(FORMS), lam=args.lam, max_rgf=args.max_rgf)
        form = best_form(comparison)
        for name, c in comparison.items():
            ho = c.get("heldout")
            print(f"[fit] form {name:11s} in-sample rms {100 * c['in_sample']['rms']:.3f} % RGF"
                  + (f", held-out rms {100 * ho['rms']:.3f} std {100 * ho['std']:.3f} max "
                     f"{100 * ho['max_abs']:.2f} % RGF" if ho else ""), file=sys.stderr)
        print(f"[fit] chosen form: {form}", file=sys.stderr)
    prov = {"grid": grid.to_dict(), "data_source": header["source"], "data_files": files,
            "n_points_fit": len(data)}
    if comparison is not None:
        prov["form_comparison"] = {"basis": "heldout" if test is not None else "in_sample",
                                   "heldout_file": args.heldout, "results": comparison}
    model = fit_model(data, grid.rpm, grid.intake_phase_deg, grid.exhaust_phase_deg, form=form, lam=args.lam,
                      engine=grid.engine, provenance=prov, max_rgf=args.max_rgf)
    model.save(args.out)
    st = model.provenance["fit"]["stats_in_sample"]
    n_used = model.provenance["fit"]["n_points_used"]
    summary = {"calibration": args.out, "calibration_id": model.calibration_id, "form": form,
               "n_points": len(data), "n_points_used": n_used, "in_sample": st}
    print(json.dumps(summary) if args.json else
          f"wrote {args.out} ({model.calibration_id}): {n_used} of {len(data)} points used, in-sample std "
          f"{100 * st['std']:.3f} % RGF, max {100 * st['max_abs']:.2f} % RGF")
    return 0


RIDGES = (1e-8, 1e-5, 1e-3)  # --smooth with --validation: regularisation candidates, chosen there
MAX_RGF_CANDIDATES = (None, 0.5, 0.6)  # --smooth with --validation and no --max-rgf: fitted-RGF cutoffs, chosen there
BANDWIDTH_CANDIDATES_RPM = (None, 600.0, 250.0, 150.0)  # --speed-bandwidth auto (None: global fit), chosen there


def _bandwidths(arg: str, val) -> list[float | None]:
    if arg == "none":
        return [None]
    if arg == "auto":
        if val is None:
            raise SystemExit("rgf rtmodel fit: --speed-bandwidth auto needs --validation (chosen there)")
        return list(BANDWIDTH_CANDIDATES_RPM)
    try:
        bw = float(arg)
    except ValueError:
        raise SystemExit(f"rgf rtmodel fit: --speed-bandwidth must be auto, none or a width in rpm, not {arg!r}")
    if not bw > 0 or not math.isfinite(bw):
        raise SystemExit(f"rgf rtmodel fit: --speed-bandwidth must be > 0 rpm, not {arg!r}")
    return [bw]


def _candidate_key(sp: str, fm: str, rg: float, cut, bw) -> str:
    return f"{sp}/{fm}/ridge {rg:g}/max_rgf {cut}" + ("" if bw is None else f"/bandwidth {bw:g} rpm")


def _cmd_fit_smooth(args, grid) -> int:
    """``fit --smooth``: smooth physical-input coefficients, chosen on validation, reported on test."""
    from .fit import error_stats, evaluate_on
    from .overlap import ValveGear
    from .domain import candidate_limits, choose_rule, rgf_max_candidates
    from .smooth import SPECS, LocalSpeed, axis, fit_smooth, tabulate

    header, data_all, files = _load_data(args.data, positive_work=True)
    sets = {}
    for name in ("validation", "test"):
        paths = getattr(args, name)
        if paths:
            h, d, f = _load_data(paths, positive_work=True)
            if h["source"] != header["source"]:
                raise SystemExit(f"rgf rtmodel fit: {name} files come from a different data source")
            sets[name] = (d, f)
    keys = {s: set(d.keys or []) for s, (d, _f) in sets.items()} | {"fit": set(data_all.keys or [])}
    for a, b in (("fit", "validation"), ("fit", "test"), ("validation", "test")):
        if keys.get(a, set()) & keys.get(b, set()):
            raise SystemExit(f"rgf rtmodel fit: the {a} and {b} sets share points; they must be disjoint")
    gear = ValveGear(grid.engine)
    axes = (axis(grid.rpm[0], grid.rpm[-1], args.tab_rpm_step),
            axis(grid.intake_phase_deg[0], grid.intake_phase_deg[-1], args.tab_phase_step),
            axis(grid.exhaust_phase_deg[0], grid.exhaust_phase_deg[-1], args.tab_phase_step))
    specs = list(SPECS) if args.smooth == "auto" else [args.smooth]
    forms = ["flow_log", "flow_ratio", "flow"] if args.form == "auto" else [args.form]
    for sp in specs:
        if sp not in SPECS:
            raise SystemExit(f"rgf rtmodel fit: unknown --smooth term set {sp!r}; choose auto or {sorted(SPECS)}")
    val = sets.get("validation", (None, None))[0]
    if len(specs) * len(forms) > 1 and val is None:
        raise SystemExit("rgf rtmodel fit: --smooth auto / --form auto need --validation (choices are made there)")
    ridges = [SPECS[specs[0]].ridge] if val is None else RIDGES
    # the highest fitted RGF is a choice too: near-misfire points (RGF > 50 %, little work) can bend
    # the fit away from the rest; the validation set decides (all its points count either way)
    cutoffs = [args.max_rgf] if args.max_rgf is not None or val is None else list(MAX_RGF_CANDIDATES)
    bandwidths = _bandwidths(args.speed_bandwidth, val)
    # with a validation set and the domain limit, every candidate is scored by the loss it reaches with
    # its own best domain rule and output limit (none or its cutoff; flagged points count as the goal's
    # max error), i.e. by the final figure; the rules' limits depend only on the fit points, so they
    # are computed once per cutoff
    joint = val is not None and args.domain == "auto"
    limits: dict[Any, Any] = {}
    comparison, best = {}, None
    for sp, fm, rg, cut, bw in itertools.product(specs, forms, ridges, cutoffs, bandwidths):
        spec = dataclasses.replace(SPECS[sp], ridge=rg)
        data = data_all if cut is None else data_all.subset(data_all.rgf <= cut)
        local = None if bw is None else LocalSpeed(tuple(axes[0]), bw)
        m = tabulate(fit_smooth(data, fm, spec, gear, local=local), gear, data, *axes)
        entry = {"in_sample": m.provenance["fit"]["stats_in_sample"]}
        if val is not None:
            ev = evaluate_on(m, val)
            entry["validation"] = {"all": ev["all"], "in_range": ev["in_range"],
                                   "n_out_of_range": ev["n_out_of_range"]}
            score = ev["all"]["rms"]
            if joint:
                if cut not in limits:
                    limits[cut] = candidate_limits(m, gear, data)
                _m, dc = choose_rule(m, gear, data, val, limits=limits[cut], rgf_maxes=rgf_max_candidates(cut))
                res = dc["results"][dc["chosen"]]
                entry["with_domain"] = {"rule": dc["chosen"], "loss": res["loss"],
                                        "validation_in_range": res["validation_in_range"],
                                        "validation_n_in_range": res["validation_n_in_range"]}
                score = res["loss"]
        else:
            score = entry["in_sample"]["rms"]
        key = _candidate_key(sp, fm, rg, cut, bw)
        comparison[key] = entry
        print(f"[fit] smooth {key:58s} in-sample rms {100 * entry['in_sample']['rms']:.3f}"
              + (f", validation rms {100 * entry['validation']['all']['rms']:.3f} max "
                 f"{100 * entry['validation']['all']['max_abs']:.2f}" if val is not None else "")
              + (f", with domain {entry['with_domain']['rule']} loss {100 * score:.3f}" if joint else "")
              + " % RGF", file=sys.stderr)
        if best is None or score < best[0]:
            best = (score, sp, fm, rg, cut, bw)
    _s, sp, fm, rg, cut, bw = best
    data = data_all if cut is None else data_all.subset(data_all.rgf <= cut)
    basis_ = ("validation: loss with the candidate's best domain rule (flagged points count as the "
              "max-error goal)" if joint else "validation (all points)") if val is not None else "in_sample"
    prov = {"grid": grid.to_dict(), "data_source": header["source"], "data_files": files,
            "n_points_fit": len(data),
            "split": {"fit": {"files": files, "n": len(data)},
                      **{s: {"files": f, "n": len(d)} for s, (d, f) in sets.items()},
                      "use": {"fit": "regression", "validation": "every choice (term set, form, ridge, cutoff, "
                                                                 "speed bandwidth, domain rule)",
                              "test": "reported only"}},
            # (the output limit rgf_max, none or the cutoff, is chosen with the domain rule, on validation)
            "smooth_comparison": {"basis": basis_, "results": comparison,
                                  "chosen": _candidate_key(sp, fm, rg, cut, bw)},
            "max_rgf": cut, "speed_bandwidth_rpm": bw}
    local = None if bw is None else LocalSpeed(tuple(axes[0]), bw)
    ccut, data_c = _correction_data(args.correction_max_rgf, cut, data, data_all)
    if ccut != cut:
        prov["correction_max_rgf"] = ccut
        prov["split"]["fit"]["n_correction_and_domain"] = len(data_c)
    model = tabulate(fit_smooth(data, fm, dataclasses.replace(SPECS[sp], ridge=rg), gear, local=local), gear, data_c,
                     *axes, provenance=prov)
    rmaxes = tuple(dict.fromkeys((*rgf_max_candidates(cut), *(() if ccut is None else (float(ccut),)))))
    if args.correction == "auto":
        lim_c = None if not joint else limits.get(cut) if ccut == cut else candidate_limits(model, gear, data_c)
        model = _choose_correction(model, gear, data_c, val, lim_c, rmaxes)
    model = _apply_domain(args, model, gear, data_c, val, axes, cut, rmaxes)
    for s, (d, _f) in sets.items():
        ev = evaluate_on(model, d)
        model.provenance[f"{s}_stats"] = {"all": ev["all"], "in_range": ev["in_range"],
                                          "n_out_of_range": ev["n_out_of_range"]}
    model.save(args.out)
    st = model.provenance["fit"]["stats_in_sample"]
    test_st = model.provenance.get("test_stats", {}).get("in_range", error_stats([]))
    summary = {"calibration": args.out, "calibration_id": model.calibration_id, "form": fm, "smooth": sp,
               "n_points": len(data), "in_sample": st, "test_in_range": test_st}
    print(json.dumps(summary) if args.json else
          f"wrote {args.out} ({model.calibration_id}): smooth {sp} / {fm}, {len(data)} fit points, in-sample rms "
          f"{100 * st['rms']:.3f} % RGF; test (reported only) in-range rms {100 * test_st['rms']:.3f} max "
          f"{100 * test_st['max_abs']:.2f} % RGF")
    return 0


def _correction_data(ccut, cut, data, data_all):
    """The correction table's and the domain limit's cutoff and fit points: the smooth stage's unless
    ``--correction-max-rgf`` raises it (points above the smooth fit's cutoff then shape the table's
    local offsets and the MAP floor, issue 11 session 10)."""
    if ccut is None or ccut == cut or cut is None:  # no smooth cutoff: every point is fitted already
        return cut, data
    if cut is not None and ccut < cut:
        raise SystemExit(f"rgf rtmodel fit: --correction-max-rgf {ccut:g} is below the smooth cutoff {cut:g}")
    return ccut, data_all.subset(data_all.rgf <= ccut)


def _choose_correction(model, gear, data, val, limits, rgf_maxes):
    """``fit --smooth --correction auto``: the coarse correction (or none) with the smallest validation
    loss (with the domain limit: the loss with its best rule and output limit among ``rgf_maxes``; else
    the rms over all points)."""
    from .correction import CANDIDATES, fit_correction
    from .domain import choose_rule
    from .fit import evaluate_on

    if val is None:
        raise SystemExit("rgf rtmodel fit: --correction auto needs --validation (chosen there)")
    results, best = {}, None
    for n, spec in enumerate(CANDIDATES):
        m = model if spec is None else fit_correction(model, data, spec)
        ev = evaluate_on(m, val)
        entry = {"validation": {"all": ev["all"], "in_range": ev["in_range"]}}
        score = ev["all"]["rms"]
        if limits is not None:
            _m, dc = choose_rule(m, gear, data, val, limits=limits, rgf_maxes=rgf_maxes)
            res = dc["results"][dc["chosen"]]
            entry["with_domain"] = {"rule": dc["chosen"], "loss": res["loss"],
                                    "validation_in_range": res["validation_in_range"],
                                    "validation_n_in_range": res["validation_n_in_range"]}
            score = res["loss"]
        if spec is not None:
            entry["in_sample"] = m.provenance["correction"]["in_sample_after"]
        label = "none" if spec is None else spec.label()
        results[label] = entry
        print(f"[fit] correction {label:28s} validation rms {100 * ev['all']['rms']:.3f}"
              + (f", with domain {entry['with_domain']['rule']} loss {100 * score:.3f}" if limits is not None else "")
              + " % RGF", file=sys.stderr)
        if best is None or (round(score, 12), n) < best[0]:
            best = ((round(score, 12), n), m, label)
    out = best[1]
    out.provenance["correction_comparison"] = {
        "basis": "validation: loss with the best domain rule" if limits is not None else "validation (all points)",
        "results": results, "chosen": best[2]}
    return out


def _apply_domain(args, model, gear, data, val, axes, cut, rgf_maxes):
    """``fit --smooth``: the domain limit (rtmodel.domain) and the output limit, chosen on validation
    (rule, and an output limit among ``rgf_maxes``); without validation the default rule and the cutoff."""
    from .domain import FLOOR_RGF_CANDIDATES, DomainRule, choose_rule, domain_limit, with_limit

    if args.domain == "none":
        return model
    if val is None:
        return with_limit(model, domain_limit(DomainRule(), gear, data, axes, model.p_int_range_pa), cut)
    # the low-RGF relaxation of the MAP floor is ranked here only, on the final model (it needs the model's
    # tables, and ranking it for every smooth candidate would triple the search)
    out, comparison = choose_rule(model, gear, data, val, rgf_maxes=rgf_maxes, floor_rgfs=FLOOR_RGF_CANDIDATES,
                                  floor_rgf_points=_floor_rgf_points(getattr(args, "floor_rgf_point", "none")))
    out.provenance["domain_comparison"] = comparison
    res = comparison["results"][comparison["chosen"]]
    print(f"[fit] domain {comparison['chosen']}: validation {res['validation_n_in_range']}/{res['validation_n']} in "
          f"range, in-range rms {100 * res['validation_in_range']['rms']:.3f} % RGF, loss {100 * res['loss']:.3f}; "
          f"{res['n_unsupported_nodes']} unsupported nodes", file=sys.stderr)
    return out


def _floor_rgf_points(arg: str) -> tuple[float | None, ...]:
    """``--floor-rgf-point``: the pointwise floors the final domain step ranks (none first)."""
    from .domain import FLOOR_RGF_POINT_CANDIDATES

    if arg == "none":
        return (None,)
    if arg == "auto":
        return FLOOR_RGF_POINT_CANDIDATES
    try:
        tau = float(arg)
    except ValueError:
        raise SystemExit(f"rgf rtmodel fit: --floor-rgf-point must be auto, none or a fraction, not {arg!r}")
    if not 0.0 < tau < 1.0:
        raise SystemExit(f"rgf rtmodel fit: --floor-rgf-point must be in (0, 1), not {arg!r}")
    return (tau,)


def _bag_digest(bag: str) -> dict[str, Any]:
    from ..replay.bag_reader import bag_files

    files = bag_files(bag)
    return {"path": str(bag), "files": [{"name": f.name, "sha256": _sha256(f)} for f in files]}


def _cmd_fit_bags(args, grid) -> int:
    """``fit --from-bags``: calibration from recorded sessions, with a fit/validation/test split."""
    from ..nodes.session_bags import read_session  # ROS glue: CDR decoding needs rclpy
    from .fit import best_form, compare_forms, evaluate_on, error_stats, fit_model
    from .sessions import SPLITS, SplitFractions, assign_splits, fit_data, session_windows, snap_to_axes

    windows, bags = [], []
    for bag in args.from_bags:
        est, avs = read_session(bag)
        ws = session_windows(str(bag), est, avs, target=args.target)
        windows += ws
        bags.append({**_bag_digest(bag), "estimates": len(est), "averages": len(avs), "windows": len(ws),
                     "windows_used": sum(w.used for w in ws)})
        print(f"[fit] {bag}: {len(ws)} engine-mean windows, {sum(w.used for w in ws)} steady and converged",
              file=sys.stderr)
    snap_to_axes(windows, grid.rpm, grid.intake_phase_deg, grid.exhaust_phase_deg, args.speed_tol, args.phase_tol)
    points = assign_splits(windows, SplitFractions(args.validation_fraction, args.test_fraction))
    data = {s: fit_data(windows, s) for s in SPLITS}
    if len(data["fit"]) == 0:
        raise ValueError(f"no steady, converged window in the fit split of {len(args.from_bags)} bag(s) "
                         f"({len(windows)} windows; reasons: {sorted({w.reason for w in windows if not w.used})[:5]})")
    val = data["validation"] if len(data["validation"]) else None
    form, comparison = args.form, None
    if form == "auto":
        comparison = compare_forms(data["fit"], val, grid.rpm, grid.intake_phase_deg, grid.exhaust_phase_deg,
                                   list(FORMS), lam=args.lam, max_rgf=args.max_rgf)
        form = best_form(comparison)
        print(f"[fit] chosen form on {'validation' if val is not None else 'in-sample'} RMS: {form}", file=sys.stderr)
    prov: dict[str, Any] = {
        "grid": grid.to_dict(), "data_source": {"kind": "recorded sessions (ResidualEstimate windows)",
                                                "target": args.target, "engine": grid.engine},
        "bags": bags, "n_points_fit": len(data["fit"]),
        "split": {"method": "whole operating points by sha256 of the point key",
                  "fractions": {"validation": args.validation_fraction, "test": args.test_fraction},
                  "points": points, "windows": {s: len(data[s]) for s in SPLITS},
                  "use": {"fit": "regression", "validation": "every choice (form)", "test": "reported only"}},
        "windows": [w.to_dict() for w in windows],
    }
    if comparison is not None:
        prov["form_comparison"] = {"basis": "validation" if val is not None else "in_sample", "results": comparison}
    model = fit_model(data["fit"], grid.rpm, grid.intake_phase_deg, grid.exhaust_phase_deg, form=form,
                      lam=args.lam, engine=grid.engine, provenance=prov, max_rgf=args.max_rgf)
    for s in ("validation", "test"):
        if len(data[s]):
            ev = evaluate_on(model, data[s])
            model.provenance[f"{s}_stats"] = {"all": ev["all"], "in_range": ev["in_range"],
                                              "n_out_of_range": ev["n_out_of_range"]}
    model.save(args.out)
    st = model.provenance["fit"]["stats_in_sample"]
    test_st = model.provenance.get("test_stats", {}).get("all", error_stats([]))
    summary = {"calibration": args.out, "calibration_id": model.calibration_id, "form": form,
               "windows": {s: len(data[s]) for s in SPLITS}, "in_sample": st, "test": test_st}
    print(json.dumps(summary) if args.json else
          f"wrote {args.out} ({model.calibration_id}): {len(data['fit'])} fit windows, in-sample rms "
          f"{100 * st['rms']:.3f} % RGF; test ({len(data['test'])} windows) rms {100 * test_st['rms']:.3f} % RGF")
    return 0


def _cmd_report(args) -> int:
    from .fit import FitData
    from .grid import MapGrid
    from .model import RtModel
    from .report import accuracy_report, format_region_table, plot_report, public
    from .sources import source_from_description
    from .sweep import converged_without_work, read_records, run_sweep

    model = RtModel.load(args.calibration)
    if args.heldout:
        paths = [Path(p) for p in args.heldout]
    else:
        grid_d = model.provenance.get("grid")
        src_d = model.provenance.get("data_source")
        if not grid_d or not src_d:
            raise SystemExit("rgf rtmodel report: calibration has no grid/data source provenance; give --heldout")
        grid = MapGrid.from_dict(grid_d)
        src = source_from_description(src_d)
        path = Path(args.heldout_out or Path("out") / "rtmodel" / f"{model.calibration_id}_heldout.jsonl")
        run_sweep(grid.heldout_points(args.n_heldout, seed=args.seed), src, path, workers=args.workers,
                  label="heldout")
        paths = [path]
    recs, sources = [], []
    for path in paths:
        header, r = read_records(path)
        recs += r
        sources.append(header["source"] if header else None)
        if header and model.provenance.get("data_source") and header["source"] != model.provenance["data_source"]:
            print(f"rgf rtmodel report: note: {path} comes from another data source than the fit "
                  f"({header['source'].get('kind')}); the error then includes the model-source mismatch",
                  file=sys.stderr)
    # A point counts when the source converged with positive work (a test cell that makes no NMEP
    # is not an operating point of the running domain).
    no_work = [r for r in recs if converged_without_work(r)]
    recs = [r for r in recs if not converged_without_work(r)]
    rep = accuracy_report(model, FitData.from_records(recs))
    rep["n_no_work"] = len(no_work)
    rep["heldout_files"] = [str(p) for p in paths]
    rep["heldout_sources"] = sources
    if args.plot:
        plot_report(rep, args.plot)
        rep["plot"] = args.plot
    out = public(rep)
    if args.store:
        model.provenance["accuracy"] = {k: v for k, v in out.items() if k != "heldout_sources"}
        model.save(args.calibration)
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        ir = out["in_range"]
        cov = 1.0 - out["n_out_of_range"] / out["n_heldout"]
        print(f"{model.calibration_id}: {out['n_heldout']} held-out points ({out['n_out_of_range']} clamped, "
              f"coverage {100 * cov:.1f} %; {out['n_no_work']} without positive NMEP left out); "
              f"in range: rms {100 * ir['rms']:.3f} bias {100 * ir['mean']:+.3f} std {100 * out['std']:.3f} "
              f"max |err| {100 * out['max_abs']:.2f} % RGF, {100 * out['frac_within_2pct']:.1f} % within +/-2 %")
        print(format_region_table(out["by_region"]))
    return 0


def _cmd_export(args) -> int:
    from .export_c import export_c
    from .model import RtModel

    h, c = export_c(RtModel.load(args.calibration), args.out_dir, args.prefix)
    print(f"wrote {h} and {c}")
    return 0


def _cmd_eval(args) -> int:
    from .model import RGF_LIMITED, RtModel

    m = RtModel.load(args.calibration)
    x = (args.rpm, args.intake, args.exhaust, args.p_int, args.p_exh)
    rgf, ok = m.evaluate(*x)
    clamps, _used = m.clamps(*x)
    if args.json:
        print(json.dumps({"rgf": rgf, "in_range": ok, "calibration_id": m.calibration_id,
                          "clamped": [{"input": c.name, "value": c.value, "clamped_to": c.clamped_to,
                                       "reason": c.reason} for c in clamps]}))
    else:
        ins = [c.describe() for c in clamps if c.name != RGF_LIMITED]
        said = ([f"inputs clamped to the calibrated range: {'; '.join(ins)}"] if ins else []) + [
            f"output limited: {c.describe()}" for c in clamps if c.name == RGF_LIMITED]
        print(f"RGF {100 * rgf:.2f} %" + ("" if ok else f" ({'; '.join(said)})"))
    return 0


def run(args: argparse.Namespace) -> int:
    """Run the chosen subcommand; returns the exit code."""
    from .sweep import BackendUnavailable

    try:
        return {"map": _cmd_map, "fit": _cmd_fit, "report": _cmd_report, "export": _cmd_export,
                "eval": _cmd_eval}[args.rt_command](args)
    except (BackendUnavailable, ValueError, FileNotFoundError) as exc:
        print(f"rgf rtmodel {args.rt_command}: {exc}", file=sys.stderr)
        return 2
