"""``saml plot --html``: the ``/viz`` forecast view written as one self-contained HTML file for
chosen or worst windows of a data set (for reports and CI artefacts): the page, its script and
style (``model/viz_assets``) inlined, the windows and the model's forecasts embedded as JSON, in
each window's target frame (the target at the origin heading along +x). Nothing is fetched.
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from model.saml.tail_metrics import METRIC_NAMES
from model.scene import AGENT_TYPES
from model.transforms import Sample

ASSETS = Path(__file__).resolve().parent / "viz_assets"


def _xy(arr: np.ndarray) -> tuple[list[float], list[float]]:
    return [round(float(v), 3) for v in arr[:, 0]], [round(float(v), 3) for v in arr[:, 1]]


def window_view(name: str, s: Sample, loc: np.ndarray, prob: np.ndarray, ti: float, category: int,
                metrics: np.ndarray, dt: float) -> dict[str, Any]:
    """One window as the page draws it: a v1-shaped request (agents ``a0`` = the target, lanes),
    the ground truth, and a /predict-shaped response (``loc [K, Tf, 2]``, ``prob [K]``)."""
    agents = []
    for i in range(s.hist.shape[0]):
        mask = s.hist_mask[i].astype(bool)
        if not mask.any():
            continue
        steps = np.nonzero(mask)[0] - (s.hist.shape[1] - 1)
        x, y = _xy(s.hist[i][mask])
        agents.append({"id": f"a{i}", "type": AGENT_TYPES[int(s.agent_type[i])],
                       "t": [round(float(k) * dt, 3) for k in steps], "x": x, "y": y})
    lanes = [{"id": f"l{j}", "points": [[round(float(p[0]), 3), round(float(p[1]), 3)] for p in seg[m]]}
             for j, (seg, m) in enumerate(zip(s.lanes, s.lane_mask.astype(bool))) if m.sum() >= 2]
    fm = s.fut_mask.astype(bool)
    fx, fy = _xy(s.fut[fm])
    order = np.argsort(-prob, kind="stable")
    tf = loc.shape[1]
    modes = []
    for k in order:
        x, y = _xy(loc[k])
        modes.append({"probability": float(prob[k]), "x": x, "y": y, "scale_across": [0.0] * tf})
    response = {"scene_id": s.scene_id, "predictions": [{
        "agent_id": "a0", "t": [round((k + 1) * dt, 3) for k in range(tf)], "modes": modes,
        "tail_index": float(ti), "tail_index_std": None, "tail_category": int(category),
        "metrics": {n: float(v) for n, v in zip(METRIC_NAMES, metrics)}}]}
    return {"name": name, "request": {"scene_id": s.scene_id, "agents": agents, "lanes": lanes},
            "futures": {"a0": {"x": fx, "y": fy}}, "response": response}


def write_forecast_html(windows: list[dict[str, Any]], out: str | Path, card: dict[str, Any],
                        title: str = "SAML forecasts") -> Path:
    """Write the page with ``windows`` (``window_view`` dicts) embedded; returns ``out``."""
    page = (ASSETS / "viz.html").read_text()
    style = (ASSETS / "viz.css").read_text()
    script = (ASSETS / "viz.js").read_text()
    data = json.dumps({"windows": windows, "card": card}).replace("</", "<\\/")
    page = page.replace('<link rel="stylesheet" href="/viz/static/viz.css">', f"<style>\n{style}</style>")
    page = page.replace('<script src="/viz/static/viz.js"></script>',
                        f"<script>window.__SAML_EMBEDDED = {data};</script>\n<script>\n{script}</script>")
    page = page.replace("<title>SAML forecast view</title>", f"<title>{html.escape(title)}</title>")
    page = page.replace('<nav><a href="/viz">scene</a> · <a href="/viz/tail">tail events</a></nav>',
                        f"<nav>{html.escape(title)}</nav>")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page)
    return out
