"""Breathing study of the simulated test cell (issue 13, item 1).

Runs the full test-cell engine at the paper cases (docs/method.md §3) (at the paper's MAP, fuel follows air at
the case AFR, so NMEP is a result) for named breathing variants of the engine / test-cell
files, and writes one JSON line per (variant, case) to a results file (resumable: a line
already present is not re-run). Progress goes to stderr.

    .venv/bin/python tools/breathing_study.py --variants base,cd_hi --cases 8,12,13 \
        --out out/breathing.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _set(d: dict, dotted: str, value) -> None:
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d[k]
    d[keys[-1]] = value


def _scale_cd(side: dict, weight, factor: float) -> None:
    """Scale each Cd by 1 + w (factor - 1), w = weight(L/D) in [0, 1], forward and reverse alike."""
    cd = side["cd"]
    for key in ("forward", "reverse"):
        cd[key] = [round(c * (1.0 + weight(ld) * (factor - 1.0)), 4) for ld, c in zip(cd["l_over_d"], cd[key])]


def _scale_cd_low(side: dict, ld0: float, ld1: float, factor: float) -> None:
    """Scale Cd by `factor` at and below L/D ld0, ramping back to 1 at ld1 (a valve that flows
    worse at low lift: a masked seat, a shrouded curtain)."""
    _scale_cd(side, lambda ld: min(max((ld1 - ld) / (ld1 - ld0), 0.0), 1.0), factor)


def _scale_cd_high(side: dict, ld0: float, ld1: float, factor: float) -> None:
    """Scale Cd by a factor that ramps from 1 at L/D ld0 to `factor` at ld1 and above."""
    _scale_cd(side, lambda ld: min(max((ld - ld0) / (ld1 - ld0), 0.0), 1.0), factor)


# variant name -> list of (target, path, value) edits; target "engine" or "cell"; value may be
# a callable taking the sub-dict for in-place edits
VARIANTS: dict[str, list] = {
    "base": [],
}


# exhaust manifold topologies (key egroups / elog): cylinder groups per collector
_GROUPS = {1: [[1, 2, 3, 4, 5, 6]],                 # 6-into-1: every blowdown 120 deg after the last
           2: [[1, 2, 3], [4, 5, 6]],               # split 2 x 3-into-1 (the default): 240 deg apart
           3: [[1, 6], [2, 5], [3, 4]]}             # three pairs (2-into-1 each): 360 deg apart
_LOG_PITCH_M = 0.105   # EC: port-to-port distance along the head (bore 93 mm + the bore bridge)
_LOG_STUB_M = 0.12     # EC: port flange to the log's axis (past the transducer and thermocouple)


def _one_collector(cell: dict) -> None:
    """One collector for all cylinders, holding both banks' collector volume; the downpipe's
    length goes to the tailpipe so the path to the cat is as long as before."""
    ex = cell["exhaust"]
    n_groups = len(ex.get("groups") or [[0]])
    ex["collector"]["volume_m3"] *= n_groups
    if n_groups > 1:
        ex["tailpipe"]["length_m"] += ex["downpipe"]["length_m"]


def _set_groups(cell: dict, n: int) -> None:
    """Regroup the manifold into _GROUPS[n] at the same total collector volume."""
    ex = cell["exhaust"]
    if n == 1:
        _one_collector(cell)
    else:
        old = len(ex.get("groups") or [[0]])
        ex["collector"]["volume_m3"] *= old / n
    ex["groups"] = _GROUPS[n]


def _log_manifold(cell: dict, outlet: str) -> None:
    """A cast log manifold as one collector at the outlet: each primary is the stub to the
    log plus the log's length from the port to the outlet (centre: between 3 and 4; rear:
    at 6). The pulses do not pass the other ports on the way (an approximation)."""
    _one_collector(cell)
    cell["exhaust"]["groups"] = _GROUPS[1]
    where = {"c": 3.5, "r": 6.0}[outlet]
    cell["exhaust"]["runner_length_by_cylinder_m"] = [
        round(_LOG_STUB_M + abs(k - where) * _LOG_PITCH_M, 4) for k in range(1, 7)]


def _bank_length(cell: dict, bank: int, length_m: float) -> None:
    """Primary length of one bank (0 front 1-3, 1 rear 4-6) of the split manifold."""
    ex = cell["exhaust"]
    by = ex.get("runner_length_by_cylinder_m") or [ex["runner"]["length_m"]] * 6
    for cyl in ex["groups"][bank]:
        by[cyl - 1] = length_m
    ex["runner_length_by_cylinder_m"] = by


def apply_variant(name: str, eng_raw: dict, cell: dict) -> None:
    for part in name.split("+"):
        if part == "base":
            continue
        key, _, val = part.partition("=")
        if key == "elog":       # log manifold, outlet c (centre) or r (rear)
            _log_manifold(cell, val)
            continue
        v = float(val)
        if key == "icdhi":      # intake Cd above L/D 0.1 scaled to v at L/D >= 0.2
            _scale_cd_high(eng_raw["intake"], 0.10, 0.20, v)
        elif key == "ecdhi":
            _scale_cd_high(eng_raw["exhaust"], 0.10, 0.20, v)
        elif key == "icdlo":    # intake Cd at L/D <= 0.05 scaled to v, back to x1 at L/D 0.10
            _scale_cd_low(eng_raw["intake"], 0.05, 0.10, v)
        elif key == "ecdlo":
            _scale_cd_low(eng_raw["exhaust"], 0.05, 0.10, v)
        elif key == "eivcramp":  # ramp length of the EIVC (low-lift) intake cam only, crank deg
            eng_raw["intake"]["cams"]["eivc"]["ramp_deg"] = v
        elif key == "idia":
            eng_raw["intake"]["diameter_m"] = v
        elif key == "edia":
            eng_raw["exhaust"]["diameter_m"] = v
        elif key == "ilift":    # EIVC cam max lift
            eng_raw["intake"]["cams"]["eivc"]["max_lift_m"] = v
        elif key == "rlen":
            cell["intake"]["runner"]["length_m"] = v
        elif key == "rdia":     # runner diameter (both ends scaled)
            r = cell["intake"]["runner"]
            s = v / r["d_out_m"]
            r["d_in_m"] *= s
            r["d_out_m"] = v
        elif key == "plen":
            cell["intake"]["plenum"]["volume_m3"] = v
        elif key == "eta":
            eng_raw["combustion_defaults"]["combustion_efficiency"] = v
        elif key == "teta":     # the independent truth's own combustion efficiency (truth only)
            cell["independent_truth"]["combustion_efficiency"] = v
        elif key in ("ibhi", "ebhi"):   # the truth's flow-bench Cd factor at L/D >= 0.2 scaled by v
            fb = cell["independent_truth"]["flow_bench_cd"]
            col = "intake_factor" if key == "ibhi" else "exhaust_factor"
            fb[col] = [round(f * (v if ld >= 0.2 else 1.0), 4) for ld, f in zip(fb["l_over_d"], fb[col])]
        elif key == "iramp":    # ramp length of both intake cams, crank deg
            for c in eng_raw["intake"]["cams"].values():
                c["ramp_deg"] = v
        elif key in ("irampH", "erampH"):   # ramp height of every intake / exhaust cam, m
            for c in eng_raw["intake" if key == "irampH" else "exhaust"]["cams"].values():
                c["ramp_height_m"] = v
        elif key == "eramp":
            for c in eng_raw["exhaust"]["cams"].values():
                c["ramp_deg"] = v
        elif key == "eexp":     # exhaust cam duration change, crank deg (both flanks)
            eng_raw["exhaust"]["cams"]["standard"]["duration_deg"] += v
        elif key in ("nvodur", "nvolift", "nvoramp"):   # the NVO cases' own low-lift intake cam
            cams = eng_raw["intake"]["cams"]
            cam = cams.setdefault("eivc_nvo", dict(cams["eivc"]))
            cam[{"nvodur": "duration_deg", "nvolift": "max_lift_m", "nvoramp": "ramp_deg"}[key]] = v
        elif key == "erdia":    # exhaust runner diameter (both ends scaled)
            r = cell["exhaust"]["runner"]
            s = v / r["d_out_m"]
            r["d_in_m"] *= s
            r["d_out_m"] = v
        elif key == "coll":     # exhaust collector volume per group, m^3
            cell["exhaust"]["collector"]["volume_m3"] = v
        elif key in ("decpconv", "nvoconv"):  # handled on the operating point (case_override)
            pass
        elif key == "restr":    # exhaust restriction (cat + muffler) effective area, m^2
            cell["exhaust"]["restriction_area_m2"] = v
        elif key == "erlen":
            cell["exhaust"]["runner"]["length_m"] = v
        elif key == "egroups":  # manifold topology, _GROUPS
            _set_groups(cell, int(v))
        elif key == "edown":    # downpipe length of the split manifold (collector to the bank merge), m
            cell["exhaust"]["downpipe"]["length_m"] = v
        elif key in ("erlenf", "erlenr"):   # primary length of the front / rear bank only
            _bank_length(cell, 0 if key == "erlenf" else 1, v)
        else:
            raise ValueError(f"unknown variant key {key!r}")


def case_override(variant: str, op):
    """Operating-point part of a variant: decpconv=1 runs the DECP cases on the conventional cam."""
    if any(k in variant for k in ("nvodur", "nvolift", "nvoramp")) and op.mode == "NVO":
        return op.with_(intake_cam="eivc_nvo")
    if "nvoconv" in variant and op.mode == "NVO":
        return op.with_(intake_cam="conventional")
    if "decpconv" in variant and op.mode == "DECP":
        return op.with_(intake_cam="conventional")
    return op


def run_point(engine: str, variant: str, case: str, dx: float | None, truth: str | None = None) -> dict:
    """One converged test-cell point of a variant: NMEP against the paper's and the breathing
    behind it (per-cylinder means: trapped air and residual at IVC, air delivered through the
    plenum, the backflows into the intake and out of the exhaust, gross and net IMEP).
    truth: "independent" or "shared" (None: the test-cell file's)."""
    from residual_estimator_ros.physics.engine_config import ENGINES_DIR, load_engine
    from residual_estimator_ros.testcell.cases import load_cases
    from residual_estimator_ros.testcell.engine import TESTCELL_DIR, MultiCylinderEngine

    eng_raw = yaml.safe_load((ENGINES_DIR / f"{engine}.yaml").read_text())
    cell = yaml.safe_load((TESTCELL_DIR / f"{engine}.yaml").read_text())
    apply_variant(variant, eng_raw, cell)
    with tempfile.TemporaryDirectory() as td:
        p = Path(td) / f"{engine}.yaml"
        p.write_text(yaml.safe_dump(eng_raw))
        eng = load_engine(p)
    mc = MultiCylinderEngine(eng, cell, dx_m=dx, truth=truth)
    op = case_override(variant, load_cases(engine)[case])
    t0 = time.perf_counter()
    r = mc.run_to_convergence(op, nmep_control="afr")
    L = r.last
    g = eng.geometry
    rho_amb = cell["ambient"]["p_pa"] / (287.0 * cell["ambient"]["t_k"])
    ve = float(np.mean(L.m_air_kg)) / (rho_amb * g.displacement_m3)
    rho_map = L.map_pa / (287.0 * L.t_int_k)
    return {"variant": variant, "case": case, "rpm": op.rpm, "nmep_bar": float(np.mean(L.nmep_pa)) / 1e5,
            "nmep_spec_bar": (op.nmep_pa or math.nan) / 1e5, "map_bar": L.map_pa / 1e5,
            "map_spec_bar": (op.map_pa or math.nan) / 1e5, "rgf": float(r.rgf_true),
            "pexh_bar": L.pexh_pa / 1e5,
            "ve_ambient": ve, "ve_map": float(np.mean(L.m_air_kg)) / (rho_map * g.displacement_m3),
            "truth": mc.truth, **_breathing(L, eng.n_cylinders),
            "converged": bool(r.converged), "cycles": int(r.cycles), "msg": r.message,
            "wall_s": round(time.perf_counter() - t0, 1)}


def _breathing(L, n_cyl: int) -> dict:
    """Per-cylinder cycle means of one cycle (mg, bar): what the cylinder traps and where it goes.
    delivered_air_mg is the plenum's air flow per cylinder and cycle; delivered / trapped > 1
    means fresh air leaves with the exhaust (blow-through, plus the unburned 1-2 %)."""
    deliv = L.airflow_kg_s * L.cycle_time_s / n_cyl
    return {"trapped_air_mg": float(np.mean(L.m_air_kg)) * 1e6, "residual_mg": float(np.mean(L.m_resid_kg)) * 1e6,
            "delivered_air_mg": deliv * 1e6, "delivered_over_trapped": deliv / float(np.mean(L.m_air_kg)),
            "int_backflow_mg": float(np.mean(L.int_backflow_kg)) * 1e6,
            "exh_backflow_mg": float(np.mean(L.exh_backflow_kg)) * 1e6,
            "gimep_bar": float(np.mean(L.gimep_pa)) / 1e5, "t_ivc_k": float(np.mean(L.t_ivc_k)),
            "p_ivc_bar": float(np.mean(L.p_ivc_pa)) / 1e5}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--engine", default="gm42_l6")
    ap.add_argument("--variants", required=True, help="comma list; a variant is key=value+key=value")
    ap.add_argument("--cases", default=",".join(str(i) for i in range(1, 27)))
    ap.add_argument("--out", default="out/breathing.jsonl")
    ap.add_argument("--dx", type=float, default=None)
    ap.add_argument("--truth", choices=("independent", "shared"), default=None,
                    help="truth sub-models (default: the test-cell file's)")
    a = ap.parse_args()
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if out.is_file():
        for line in out.read_text().splitlines():
            d = json.loads(line)
            done.add((d["variant"], d["case"]))
    for v in a.variants.split(","):
        for c in a.cases.split(","):
            if (v, c) in done:
                continue
            try:
                d = run_point(a.engine, v, c, a.dx, a.truth)
            except Exception as e:  # a failed point is a result too, with its reason
                d = {"variant": v, "case": c, "error": f"{type(e).__name__}: {e}"}
            with out.open("a") as f:
                f.write(json.dumps(d) + "\n")
            print(f"[breathing] {v} case {c}: NMEP {d.get('nmep_bar', float('nan')):.2f} / "
                  f"{d.get('nmep_spec_bar', float('nan')):.2f} bar, RGF {d.get('rgf', float('nan')):.3f}, "
                  f"{d.get('wall_s')} s {d.get('error', '')}", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
