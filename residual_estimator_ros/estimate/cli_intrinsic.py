"""``rgf intrinsic``: intrinsic-error study over the GM cases (docs/method.md §3)."""

from __future__ import annotations

import argparse
import json
import math

from residual_estimator_ros.estimate.cli_common import add_estimator_options, config_kwargs


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rgf intrinsic``."""
    parser.add_argument("--engine", default="gm42_l6")
    parser.add_argument("--cases", default="", help="comma-separated case names (default: all in the case file)")
    parser.add_argument("--cylinder", type=int, default=0, help="cylinder 1..N, 0 = engine mean (default)")
    parser.add_argument("--workers", type=int, default=0, help="processes (default: all cores)")
    parser.add_argument("--plot", help="PNG file for the error-vs-true-RGF plot")
    parser.add_argument("--record-dir", default=None,
                        help="cache directory for the test-cell records (reused by later runs)")
    parser.add_argument("--json", action="store_true", help="print the JSON list of results")
    parser.add_argument("--truth", choices=("independent", "shared"), default="independent",
                        help="test-cell truth: its own cylinder sub-models (independent, default) or "
                             "the estimator's (shared: a lower bound of the error)")
    parser.add_argument("--truth-shared", default=None, metavar="LIST",
                        help="independent truth with these of its sub-models switched back to the shared "
                             "ones, comma-separated: heat_transfer, wall_temperatures, crevice, blowby, "
                             "flow_bench_cd, manifold_temperature (a study that splits its error)")
    parser.add_argument("--cases-file", default=None,
                        help="other case file (YAML), e.g. config/heldout/gm42_l6_heldout.yaml")
    parser.add_argument("--input-errors", type=int, default=None, metavar="SEED",
                        help="give every input a random error from its 1-sigma (seeded per case): the "
                             "calibration check of rgf_sigma (default: perfect inputs)")
    add_estimator_options(parser)


def run(args: argparse.Namespace) -> int:
    """Run the study; exit code 1 if any case failed to converge."""
    from residual_estimator_ros.estimate.studies import plot_intrinsic, run_intrinsic

    if args.cases:
        cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    else:
        from residual_estimator_ros.testcell.cases import load_cases
        cases = list(load_cases(args.engine, args.cases_file).keys())
    shared = None
    if args.truth_shared is not None:
        if args.truth != "independent":
            raise SystemExit("--truth-shared applies to --truth independent only")
        shared = tuple(s.strip() for s in args.truth_shared.split(",") if s.strip())
    kw = config_kwargs(args)
    kw["compute_sigma"] = True
    rows = run_intrinsic(args.engine, cases, kw, args.cylinder, args.workers or None, args.record_dir,
                         truth=args.truth, cases_file=args.cases_file, input_errors_seed=args.input_errors,
                         shared_sub_models=shared)
    if args.plot:
        what = "port-pressure method" if args.method == "port-pressure" else f"mode {args.mode}, pegging {args.pegging}"
        plot_intrinsic(rows, args.plot, f"{args.engine}: intrinsic error, {what}, {args.truth} truth")
    if args.json:
        print(json.dumps(rows, default=float, indent=1))
    else:
        inputs = ("perfect" if args.input_errors is None
                  else f"random errors from their 1-sigma, seed {args.input_errors}")
        sub = "" if shared is None else f", sub-models switched to the shared: {', '.join(shared) or 'none'}"
        site = rows[0].get("intake_temperature_site", "?") if rows else "?"
        print(f"truth: {args.truth} (test-cell cylinder sub-models{sub}; intake air temperature measured at "
              f"the {site}, the estimator told so); inputs: {inputs}")
        print(f"{'case':>5} {'true %':>8} {'est %':>8} {'err %':>7} {'Fox %':>7}  status")
        for r in rows:
            print(f"{r['case']:>5} {100 * r['rgf_true']:8.2f} {100 * r['rgf_est']:8.2f} "
                  f"{100 * r['error']:7.2f} {100 * r.get('rgf_fox', math.nan):7.2f}  {r['status']}")
        s = summarize(rows)
        if s["n"]:
            print(f"converged {s['n']}/{len(rows)}; RMS {100 * s['rms']:.2f} % RGF, bias {100 * s['bias']:+.2f} %, "
                  f"worst {100 * s['worst']:+.2f} % (case {s['worst_case']}); within 1 sigma "
                  f"{100 * s['within_1sigma']:.0f} % of {s['n_sigma']}")
    return 0 if all(r["converged"] for r in rows) else 1


def summarize(rows: list[dict]) -> dict:
    """RMS, bias (mean), worst error and 1-sigma coverage over the converged rows."""
    ok = [r for r in rows if r.get("converged") and math.isfinite(r.get("error", math.nan))]
    out = {"n": len(ok), "n_total": len(rows), "failed": [r["case"] for r in rows if r not in ok]}
    if not ok:
        return out
    e = [r["error"] for r in ok]
    w = max(ok, key=lambda r: abs(r["error"]))
    sig = [r for r in ok if math.isfinite(r.get("rgf_sigma", math.nan)) and r["rgf_sigma"] > 0]
    out.update(rms=(sum(x * x for x in e) / len(e)) ** 0.5, bias=sum(e) / len(e), worst=w["error"],
               worst_case=w["case"], n_sigma=len(sig),
               within_1sigma=(sum(abs(r["error"]) <= r["rgf_sigma"] for r in sig) / len(sig)) if sig else math.nan)
    return out
