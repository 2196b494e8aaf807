"""The test cell in the high-speed, large-overlap, near-wide-open corner (issue 11): is the jump of
its true RGF between neighbouring operating points physical or an artifact of the cell?

    python tools/testcell_corner_study.py line --out F.jsonl [--mode cold|long|up|down] \
        --rpm 2750 --ip 73 --ep 76 --map 0.80:0.95:16 --pexh 1.02 [--cfl C] [--refine K]

Each of rpm, ip, ep, map (bar), pexh (bar) is a value or a range A:B:N (N points, A and B
included); ranges must have the same N (a line through the 5-D box). Modes: ``cold`` = what
the mapping sweep does (``TestCellSource``: a fresh start per point, the cell's convergence
test); ``long`` = a fresh start run 80 cycles with the stop test off (is the accepted state
steady?); ``up`` / ``down`` = one engine walked along the line in that order, each point
started from the previous point's converged state (``warm=True``; hysteresis = more than one
periodic state); ``from`` = each point started from the converged state of ``--anchor`` (a far
start: a state of another branch, if there is one). ``traces`` saves cylinder 1's crank
traces of fresh-start runs (npz).
``core`` runs the same line through the physics core's single-cylinder simulation (constant
boundary pressures, no 1-D pipes). One JSON line per point (resumable by key); progress on
stderr. Pure physics.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from residual_estimator_ros.rtmodel.grid import MapPoint
from residual_estimator_ros.rtmodel.sources import TestCellSource
from residual_estimator_ros.testcell.engine import MultiCylinderEngine

N_LONG = 80


def _axis(text: str) -> list[float]:
    """'v' or 'a:b:n' -> values."""
    parts = [float(x) for x in text.split(":")]
    if len(parts) == 1:
        return parts
    a, b, n = parts
    return list(np.linspace(a, b, int(n)))


def line_points(args: argparse.Namespace) -> list[MapPoint]:
    """The line's MapPoints (pressures in Pa)."""
    axes = {k: _axis(getattr(args, k)) for k in ("rpm", "ip", "ep", "map", "pexh")}
    n = max(len(v) for v in axes.values())
    if any(len(v) not in (1, n) for v in axes.values()):
        raise SystemExit("ranges must all have the same number of points")
    get = {k: (v * n if len(v) == 1 else v) for k, v in axes.items()}
    return [MapPoint(get["rpm"][i], get["ip"][i], get["ep"][i], get["map"][i] * 1e5, get["pexh"][i] * 1e5)
            for i in range(n)]


def make_engine(cfl: float | None, refine: int) -> MultiCylinderEngine:
    """The GM test cell, optionally at another CFL number or with pipe cells and crank cap / refine."""
    eng = MultiCylinderEngine.from_config("gm42_l6")
    if refine != 1:
        cell = eng.cell
        grid = dataclasses.replace(cell.grid, dx_m=cell.grid.dx_m / refine,
                                   dphi_max_deg=cell.grid.dphi_max_deg / refine)
        eng = MultiCylinderEngine(eng.eng, dataclasses.replace(cell, grid=grid))
    if cfl is not None:
        eng.cfl = cfl
    return eng


def no_stop(eng: MultiCylinderEngine, n: int) -> None:
    """Turn the convergence stop off: the run goes n cycles."""
    conv = dataclasses.replace(eng.cell.convergence, max_cycles=n, rgf_tol=1e-12, mass_tol_rel=1e-12,
                               balance_tol_rel=1e-12)
    eng.cell = dataclasses.replace(eng.cell, convergence=conv)


def overlap_state(run) -> dict:
    """Cylinder 1 over the valve overlap (IVO..EVC, threshold events, cylinder angles): mean
    exhaust-port minus intake-port pressure (Pa), mean exhaust-port gas temperature at the
    thermocouple cell (K), and cycle-mean exhaust-port temperature (K)."""
    th = np.asarray(run.theta_deg) % 720.0          # 0..720, firing TDC 0, gas-exchange TDC at 360
    ivo, evc = run.controls["ivo_deg"] % 720.0, run.controls["evc_deg"] % 720.0
    win = (th >= ivo) & (th <= evc) if ivo < evc else (th >= ivo) | (th <= evc)
    tr = run.traces
    dp = tr["p_exh_port_pa"][0] - tr["p_int_port_pa"][0]
    t_tc = tr["t_exh_tc_gas_k"][0]
    return {"ivo_deg": float(ivo), "evc_deg": float(evc), "overlap_deg": float((evc - ivo) % 720.0),
            "dp_overlap_pa": float(dp[win].mean()), "t_exh_overlap_k": float(t_tc[win].mean()),
            "t_exh_mean_k": float(t_tc.mean())}


def summarise(run, point: MapPoint, extra: dict) -> dict:
    """One JSON-able record of a run: truth, flows and the per-cycle history."""
    last = run.last
    hist = run.history
    tr = run.traces
    mdi, mde = tr["mdot_int_kg_s"], tr["mdot_exh_kg_s"]
    dth = float(run.theta_deg[1] - run.theta_deg[0])
    dt = dth / (6.0 * point.rpm)
    rec = {"key": point.key(), "point": point.to_dict(), **extra,
           "converged": bool(run.converged), "cycles": int(run.cycles), "rgf": float(run.rgf_true),
           "rgf_per_cyl": [float(v) for v in last.rgf], "nmep_pa": float(np.mean(last.nmep_pa)),
           "map_pa": float(last.map_pa), "pexh_pa": float(last.pexh_pa), "airflow_kg_s": float(last.airflow_kg_s),
           "m_trap_kg": float(np.mean(last.m_trap_kg)), "m_resid_kg": float(np.mean(last.m_resid_kg)),
           "t_ivc_k": float(np.mean(last.t_ivc_k)), "p_ivc_pa": float(np.mean(last.p_ivc_pa)),
           "int_backflow_kg": float(np.mean(last.int_backflow_kg)),
           "exh_backflow_kg": float(np.mean(last.exh_backflow_kg)),
           # reverse flows from the traces (kg per cycle, mean over cylinders)
           "exh_in_kg": float(np.mean(np.sum(np.clip(mde, 0, None), axis=1)) * dt),
           "int_out_kg": float(np.mean(np.sum(np.clip(-mdi, 0, None), axis=1)) * dt),
           "message": run.message, "steps": int(last.steps), **overlap_state(run),
           "hist_rgf": [h.get("rgf") for h in hist], "hist_d_rgf": [h.get("d_rgf") for h in hist],
           "hist_map_pa": [h.get("map_pa") for h in hist], "hist_nmep_pa": [h.get("nmep_pa") for h in hist],
           "hist_throttle_m2": [h.get("a_throttle_m2") for h in hist]}
    return rec


def _anchor(args: argparse.Namespace) -> MapPoint | None:
    """Mode ``from``: the point (rpm,ip,ep,map_bar,pexh_bar) every line point is started from."""
    if args.mode != "from":
        return None
    rpm, ip, ep, mp, pe = (float(x) for x in args.anchor.split(","))
    return MapPoint(rpm, ip, ep, mp * 1e5, pe * 1e5)


def run_line(args: argparse.Namespace) -> int:
    """Run the line in the chosen mode, appending records to args.out."""
    pts = line_points(args)
    if args.mode == "down":
        pts = pts[::-1]
    out = Path(args.out)
    done = set()
    if out.is_file():
        done = {json.loads(s)["key"] for s in out.read_text().splitlines() if s.strip()}
    eng = make_engine(args.cfl, args.refine)
    if args.mode == "long":
        no_stop(eng, N_LONG)
    src = TestCellSource()
    warm = False
    anchor = _anchor(args)
    for p in pts:
        if p.key() in done and args.mode not in ("up", "down"):
            continue
        t0 = time.process_time()
        if anchor is not None:
            eng.run_to_convergence(src.operating_point(anchor))
            warm = True
        run = eng.run_to_convergence(src.operating_point(p), warm=warm)
        if args.mode in ("up", "down"):
            warm = True
        rec = summarise(run, p, {"mode": args.mode, "anchor": args.anchor if anchor else None,
                                 "cfl": args.cfl, "refine": args.refine,
                                 "cpu_s": time.process_time() - t0})
        if p.key() not in done:
            with out.open("a") as f:
                f.write(json.dumps(rec) + "\n")
        print(f"{args.mode} rpm {p.rpm:.0f} ip {p.intake_phase_deg:.1f} ep {p.exhaust_phase_deg:.1f} "
              f"MAP {p.p_int_pa / 1e5:.3f} -> RGF {rec['rgf']:.4f} conv {rec['converged']} cyc {rec['cycles']} "
              f"NMEP {rec['nmep_pa'] / 1e5:.2f} bar  {rec['message'][:80]}", file=sys.stderr, flush=True)
    return 0


def run_core_line(args: argparse.Namespace) -> int:
    """The same line through the physics core (single cylinder, constant boundary pressures): an
    independent code with no 1-D pipes, as a check that the response is the operating point's."""
    from residual_estimator_ros.rtmodel.sources import SingleCylinderSource

    src = SingleCylinderSource()
    out = Path(args.out)
    done = set()
    if out.is_file():
        done = {json.loads(s)["key"] for s in out.read_text().splitlines() if s.strip()}
    for p in line_points(args):
        if p.key() in done:
            continue
        r = src(p)
        rec = {"key": p.key(), "point": p.to_dict(), "mode": "core", "rgf": r.rgf, "ok": r.ok, **r.meta}
        with out.open("a") as f:
            f.write(json.dumps(rec) + "\n")
        print(f"core MAP {p.p_int_pa / 1e5:.3f} rpm {p.rpm:.0f} -> RGF {r.rgf:.4f} ok {r.ok}",
              file=sys.stderr, flush=True)
    return 0


def run_traces(args: argparse.Namespace) -> int:
    """Fresh-start runs of the line's points, cylinder 1's crank traces into one npz (args.out)."""
    eng = make_engine(args.cfl, args.refine)
    src = TestCellSource()
    arrays: dict[str, np.ndarray] = {}
    for i, p in enumerate(line_points(args)):
        run = eng.run_to_convergence(src.operating_point(p))
        arrays[f"theta_deg_{i}"] = np.asarray(run.theta_deg)
        for n in ("p_pa", "mdot_int_kg_s", "mdot_exh_kg_s", "p_int_port_pa", "p_exh_port_pa", "t_exh_tc_gas_k"):
            arrays[f"{n}_{i}"] = run.traces[n][0].astype(np.float32)
        arrays[f"point_{i}"] = np.array([p.rpm, p.intake_phase_deg, p.exhaust_phase_deg, p.p_int_pa, p.p_exh_pa,
                                         run.rgf_true, run.controls["ivo_deg"], run.controls["evc_deg"]])
        print(f"traces rpm {p.rpm:.0f} MAP {p.p_int_pa / 1e5:.3f} -> RGF {run.rgf_true:.4f}", file=sys.stderr,
              flush=True)
    np.savez_compressed(args.out, **arrays)
    return 0


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cmd", choices=["line", "core", "traces"])
    ap.add_argument("--out", required=True)
    ap.add_argument("--mode", choices=["cold", "long", "up", "down", "from"], default="cold")
    ap.add_argument("--anchor", default="2750,73,76,0.95,1.02",
                    help="mode from: rpm,ip,ep,MAP bar,P_exh bar of the converged state each point starts from")
    ap.add_argument("--rpm", default="2750")
    ap.add_argument("--ip", default="73")
    ap.add_argument("--ep", default="76")
    ap.add_argument("--map", default="0.80:0.95:16")
    ap.add_argument("--pexh", default="1.02")
    ap.add_argument("--cfl", type=float, default=None)
    ap.add_argument("--refine", type=int, default=1)
    args = ap.parse_args(argv)
    cmds = {"core": run_core_line, "traces": run_traces, "line": run_line}
    return cmds[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
