"""Figures of the test-cell corner study (docs/findings/testcell_corner.md) from the JSON lines
of tools/testcell_corner_study.py in docs/results/testcell_corner/.

    python tools/plot_testcell_corner.py [--dir docs/results/testcell_corner]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

STYLE = {"cold": ("k", "o", "-", "fresh start (mapping sweep)"),
         "up": ("tab:blue", "^", "", "warm, walked up"),
         "down": ("tab:orange", "v", "", "warm, walked down"),
         "long": ("tab:green", "s", "", "80 cycles, no stop test"),
         "cfl04": ("tab:red", "x", "", "CFL 0.4 (default 0.8)"),
         "refine2": ("tab:purple", "+", "", "pipe cells and crank cap / 2"),
         "refine4": ("tab:brown", "*", "", "pipe cells and crank cap / 4"),
         "core": ("tab:gray", "D", "--", "physics core (constant boundaries; not converged at 15 of 16)")}


def load(path: Path) -> list[dict]:
    """Records of one JSON-lines file ([] when absent)."""
    if not path.is_file():
        return []
    return [json.loads(s) for s in path.read_text().splitlines() if s.strip()]


def _series(ax, recs: list[dict], x: str, style: str, scale: float = 1.0) -> None:
    if not recs:
        return
    c, m, ls, lab = STYLE[style]
    recs = sorted(recs, key=lambda r: r["point"][x])
    xs = [r["point"][x] * scale for r in recs]
    ys = [100.0 * r["rgf"] for r in recs]
    ax.plot(xs, ys, color=c, marker=m, ls=ls or "none", label=lab, ms=6 if m not in "x+" else 8, mfc="none")
    bad = [(xx, yy) for xx, yy, r in zip(xs, ys, recs) if r.get("converged", r.get("ok")) is False
           and style == "cold"]
    if bad:
        ax.plot(*zip(*bad), "r*", ms=12, label="not converged (stop test)")


def fig_lines(d: Path, out: Path) -> None:
    """RGF along the MAP line and along the speed line, every check on the same axes."""
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.8))
    ax = axs[0]
    for st, fn in (("cold", "mapline_cold"), ("up", "mapline_up"), ("down", "mapline_down"),
                   ("long", "mapline_long"), ("cfl04", "mapline_cfl04"), ("refine2", "mapline_refine2"),
                   ("core", "mapline_core")):
        _series(ax, load(d / f"{fn}.jsonl"), "p_int_pa", st, 1e-5)
    ax.axhline(40, color="0.6", lw=0.8, ls=":")
    ax.set(xlabel="MAP (bar)", ylabel="true RGF (%)",
           title="2750 rpm, intake adv. 73, exhaust ret. 76 deg, P_exh 1.02 bar")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax = axs[1]
    cold = load(d / "rpmline_cold.jsonl") + load(d / "rpmfine_cold.jsonl")
    seen: dict[str, dict] = {}
    for r in cold:
        seen.setdefault(r["key"], r)
    for st, recs in (("cold", list(seen.values())), ("up", load(d / "rpmfine_up.jsonl")),
                     ("down", load(d / "rpmfine_down.jsonl")), ("long", load(d / "rpm_long.jsonl")),
                     ("cfl04", load(d / "rpm_cfl04.jsonl")), ("refine2", load(d / "rpm_refine2.jsonl")),
                     ("refine4", load(d / "rpm_refine4.jsonl")),
                     ("core", load(d / "rpmline_core.jsonl"))):
        _series(ax, recs, "rpm", st)
    ax.axhline(40, color="0.6", lw=0.8, ls=":")
    ax.set(xlabel="speed (rpm)", ylabel="true RGF (%)", title="MAP 0.87 bar, same phasers and P_exh")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def fig_flows(d: Path, out: Path) -> None:
    """Per-cycle masses (means over the six cylinders) along both lines."""
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.8))
    for ax, fn, x, scale, lab in ((axs[0], "mapline_cold", "p_int_pa", 1e-5, "MAP (bar)"),
                                  (axs[1], "rpmline_cold", "rpm", 1.0, "speed (rpm)")):
        recs = sorted(load(d / f"{fn}.jsonl"), key=lambda r: r["point"][x])
        if not recs:
            continue
        xs = [r["point"][x] * scale for r in recs]
        mg = 1e6
        ax.plot(xs, [r["m_trap_kg"] * mg for r in recs], "k-o", label="trapped at IVC")
        ax.plot(xs, [r["m_resid_kg"] * mg for r in recs], "r-o", label="burned (residual) at IVC")
        ax.plot(xs, [(r["m_trap_kg"] - r["m_resid_kg"]) * mg for r in recs], "b-o", label="fresh charge at IVC")
        ax.plot(xs, [r["exh_backflow_kg"] * mg for r in recs], "m--s", label="exhaust -> cylinder (backflow)")
        ax.plot(xs, [r["int_backflow_kg"] * mg for r in recs], "c--s", label="cylinder -> intake (backflow)")
        ax.set(xlabel=lab, ylabel="mass per cylinder and cycle (mg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left" if x == "rpm" else "upper right")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def fig_other(d: Path, out: Path) -> None:
    """RGF along the phaser line and the back-pressure line (fresh starts)."""
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.2))
    recs = sorted(load(d / "phaseline_cold.jsonl"), key=lambda r: r["point"]["intake_phase_deg"])
    if recs:
        xs = [r["point"]["intake_phase_deg"] + r["point"]["exhaust_phase_deg"] for r in recs]
        axs[0].plot(xs, [100 * r["rgf"] for r in recs], "k-o")
        axs[0].set(xlabel="intake advance + exhaust retard (deg); ip 60..85, ep 63..88",
                   ylabel="true RGF (%)", title="2750 rpm, MAP 0.87, P_exh 1.02 bar")
    recs = sorted(load(d / "pexhline_cold.jsonl"), key=lambda r: r["point"]["p_exh_pa"])
    if recs:
        axs[1].plot([r["pexh_pa"] * 1e-5 for r in recs], [100 * r["rgf"] for r in recs], "k-o")
        axs[1].set(xlabel="achieved P_exh (bar; targets 1.00 and 1.01 end at the open exhaust's 1.013)",
                   ylabel="true RGF (%)", title="2750 rpm, ip 73, ep 76, MAP 0.87")
    for ax in axs:
        ax.axhline(40, color="0.6", lw=0.8, ls=":")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def fig_traces(d: Path, out: Path) -> None:
    """Cylinder 1 around gas-exchange TDC: port pressures and valve flows of the traced points."""
    import numpy as np

    path = d / "traces_rpm.npz"
    if not path.is_file():
        return
    z = np.load(path)
    n = len([k for k in z.files if k.startswith("point_")])
    fig, axs = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    colours = ("tab:red", "tab:blue", "tab:green", "tab:purple")
    for i in range(n):
        pt = z[f"point_{i}"]
        th = z[f"theta_deg_{i}"] % 720.0
        o = np.argsort(th)
        th = th[o]
        lab = f"{pt[0]:.0f} rpm, RGF {100 * pt[5]:.1f} %"
        c = colours[i % len(colours)]
        axs[0].plot(th, z[f"p_exh_port_pa_{i}"][o] / 1e5, color=c, label=f"exhaust port, {lab}")
        axs[0].plot(th, z[f"p_int_port_pa_{i}"][o] / 1e5, color=c, ls="--", label=f"intake port, {lab}")
        axs[1].plot(th, z[f"mdot_exh_kg_s_{i}"][o] * 1e3, color=c, label=f"exhaust valve, {lab}")
        axs[1].plot(th, z[f"mdot_int_kg_s_{i}"][o] * 1e3, color=c, ls="--", label=f"intake valve, {lab}")
        for ax in axs:
            for ev in (pt[6] % 720.0, pt[7] % 720.0):
                ax.axvline(ev, color=c, lw=0.6, ls=":")
    axs[0].set(ylabel="port pressure (bar)", title="MAP 0.87 bar, P_exh 1.02 bar, ip 73, ep 76 deg; "
               "dotted: IVO / EVC")
    axs[1].set(xlabel="crank angle (deg, gas-exchange TDC = 360)", ylabel="into cylinder (g/s)", xlim=(240, 500))
    axs[1].axhline(0.0, color="k", lw=0.6)
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def fig_model(d: Path, out: Path) -> None:
    """Truth and the shipped real-time model (tools/rtmodel_corner_flag_check.py) along three lines."""
    recs = load(d / "model_on_lines.jsonl")
    if not recs:
        return
    panels = (("mapline_cold", lambda r: r["map_pa"] * 1e-5, "MAP (bar)", "2750 rpm, ip 73, ep 76, P_exh 1.02"),
              ("phaseline_cold", lambda r: r["point"]["intake_phase_deg"] + r["point"]["exhaust_phase_deg"],
               "intake advance + exhaust retard (deg)", "2750 rpm, MAP 0.87, P_exh 1.02"),
              ("rpmfine_cold", lambda r: r["point"]["rpm"], "speed (rpm)", "MAP 0.87, ip 73, ep 76"))
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.4))
    for ax, (line, fx, xl, title) in zip(axs, panels):
        rs = sorted([r for r in recs if r["line"] == line] + ([r for r in recs if r["line"] == "rpmline_cold"]
                    if line == "rpmfine_cold" else []), key=fx)
        xs = [fx(r) for r in rs]
        ax.plot(xs, [100 * r["true_rgf"] for r in rs], "k-o", label="test cell (truth)")
        inr = [(fx(r), 100 * r["model_rgf"]) for r in rs if r["model_ok"]]
        fl = [(fx(r), 100 * r["model_rgf"]) for r in rs if not r["model_ok"]]
        if inr:
            ax.plot(*zip(*inr), "bs", label="real-time model, in range")
        if fl:
            ax.plot(*zip(*fl), "s", color="0.6", mfc="none", label="real-time model, flagged")
        ax.set(xlabel=xl, ylabel="RGF (%)", title=title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def fig_collapse(d: Path, out: Path) -> None:
    """True RGF against the re-breathed exhaust mass over the trapped mass, every fresh-start line."""
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for fn, c, lab in (("mapline_cold", "k", "MAP line"), ("phaseline_cold", "tab:blue", "phaser line"),
                       ("pexhline_cold", "tab:orange", "P_exh line"), ("rpmline_cold", "tab:green", "speed line"),
                       ("rpmfine_cold", "tab:green", None)):
        recs = load(d / f"{fn}.jsonl")
        if recs:
            ax.plot([r["exh_backflow_kg"] / r["m_trap_kg"] for r in recs], [100 * r["rgf"] for r in recs], "o",
                    color=c, label=lab, mfc="none" if fn == "rpmfine_cold" else c, ms=5)
    ax.set(xlabel="exhaust -> cylinder re-breathing / trapped mass", ylabel="true RGF (%)",
           title="the corner's lines against their re-breathing")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dir", default="docs/results/testcell_corner")
    args = ap.parse_args(argv)
    d = Path(args.dir)
    fig_lines(d, d / "corner_lines.png")
    fig_flows(d, d / "corner_flows.png")
    fig_other(d, d / "corner_other_lines.png")
    fig_traces(d, d / "corner_traces.png")
    fig_model(d, d / "corner_model.png")
    fig_collapse(d, d / "corner_collapse.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
