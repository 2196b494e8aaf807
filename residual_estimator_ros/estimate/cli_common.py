"""Options shared by the estimator's CLI commands."""

from __future__ import annotations

import argparse

from residual_estimator_ros.estimate.estimator import METHODS, PEGGING, RESID_MODES
from residual_estimator_ros.estimate.options import FallbackChoice, option_values


def add_estimator_options(parser: argparse.ArgumentParser) -> None:
    """--mode, --pegging, --method, --no-exhaust-ht, --step, --fallback-choice."""
    parser.add_argument("--mode", default="bc", choices=RESID_MODES,
                        help="residual modulation: a (source), b (backflow area), c (P_exh), bc (default)")
    parser.add_argument("--pegging", default="polyc", choices=PEGGING,
                        help="pegging method (polyc = auto-pegging, default)")
    parser.add_argument("--known-offset", type=float, default=0.0,
                        help="offset for --pegging known, Pa (added to the relative trace)")
    parser.add_argument("--method", default="cylinder-pressure", choices=METHODS)
    parser.add_argument("--no-exhaust-ht", action="store_true",
                        help="do not fit the exhaust-pipe HT multiplier to the exhaust temperature")
    parser.add_argument("--step", type=float, default=0.5, help="simulation crank step, deg")
    parser.add_argument("--fallback-choice", default=None, choices=option_values(FallbackChoice),
                        help="which converging fallback set-up is taken when the configured one fails: "
                             "the first in order, or the one closest to the measured cylinder pressure "
                             "before IVC (default: the estimator's)")


def config_kwargs(args: argparse.Namespace) -> dict:
    """EstimatorConfig keyword arguments from the shared options."""
    kw = {"resid_mode": args.mode, "pegging": args.pegging, "known_offset_pa": args.known_offset,
          "method": args.method, "fit_exhaust_ht": not args.no_exhaust_ht, "step_deg": args.step}
    if getattr(args, "fallback_choice", None) is not None:
        kw["fallback_choice"] = args.fallback_choice
    return kw
