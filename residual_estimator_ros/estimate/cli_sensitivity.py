"""``rgf sensitivity``: input-induced RGF error at one case (docs/method.md §3, §4)."""

from __future__ import annotations

import argparse
import json
import math

from residual_estimator_ros.estimate.cli_common import add_estimator_options, config_kwargs


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rgf sensitivity``."""
    parser.add_argument("--engine", default="gm42_l6")
    parser.add_argument("--case", default="8")
    parser.add_argument("--autopeg", action="store_true",
                        help="auto-pegging on (default off: pegging known, so its sensitivity is visible)")
    parser.add_argument("--source", default="testcell", choices=["testcell", "sim"],
                        help="nominal window from the test cell (default) or the core simulation")
    parser.add_argument("--workers", type=int, default=0, help="processes (default: all cores)")
    parser.add_argument("--plot", help="PNG file for the bar plots")
    parser.add_argument("--json", action="store_true")
    add_estimator_options(parser)


def run(args: argparse.Namespace) -> int:
    """Run the study and print/plot."""
    from residual_estimator_ros.estimate.studies import plot_sensitivity, run_sensitivity

    kw = config_kwargs(args)
    kw["pegging"] = "polyc" if args.autopeg else ("known" if args.pegging == "polyc" else args.pegging)
    res = run_sensitivity(args.engine, args.case, kw, args.workers or None, args.source)
    if not res["rows"]:
        print(f"nominal estimate failed: {res['nominal']['status']}")
        return 1
    if args.plot:
        plot_sensitivity(res, args.plot, f"{args.engine} case {args.case}: input sensitivity "
                         f"({args.method}, {'auto-pegging' if args.autopeg else 'pegging ' + kw['pegging']}, "
                         f"{args.source})",
                         args.autopeg)
    if args.json:
        print(json.dumps(res, default=float, indent=1))
    else:
        print(f"nominal RGF {100 * res['nominal']['rgf']:.2f} % (true {100 * res['rgf_true']:.2f} %)")
        print(f"{'parameter':<36} {'|dRGF| %':>9} {'peg kPa':>8} {'lin. sigma %':>12}")
        for s in res["summary"]:
            lsc = s["linear_sigma_contribution"]
            print(f"{s['label'] + ' ' + format(s['delta'], 'g') + ' ' + s['unit']:<36} "
                  f"{100 * s['abs_d_rgf']:9.3f} {s['pegging_error_pa'] / 1e3:8.3f} "
                  f"{100 * lsc if math.isfinite(lsc) else math.nan:12.3f}")
    return 0
