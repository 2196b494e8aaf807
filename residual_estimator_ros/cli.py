"""rgf: residual gas estimation tools (SAE 2008-01-0093) - simulate, estimate, study, model, run ROS nodes.

One entry point; subcommands are implemented next to what they run.

Each subcommand module exposes ``add_arguments(parser)`` and ``run(args) -> int``.
Modules are imported only when their subcommand is used, so ``rgf co2`` does
not pay for numba compilation or rclpy start-up.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

# name -> (module, one-line help). Order is the order shown in --help.
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("residual_estimator_ros.testcell.cli", "run the simulated test cell at an operating point"),
    "estimate": ("residual_estimator_ros.estimate.cli_estimate", "estimate RGF for one window of test-cell data"),
    "intrinsic": ("residual_estimator_ros.estimate.cli_intrinsic", "intrinsic-error study over the 26 GM cases"),
    "sensitivity": ("residual_estimator_ros.estimate.cli_sensitivity", "input-sensitivity study at one case"),
    "co2": ("residual_estimator_ros.estimate.cli_co2", "RGF from in-cylinder and exhaust CO2 samples"),
    "rtmodel": ("residual_estimator_ros.rtmodel.cli", "real-time model: map, fit, report, export, eval"),
    "import": ("residual_estimator_ros.nodes.import_cli", "MDF4/CSV indicating data -> bag or the graph's topics"),
    "export": ("residual_estimator_ros.nodes.export_cli", "bag -> MDF4/CSV: estimates, real-time RGF, cycle averages"),
    "bag": ("residual_estimator_ros.record.cli", "bags: reindex a killed bag, info"),
    "launch": ("residual_estimator_ros.nodes.launch", "start a configured graph of nodes (ros2 launch stand-in)"),
    "demo": ("residual_estimator_ros.nodes.demo", "run the whole graph on the simulated test cell"),
    "doe": ("residual_estimator_ros.nodes.doe", "record a design-of-experiments session (rtmodel calibration)"),
    "info": ("residual_estimator_ros.nodes.selftest", "print versions and the install check"),
}


def build_parser() -> argparse.ArgumentParser:
    """Parser with every subcommand; a subcommand's own options come from its module."""
    parser = argparse.ArgumentParser(prog="rgf", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_mod, help_text) in COMMANDS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch to the subcommand's module; returns the process exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        parser = build_parser()
        if argv and argv[0] not in ("-h", "--help"):
            parser.print_help(sys.stderr)
            print(f"\nrgf: unknown command {argv[0]!r}", file=sys.stderr)
            return 2
        parser.print_help()
        return 0
    name, rest = argv[0], argv[1:]
    module_name, help_text = COMMANDS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and module_name.startswith(exc.name):
            print(f"rgf {name}: not available in this version ({module_name} missing)", file=sys.stderr)
            return 2
        raise
    sub_parser = argparse.ArgumentParser(prog=f"rgf {name}", description=help_text)
    module.add_arguments(sub_parser)
    args = sub_parser.parse_args(rest)
    return int(module.run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
