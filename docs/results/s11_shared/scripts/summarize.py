# ruff: noqa: E501, E741
"""Per-case term audit of the shared truth (session 11): the audit_*.jsonl rows merged per case,
written as docs/results/s11_shared/terms_<set>.json and printed as markdown rows."""
import json
import glob
import math
import numpy as np

rows = {}
for f in sorted(glob.glob("docs/results/s11_shared/audit_*.jsonl")):
    for l in open(f):
        r = json.loads(l)
        rows.setdefault(r["record"], {}).update({k: v for k, v in r.items() if not (isinstance(v, dict) and "error_pct" not in v)})

def setname(rec):
    return "gm26" if rec.startswith("gm42") else ("dd" if rec.startswith("diesel") else "g")

out = {"gm26": [], "dd": [], "g": []}
for rec, r in rows.items():
    d = r.get("default")
    case = rec.split("_case")[1].split("_")[0]
    row = {"case": case, "record": rec, "rgf_true_pct": 100 * r["rgf_true"]}
    if d and "compression" in d:
        ivc = d["compression"]["angles"][2]
        row.update({
            "error_pct": d["error_pct"], "status": d["status"],
            "m_trap_core_minus_true_pct": 100 * (d["m_trap_core_mg"] / d["m_trap_true_mg"] - 1),
            "m_burned_core_minus_true_mg": d["m_burned_core_mg"] - d["m_resid_true_mg"],
            "t_ivc_core_k": ivc["t_core_k"], "t_ivc_true_k": r["t_ivc_true_k"],
            "t_ivc_core_minus_true_k": ivc["t_core_k"] - r["t_ivc_true_k"],
            "p_ivc_core_minus_true_kpa": ivc["p_core_kpa"] - r["p_ivc_true_kpa"],
            "pegging_offset_pa": 1e3 * d["pegging_offset_kpa"], "p_int_minus_map_kpa": d["p_int_minus_map_kpa"],
            "p_exh_minus_measured_kpa": d["p_exh_minus_measured_kpa"], "backflow_area_scale": d["backflow_area_scale"],
            "ht_mult_exh": d["ht_mult_exh"], "resid_mode": d["resid_mode"]})
    for v in ("peg_true", "no_ht_fit", "int_trace", "both_traces"):
        if v in r and "error_pct" in r[v]:
            row[f"error_{v}_pct"] = r[v]["error_pct"]
    out[setname(rec)].append(row)

def key(c):
    s = "".join(ch for ch in c["case"] if ch.isdigit())
    return int(s) if s else 0

for k in out:
    out[k].sort(key=key)
    json.dump(out[k], open(f"docs/results/s11_shared/terms_{k}.json", "w"), indent=1, default=float)

def f(x, fmt="%+.2f"):
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else fmt % x

for k in out:
    print(f"\n### {k}\n| case | true % | error % | dT_IVC K | dm_trap % | d burned mg | peg Pa | P_int-MAP kPa | b | HT mult | peg true | HT not fitted | port traces |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for c in out[k]:
        print(f"| {c['case']} | {c['rgf_true_pct']:.2f} | {f(c.get('error_pct'))} | {f(c.get('t_ivc_core_minus_true_k'), '%+.1f')} | "
              f"{f(c.get('m_trap_core_minus_true_pct'))} | {f(c.get('m_burned_core_minus_true_mg'), '%+.1f')} | {f(c.get('pegging_offset_pa'), '%+.0f')} | "
              f"{f(c.get('p_int_minus_map_kpa'), '%+.1f')} | {f(c.get('backflow_area_scale'), '%.2f')} | {f(c.get('ht_mult_exh'), '%.2f')} | "
              f"{f(c.get('error_peg_true_pct'))} | {f(c.get('error_no_ht_fit_pct'))} | {f(c.get('error_both_traces_pct'))} |")
    e = np.array([c["error_pct"] for c in out[k] if "error_pct" in c])
    dT = np.array([c["t_ivc_core_minus_true_k"] for c in out[k] if "error_pct" in c])
    dm = np.array([c["m_trap_core_minus_true_pct"] for c in out[k] if "error_pct" in c])
    if len(e) > 2:
        print(f"n {len(e)} RMS {np.sqrt(np.mean(e**2)):.2f} bias {e.mean():+.2f}; corr(err, dT_IVC) {np.corrcoef(e, dT)[0,1]:+.2f}, corr(err, dm_trap) {np.corrcoef(e, dm)[0,1]:+.2f}; mean dT {dT.mean():+.1f} K")
    for v in ("peg_true", "no_ht_fit", "int_trace", "both_traces"):
        ev = np.array([c[f"error_{v}_pct"] for c in out[k] if f"error_{v}_pct" in c])
        if len(ev):
            base = np.array([c["error_pct"] for c in out[k] if f"error_{v}_pct" in c])
            print(f"  {v}: n {len(ev)} RMS {np.sqrt(np.mean(ev**2)):.2f} bias {ev.mean():+.2f} (same cases default RMS {np.sqrt(np.mean(base**2)):.2f} bias {base.mean():+.2f})")
