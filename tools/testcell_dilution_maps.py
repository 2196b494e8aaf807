"""Re-run a sample of the validation maps' points with the test cell's present configuration.

For the dilution-limited burn (docs/findings/testcell_combustion_dilution.md): which counted
points of config/calibration/maps/gm42_l6_tc_validation{,_b,_c}.jsonl (converged, NMEP > 0)
would no longer count when the test cell burns by its dilution. Sample: every counted point with
true RGF above --rgf-min plus --others counted points drawn at random from the rest (seed
--seed), in one shuffled order so that a partial run is a fair sample. Each point is re-run
exactly as the map ran it (rtmodel.sources.TestCellSource, the header's template case and
overrides); the config directory is the environment's (RGF_CONFIG_DIR selects a test-cell file
with burn_dilution on). One JSON line per point (resumable).

    RGF_CONFIG_DIR=out/cfg_dil .venv/bin/python tools/testcell_dilution_maps.py --out out/dil_maps.jsonl
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAPS = ("gm42_l6_tc_validation", "gm42_l6_tc_validation_b", "gm42_l6_tc_validation_c")


def counted(rec: dict) -> bool:
    """Converged with positive NMEP (what the validation counts; failed points never count)."""
    return bool(rec.get("ok")) and rec.get("meta", {}).get("nmep_pa", 1.0) > 0


def sample(rgf_min: float, others: int, seed: int) -> list[tuple[str, dict, dict]]:
    """(map name, header, record) of the sample, shuffled."""
    hi, rest = [], []
    for name in MAPS:
        lines = (ROOT / "config/calibration/maps" / f"{name}.jsonl").read_text().splitlines()
        header = json.loads(lines[0])
        for line in lines[1:]:
            r = json.loads(line)
            if counted(r):
                (hi if r["rgf"] > rgf_min else rest).append((name, header, r))
    rng = random.Random(seed)
    picked = hi + rng.sample(rest, min(others, len(rest)))
    rng.shuffle(picked)
    return picked


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--out", required=True)
    ap.add_argument("--rgf-min", type=float, default=0.3)
    ap.add_argument("--others", type=int, default=20)
    ap.add_argument("--seed", type=int, default=11)
    a = ap.parse_args()
    from residual_estimator_ros.rtmodel.sources import MapPoint, TestCellSource

    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = {(d["map"], d["key"]) for d in map(json.loads, out.read_text().splitlines())} if out.is_file() else set()
    srcs: dict[str, TestCellSource] = {}
    pts = sample(a.rgf_min, a.others, a.seed)
    for i, (name, header, r) in enumerate(pts):
        if (name, r["key"]) in done:
            continue
        s = header["source"]
        src = srcs.setdefault(name, TestCellSource(engine=s["engine"], template_case=s["template_case"],
                                                   overrides=s.get("overrides", {})))
        t0 = time.perf_counter()
        res = src(MapPoint(**r["point"]))
        new = {"ok": bool(res.ok), "rgf": res.rgf, "meta": res.meta}
        d = {"map": name, "key": r["key"], "point": r["point"], "rgf_before": r["rgf"],
             "nmep_before_pa": r["meta"]["nmep_pa"], "rgf_after": res.rgf, "ok_after": bool(res.ok),
             "nmep_after_pa": res.meta["nmep_pa"], "counted_after": counted(new),
             "message_after": res.meta.get("message", ""), "wall_s": round(time.perf_counter() - t0, 1)}
        with out.open("a") as f:
            f.write(json.dumps(d) + "\n")
        print(f"[dil-maps] {i + 1}/{len(pts)} {name} RGF {r['rgf']:.3f} -> {res.rgf:.3f}, NMEP "
              f"{r['meta']['nmep_pa'] / 1e5:.2f} -> {res.meta['nmep_pa'] / 1e5:.2f} bar, counted {d['counted_after']} "
              f"({d['wall_s']} s) {d['message_after']}", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
