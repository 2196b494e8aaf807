"""``rgf co2``: RGF from in-cylinder and exhaust CO2 samples (docs/method.md §5)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from residual_estimator_ros.estimate.co2 import FUELS, FuelSpec, rgf_from_co2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rgf co2`` (fractions 0..1, not percent)."""
    parser.add_argument("--x-co2-cyl", type=float, required=True,
                        help="in-cylinder sample CO2, wet molar fraction (0..1)")
    parser.add_argument("--x-co2-exh", type=float, required=True,
                        help="exhaust sample CO2, wet molar fraction (0..1)")
    parser.add_argument("--afr", type=float, required=True, help="air-fuel mass ratio")
    parser.add_argument("--fuel", default="gasoline", choices=sorted(FUELS),
                        help="fuel (H/C and vapour molecular weight)")
    parser.add_argument("--h-to-c", type=float, default=None, help="override fuel molar H/C")
    parser.add_argument("--fuel-mw", type=float, default=None,
                        help="override fuel vapour molecular weight, kg/mol")
    parser.add_argument("--egr", type=float, default=0.0,
                        help="EGR mass fraction of intake gas M_egr/(M_air+M_egr), 0..1")
    parser.add_argument("--charge", default="homogeneous", choices=["homogeneous", "stratified"],
                        help="homogeneous (fuel in sample) or stratified / late injection (no fuel)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    """Compute and print; exit code 2 on inconsistent input."""
    spec = FUELS[args.fuel]
    if args.h_to_c is not None or args.fuel_mw is not None:
        spec = FuelSpec(h_to_c=args.h_to_c if args.h_to_c is not None else spec.h_to_c,
                        w_molecule=args.fuel_mw if args.fuel_mw is not None else spec.w_molecule)
    try:
        res = rgf_from_co2(args.x_co2_cyl, args.x_co2_exh, args.afr, spec, args.egr, args.charge)
    except ValueError as exc:
        print(f"rgf co2: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(dataclasses.asdict(res)))
    else:
        print(f"RGF ({res.charge} definition): {100 * res.rgf:.2f} %")
        print(f"  RGF with fuel in M_trap:     {100 * res.rgf_with_fuel:.2f} %")
        print(f"  RGF without fuel in M_trap:  {100 * res.rgf_no_fuel:.2f} %")
        print(f"  total burned-gas fraction:   {100 * res.burned_gas_fraction:.2f} %")
        print(f"  W_cyl {1e3 * res.w_cyl:.3f} g/mol, W_exh {1e3 * res.w_exh:.3f} g/mol")
    return 0
