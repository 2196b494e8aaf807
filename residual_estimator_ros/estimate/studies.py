"""Accuracy studies of the estimator (docs/method.md §3): intrinsic error and input sensitivity.

Both run against the simulated multi-cylinder test cell with perfect sensors.
They are CLI runs (``rgf intrinsic``, ``rgf sensitivity``), never unit tests.
"""

from __future__ import annotations

import math
import os
import sys
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

import numpy as np

from residual_estimator_ros.estimate.co2 import FUELS, stoich_afr
from residual_estimator_ros.estimate.estimator import EstimatorConfig, ResidualEstimator
from residual_estimator_ros.estimate.fox import fox_rgf, overlap_factor
from residual_estimator_ros.estimate.options import IntakeTemperatureSite
from residual_estimator_ros.estimate.testcell_bridge import record_case, window_from_record
from residual_estimator_ros.estimate.uncertainty import apply_perturbation, parameters_for
from residual_estimator_ros.estimate.window import Window


def progress(msg: str) -> None:
    """One progress line on stderr."""
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def fox_for_window(engine: Any, w: Window, fuel: str = "gasoline") -> float:
    """Fox-Cheng-Heywood RGF at the window's operating point (MAP and exhaust pressure as p_i, p_e)."""
    th = np.arange(0.0, 720.0, 0.25)
    ic = engine.intake.cam(w.intake_cam or None)
    ec = engine.exhaust.cam(w.exhaust_cam or None)
    li = ic.lift(th, -w.intake_phase_deg)
    le = ec.lift(th, w.exhaust_phase_deg)
    # overlap sits around gas-exchange TDC = 360 in this 0..720 frame
    of = overlap_factor(th, li, le, engine.intake.diameter_m, engine.exhaust.diameter_m,
                        engine.geometry.displacement_m3, engine.intake.n_valves, engine.exhaust.n_valves)
    phi = stoich_afr(FUELS[fuel]) / w.afr_value()
    return fox_rgf(of, w.rpm, w.map_pa, w.pexh_pa, phi, engine.geometry.compression_ratio)


def _input_errors(seed: int | None, case: str, cfg: EstimatorConfig, eng: Any) -> dict[str, float]:
    """Random input errors of a case (empty without a seed): each input normal with its 1-sigma,
    seeded by (seed, case) so a case draws the same errors in any process and order."""
    if seed is None:
        return {}
    from residual_estimator_ros.estimate.uncertainty import default_sigmas, draw_input_errors

    method = cfg.method.value
    rng = np.random.default_rng([int(seed), zlib.crc32(str(case).encode())])
    return draw_input_errors(rng, cfg.sigmas or default_sigmas(method, eng), method)


def truth_intake_temperature_site(truth_model: str, shared: tuple[str, ...] | None) -> str:
    """Where a test-cell truth measures the intake air temperature it records: the manifold
    (the independent truth), or the air box before the plenum (the shared truth, and the
    independent one with its manifold_temperature sub-model shared); the estimator is told."""
    at_air_box = truth_model == "shared" or "manifold_temperature" in (shared or ())
    return IntakeTemperatureSite.AIR_BOX.value if at_air_box else IntakeTemperatureSite.MANIFOLD.value


def _perturbed(w: Window, model: dict[str, float], errors: dict[str, float]) -> tuple[Window, dict[str, float]]:
    """The window and model assumptions with every drawn input error applied."""
    for name, d in errors.items():
        w, model = apply_perturbation(w, model, name, d)
    return w, model


def _intrinsic_case(args: tuple) -> dict:
    engine_name, case, cfg_kw, cylinder, record_dir, truth_model, cases_file, seed, shared = args
    from residual_estimator_ros.physics.engine_config import load_engine

    t0 = time.perf_counter()
    eng = load_engine(engine_name)
    rec = None
    path = None
    if record_dir:
        from residual_estimator_ros.testcell.fingerprint import model_fingerprint

        # keyed by the model: an edited engine/test-cell/case file or physics never reuses a record
        tag = "" if cases_file is None else f"_{os.path.splitext(os.path.basename(cases_file))[0]}"
        truth_tag = truth_model if shared is None else f"{truth_model}-shared-{'+'.join(sorted(shared)) or 'none'}"
        path = os.path.join(record_dir, f"{engine_name}{tag}_case{case}_{truth_tag}_{model_fingerprint()}.npz")
    if path and os.path.isfile(path):
        from residual_estimator_ros.estimate.testcell_bridge import load_record
        rec = load_record(path)          # cached perfect-sensor record of an earlier run
    if rec is None:
        rec = record_case(engine_name, case, n_cycles=3, perfect=True, truth=truth_model,
                          cases_file=cases_file, shared_sub_models=shared)
        if path:
            os.makedirs(record_dir, exist_ok=True)
            rec.save(path)
    w, truth = window_from_record(rec, cylinder=cylinder)
    cfg = EstimatorConfig(**{"intake_temperature_site": truth_intake_temperature_site(truth_model, shared), **cfg_kw})
    errors = _input_errors(seed, case, cfg, eng)
    w_est, model = _perturbed(w, dict(cfg.model), errors)
    est = ResidualEstimator(eng, cfg).estimate(w_est, model=model)
    try:
        fox = fox_for_window(eng, w)
    except (ValueError, AttributeError) as exc:
        fox = float("nan")
        progress(f"case {case}: Fox correlation unavailable: {exc}")
    return {
        "case": case, "mode": (truth.extra or {}).get("mode", ""),
        # the truth is burned species at IVC, as the published rgf: compare like with like;
        # the "not fresh this cycle" RGF also counts carried-over unburned mixture
        "truth_model": truth_model, "truth_shared_sub_models": list(shared or ()),
        "intake_temperature_site": str(cfg.intake_temperature_site),
        "rgf_true": truth.rgf, "rgf_est": est.rgf, "error": est.rgf - truth.rgf,
        "rgf_est_not_fresh": est.rgf_not_fresh, "error_not_fresh": est.rgf_not_fresh - truth.rgf,
        "converged": est.converged, "status": est.status, "rgf_sigma": est.rgf_sigma,
        "rgf_sigma_inputs": est.rgf_sigma_inputs, "input_errors": errors,
        "rgf_fox": fox, "fox_error": fox - truth.rgf, "pegging_offset_pa": est.pegging_offset_pa,
        "pegging_offset_true_pa": truth.pegging_offset_pa, "iterations": est.iterations,
        "simulations": est.simulations, "estimate_s": est.elapsed_s, "total_s": time.perf_counter() - t0,
        "blow_through_flag": "blow-through" in est.status,
        "pre_ivc_pressure_mismatch_pa": est.pre_ivc_pressure_mismatch_pa,
        "fitted_intake_pressure_pa": est.fitted_intake_pressure_pa,
        "fitted_exhaust_pressure_pa": est.fitted_exhaust_pressure_pa,
        **_breathing(rec, eng),
    }


def _breathing(rec: Any, eng: Any) -> dict:
    """NMEP, MAP and volumetric efficiency (trapped-air based, on ambient density) of a record."""
    try:
        nmep = float(np.mean(rec.nmep_pa))
        air = float(np.mean(rec.airflow_true_kg_s)) / eng.n_cylinders     # kg/s per cylinder
        rpm = float(np.mean(rec.rpm))
        m_cyc = air * 120.0 / rpm
        rho = 1.0e5 / (287.0 * 298.15)
        return {"nmep_bar": nmep / 1e5, "map_bar": float(np.mean(rec.map_true_pa)) / 1e5,
                "ve_ambient": m_cyc / (rho * eng.geometry.displacement_m3),
                "t_int_k": float(np.mean(rec.t_int_k))}
    except (AttributeError, KeyError, TypeError, ValueError):
        return {}


def run_intrinsic(engine_name: str, cases: list[str], cfg_kw: dict, cylinder: int = 0,
                  workers: int | None = None, record_dir: str | None = None,
                  truth: str = "independent", cases_file: str | None = None,
                  input_errors_seed: int | None = None,
                  shared_sub_models: tuple[str, ...] | None = None) -> list[dict]:
    """Intrinsic-error study over the given cases with a process pool; rows in case order.

    ``input_errors_seed``: give every input a random error drawn from its 1-sigma (seeded per
    case) before estimating, so the error is what a user meets and the published 1-sigma
    (inputs and structure) can be checked for calibration; None = perfect inputs.

    ``shared_sub_models``: independent truth only, its sub-models switched back to the shared
    ones (testcell.config.TruthSubModel values; None = the test-cell file's choice).

    ``record_dir``: cache of the test-cell records (written on the first run, read after by
    runs of the same model: the file name carries testcell.fingerprint.model_fingerprint())."""
    workers = workers or os.cpu_count() or 1
    rows: list[dict] = []
    jobs = [(engine_name, c, cfg_kw, cylinder, record_dir, truth, cases_file, input_errors_seed, shared_sub_models)
            for c in cases]
    inputs = "perfect inputs" if input_errors_seed is None else f"random input errors, seed {input_errors_seed}"
    progress(f"intrinsic study: {len(jobs)} cases on {workers} processes, {truth} truth, {inputs}")
    if workers == 1:
        for j in jobs:
            rows.append(_intrinsic_case(j))
            r = rows[-1]
            progress(f"case {r['case']}: true {100 * r['rgf_true']:.2f} % est {100 * r['rgf_est']:.2f} % "
                     f"({r['status']}) [{len(rows)}/{len(jobs)}]")
    else:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            futs = {ex.submit(_intrinsic_case, j): j[1] for j in jobs}
            for f in as_completed(futs):
                try:
                    r = f.result()
                except Exception as exc:  # a crashed case is reported, the study goes on
                    r = {"case": futs[f], "mode": "", "rgf_true": math.nan, "rgf_est": math.nan,
                         "error": math.nan, "converged": False, "status": f"crashed: {exc!r}",
                         "rgf_fox": math.nan, "fox_error": math.nan}
                rows.append(r)
                progress(f"case {r['case']}: true {100 * r['rgf_true']:.2f} % est {100 * r['rgf_est']:.2f} % "
                         f"({r['status']}) [{len(rows)}/{len(jobs)}]")
    order = {c: i for i, c in enumerate(cases)}
    rows.sort(key=lambda r: order[r["case"]])
    return rows


MODE_GROUPS = (("EIVC", "EIVC + DICP"), ("low overlap", "conventional, low overlap"),
               ("high overlap", "conventional, high overlap"), ("DECP", "DECP (exhaust backflow)"),
               ("negative", "negative valve overlap"))


def mode_group(mode: str, case: str) -> str:
    """Plot group of a case from its mode label (falls back on the docs/method.md §3 case numbers)."""
    for key, label in MODE_GROUPS:
        if key.lower() in mode.lower():
            return label
    n = int(case) if str(case).isdigit() else 0
    if 1 <= n <= 13:
        return MODE_GROUPS[0][1]
    if n == 14:
        return MODE_GROUPS[1][1]
    if n == 15:
        return MODE_GROUPS[2][1]
    if 16 <= n <= 22:
        return MODE_GROUPS[3][1]
    return MODE_GROUPS[4][1]


def plot_intrinsic(rows: list[dict], path: str, title: str) -> None:
    """Error vs true RGF by mode (like the paper's Figure 3), with the Fox baseline."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    markers = dict(zip([g[1] for g in MODE_GROUPS], "osD^v"))
    for label in markers:
        sel = [r for r in rows if mode_group(r.get("mode", ""), r["case"]) == label and r["converged"]]
        if sel:
            ax.plot([100 * r["rgf_true"] for r in sel], [100 * r["error"] for r in sel], markers[label],
                    label=label, ms=7)
    fox = [r for r in rows if math.isfinite(r.get("rgf_fox", math.nan))]
    if fox:
        ax.plot([100 * r["rgf_true"] for r in fox], [100 * r["fox_error"] for r in fox], "x", color="0.6",
                label="Fox-Cheng-Heywood 1993 (baseline)")
    for y in (-0.5, 0.5):
        ax.axhline(y, color="r", ls="--", lw=0.8)
    ax.axhline(0, color="k", lw=0.5)
    failed = [r["case"] for r in rows if not r["converged"]]
    if failed:
        ax.text(0.01, 0.02, f"not converged: cases {', '.join(failed)}", transform=ax.transAxes, fontsize=8)
    ax.set_xlabel("true RGF (test cell), %")
    ax.set_ylabel("estimated - true RGF, % RGF")
    ax.set_title(title)
    est_err = [abs(r["error"]) for r in rows if r["converged"]]
    if est_err:
        ax.set_ylim(-max(2.0, 110 * max(est_err)), max(2.0, 110 * max(est_err)))
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------- sensitivity
def _sens_job(args: tuple) -> dict:
    engine_name, w, cfg_kw, nominal_state, name, delta, nominal_rgf, nominal_peg = args
    from residual_estimator_ros.physics.engine_config import load_engine

    eng = load_engine(engine_name)
    est = ResidualEstimator(eng, EstimatorConfig(**cfg_kw))
    w2, m2 = apply_perturbation(w, dict(cfg_kw.get("model", {})), name, delta)
    e = est.estimate(w2, warm=nominal_state, model=m2, compute_sigma=False)
    # a shifted raw trace needs an offset shifted the other way: only the rest is error
    peg_err = e.pegging_offset_pa - nominal_peg + (delta if name == "pegging" else 0.0)
    return {"parameter": name, "delta": delta, "rgf": e.rgf, "d_rgf": e.rgf - nominal_rgf,
            "pegging_error_pa": peg_err, "converged": e.converged,
            "status": e.status}


def run_sensitivity(engine_name: str, case: str, cfg_kw: dict, workers: int | None = None,
                    source: str = "testcell") -> dict:
    """Input-sensitivity study at one case: every applicable parameter, both signs.

    source "testcell": nominal window from the multi-cylinder test cell (perfect
    sensors); "sim": from the core simulation at the case's operating point."""
    from residual_estimator_ros.physics.engine_config import load_engine

    workers = workers or os.cpu_count() or 1
    eng = load_engine(engine_name)
    if source == "sim":
        from residual_estimator_ros.estimate.synthetic import synthetic_window
        from residual_estimator_ros.testcell.cases import load_cases
        progress(f"sensitivity: case {case} window from the core simulation")
        w, truth = synthetic_window(eng, load_cases(engine_name)[str(case)])
    else:
        progress(f"sensitivity: recording case {case} in the test cell")
        rec = record_case(engine_name, case, n_cycles=3, perfect=True)
        w, truth = window_from_record(rec, cylinder=0)
    cfg = EstimatorConfig(**cfg_kw)
    if cfg.pegging == "known" and math.isfinite(truth.pegging_offset_pa):
        cfg_kw = dict(cfg_kw, known_offset_pa=truth.pegging_offset_pa)
        cfg = EstimatorConfig(**cfg_kw)
    nominal = ResidualEstimator(eng, cfg).estimate(w)
    progress(f"nominal: RGF {100 * nominal.rgf:.2f} % (true {100 * truth.rgf:.2f} %), {nominal.status}, "
             f"sigma {100 * nominal.rgf_sigma:.2f} %")
    if not nominal.converged:
        return {"case": case, "nominal": nominal.as_dict(), "rgf_true": truth.rgf, "rows": []}
    params = parameters_for(cfg.method)
    if cfg.method == "port-pressure" and w.p_int_port_pa is None:
        params = [p for p in params if p.name not in ("int_port_gain", "exh_port_gain")]
    autopeg = cfg.pegging == "polyc"
    jobs = [(engine_name, w, cfg_kw, nominal.solver_state, p.name, s * p.study_delta(autopeg), nominal.rgf,
             nominal.pegging_offset_pa) for p in params for s in (1.0, -1.0)]
    rows: list[dict] = []
    with ProcessPoolExecutor(max_workers=workers) as ex:
        futs = [ex.submit(_sens_job, j) for j in jobs]
        for f in as_completed(futs):
            r = f.result()
            rows.append(r)
            progress(f"{r['parameter']} {r['delta']:+g}: dRGF {100 * r['d_rgf']:+.3f} % "
                     f"[{len(rows)}/{len(jobs)}]")
    order = {p.name: i for i, p in enumerate(params)}
    rows.sort(key=lambda r: (order[r["parameter"]], -r["delta"]))
    labels = {p.name: p.label for p in params}
    summary = []
    for p in params:
        pr = [r for r in rows if r["parameter"] == p.name]
        summary.append({"parameter": p.name, "label": labels[p.name], "delta": p.study_delta(autopeg),
                        "unit": p.unit,
                        "abs_d_rgf": max(abs(r["d_rgf"]) for r in pr) if all(r["converged"] for r in pr)
                        else math.nan,
                        "pegging_error_pa": max(abs(r["pegging_error_pa"]) for r in pr),
                        "converged": all(r["converged"] for r in pr),
                        # the signs that did converge, so a plot can show them beside the failure
                        "abs_d_rgf_converged": max((abs(r["d_rgf"]) for r in pr if r["converged"]),
                                                   default=math.nan),
                        "failed_deltas": [r["delta"] for r in pr if not r["converged"]],
                        "linear_sigma_contribution": nominal.rgf_sigma_contributions.get(p.name, math.nan)})
    return {"case": case, "source": source, "rgf_true": truth.rgf, "nominal": nominal.as_dict(), "rows": rows,
            "summary": summary, "config": {k: v for k, v in cfg_kw.items() if k != "model"}}


def plot_sensitivity(result: dict, path: str, title: str, autopeg: bool) -> None:
    """Bar plots like the paper's Figure 5: |dRGF| per parameter (and pegging error with auto-pegging)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["summary"]
    n = 2 if autopeg else 1
    fig, axes = plt.subplots(n, 1, figsize=(10, 4.2 * n), squeeze=False)
    labels = [f"{r['label']} ({r['delta']:g} {r['unit']})" for r in s]
    y = np.arange(len(s))
    ax = axes[0, 0]
    ok = [math.isfinite(r["abs_d_rgf"]) for r in s]
    ax.barh(y, [100 * r["abs_d_rgf"] if good else 0 for r, good in zip(s, ok)], color="C0")
    # A perturbation whose estimate failed is shown, not hidden as a zero bar: the signs that
    # converged in grey, and the failed sign named.
    for yi, r, good in zip(y, s, ok):
        if good:
            continue
        part = r.get("abs_d_rgf_converged", math.nan)
        ax.barh(yi, 100 * part if math.isfinite(part) else 0, color="0.7", hatch="//")
        failed = ", ".join(f"{d:+g}" for d in r.get("failed_deltas", []))
        ax.annotate(f"failed at {failed}", (100 * part if math.isfinite(part) else 0, yi),
                    xytext=(4, 0), textcoords="offset points", va="center", fontsize=7, color="C3")
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("|delta RGF|, % RGF")
    ax.set_title(title)
    ax.grid(axis="x", alpha=0.3)
    if autopeg:
        ax2 = axes[1, 0]
        ax2.barh(y, [r["pegging_error_pa"] / 1e3 for r in s], color="C1")
        ax2.set_yticks(y, labels, fontsize=7)
        ax2.invert_yaxis()
        ax2.set_xlabel("|pegging error|, kPa")
        ax2.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
