"""`rgf import` and `rgf export`: test-cell files (ASAM MDF4, CSV) to bags and topics, bags to files.

ROS glue only: the reading, unit and crank-basis conversion and the result table are
``exchange/`` (pure); here records become messages (CDR through rclpy.serialization)
in a bag written by ``record.BagWriter``, or are published by ``rgf_player``.
"""

from __future__ import annotations

import argparse

import shutil
import sys
import tempfile
from pathlib import Path

from ..exchange.channel_map import load_channel_map
from ..exchange.errors import ExchangeError
from ..exchange.indicating import IndicatingRecord, read_indicating
from ..exchange.results import EstimateRow, RealtimeRow, build_table, write_csv, write_mdf4
from ..ingest.records import Averages, PressureCycle
from .common import AVERAGES, ESTIMATE, PRESSURE, REALTIME, TOPIC_TYPES, qualify

_AVERAGES, _REALTIME, _ESTIMATE = AVERAGES, REALTIME, ESTIMATE  # relative names (rows_from_bag)

EXCHANGE_SUFFIXES = (".mf4", ".mdf", ".dat", ".csv")


def is_exchange_file(path: str) -> bool:
    """True for a file the import reads (MDF4 / CSV), as opposed to a bag."""
    return Path(path).suffix.lower() in EXCHANGE_SUFFIXES


# -- records -> messages -> bag --------------------------------------------------------------
def record_to_bag(rec: IndicatingRecord, bag_dir: str | Path, frame_id: str = "testcell") -> Path:
    """Write the record's pressure and averages messages as a rosbag2 MCAP bag.

    Written in a temporary directory next to ``bag_dir`` and moved into place at the end, so a
    failed import leaves no half-written bag."""
    from rclpy.serialization import serialize_message

    from .convert import to_msg

    from ..record.bag_writer import BagWriter
    from ..record.msgdef import qos_to_v9
    from .common import data_qos

    final = Path(bag_dir)
    if final.exists():
        raise ExchangeError(final, "bag directory exists already (choose another --bag)")
    final.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    try:
        w = BagWriter(staging / final.name)
        qos = [qos_to_v9(data_qos(500))]
        # written as recorded in the root namespace (/rgf/pressure ...): the player moves them
        # into its own namespace
        for topic in (PRESSURE, AVERAGES):
            w.add_topic(qualify(topic), TOPIC_TYPES[topic], qos)
        by_cycle: dict[int, list[PressureCycle]] = {}
        for pc in rec.pressure:
            by_cycle.setdefault(pc.cycle, []).append(pc)
        for a in rec.averages:
            for pc in by_cycle.get(a.cycle, []):
                w.write(qualify(PRESSURE), serialize_message(to_msg(pc, frame_id=frame_id)), pc.stamp_ns)
            w.write(qualify(AVERAGES), serialize_message(to_msg(a, frame_id=frame_id)), a.stamp_ns)
        w.close()
        (staging / final.name).rename(final)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return final


# -- bag -> rows -------------------------------------------------------------------------------
def rows_from_bag(bag: str | Path) -> tuple[list[Averages], list[RealtimeRow], list[EstimateRow]]:
    """The averages, real-time RGF and estimates stored in a bag (its topics in the namespace it
    was recorded in: /rgf/* for a bag of the root namespace, /cell7/rgf/* for one of /cell7)."""
    from rclpy.serialization import deserialize_message

    from ..replay.bag_reader import BagReader, bag_custom_data
    from .common import msg_class
    from .convert import from_msg
    from .recorder_node import NAMESPACE_KEY

    reader = BagReader(bag)
    ns = bag_custom_data(bag).get(NAMESPACE_KEY, "/")
    AVERAGES, REALTIME, ESTIMATE = (qualify(t, ns) for t in (_AVERAGES, _REALTIME, _ESTIMATE))
    cls = {qualify(t, ns): msg_class(TOPIC_TYPES[t]) for t in (_AVERAGES, _REALTIME, _ESTIMATE)}
    av: dict[int, Averages] = {}
    rt: dict[int, RealtimeRow] = {}
    est: dict[tuple[int, int], EstimateRow] = {}
    for bm in reader.messages([AVERAGES, REALTIME, ESTIMATE]):
        m = deserialize_message(bm.data, cls[bm.topic])
        if bm.topic == AVERAGES:
            av[int(m.cycle)] = from_msg(m)
        elif bm.topic == REALTIME:
            rt[int(m.cycle)] = RealtimeRow(int(m.cycle), float(m.rgf), bool(m.in_range), bool(m.valid))
        else:
            est[(int(m.first_cycle), int(m.cylinder))] = EstimateRow(
                int(m.first_cycle), int(m.last_cycle), int(m.cylinder), float(m.rgf), float(m.rgf_sigma),
                float(m.rgf_burned), float(m.rgf_no_fuel), float(m.temperature_ivc_k), float(m.pegging_offset_pa),
                bool(m.converged), str(m.status))
    return list(av.values()), list(rt.values()), list(est.values())


# -- rgf import ------------------------------------------------------------------------------
def add_import_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", help="one MDF4 file, or the angle-domain and cycle-domain CSV files")
    parser.add_argument("--map", required=True, metavar="YAML",
                        help="channel map (a path, or a name in config/exchange/, e.g. kibox_like)")
    out = parser.add_mutually_exclusive_group(required=True)
    out.add_argument("--bag", metavar="DIR", help="convert into this rosbag2 MCAP bag directory")
    out.add_argument("--publish", action="store_true",
                     help="publish on the graph's topics (/rgf/pressure, /rgf/averages) through rgf_player")
    parser.add_argument("--rate", type=float, default=1.0, help="--publish: 1 = engine timing, 0 = as fast as possible")
    parser.add_argument("--frame-id", default="testcell", help="frame_id of the messages")


def read_files(files: list[str], map_name: str) -> IndicatingRecord:
    """Channel map + files -> record (ExchangeError on any bad input)."""
    return read_indicating(files, load_channel_map(map_name))


def run_import(args: argparse.Namespace) -> int:
    try:
        rec = read_files(args.files, args.map)
        for why in rec.dropped:
            print(f"rgf import: dropped {why}", file=sys.stderr)
        if args.bag:
            bag = record_to_bag(rec, args.bag, args.frame_id)
            print(f"rgf import: {len(rec.averages)} cycles x {rec.n_cylinders} cylinders from {rec.source} "
                  f"-> bag {bag}")
            return 0
    except ExchangeError as exc:
        print(f"rgf import: {exc}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="rgf_import_") as tmp:
        bag = record_to_bag(rec, Path(tmp) / "import", args.frame_id)
        from .player_node import main as player_main

        print(f"rgf import: publishing {len(rec.averages)} cycles from {rec.source}", file=sys.stderr)
        return player_main(["--ros-args", "-p", f"bag:={bag}", "-p", f"rate:={float(args.rate)}",
                            "-p", "exit_when_done:=true"])


# -- rgf export -------------------------------------------------------------------------------
def add_export_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag",
                        help="rosbag2 MCAP bag directory (or .mcap file) with averages, real-time RGF, estimates")
    parser.add_argument("--mdf4", metavar="OUT.mf4", help="write an ASAM MDF4 file")
    parser.add_argument("--csv", metavar="OUT.csv", help="write a CSV file")


def run_export(args: argparse.Namespace) -> int:
    if not args.mdf4 and not args.csv:
        print("rgf export: give --mdf4 OUT.mf4 and/or --csv OUT.csv", file=sys.stderr)
        return 2
    try:
        if not Path(args.bag).exists():
            raise ExchangeError(args.bag, "bag not found")
        av, rt, est = rows_from_bag(args.bag)
        try:
            table = build_table(av, rt, est)
        except ValueError as exc:
            raise ExchangeError(args.bag, str(exc))
        if args.mdf4:
            write_mdf4(table, args.mdf4, comment=f"rgf export of {Path(args.bag).name}")
        if args.csv:
            write_csv(table, args.csv)
    except ExchangeError as exc:
        print(f"rgf export: {exc}", file=sys.stderr)
        return 2
    n_est = sum(1 for e in est if e.cylinder == 0 and e.converged)
    print(f"rgf export: {table.cycles.size} cycles ({len(av)} averages, {len(rt)} real-time RGF, "
          f"{len(est)} estimates, {n_est} converged engine means) -> "
          + ", ".join(p for p in (args.mdf4, args.csv) if p))
    return 0



