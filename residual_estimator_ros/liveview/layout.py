"""The shipped Foxglove layout (config/liveview/rgf_liveview_layout.json) as data.

Pressure traces of cylinder 1 (and 4) over the crank-angle sample index, RGF per cycle
(real-time and estimate with its +/- 1 sigma band, engine mean), status log, diagnostics,
and the newest estimate in full. Written as the layout JSON Foxglove imports
(Layout -> Import from file); ``write_layout`` regenerates the shipped file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .payloads import RGF_ESTIMATE, RGF_REALTIME, STATUS

PRESSURE = "/rgf/pressure"
ESTIMATE = "/rgf/estimate"
DIAGNOSTICS = "/diagnostics"


def _plot(title: str, series: list[dict[str, Any]], x_axis: str = "timestamp", y_label: str = "") -> dict:
    cfg: dict[str, Any] = {"paths": series, "showLegend": True, "legendDisplay": "top", "xAxisVal": x_axis,
                           "isSynced": x_axis == "timestamp"}
    if y_label:
        cfg["yAxisLabel"] = y_label
    return {"type": "panel", "panelType": "Plot", "title": title, "version": 1, "config": cfg}


def layout_dict(cylinders: tuple[int, ...] = (1, 4)) -> dict[str, Any]:
    """The layout as a JSON-able dict (Foxglove layout format, version 1 panels)."""
    traces = _plot("cylinder pressure, newest cycle (Pa over sample: theta = -360 + i * step deg)",
                   [{"value": f"{PRESSURE}{{cylinder=={c}}}.pressure_pa[:]", "label": f"cyl {c}", "enabled": True,
                     "timestampMethod": "receiveTime"} for c in cylinders], x_axis="index", y_label="Pa")
    rgf = _plot("RGF per cycle: real-time and estimate +/- 1 sigma (engine mean)", [
        {"value": f"{RGF_REALTIME}.rgf", "label": "real-time", "enabled": True, "timestampMethod": "receiveTime"},
        {"value": f"{RGF_ESTIMATE}{{cylinder==0}}.rgf", "label": "estimate", "enabled": True,
         "timestampMethod": "receiveTime"},
        {"value": f"{RGF_ESTIMATE}{{cylinder==0}}.rgf_lo", "label": "estimate - 1 sigma", "enabled": True,
         "timestampMethod": "receiveTime"},
        {"value": f"{RGF_ESTIMATE}{{cylinder==0}}.rgf_hi", "label": "estimate + 1 sigma", "enabled": True,
         "timestampMethod": "receiveTime"},
    ], y_label="fraction")
    status = {"type": "panel", "panelType": "RawMessages", "title": "status", "version": 1,
              "config": {"topicPath": STATUS, "expansion": "all"}}
    est = {"type": "panel", "panelType": "RawMessages", "title": "newest estimate", "version": 1,
           "config": {"topicPath": f"{ESTIMATE}{{cylinder==0}}", "expansion": "all"}}
    diag = {"type": "panel", "panelType": "DiagnosticSummary", "title": "diagnostics", "version": 1,
            "config": {"topicToRender": DIAGNOSTICS, "pinnedIds": [], "hardwareIdFilter": "", "sortByLevel": True}}
    return _sdk_layout(traces, rgf, status, est, diag)


def _sdk_layout(traces: dict, rgf: dict, status: dict, est: dict, diag: dict) -> dict[str, Any]:
    """Arrange the panels with foxglove-sdk's layout classes, so the file is in the SDK's format."""
    import foxglove.layouts as fl

    def panel(d: dict) -> "fl.Panel":
        return fl.Panel(panel_type=d["panelType"], config=d["config"], title=d["title"], version=d["version"])

    def col(*items: dict) -> "fl.SplitContainer":
        return fl.SplitContainer(direction="column", items=[fl.SplitItem(content=panel(d)) for d in items])

    lay = fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=col(traces, rgf)),
        fl.SplitItem(proportion=1, content=col(status, est, diag))]))
    return json.loads(lay.to_json())


def layout_topics(d: dict[str, Any] | None = None) -> set[str]:
    """Every topic a layout's panels read (for the test against the advertised channels)."""
    import re

    text = json.dumps(d if d is not None else layout_dict())
    return set(re.findall(r'"(/[a-z_/]+)(?:\{[^"]*\})?(?:\.[^"]*)?"', text))


def write_layout(path: str | Path) -> Path:
    """Write the layout JSON (sorted keys, so the shipped file diffs cleanly)."""
    p = Path(path)
    p.write_text(json.dumps(layout_dict(), indent=2, sort_keys=True) + "\n")
    return p
