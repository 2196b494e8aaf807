"""Base (s10-film, the estimator without a port-fuel model) against this branch (the core's port
fuel film): RMS / bias / worst per set and truth, the decision rule, and per-case errors.

    python docs/results/s10_estfuel/cmp.py
"""
import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
FILM = HERE.parent / "s9_fuelfilm"
SETS = [  # (label, base file, after file)
    ("GM 26 independent", FILM / "film_gm42_l6_independent.json", HERE / "est_gm42_l6_independent.json"),
    ("GM 26 shared", FILM / "film_gm42_l6_shared.json", HERE / "est_gm42_l6_shared.json"),
    ("DD1-DD8 independent", HERE / "base_diesel05_sc_independent.json", HERE / "est_diesel05_sc_independent.json"),
    ("G01-G10 independent", FILM / "film_gdi16_i4_independent.json", HERE / "est_gdi16_i4_independent.json"),
    ("DD1-DD8 shared", HERE / "base_diesel05_sc_shared.json", HERE / "est_diesel05_sc_shared.json"),
    ("G01-G10 shared", FILM / "film_gdi16_i4_shared.json", HERE / "est_gdi16_i4_shared.json"),
]
DECISION = ("GM 26 independent", "GM 26 shared", "DD1-DD8 independent", "G01-G10 independent")


def stats(rows: list[dict]) -> tuple[int, int, float, float, float, str]:
    ok = [r for r in rows if r["converged"]]
    e = [100 * r["error"] for r in ok]
    rms = math.sqrt(sum(x * x for x in e) / len(e)) if e else math.nan
    w = max(ok, key=lambda r: abs(r["error"])) if ok else None
    return len(ok), len(rows), rms, sum(e) / len(e) if e else math.nan, \
        100 * w["error"] if w else math.nan, w["case"] if w else "-"


def load(p: Path) -> list[dict] | None:
    return json.loads(p.read_text()) if p.is_file() else None


def main() -> None:
    rms = {}
    print("| set | base | this branch |\n| --- | --- | --- |")
    for lab, b, a in SETS:
        cells = []
        for p in (b, a):
            d = load(p)
            if d is None:
                cells.append("-")
                continue
            n, t, r, bias, worst, wc = stats(d)
            rms.setdefault(lab, []).append(r)
            cells.append(f"{n}/{t}, {r:.2f} / {bias:+.2f} / {worst:+.2f} ({wc})")
        print(f"| {lab} | {cells[0]} | {cells[1]} |")
    if all(len(rms.get(k, [])) == 2 for k in DECISION):
        worse = [k for k in DECISION if rms[k][1] > rms[k][0] + 0.02]
        ss0 = sum(rms[k][0] ** 2 for k in DECISION)
        ss1 = sum(rms[k][1] ** 2 for k in DECISION)
        print(f"\ndecision: sum of squares {ss0:.3f} -> {ss1:.3f}; worse by > 0.02: {worse or 'none'}")
    for lab, b, a in SETS:
        db, da = load(b), load(a)
        if not db or not da:
            continue
        base = {r["case"]: r for r in db}
        print(f"\n{lab}: case | true % base / after | error base | after | 1-sigma after")
        for r in da:
            q = base.get(r["case"])
            eb = ("%+.2f" % (100 * q["error"]) if q["converged"] else "failed") if q else "-"
            ea = "%+.2f" % (100 * r["error"]) if r["converged"] else "failed"
            tb = 100 * q["rgf_true"] if q else math.nan
            print(f"| {r['case']} | {tb:.2f} / {100 * r['rgf_true']:.2f} | {eb} | {ea} | {100 * r['rgf_sigma']:.2f} |")


if __name__ == "__main__":
    main()
