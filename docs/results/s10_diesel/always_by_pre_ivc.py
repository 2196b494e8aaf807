"""Offline control of docs/findings/intrinsic_error.md (session 10, s10-diesel): per point, the
converged one of the default (b+c) and the mode-a run with the smaller |pre-IVC pressure mismatch|.

Run from the checkout root: python docs/results/s10_diesel/always_by_pre_ivc.py"""

from __future__ import annotations

import json
import math

DIR = "docs/results/s10_diesel"
SETS = [("GM ind", "pre_gm_ind", "modea_gm_ind"), ("GM sh", "pre_gm_sh", "modea_gm_sh"),
        ("DD ind", "fin_dd_ind", "modea_dd_ind"), ("DD sh", "fin_dd_sh", "modea_dd_sh"),
        ("G ind", "pre_g_ind", "modea_g_ind")]


def load(name: str) -> dict[str, dict]:
    """Rows of one run by case."""
    with open(f"{DIR}/{name}.json") as f:
        return {r["case"]: r for r in json.load(f)}


def stats(rows: list[dict]) -> tuple[int, float, float]:
    """(converged, RMS, bias) over the converged rows, fraction RGF."""
    e = [r["error"] for r in rows if r["converged"]]
    return len(e), math.sqrt(sum(x * x for x in e) / len(e)), sum(e) / len(e)


def main() -> None:
    for name, f_bc, f_a in SETS:
        bc, a = load(f_bc), load(f_a)
        chosen = []
        for k in bc:
            cand = [r for r in (bc[k], a[k]) if r["converged"]] or [bc[k]]
            chosen.append(min(cand, key=lambda r: abs(r["pre_ivc_pressure_mismatch_pa"])))
        n_a = sum(1 for k, r in zip(bc, chosen) if r is a[k])
        line = [name]
        for label, rows in (("bc", list(bc.values())), ("a", list(a.values())), ("always", chosen)):
            n, rms, bias = stats(rows)
            line.append(f"{label} {n}/{len(rows)} {100 * rms:.3f} {100 * bias:+.3f}")
        pre = sorted(abs(r["pre_ivc_pressure_mismatch_pa"]) / 1e3 for r in bc.values() if r["converged"])
        print(" | ".join(line) + f" (a taken at {n_a}); bc |pre-IVC| median {pre[len(pre) // 2]:.1f}, "
              f"max {pre[-1]:.1f} kPa")


if __name__ == "__main__":
    main()
